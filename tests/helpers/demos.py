"""Small demos the tests build themselves."""

from __future__ import annotations

import numpy as np

from tasksuccess.demos.demo import Demo


def square_demo(index: int, frames: int = 24, size: int = 64, success_from: int | None = None, seed: int = 0) -> Demo:
    """A noisy scene in which a bright square appears once the task has succeeded."""
    rng = np.random.default_rng([seed, index])
    images = rng.integers(0, 60, (frames, size, size, 3), dtype=np.uint8)
    success_from = frames * 3 // 4 if success_from is None else success_from
    labels = np.arange(frames) >= success_from
    images[labels, size // 4 : size // 2, size // 4 : size // 2] = 230
    return Demo(images, labels, fps=10.0, task="square", condition="train", name=f"demo_{index:03d}")
