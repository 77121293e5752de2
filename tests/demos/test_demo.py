import numpy as np
import pytest

from tasksuccess.demos.demo import Demo
from tasksuccess.core.errors import DataError


def test_progress_runs_from_zero_at_first_frame_to_one_at_last():
    demo = Demo(np.zeros((5, 8, 8, 3), np.uint8), np.array([0, 0, 0, 1, 1], bool))
    np.testing.assert_allclose(demo.timing, [0.0, 0.25, 0.5, 0.75, 1.0])
    single = Demo(np.zeros((1, 8, 8, 3), np.uint8), np.array([True]))
    np.testing.assert_allclose(single.timing, [0.0])


def test_success_index_is_first_success_frame_or_none():
    frames = np.zeros((4, 8, 8, 3), np.uint8)
    assert Demo(frames, np.array([0, 0, 1, 1], bool)).success_index == 2
    assert Demo(frames, np.zeros(4, bool)).success_index is None
    assert Demo(frames, None).success_index is None


def test_without_labels_drops_labels_and_keeps_frames():
    demo = Demo(np.ones((3, 8, 8, 3), np.uint8), np.array([0, 1, 1], bool), name="a")
    unlabelled = demo.without_labels()
    assert unlabelled.success is None and not unlabelled.labelled
    assert demo.labelled
    np.testing.assert_array_equal(unlabelled.frames, demo.frames)


@pytest.mark.parametrize(
    "frames, labels, message",
    [
        (np.zeros((3, 8, 8), np.uint8), None, "T x H x W x 3"),
        (np.zeros((0, 8, 8, 3), np.uint8), None, "at least one frame"),
        (np.zeros((3, 8, 8, 3), np.float32), None, "uint8"),
        (np.zeros((3, 8, 8, 3), np.uint8), np.zeros(2, bool), "2 labels for 3 frames"),
    ],
)
def test_malformed_demo_is_refused_with_reason(frames, labels, message):
    with pytest.raises(DataError, match=message):
        Demo(frames, labels, name="bad")


def test_a_demo_carries_other_cameras_checked_like_its_frames():
    frames = np.zeros((4, 8, 8, 3), dtype=np.uint8)
    demo = Demo(frames, np.array([0, 0, 1, 1], bool), camera="front", views={"wrist": np.ones((4, 6, 6, 3), np.uint8)})
    assert demo.cameras == ["front", "wrist"] and demo.camera_frames("wrist").shape == (4, 6, 6, 3)
    assert demo.without_labels().views.keys() == {"wrist"}
    with pytest.raises(DataError, match="no camera 'top'"):
        demo.camera_frames("top")
    with pytest.raises(DataError, match="view 'wrist' has 3 frames"):
        Demo(frames, None, views={"wrist": np.ones((3, 6, 6, 3), np.uint8)})
    with pytest.raises(DataError, match="name of the main camera"):
        Demo(frames, None, views={"main": frames})
