"""Training-time augmentation: random shift/crop and colour jitter, seeded by a generator."""

from __future__ import annotations

import torch
import torch.nn.functional as F


def augment(images: torch.Tensor, generator: torch.Generator, shift: float = 0.08, jitter: float = 0.2) -> torch.Tensor:
    """Images are float B x 3 x S x S in [0, 1]; each one gets its own crop and colours."""
    count = images.shape[0]

    def uniform(low: float, high: float, *shape: int) -> torch.Tensor:
        return low + (high - low) * torch.rand(count, *shape, generator=generator)

    scale = uniform(1.0 - shift, 1.0)
    translation = uniform(-shift, shift, 2)
    theta = torch.zeros(count, 2, 3)
    theta[:, 0, 0] = theta[:, 1, 1] = scale
    theta[:, :, 2] = translation
    grid = F.affine_grid(theta, list(images.shape), align_corners=False).to(images.device)
    images = F.grid_sample(images, grid, mode="bilinear", padding_mode="border", align_corners=False)

    brightness = uniform(1.0 - jitter, 1.0 + jitter, 1, 1, 1).to(images.device)
    contrast = uniform(1.0 - jitter, 1.0 + jitter, 1, 1, 1).to(images.device)
    saturation = uniform(1.0 - jitter, 1.0 + jitter, 1, 1, 1).to(images.device)
    images = images * brightness
    mean = images.mean(dim=(1, 2, 3), keepdim=True)
    images = (images - mean) * contrast + mean
    gray = images.mean(dim=1, keepdim=True)
    images = (images - gray) * saturation + gray
    return images.clamp(0.0, 1.0).contiguous(memory_format=torch.channels_last)
