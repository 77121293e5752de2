"""Batches for the epoch loop: single frames, a frozen backbone's cached features, or windows of cached embeddings.

A stage of training says what its samples are (`Stage.samples`); the sampler of that kind
makes its training batches (augmented frames, or windows with their label
sequences), its validation batches (only the current frame's label counts) and
draws of unlabelled target frames.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from tasksuccess.models.sequence import gather_windows, window_indices
from tasksuccess.core.preprocessing import Preprocessing
from tasksuccess.training.augmentation import augment
from tasksuccess.training.frames import FrameSet

IGNORED = -100  # cross-entropy's ignore_index: steps whose label training may not read
EMBEDDING_CHUNK = 64


@dataclass
class Batch:
    images: torch.Tensor  # float B x 3 x S x S on the training device
    labels: torch.Tensor  # int64 B
    timing: torch.Tensor  # float32 B, t / (T - 1): what the timing output learns


@dataclass
class TargetBatch:
    images: torch.Tensor  # float B x 3 x S x S, unlabelled target frames
    timing: torch.Tensor  # float32 B, t / (T - 1) within their demo: known without any success label
    second_view: torch.Tensor | None = None  # the same frames augmented again, for a consistency loss


@dataclass
class WindowBatch:
    embeddings: torch.Tensor  # float B x W x E, zeros at padded steps
    padding: torch.Tensor  # bool B x W, True before the demo's first frame
    labels: torch.Tensor  # int64 B x W, IGNORED where padded or not a training frame
    timing: torch.Tensor  # float32 B x W


@dataclass
class FeatureBatch:
    features: torch.Tensor  # float B x ..., a frozen backbone's features of each frame
    labels: torch.Tensor  # int64 B
    timing: torch.Tensor  # float32 B


class FeatureSampler:
    """Batches of a frozen backbone's features, computed once per frame (no augmentation: the features are fixed)."""

    def __init__(self, frames: FrameSet, features: torch.Tensor, device: torch.device) -> None:
        self.frames, self.features, self.device = frames, features, device

    def batch(self, indices: torch.Tensor) -> FeatureBatch:
        return FeatureBatch(features=self.features[indices].to(self.device), labels=self.frames.labels[indices].to(self.device),
                            timing=self.frames.timing[indices].to(self.device))

    def training_batch(self, indices: torch.Tensor, generator: torch.Generator) -> FeatureBatch:
        return self.batch(indices)


class FrameSampler:
    def __init__(self, frames: FrameSet, device: torch.device, augmentation: str | None = None) -> None:
        self.frames, self.device, self.augmentation = frames, device, augmentation

    def batch(self, indices: torch.Tensor) -> Batch:
        return Batch(images=Preprocessing.scale(self.frames.images[indices]).to(self.device),
                     labels=self.frames.labels[indices].to(self.device),
                     timing=self.frames.timing[indices].to(self.device))

    def training_batch(self, indices: torch.Tensor, generator: torch.Generator) -> Batch:
        batch = self.batch(indices)
        if self.augmentation:
            batch.images = augment(batch.images, generator, self.augmentation)
        return batch


class TargetSampler:
    """Random draws of unlabelled target frames, one per source frame of a batch."""

    def __init__(self, frames: FrameSet, device: torch.device, augmentation: str | None = None,
                 second_view: bool = False) -> None:
        self.frames, self.device, self.augmentation, self.second_view = frames, device, augmentation, second_view

    def draw(self, count: int, generator: torch.Generator) -> TargetBatch:
        chosen = torch.randint(len(self.frames), (count,), generator=generator)
        images = Preprocessing.scale(self.frames.images[chosen]).to(self.device)
        augmented = augment(images, generator, self.augmentation) if self.augmentation else images
        second = (augment(images, generator, self.augmentation) if self.augmentation else images) if self.second_view else None
        return TargetBatch(augmented, self.frames.timing[chosen].to(self.device), second)


class WindowSampler:
    """Windows of the last `window` frames, over embeddings computed once per frame.

    `readable` marks the frames whose labels training may read (the run's training
    frames): a window's other steps are still inputs, but their labels are ignored,
    so that frames held out for validation never teach the network through a
    neighbour's window.

    `rewind` (ReWiND, Zhang et al., CoRL 2025) is the share of each training batch's
    windows that play their demo forward to a later frame and back to the window's
    own frame, every step keeping its frame's label and timing: success (near a
    demo's end) is then no function of the position in a window. Validation
    windows stay forward, as at inference.
    """

    def __init__(self, frames: FrameSet, embeddings: torch.Tensor, window: int, device: torch.device,
                 readable: np.ndarray | None = None, rewind: float = 0.0) -> None:
        self.frames, self.embeddings, self.window, self.device, self.rewind = frames, embeddings, window, device, rewind
        self.frames_after = torch.bincount(frames.demo_index)[frames.demo_index] - 1 - frames.frame_index  # in its demo
        self.readable = None
        if readable is not None:
            self.readable = torch.zeros(len(frames), dtype=torch.bool)
            self.readable[torch.as_tensor(readable, dtype=torch.int64)] = True

    def batch(self, indices: torch.Tensor) -> WindowBatch:
        """Validation windows: only the last step (the current frame) is labelled."""
        windows = self._windows(indices)
        windows.labels[:, :-1] = IGNORED
        return windows

    def training_batch(self, indices: torch.Tensor, generator: torch.Generator) -> WindowBatch:
        return self._windows(indices, self.rewound_turns(indices, generator) if self.rewind else None)

    def rewound_turns(self, ends: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """How far past its end each window turns back: a random 1 to window - 1 frames (within its demo) for a
        `rewind` share of the batch chosen at random, 0 (forward) for the rest and for windows ending their demo."""
        chosen = torch.randperm(len(ends), generator=generator)[: round(self.rewind * len(ends))]
        furthest = self.frames_after[ends[chosen]].clamp(max=self.window - 1)
        turns = torch.zeros_like(ends)
        turns[chosen] = torch.where(furthest > 0, (torch.rand(len(chosen), generator=generator) * furthest).long() + 1, 0)
        return turns

    def _windows(self, ends: torch.Tensor, turns: torch.Tensor | None = None) -> WindowBatch:
        indices, padding = window_indices(ends, self.frames.frame_index, self.window, turns)
        labels = self.frames.labels[indices].masked_fill(padding, IGNORED)
        if self.readable is not None:
            labels = labels.masked_fill(~self.readable[indices], IGNORED)
        return WindowBatch(embeddings=gather_windows(self.embeddings, indices, padding).to(self.device),
                           padding=padding.to(self.device), labels=labels.to(self.device),
                           timing=self.frames.timing[indices].to(self.device))


def frame_embeddings(network: nn.Module, frames: FrameSet, device: torch.device) -> torch.Tensor:
    """Every frame's embedding by the (frozen) frame network, once, in fp32 as at inference."""
    network.eval()
    with torch.inference_mode():
        chunks = [network.embed(Preprocessing.scale(frames.images[start : start + EMBEDDING_CHUNK]).to(device)).float()
                  for start in range(0, len(frames), EMBEDDING_CHUNK)]
    return torch.cat(chunks).clone()
