"""Frames and image files: smooth frames a codec keeps, the bytes of an encoded frame, folders of numbered frames."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from helpers.demos import square_demo
from PIL import Image


def smooth_frames(count: int, size: int = 64) -> np.ndarray:
    """A gradient scene with a square that moves one step per frame: easy on a codec, easy to tell frames apart."""
    y, x = np.mgrid[0:size, 0:size]
    frames = np.zeros((count, size, size, 3), dtype=np.uint8)
    for index in range(count):
        frames[index, ..., 0] = (x * 3) % 256
        frames[index, ..., 1] = (y * 3) % 256
        frames[index, ..., 2] = 80
        left = (index * 2) % (size - 12)
        frames[index, 20:32, left : left + 12] = 250
    return frames


def image_bytes(frame: np.ndarray, format: str = "PNG", **options) -> bytes:
    """One frame as the bytes of an image file (PNG unless told), as datasets hold an image feature."""
    buffer = io.BytesIO()
    Image.fromarray(frame).save(buffer, format=format, **options)
    return buffer.getvalue()


def write_frames(folder: Path, frames: np.ndarray, name: str = "{}.png") -> Path:
    """A folder of numbered image files (`name` formatted with each frame's number), as a recorder leaves them."""
    folder.mkdir(parents=True, exist_ok=True)
    for number, frame in enumerate(frames):
        Image.fromarray(frame).save(folder / name.format(number))
    return folder


def image_folders(root: Path, count: int = 2, frames: int = 12, size: int = 32) -> Path:
    """Raw recordings: one folder of numbered frames per square demo (take_0, take_1 ...), no labels."""
    for index in range(count):
        write_frames(root / f"take_{index}", square_demo(index, frames=frames, size=size).frames)
    return root
