"""Training frames in memory, and how they are split into training and validation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from tasksuccess.demos.demo import Demo
from tasksuccess.core.errors import DataError
from tasksuccess.core.preprocessing import Preprocessing

WHOLE_DEMO_VALIDATION_MINIMUM = 5  # with fewer demos, hold out stratified frames instead


@dataclass
class FrameSet:
    """Every frame of some demos, resized once and kept as uint8 to save memory.

    `labels` is None for unlabelled (target-domain) frames; `demo_index` and
    `frame_index` say where each frame came from. `timing` is NaN for the frames
    of an episode that is no expert demo (a labelled rollout): how far into an
    expert's demo a frame lies means nothing there, so it has no timing target.
    """

    images: torch.Tensor  # uint8 N x 3 x S x S, or N x V x 3 x S x S for a model that reads V named cameras
    labels: torch.Tensor | None  # int64 N
    timing: torch.Tensor  # float32 N, t / (T - 1) within its demo, NaN where it has no timing target
    demo_index: torch.Tensor  # int64 N
    frame_index: torch.Tensor  # int64 N

    @classmethod
    def from_demos(cls, demos: list[Demo], preprocessing: Preprocessing, labelled: bool = True,
                   cameras: list[str] | None = None, has_timing: list[bool] | None = None) -> FrameSet:
        """`has_timing` says of each demo whether its frames have a timing target (None: all do)."""
        images = torch.cat([preprocessing.resize_views(demo.frames if cameras is None else demo, cameras)
                            for demo in demos])
        labels = None
        if labelled:
            labels = torch.from_numpy(np.concatenate([demo.success for demo in demos]).astype(np.int64))
        has_timing = [True] * len(demos) if has_timing is None else has_timing
        return cls(
            images=images,
            labels=labels,
            timing=torch.from_numpy(np.concatenate([demo.timing if timed else np.full(len(demo), np.nan, np.float32)
                                                    for demo, timed in zip(demos, has_timing, strict=True)])),
            demo_index=torch.cat([torch.full((len(demo),), index, dtype=torch.int64) for index, demo in enumerate(demos)]),
            frame_index=torch.cat([torch.arange(len(demo), dtype=torch.int64) for demo in demos]),
        )

    def __len__(self) -> int:
        return int(self.images.shape[0])


def check_each_labelled(demos: list[Demo], role: str) -> None:
    """Every demo is a Demo with labels; one without is named."""
    for demo in demos:
        if not isinstance(demo, Demo):
            raise DataError(f"{role}s must be Demo objects, got {type(demo).__name__}")
        if not demo.labelled:
            raise DataError(f"{demo.source or demo.name}: {role} has no success labels")


def check_labelled(demos: list[Demo], role: str) -> None:
    """Labelled demos that hold both classes between them."""
    if not demos:
        raise DataError(f"no {role} demos given")
    check_each_labelled(demos, f"{role} demo")
    labels = np.concatenate([demo.success for demo in demos])
    if labels.all() or not labels.any():
        which = "success" if not labels.any() else "non-success"
        raise DataError(f"the {role} demos hold no {which} frames; a classifier needs both classes")


def split_validation(demos: list[Demo], fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray, dict]:
    """Indices (into `FrameSet.from_demos(demos)`) of training and validation frames.

    With 5 or more demos whole demos are held out, so validation sees episodes the
    network never saw; with fewer, frames are held out stratified by label.
    """
    rng = np.random.default_rng(seed)
    demo_of_frame = np.concatenate([np.full(len(demo), index) for index, demo in enumerate(demos)])
    if len(demos) >= WHOLE_DEMO_VALIDATION_MINIMUM:
        count = max(1, int(round(fraction * len(demos))))
        held_out = np.sort(rng.choice(len(demos), size=count, replace=False))
        is_validation = np.isin(demo_of_frame, held_out)
        summary = {"mode": "whole demos", "demos": [demos[index].name for index in held_out]}
    else:
        labels = np.concatenate([demo.success for demo in demos])
        is_validation = np.zeros(len(labels), dtype=bool)
        for label in (False, True):
            members = np.flatnonzero(labels == label)
            count = max(1, int(round(fraction * len(members)))) if len(members) > 1 else 0
            is_validation[rng.choice(members, size=count, replace=False)] = True
        summary = {"mode": "stratified frames"}
    train_indices, validation_indices = np.flatnonzero(~is_validation), np.flatnonzero(is_validation)
    summary["train_frames"], summary["validation_frames"] = len(train_indices), len(validation_indices)
    return train_indices, validation_indices, summary


def epoch_batches(
    labels: torch.Tensor, indices: np.ndarray, batch_size: int, generator: torch.Generator, balanced: bool
) -> list[torch.Tensor]:
    """One epoch of batches of frame indices; balanced draws both classes equally often.

    A last batch of a single frame joins the one before it (BatchNorm needs two).
    """
    indices = torch.as_tensor(indices, dtype=torch.int64)
    if balanced:
        chosen = labels[indices]
        weights = torch.where(chosen == 1, 1.0 / chosen.sum().clamp(min=1), 1.0 / (chosen == 0).sum().clamp(min=1))
        order = indices[torch.multinomial(weights.double(), len(indices), replacement=True, generator=generator)]
    else:
        order = indices[torch.randperm(len(indices), generator=generator)]
    batches = list(order.split(batch_size))
    if len(batches) > 1 and len(batches[-1]) == 1:
        last = batches.pop()
        batches[-1] = torch.cat([batches[-1], last])
    return batches


QUANTISATION_FRAMES = 64


def quantisation_sample(frames: FrameSet, target_frames: FrameSet | None, seed: int) -> torch.Tensor:
    """The quantisation frames INT8 quantises on: a few training frames kept with the model, half of them from the
    unlabelled target frames when there are some (the look it will see), drawn with the seed; never a test frame."""
    sets = [frames] + ([target_frames] if target_frames is not None and len(target_frames) else [])
    generator, per_set = np.random.default_rng(seed), QUANTISATION_FRAMES // len(sets)
    return torch.cat([frame_set.images[np.sort(generator.choice(len(frame_set), min(per_set, len(frame_set)),
                                                                replace=False))]
                      for frame_set in sets]).contiguous()


def with_new_target(quantisation_frames: torch.Tensor, target_frames: FrameSet, seed: int) -> torch.Tensor:
    """An adapted classifier's quantisation sample: the training half of its original one (training frames come
    first in every sample) and frames of the new scene in place of the rest."""
    half = QUANTISATION_FRAMES // 2
    chosen = np.random.default_rng(seed).choice(len(target_frames), min(half, len(target_frames)), replace=False)
    return torch.cat([quantisation_frames[:half], target_frames.images[np.sort(chosen)]]).contiguous()
