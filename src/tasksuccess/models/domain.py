"""Domain adaptation parts: the domain discriminator, gradient reversal, and the wrapper.

The discriminator reads the flattened trunk map (10x10x256 at 160x160 input):
Dense 100 -> BN -> ReLU -> Dropout 0.25 -> Dense 50 -> BN -> ReLU -> Dropout 0.25
-> Dense 2. Source frames are domain 0, target frames domain 1.
"""

from __future__ import annotations

import copy

import torch
from torch import nn

from tasksuccess.models.fcn import TRUNK_CHANNELS

SOURCE_DOMAIN, TARGET_DOMAIN = 0, 1


def trunk_feature_size(image_size: int) -> int:
    side = image_size // 2 ** len(TRUNK_CHANNELS)
    return TRUNK_CHANNELS[-1] * side * side


class DomainHead(nn.Sequential):
    def __init__(self, in_features: int) -> None:
        super().__init__(
            nn.Flatten(),
            nn.Linear(in_features, 100),
            nn.BatchNorm1d(100),
            nn.ReLU(inplace=True),
            nn.Dropout(0.25),
            nn.Linear(100, 50),
            nn.BatchNorm1d(50),
            nn.ReLU(inplace=True),
            nn.Dropout(0.25),
            nn.Linear(50, 2),
        )


class _ReverseGradient(torch.autograd.Function):
    @staticmethod
    def forward(context, features: torch.Tensor, strength: float) -> torch.Tensor:
        context.strength = strength
        return features.view_as(features)

    @staticmethod
    def backward(context, gradient: torch.Tensor):
        return -context.strength * gradient, None


def reverse_gradient(features: torch.Tensor, strength: float) -> torch.Tensor:
    """Identity forward; multiplies the gradient by -strength backward (Ganin & Lempitsky 2015)."""
    return _ReverseGradient.apply(features, strength)


class DomainAdversarial(nn.Module):
    """A classifier network plus a domain head on its trunk features.

    The forward pass is the classifier's alone, so inference ignores the domain head.
    """

    def __init__(self, classifier: nn.Module, image_size: int) -> None:
        super().__init__()
        self.classifier = classifier
        self.domain_head = DomainHead(trunk_feature_size(image_size))

    def forward(self, images: torch.Tensor) -> dict[str, torch.Tensor]:
        return self.classifier(images)


class TargetEncoderAdversarial(DomainAdversarial):
    """Tzeng et al.'s ADDA: a frozen copy of the source trunk beside the adapted (target) trunk.

    `classifier.trunk` becomes the target encoder; `source_trunk` keeps the encoder
    the class head was trained with, as the discriminator's reference.
    """

    def __init__(self, classifier: nn.Module, image_size: int) -> None:
        super().__init__(classifier, image_size)
        self.source_trunk = copy.deepcopy(classifier.trunk).requires_grad_(False)

    def freeze_source_encoder(self) -> None:
        self.source_trunk.load_state_dict(self.classifier.trunk.state_dict())
