"""The contract between networks and the code that trains them.

Objectives, domain heads and BatchNorm recalibration use this and nothing else, so a
new network needs no edits outside its own file.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import torch
from torch import nn


@runtime_checkable
class SuccessNetwork(Protocol):
    """A network that says whether a task has succeeded.

    `forward(images)` takes float B x 3 x S x S in [0, 1] and returns a dict:
    `logits` (B x 2: non-success, success), `features` (the encoder's output,
    B x ..., what a domain head reads) and, when the network predicts it,
    `timing` (B: the predicted task-completion proportion t / (T - 1)).
    `encoder` maps images to `features`; `feature_size(image_size)` is the
    number of values per frame in `features` at that input size.
    """

    encoder: nn.Module

    def forward(self, images: torch.Tensor) -> dict[str, torch.Tensor]: ...

    def feature_size(self, image_size: int) -> int: ...


@runtime_checkable
class WindowNetwork(Protocol):
    """A network that reads windows of frames (its config's `reads` is "window").

    `frame_network` is a frame network (trained first, then frozen) whose
    `embed(images)` gives B x E per frame, `embedding_size` values each;
    `forward(embeddings, padding)` takes B x W x E windows, oldest step first, and
    B x W padding (True where the window reaches before its demo's first frame)
    and returns `logits` (B x 2, the last step's: the current frame's) and
    `step_logits` (B x W x 2). BatchNorm statistics live in `frame_network`.
    """

    frame_network: nn.Module
    embedding_size: int

    def embed(self, images: torch.Tensor) -> torch.Tensor: ...

    def head_parameters(self): ...

    def forward(self, embeddings: torch.Tensor, padding: torch.Tensor) -> dict[str, torch.Tensor]: ...


def image_network(network: nn.Module) -> nn.Module:
    """The part of a network that reads images (and holds its BatchNorm layers)."""
    return network.frame_network if isinstance(network, WindowNetwork) else network
