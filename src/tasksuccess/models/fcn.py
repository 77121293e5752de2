"""The paper's fully convolutional networks: the shared trunk, FCN and T-FCN.

Layouts follow the paper's figure (REFERENCE.md section 1). Every block is
[3x3 conv, padding 1, ReLU, BatchNorm, 2x2 max-pool]; at 160x160 input the trunk
gives a 10x10x256 map. Networks return a dict so that objectives can pick what
they need: `logits` (B x 2, non-success/success), `features` (the trunk map) and,
for T-FCN, `timing` (B, the predicted task-completion proportion).
"""

from __future__ import annotations

import torch
from torch import nn

TRUNK_CHANNELS = (64, 128, 256, 256)


def conv_block(in_channels: int, out_channels: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(in_channels, out_channels, kernel_size=3, padding=1),
        nn.ReLU(inplace=True),
        nn.BatchNorm2d(out_channels),
        nn.MaxPool2d(2),
    )


class Trunk(nn.Sequential):
    """Four conv blocks, 64-128-256-256 filters: 160 -> 10 spatially."""

    def __init__(self, channels: tuple[int, ...] = TRUNK_CHANNELS) -> None:
        blocks, previous = [], 3
        for width in channels:
            blocks.append(conv_block(previous, width))
            previous = width
        super().__init__(*blocks)
        self.out_channels = previous


class FCN(nn.Module):
    """Trunk, two more conv blocks (128, 64), a 2-filter conv and global average pooling."""

    def __init__(self) -> None:
        super().__init__()
        self.trunk = Trunk()
        self.head = nn.Sequential(
            conv_block(self.trunk.out_channels, 128),
            conv_block(128, 64),
            nn.Conv2d(64, 2, kernel_size=3, padding=1),
            nn.AdaptiveAvgPool2d(1),
            nn.Flatten(),
        )

    def forward(self, images: torch.Tensor) -> dict[str, torch.Tensor]:
        features = self.trunk(images)
        return {"logits": self.head(features), "features": features}


class TimingFCN(nn.Module):
    """T-FCN: a class path and a timing path that exchange their maps at every stage.

    Each path: conv 128 + pool, concatenate the other path's map, conv 64 + pool,
    concatenate, conv 2 + global average pool, concatenate (4 values), then
    Dense(2) for the class path and Dense(1) for the timing path.
    """

    def __init__(self) -> None:
        super().__init__()
        self.trunk = Trunk()
        width = self.trunk.out_channels
        self.class_stage1, self.timing_stage1 = conv_block(width, 128), conv_block(width, 128)
        self.class_stage2, self.timing_stage2 = conv_block(256, 64), conv_block(256, 64)
        self.class_stage3, self.timing_stage3 = (
            nn.Sequential(nn.Conv2d(128, 2, kernel_size=3, padding=1), nn.AdaptiveAvgPool2d(1), nn.Flatten())
            for _ in range(2)
        )
        self.class_output = nn.Linear(4, 2)
        self.timing_output = nn.Linear(4, 1)

    def forward(self, images: torch.Tensor) -> dict[str, torch.Tensor]:
        features = self.trunk(images)
        class_map, timing_map = self.class_stage1(features), self.timing_stage1(features)
        class_map, timing_map = (
            self.class_stage2(torch.cat([class_map, timing_map], dim=1)),
            self.timing_stage2(torch.cat([timing_map, class_map], dim=1)),
        )
        class_vector, timing_vector = (
            self.class_stage3(torch.cat([class_map, timing_map], dim=1)),
            self.timing_stage3(torch.cat([timing_map, class_map], dim=1)),
        )
        logits = self.class_output(torch.cat([class_vector, timing_vector], dim=1))
        timing = self.timing_output(torch.cat([timing_vector, class_vector], dim=1)).squeeze(1)
        return {"logits": logits, "timing": timing, "features": features}
