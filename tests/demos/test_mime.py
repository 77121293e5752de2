"""The MIME reader: a demo folder's videos, labelled by a success rule or by the gripper and joint streams."""

import numpy as np
import pytest
from helpers.videos import write_mime_demo

from tasksuccess.core.errors import ConfigError, DataError
from tasksuccess.demos import detect_format, read_demos
from tasksuccess.demos.formats import find_demos


@pytest.fixture
def mime_task(tmp_path):
    task = tmp_path / "4"
    write_mime_demo(task / "4329Aug02")
    write_mime_demo(task / "4330Aug02", still_from=1.0, release_at=0.8)
    return task


@pytest.mark.parametrize("rule, first", [("last-fraction:0.25", [15, 15]), ("frame:5", [5, 5]), ("time:1.0", [10, 10]),
                                         ("gripper-release", [12, 8]), ("still", [15, 10])])
def test_each_success_rule_sets_the_boundary_from_its_stream(mime_task, rule, first):
    demos = read_demos(mime_task, success_rule=rule)
    assert detect_format(mime_task) == "mime"
    assert [demo.success_index for demo in demos] == first
    assert all(demo.success[demo.success_index:].all() and demo.metadata["success_rule"] == rule for demo in demos)
    assert [demo.name for demo in demos] == ["4-4329Aug02", "4-4330Aug02"] and demos[0].task == "4"


def test_the_camera_fps_and_labels_come_from_the_video_and_the_rule(mime_task):
    robot, = read_demos(mime_task / "4329Aug02")
    assert not robot.labelled and robot.camera == "rd_kinect" and robot.fps == 10 and len(robot) == 20
    hand, = read_demos(mime_task / "4329Aug02", camera="sk_left", fps=5, success_rule="time:1.0")
    assert hand.camera == "sk_left" and len(hand) == 10 and hand.success_index == 5
    assert not np.array_equal(hand.frames[0], robot.frames[0])  # another camera's video


def test_bad_mime_inputs_name_the_file_or_the_rule(mime_task):
    demo = mime_task / "4329Aug02"
    with open(demo / "joint_angles.txt", "a") as file:
        file.write("__import__('os').system('echo pwned')\n")
    with pytest.raises(DataError, match=r"joint_angles.txt: line 202 is not a dict literal"):
        read_demos(demo)
    (demo / "joint_angles.txt").write_text("{'left_s0': 0.1}\n")
    (demo / "rd_kinect_rgb.mp4").unlink()
    with pytest.raises(DataError, match="rd_kinect_rgb.mp4: no such video file"):
        read_demos(demo)
    with pytest.raises(ConfigError, match="unknown success rule 'last:3'"):
        read_demos(mime_task / "4330Aug02", success_rule="last:3")
    with pytest.raises(ConfigError, match="unknown MIME camera"):
        read_demos(mime_task / "4330Aug02", camera="top")
    (mime_task / "4330Aug02" / "left_gripper.txt").write_text("0\n" * 200)
    (mime_task / "4330Aug02" / "right_gripper.txt").write_text("0\n" * 200)
    with pytest.raises(DataError, match="the gripper never opens"):
        read_demos(mime_task / "4330Aug02", success_rule="gripper-release")


def test_frame_and_time_rules_name_the_videos_own_frames_when_resampled(mime_task):
    demo = mime_task / "4329Aug02"
    # frame 6 of the 10 fps video is at 0.6 s: at 4 fps the first tick showing it is at 0.75 s (frame 3)
    resampled, = read_demos(demo, fps=4, success_rule="frame:6")
    assert len(resampled) == 8 and resampled.success_index == 3
    timed, = read_demos(demo, fps=4, success_rule="time:0.6")
    assert timed.success_index == 3 and timed.metadata["first_success_s"] == pytest.approx(0.75)
    np.testing.assert_allclose(timed.times, np.arange(8) / 4)  # the ticks kept, for predict's time column
    whole, = read_demos(demo, success_rule="time:0.49")  # within half a frame of frame 5: the frame shown then
    assert whole.success_index == 5 and whole.metadata["variable_frame_rate"] is False


def test_each_entry_says_whether_its_demo_is_labelled_before_it_is_decoded(mime_task):
    """A success rule labels every MIME demo; without one none is labelled."""
    for options, expected in (({}, [False, False]), ({"success_rule": "frame:5"}, [True, True])):
        entries = find_demos(mime_task, **options)
        assert [entry.labelled for entry in entries] == [entry.load(None).labelled for entry in entries] == expected
