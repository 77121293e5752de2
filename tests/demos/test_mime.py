import numpy as np
import pytest
from test_video import smooth_frames

from tasksuccess.demos import detect_format, read_demos
from tasksuccess.demos.video_files import write_video
from tasksuccess.core.errors import ConfigError, DataError

JOINTS = ["left_s0", "left_s1", "right_s0", "right_s1"]


def write_mime_demo(folder, seconds: float = 2.0, fps: int = 10, still_from: float = 1.5, release_at: float = 1.2):
    """A MIME demo folder: videos, joint angles moving until `still_from`, the left gripper opening at `release_at`."""
    folder.mkdir(parents=True)
    frames = smooth_frames(int(seconds * fps))
    for name in ("rd_kinect_rgb.mp4", "hd_kinect_rgb.mp4", "RD_sk_left_rgb.mp4", "RD_sk_right_rgb.mp4"):
        write_video(folder / name, frames if name.startswith("rd") else frames[:, ::-1].copy(), fps=fps)
    samples = int(seconds * 100)
    lines = []
    for index in range(samples):
        angle = min(index, int(still_from * 100)) * 0.01
        lines.append(repr({name: angle * (offset + 1) for offset, name in enumerate(JOINTS)}))
        if index == 3:
            lines.append(repr({"left_gripper_finger": 0.5}))  # a line of gripper-finger keys only: skipped
    (folder / "joint_angles.txt").write_text("\n".join(lines) + "\n")
    left = [0.0 if index < release_at * 100 else 100.0 for index in range(samples)]
    (folder / "left_gripper.txt").write_text("\n".join(f"{value:g}" for value in left) + "\n")
    (folder / "right_gripper.txt").write_text("\n".join("50" for _ in range(samples)) + "\n")
    return folder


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
