"""What the sequence models share: their config, the frozen frame embedder, and windows of frames.

A sequence model reads a window of the last `window` frames, the current one
last. Each frame is first embedded by a frame network (an FCN or T-FCN, trained
as the first stage of the same `fit` and then frozen, or taken from a trained
classifier); the sequence head then gives a prediction per step of the window.
The prediction for the window's last step is the one for the current frame. A
window never reaches before its demo's first frame: missing steps are zeros,
marked as padding.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import torch
from torch import nn

from tasksuccess.core.errors import ConfigError
from tasksuccess.models.fcn import FCN, FCNConfig, TimingFCN, make_trunk
from tasksuccess.core.option_fields import option

EMBEDDERS = {"fcn": FCN, "t-fcn": TimingFCN}
MAX_WINDOW = 64


@dataclass
class SequenceConfig(FCNConfig):
    """Options of every sequence model; `width` is the embedder's."""

    reads: ClassVar[str] = "window"
    has_embedder: ClassVar[bool] = True

    window: int = option(10, "frames each prediction reads: the current one and those before it (the paper: 10)",
                         minimum=1, maximum=MAX_WINDOW)
    embedder_model: str = option("fcn", "the frame network whose embeddings the sequence reads", tuple(EMBEDDERS))
    embedding_dropout: float = option(0.0, "dropout on the embeddings the sequence head reads, in training",
                                      minimum=0, below=1)


def build_embedder(config: SequenceConfig) -> nn.Module:
    if config.cameras:
        raise ConfigError("sequence models read one camera; cameras=... is for the frame models (fcn, t-fcn, ...)")
    return EMBEDDERS[config.embedder_model](config.width, make_trunk(config))


class SequenceNetwork(nn.Module):
    """A frame network (the embedder) and a sequence head over windows of its embeddings.

    `embed(images)` gives B x E per frame; `forward(embeddings, padding)` takes
    B x W x E windows (oldest first) and their padding mask (B x W, True where the
    window reaches before the demo) and returns `logits` (B x 2, the last step's)
    and `step_logits` (B x W x 2, every step's).
    """

    def __init__(self, frame_network: nn.Module, head: nn.Module, config: SequenceConfig) -> None:
        super().__init__()
        self.frame_network = frame_network
        self.head = head
        self.embedding_dropout = nn.Dropout(config.embedding_dropout)
        self.embedding_size = frame_network.embedding_size(config.image_size)

    def embed(self, images: torch.Tensor) -> torch.Tensor:
        return self.frame_network.embed(images)

    def head_parameters(self):
        return self.head.parameters()

    def forward(self, embeddings: torch.Tensor, padding: torch.Tensor) -> dict[str, torch.Tensor]:
        step_logits = self.head(self.embedding_dropout(embeddings), padding)
        return {"logits": step_logits[:, -1], "step_logits": step_logits}


def window_indices(ends: torch.Tensor, frame_index: torch.Tensor, window: int,
                   turns: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """The frames of the windows that end at `ends`, oldest first, and which steps are padding.

    `ends` index a sequence of frames in which each demo's frames are contiguous and
    in time order; `frame_index[ends]` is each end's position in its demo. Steps
    before a demo's first frame are padding (their index is 0, to be masked), so a
    window never holds a frame of another demo.

    `turns` (rewound training windows, ReWiND): how many frames past its end each
    window goes before it plays back to its end, e.g. turn 2 ends ..., e, e+1, e+2,
    e+1, e; 0 is a forward window. The caller keeps e + turn within the demo.
    """
    from_last = torch.arange(window - 1, -1, -1)[None, :]  # steps before the window's last
    offsets = -from_last if turns is None else turns[:, None] - (from_last - turns[:, None]).abs()
    padding = frame_index[ends][:, None] + offsets < 0
    indices = (ends[:, None] + offsets).masked_fill(padding, 0)
    return indices, padding


def gather_windows(embeddings: torch.Tensor, indices: torch.Tensor, padding: torch.Tensor) -> torch.Tensor:
    """B x W x E windows of per-frame embeddings (N x E), zeros at padded steps."""
    return embeddings[indices].masked_fill(padding[..., None], 0.0)


def causal_mask(padding: torch.Tensor) -> torch.Tensor:
    """B x W x W: which steps each step may attend to (True), itself and those before it.

    Real steps do not attend to padding; padded steps (whose outputs are never
    scored) attend to the steps before them, so no row is empty.
    """
    steps = padding.shape[1]
    allowed = torch.ones(steps, steps, dtype=torch.bool, device=padding.device).tril()
    return allowed & ~(padding[:, None, :] & ~padding[:, :, None])
