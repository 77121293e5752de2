"""MIME (Sharma et al. 2018): Baxter demos as videos with joint-angle and gripper streams at 100 Hz.

Layout: `<task>/<demo>/` folders holding `hd_kinect_rgb.mp4` (the human demo),
`rd_kinect_rgb.mp4` (the robot demo), `RD_sk_left_rgb.mp4`, `RD_sk_right_rgb.mp4`,
`joint_angles.txt` (one Python dict literal per line, parsed with
`ast.literal_eval`, never `eval`; lines holding only gripper-finger keys are
skipped), `left_gripper.txt` and `right_gripper.txt` (one number per line). Every
MIME demo ends in success and none carries a label, so the first success frame
comes from a rule the user picks (`success_rule=`), recorded with each demo:

- `last-fraction:F`: the last F of the frames;
- `frame:N` / `time:S`: from frame N of the video, or from S seconds into it (with
  `fps=`, N and S still name the video's own frames and clock; see `demos/video.py`);
- `gripper-release`: from the last opening of the active arm's gripper (the gripper
  whose reading varies most; opening = rising through the middle of its range);
- `still`: from the start of the final motionless segment of the joint angles.

The text streams are taken as sampled at 100 Hz from the video's first frame.
Without a rule the demos are unlabelled.
"""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np

from tasksuccess.demos.demo import Demo
from tasksuccess.demos.formats import non_negative_number, register_format
from tasksuccess.demos.lazy import DemoEntry
from tasksuccess.demos.video_files import Video, checked_fps, read_video, video_frame_count
from tasksuccess.core.errors import ConfigError, DataError

JOINTS_FILE = "joint_angles.txt"
CAMERAS = {"rd_kinect": "rd_kinect_rgb.mp4", "hd_kinect": "hd_kinect_rgb.mp4", "sk_left": "RD_sk_left_rgb.mp4",
           "sk_right": "RD_sk_right_rgb.mp4"}
STREAM_HZ = 100.0
STILL_SHARE = 0.05  # slower than this share of the demo's peak joint speed counts as motionless
SUCCESS_RULES = ("last-fraction:F", "frame:N", "time:S", "gripper-release", "still")


def is_mime_demo(folder: Path) -> bool:
    return folder.is_dir() and (folder / JOINTS_FILE).is_file()


def holds_mime(path: Path) -> bool:
    return path.is_dir() and (is_mime_demo(path) or any(is_mime_demo(child) for child in path.iterdir()))


def read_joint_angles(path: Path) -> np.ndarray:
    """Joint angles, samples x joints, in the order of the first line's keys."""
    rows, keys = [], None
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as error:
        raise DataError(f"{path}: cannot be read ({error})") from None
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            values = ast.literal_eval(line.strip())
        except (ValueError, SyntaxError, MemoryError, RecursionError):
            raise DataError(f"{path}: line {number} is not a dict literal") from None
        if not isinstance(values, dict):
            raise DataError(f"{path}: line {number} is not a dict literal")
        joints = {key: value for key, value in values.items() if "gripper" not in str(key)}
        if not joints:  # a line of gripper-finger readings only
            continue
        keys = keys or sorted(joints)
        try:
            rows.append([float(joints[key]) for key in keys])
        except (KeyError, TypeError, ValueError):
            raise DataError(f"{path}: line {number} does not hold the joints of line 1 as numbers") from None
    if not rows:
        raise DataError(f"{path}: holds no joint angles")
    return np.asarray(rows)


def read_numbers(path: Path) -> np.ndarray:
    try:
        return np.asarray([float(line) for line in path.read_text(encoding="utf-8").split()], dtype=np.float64)
    except (OSError, UnicodeDecodeError) as error:
        raise DataError(f"{path}: cannot be read ({error})") from None
    except ValueError as error:
        raise DataError(f"{path}: not one number per line ({error})") from None


def _last_release(gripper: np.ndarray) -> int | None:
    """The sample at which the gripper last rose through the middle of its range."""
    middle = (gripper.min() + gripper.max()) / 2
    above = gripper > middle
    rises = np.flatnonzero(~above[:-1] & above[1:]) + 1
    return int(rises[-1]) if len(rises) else None


def _start_of_stillness(joints: np.ndarray) -> int:
    speed = np.linalg.norm(np.diff(joints, axis=0), axis=1)
    moving = np.flatnonzero(speed > STILL_SHARE * speed.max()) if speed.size and speed.max() > 0 else np.array([])
    return int(moving[-1]) + 1 if len(moving) else 0


def boundary_time(rule: str, folder: Path) -> float:
    """Seconds from the video's start at which success begins under a time, gripper-release or still rule."""
    if rule == "gripper-release":
        grippers = {side: read_numbers(folder / f"{side}_gripper.txt") for side in ("left", "right")
                    if (folder / f"{side}_gripper.txt").is_file()}
        if not grippers:
            raise DataError(f"{folder}: gripper-release needs left_gripper.txt or right_gripper.txt")
        side, gripper = max(grippers.items(), key=lambda item: item[1].std() if item[1].size else -1)
        sample = _last_release(gripper) if gripper.size > 1 else None
        if sample is None:
            raise DataError(f"{folder / f'{side}_gripper.txt'}: the gripper never opens; pick another success rule")
        return sample / STREAM_HZ
    if rule == "still":
        return _start_of_stillness(read_joint_angles(folder / JOINTS_FILE)) / STREAM_HZ
    return _number(rule.partition(":")[2], rule)  # time:S


