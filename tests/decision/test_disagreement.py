"""The frames a model is unsure of: its members fall on both sides of the threshold."""

import numpy as np

from tasksuccess.decision import TemporalFilter
from tasksuccess.decision.disagreement import UNSURE_TARGET_SHARE, members_disagree, unsure_warning


def test_a_frame_is_uncertain_only_where_the_members_fall_on_both_sides_of_the_threshold():
    members = np.array([[0.1, 0.7, 0.9, 0.4],
                        [0.2, 0.3, 0.8, 0.45],
                        [0.1, 0.8, 0.95, 0.49]])
    np.testing.assert_array_equal(members_disagree(members, "frame", None, 0.5), [False, True, False, False])
    np.testing.assert_array_equal(members_disagree(members, "frame", None, 0.42), [False, True, False, True])
    assert not members_disagree(members[:1], "frame", None, 0.5).any()  # one network is never unsure


def test_each_member_is_decoded_as_the_model_decodes_an_episode():
    temporal_filter = TemporalFilter(0.05, 0.001, 0.001, 0.25)
    members = np.array([[0.1, 0.1, 0.1, 0.1, 0.6], [0.1, 0.1, 0.1, 0.1, 0.9]])  # agree frame by frame
    filtered = np.stack([temporal_filter.filter(member) for member in members]) >= 0.5
    expected = filtered.any(axis=0) & ~filtered.all(axis=0)
    np.testing.assert_array_equal(members_disagree(members, "filter", temporal_filter, 0.5), expected)
    assert not np.array_equal(expected, members_disagree(members, "frame", None, 0.5))


def test_the_warning_comes_only_above_the_share_and_with_several_networks():
    assert unsure_warning(UNSURE_TARGET_SHARE, 3, 100) is None
    assert unsure_warning(0.5, 1, 100) is None
    message = unsure_warning(0.25, 3, 80)
    assert "25% of the 80 target frames" in message and "tasksuccess label" in message
