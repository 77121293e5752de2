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
from tasksuccess.models.fcn import FCN, TimingFCN


@dataclass(frozen=True)
class ModelSpec:
    name: str
    build: Callable[[], nn.Module]
    objective: str  # "supervised", "timing", ... (see tasksuccess.training.objectives)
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


def build_network(name: str) -> nn.Module:
    return model_spec(name).build()


register(ModelSpec("fcn", FCN, "supervised", description="the paper's FCN: trunk + two conv blocks + conv 2 + GAP"))
register(ModelSpec("t-fcn", TimingFCN, "timing", description="FCN with a cross-linked timing path (class + timing losses)"))
