"""Demos found on disk but decoded only when used, one at a time and at the size a model reads.

A reader scans its layout into `DemoEntry`s (a name; a frame count and whether
it is labelled, when the format states them; and a `load(image_size)` that
decodes). `LazyDemos` is the sequence of them: indexing decodes one demo and
keeps nothing, so a data set larger than memory can still be shown, predicted
and scored demo by demo.
Frames are resized while they are decoded (`FrameCollector`), so a long
high-resolution video never sits in memory at its full size.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Callable

import numpy as np

from tasksuccess.demos.demo import Demo
from tasksuccess.core.preprocessing import Preprocessing

RESIZE_CHUNK = 64  # frames decoded at full size before they are resized


@dataclass(frozen=True)
class DemoEntry:
    """One demo on disk, not yet decoded."""

    name: str
    source: str  # the file or folder, for messages
    load: Callable[[int | None], Demo]  # image_size (None: as stored) -> the decoded demo
    frames: int | None = None  # how many frames, when the format says so without decoding
    labelled: bool | None = None  # whether it has labels, when the format says so without decoding (None: unknown)


class FrameCollector:
    """Frames appended one by one, resized to `image_size` x `image_size` in chunks as they arrive."""

    def __init__(self, image_size: int | None) -> None:
        self.preprocessing = Preprocessing(image_size) if image_size else None
        self.chunks: list[np.ndarray] = []
        self.pending: list[np.ndarray] = []

    def add(self, frame: np.ndarray) -> None:
        self.pending.append(frame)
        if self.preprocessing is not None and len(self.pending) >= RESIZE_CHUNK:
            self._flush()

    def _flush(self) -> None:
        if self.pending:
            self.chunks.append(resize_frames(np.stack(self.pending), self.preprocessing))
            self.pending = []

    def __len__(self) -> int:
        return sum(len(chunk) for chunk in self.chunks) + len(self.pending)

    def stack(self) -> np.ndarray:
        """uint8 T x H x W x 3; with no frames, an empty array that `Demo` refuses with the demo's name."""
        self._flush()
        if not self.chunks:
            return np.zeros((0, 0, 0, 3), dtype=np.uint8)
        return np.concatenate(self.chunks) if len(self.chunks) > 1 else self.chunks[0]


def resize_frames(frames: np.ndarray, preprocessing: Preprocessing | None) -> np.ndarray:
    """uint8 T x H x W x 3 at the preprocessing's size, resized exactly as a model resizes its input."""
    if preprocessing is None:
        return frames
    return preprocessing.resize(frames).permute(0, 2, 3, 1).contiguous().numpy()


class LazyDemos(Sequence):
    """The demos of some `DemoEntry`s, each decoded (at `image_size` when given) when it is indexed."""

    def __init__(self, entries: list[DemoEntry], image_size: int | None = None, reading: dict | None = None) -> None:
        self.entries = list(entries)
        self.image_size = image_size
        self.reading = reading  # the format and reader options they were found with; each demo carries it

    def __len__(self) -> int:
        return len(self.entries)

    def __getitem__(self, index):
        if isinstance(index, slice):
            return LazyDemos(self.entries[index], self.image_size, self.reading)
        demo = self.entries[index].load(self.image_size)
        if self.reading is not None:
            demo.metadata["reading"] = self.reading
        return demo

    def __repr__(self) -> str:
        return f"LazyDemos({len(self)} demos, image_size={self.image_size})"

    def at_size(self, image_size: int | None) -> LazyDemos:
        return LazyDemos(self.entries, image_size, self.reading)

    @property
    def names(self) -> list[str]:
        return [entry.name for entry in self.entries]

    def is_labelled(self, index: int) -> bool:
        """Whether demo `index` has labels: its entry says so where its format knows, so only the others are decoded
        (a folder of rollouts labelled a few at a time is not decoded whole to find them)."""
        known = self.entries[index].labelled
        return self[index].labelled if known is None else known

    def frame_count(self) -> int | None:
        """Frames in all demos, from the formats' own counts; None when a format gives none."""
        counts = [entry.frames for entry in self.entries]
        return None if any(count is None for count in counts) else int(sum(counts))


def in_memory(demos, image_size: int | None = None) -> list[Demo]:
    """A list of decoded demos: lazy ones decoded (at `image_size`), a list as it is."""
    if isinstance(demos, LazyDemos):
        return list(demos.at_size(image_size))
    return list(demos)
