"""Domain adaptation models: DANN, the paper's ADDA, canonical ADDA and T-FCN-ADDA.

The discriminator reads the flattened encoder map (10x10x256 at 160x160 input):
Dense 100 -> BN -> ReLU -> Dropout 0.25 -> Dense 50 -> BN -> ReLU -> Dropout 0.25
-> Dense 2. Source frames are domain 0, target frames domain 1. It finds its input
size through the network contract (`feature_size`), whatever the classifier.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import torch
from torch import nn

from tasksuccess.models.fcn import FCN, FCNConfig, TimingFCN, TimingFCNConfig, make_trunk
from tasksuccess.models.registry import register_model
from tasksuccess.core.option_fields import option

SOURCE_DOMAIN, TARGET_DOMAIN = 0, 1
SCHEDULES = ("ramp", "constant")
SCHEDULE_HELP = "ramp: the domain term grows as 2/(1+exp(-10p))-1 over training (Ganin); constant: full from the start"


@dataclass
class DannConfig(FCNConfig):
    domain_lambda: float = option(1.0, "strength of the gradient reversal", minimum=0)
    domain_schedule: str = option("ramp", SCHEDULE_HELP, SCHEDULES)


@dataclass
class AddaConfig(FCNConfig):
    domain_weight: float = option(2.0, "weight of the loss for fooling the domain head", minimum=0)
    domain_schedule: str = option("ramp", SCHEDULE_HELP, SCHEDULES)


@dataclass
class TimingAddaConfig(TimingFCNConfig):
    domain_weight: float = option(2.0, "weight of the loss for fooling the domain head", minimum=0)
    domain_schedule: str = option("ramp", SCHEDULE_HELP, SCHEDULES)


@dataclass
class CanonicalAddaConfig(FCNConfig):
    adaptation_epochs: int = option(20, "epochs of target-encoder adaptation after source training", minimum=1)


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
    """A classifier network plus a domain head on its encoder's features.

    The forward pass is the classifier's alone, so inference ignores the domain head.
    """

    def __init__(self, classifier: nn.Module, image_size: int) -> None:
        super().__init__()
        self.classifier = classifier
        self.domain_head = DomainHead(classifier.feature_size(image_size))

    @property
    def encoder(self) -> nn.Module:
        return self.classifier.encoder

    def feature_size(self, image_size: int) -> int:
        return self.classifier.feature_size(image_size)

    def classifier_parameters(self):
        """Everything but the domain head: what the classification step trains."""
        return self.classifier.parameters()

    def forward(self, images: torch.Tensor) -> dict[str, torch.Tensor]:
        return self.classifier(images)


class TargetEncoderAdversarial(DomainAdversarial):
    """Tzeng et al.'s ADDA: a frozen copy of the source encoder beside the adapted (target) one.

    The classifier's encoder becomes the target encoder; `source_encoder` keeps the
    encoder the class head was trained with, as the discriminator's reference.
    """

    def __init__(self, classifier: nn.Module, image_size: int) -> None:
        super().__init__(classifier, image_size)
        self.source_encoder = copy.deepcopy(classifier.encoder).requires_grad_(False)

    def freeze_source_encoder(self) -> None:
        self.source_encoder.load_state_dict(self.encoder.state_dict())


@register_model("dann", config=DannConfig, objective="dann", adapts_to_target=True,
                description="FCN + domain head behind gradient reversal (Ganin's lambda schedule)")
def build_dann(config: DannConfig) -> DomainAdversarial:
    return DomainAdversarial(FCN(config.width, make_trunk(config)), config.image_size)


@register_model("adda", config=AddaConfig, objective="adda", adapts_to_target=True,
                description="FCN + domain head, the paper's alternating adversarial updates")
def build_adda(config: AddaConfig) -> DomainAdversarial:
    return DomainAdversarial(FCN(config.width, make_trunk(config)), config.image_size)


@register_model("adda-canonical", config=CanonicalAddaConfig, objective="adda-canonical", adapts_to_target=True,
                description="Tzeng et al.: source FCN first, then a separate target encoder against a discriminator")
def build_canonical_adda(config: CanonicalAddaConfig) -> TargetEncoderAdversarial:
    return TargetEncoderAdversarial(FCN(config.width, make_trunk(config)), config.image_size)


@register_model("t-fcn-adda", config=TimingAddaConfig, objective="adda", adapts_to_target=True,
                description="T-FCN + domain head on the trunk, the paper's alternating adversarial updates")
def build_timing_adda(config: TimingAddaConfig) -> DomainAdversarial:
    return DomainAdversarial(TimingFCN(config.width, make_trunk(config)), config.image_size)
