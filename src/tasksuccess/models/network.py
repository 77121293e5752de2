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
