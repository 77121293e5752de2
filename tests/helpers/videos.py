"""Video files and video folders: square demos and smooth clips as mp4, turned and variable-rate videos, MIME demos."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import av
import numpy as np
from helpers.demos import square_demo
from helpers.files import write_csv
from helpers.images import smooth_frames

from tasksuccess.demos.video_files import write_video


def square_videos(folder: Path, count: int = 3, frames: int = 30, size: int = 64,
                  names: list[str] | None = None) -> Path:
    """A video folder of square demos at 10 fps, one mp4 each, named demo_0, demo_1 ... or `names`."""
    folder.mkdir(parents=True, exist_ok=True)
    for index, name in enumerate(names or [f"demo_{index}" for index in range(count)]):
        write_video(folder / f"{name}.mp4", square_demo(index, frames=frames, size=size).frames, 10.0)
    return folder


def write_video_folder(root: Path, lengths: tuple[int, ...] = (20, 24), fps: float = 10) -> Path:
    """A video folder of smooth 64 x 64 clips demo_0.mp4, demo_1.mp4 ... of these frame counts, no labels."""
    root.mkdir()
    for index, count in enumerate(lengths):
        write_video(root / f"demo_{index}.mp4", smooth_frames(count), fps=fps)
    return root


def clip_folder(root: Path, frames: int, fps: float, labels: list | None = None) -> Path:
    """A video folder holding clip.mp4 (`frames` smooth 32 x 32 frames at `fps`) and, when given, labels.csv of these
    rows."""
    root.mkdir(parents=True)
    write_video(root / "clip.mp4", smooth_frames(frames, size=32), fps=fps)
    if labels is not None:
        write_csv(root / "labels.csv", labels)
    return root


def write_turned_video(path: Path, image: np.ndarray, degrees: float, mirror: bool = False, frames: int = 2) -> Path:
    """An H.264 mp4 of `image` whose display matrix says to turn it `degrees` counter-clockwise (then mirror it)."""
    with av.open(str(path), mode="w") as container:
        stream = container.add_stream("libx264", rate=10)
        stream.width, stream.height, stream.pix_fmt = image.shape[1], image.shape[0], "yuv420p"
        stream.set_display_rotation(degrees, hflip=mirror)
        for _ in range(frames):
            for packet in stream.encode(av.VideoFrame.from_ndarray(image, format="rgb24")):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)
    return path


def write_variable_rate_video(path: Path, times: list[float]) -> Path:
    """An H.264 mp4 whose frames are at `times` seconds (a millisecond clock), as a phone's variable rate gives."""
    with av.open(str(path), mode="w") as container:
        stream = container.add_stream("libx264", rate=10)
        stream.width = stream.height = 32
        stream.pix_fmt = "yuv420p"
        stream.codec_context.time_base = Fraction(1, 1000)
        for image, seconds in zip(smooth_frames(len(times), size=32), times):
            frame = av.VideoFrame.from_ndarray(image, format="rgb24")
            frame.pts, frame.time_base = round(seconds * 1000), Fraction(1, 1000)
            for packet in stream.encode(frame):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)
    return path


MIME_JOINTS = ["left_s0", "left_s1", "right_s0", "right_s1"]


def write_mime_demo(folder: Path, seconds: float = 2.0, fps: int = 10, still_from: float = 1.5,
                    release_at: float = 1.2) -> Path:
    """A MIME demo folder: videos, joint angles moving until `still_from`, the left gripper opening at `release_at`."""
    folder.mkdir(parents=True)
    frames = smooth_frames(int(seconds * fps))
    for name in ("rd_kinect_rgb.mp4", "hd_kinect_rgb.mp4", "RD_sk_left_rgb.mp4", "RD_sk_right_rgb.mp4"):
        write_video(folder / name, frames if name.startswith("rd") else frames[:, ::-1].copy(), fps=fps)
    samples = int(seconds * 100)
    lines = []
    for index in range(samples):
        angle = min(index, int(still_from * 100)) * 0.01
        lines.append(repr({name: angle * (offset + 1) for offset, name in enumerate(MIME_JOINTS)}))
        if index == 3:
            lines.append(repr({"left_gripper_finger": 0.5}))  # a line of gripper-finger keys only: skipped
    (folder / "joint_angles.txt").write_text("\n".join(lines) + "\n")
    left = [0.0 if index < release_at * 100 else 100.0 for index in range(samples)]
    (folder / "left_gripper.txt").write_text("\n".join(f"{value:g}" for value in left) + "\n")
    (folder / "right_gripper.txt").write_text("\n".join("50" for _ in range(samples)) + "\n")
    return folder