def _number(text: str, rule: str) -> float:
    number, problem = non_negative_number(text)
    if problem == "not a number":
        raise ConfigError(f"success rule {rule!r} needs a number after ':'; rules: {', '.join(SUCCESS_RULES)}")
    if number is None:
        raise ConfigError(f"success rule {rule!r}: the number must be 0 or more")
    return number


def success_labels(rule: str, folder: Path, video: Video) -> np.ndarray:
    """Each kept frame's label under `rule`; frame numbers and times name the source video's frames.

    A boundary past the video's last frame is an error: every MIME demo succeeds,
    so reading it as 'never succeeds' would be a silent wrong label.
    """
    kind, _, value = rule.partition(":")
    count = len(video.source_times)
    if kind == "last-fraction":
        fraction = _number(value, rule)
        if not 0 < fraction <= 1:
            raise ConfigError(f"success rule {rule!r}: the fraction must be in (0, 1]")
        labels = np.zeros(len(video.frames), dtype=bool)
        labels[int(round(len(video.frames) * (1 - fraction))):] = True
        return labels
    if kind == "frame":
        number = _number(value, rule)
        if not number.is_integer():
            raise ConfigError(f"success rule {rule!r}: the frame must be a whole number")
        if number >= count:
            raise ConfigError(f"{folder}: success rule {rule!r} is past the video's last frame "
                              f"(it has {count} frames, 0 to {count - 1})")
        return video.success_from(int(number), f"{folder}: success rule {rule!r}")
    if kind in ("time", "gripper-release", "still"):
        seconds = boundary_time(rule, folder)
        first = video.frame_at_time(seconds)
        if first is None:
            error = ConfigError if kind == "time" else DataError
            raise error(f"{folder}: success rule {rule!r} puts the first success at {seconds:g} s, after the video's "
                        f"last frame (at {video.source_times[-1]:.3f} s)")
        return video.success_from(first, f"{folder}: success rule {rule!r}")
    raise ConfigError(f"unknown success rule {rule!r}; rules: {', '.join(SUCCESS_RULES)}")


def read_mime_demo(folder: Path, camera: str = "rd_kinect", success_rule: str | None = None,
                   fps: float | None = None, image_size: int | None = None) -> Demo:
    if camera not in CAMERAS:
        raise ConfigError(f"unknown MIME camera {camera!r}; cameras: {', '.join(CAMERAS)}")
    video = read_video(folder / CAMERAS[camera], fps=fps, image_size=image_size)
    read_joint_angles(folder / JOINTS_FILE)  # a broken stream is an error whatever the rule
    success = success_labels(success_rule, folder, video) if success_rule else None
    task = folder.parent.name
    return Demo(video.frames, success, fps=video.fps, task=task, name=f"{task}-{folder.name}", source=str(folder),
                camera=camera, times=video.times,
                metadata={"format": "mime", "success_rule": success_rule, **video.timing_metadata(),
                          "first_success_s": (float(video.times[np.argmax(success)])
                                              if success is not None and success.any() else None)})


# Priority 30: before the video format (40), since a MIME demo folder also holds mp4s.
@register_format("mime", detect=holds_mime, priority=30,
                 description="MIME: <task>/<demo>/ with Kinect and hand-camera mp4s, joint_angles.txt, grippers",
                 option_help={"camera": "rd_kinect (default), hd_kinect, sk_left or sk_right",
                              "success_rule": "where success starts: last-fraction:F, frame:N, time:S, gripper-release "
                                              "or still (default: unlabelled)",
                              "fps": "resample to this frame rate (default: the video's own)"})
def find_mime(path: Path, camera: str = "rd_kinect", success_rule: str | None = None,
              fps: float | None = None) -> list[DemoEntry]:
    """A MIME demo folder, or a task folder of them, read from `camera`; labelled by `success_rule` when given."""
    from tasksuccess.demos.kitchen import natural_key

    fps = checked_fps(fps)
    folders = [path] if is_mime_demo(path) else sorted((child for child in path.iterdir() if is_mime_demo(child)),
                                                      key=lambda child: natural_key(child.name))
    if camera not in CAMERAS:
        raise ConfigError(f"unknown MIME camera {camera!r}; cameras: {', '.join(CAMERAS)}")
    return [DemoEntry(f"{folder.parent.name}-{folder.name}", str(folder),
                      lambda size, folder=folder: read_mime_demo(folder, camera, success_rule, fps, size),
                      frames=video_frame_count(folder / CAMERAS[camera], fps), labelled=bool(success_rule))
            for folder in folders]
