"""One registry from model name to how to build and train it.

An entry says which network to build, which training objective fits it, what
the network reads (single frames or windows of frames) and whether training
needs unlabelled target-domain frames. Later models register themselves here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from torch import nn

from tasksuccess.errors import ConfigError
from tasksuccess.models.domain import DomainAdversarial, TargetEncoderAdversarial
from tasksuccess.models.fcn import FCN, TimingFCN


@dataclass(frozen=True)
class ModelSpec:
    name: str
    build: Callable[[int], nn.Module]  # image size -> network
    objective: str  # a key of tasksuccess.training.objectives.OBJECTIVES
    reads: str = "frame"  # "frame" or "window"
    needs_target: bool = False
    description: str = ""


_REGISTRY: dict[str, ModelSpec] = {}


def register(spec: ModelSpec) -> ModelSpec:
    _REGISTRY[spec.name] = spec
    return spec


def model_spec(name: str) -> ModelSpec:
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ConfigError(f"unknown model {name!r}; available: {', '.join(model_names())}") from None


def model_names() -> list[str]:
    return list(_REGISTRY)


def build_network(name: str, image_size: int = 160) -> nn.Module:
    return model_spec(name).build(image_size)


register(ModelSpec("fcn", lambda size: FCN(), "supervised", description="the paper's FCN: trunk, two conv blocks, conv 2, GAP"))
register(ModelSpec("t-fcn", lambda size: TimingFCN(), "supervised", description="FCN with a cross-linked timing path (class + timing losses)"))
register(ModelSpec(
    "dann", lambda size: DomainAdversarial(FCN(), size), "dann", needs_target=True,
    description="FCN + domain head behind gradient reversal (Ganin's lambda schedule)",
))
register(ModelSpec(
    "adda", lambda size: DomainAdversarial(FCN(), size), "adda", needs_target=True,
    description="FCN + domain head, the paper's alternating adversarial updates",
))
register(ModelSpec(
    "adda-canonical", lambda size: TargetEncoderAdversarial(FCN(), size), "adda-canonical", needs_target=True,
    description="Tzeng et al.: source FCN first, then a separate target encoder against a discriminator",
))
register(ModelSpec(
    "t-fcn-adda", lambda size: DomainAdversarial(TimingFCN(), size), "adda", needs_target=True,
    description="T-FCN + domain head on the trunk, the paper's alternating adversarial updates",
))
