"""fit and adapt say how often the members decide differently on the target frames, and warn when it is often."""

import warnings

import numpy as np
import pytest
from helpers.demos import square_demo

from tasksuccess.decision import disagreement
from tasksuccess.core.errors import DataWarning
from tasksuccess.training import fit
from tasksuccess.training.adapt import adapt_to_target


@pytest.fixture(scope="module")
def trained(square_demos_module):
    return fit("fcn", square_demos_module, epochs=1, image_size=64, width=8, folds=3, seed=0, progress=False)


@pytest.fixture(scope="module")
def square_demos_module():
    return [square_demo(index) for index in range(4)]


def test_the_share_of_target_frames_the_members_decide_differently_on_is_kept_and_warned_of_above_the_bound(
        trained, monkeypatch):
    target = [square_demo(index, seed=3).without_labels() for index in range(2)]
    monkeypatch.setattr(disagreement, "UNSURE_TARGET_SHARE", 1.0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        adapted = adapt_to_target(trained, target)
    assert not [warning for warning in caught if "decide differently" in str(warning.message)]
    record = adapted.training.target_agreement
    share = np.concatenate([adapted.predict_uncertain(demo) for demo in target]).mean()
    assert record["members_disagree_on"] == pytest.approx(share) and record["frames"] == 48
    assert record["unsure"] is False and record["decoder"] == adapted.decoder

    monkeypatch.setattr(disagreement, "UNSURE_TARGET_SHARE", -1.0)
    with pytest.warns(DataWarning, match="decide differently on .* of the 48 target frames"):
        adapted = adapt_to_target(trained, target)
    assert adapted.training.target_agreement["unsure"] is True


def test_without_target_frames_nothing_is_claimed(trained):
    assert "target_agreement" not in trained.training
