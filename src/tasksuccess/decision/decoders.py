"""Decoders: how an episode's calibrated per-frame P(success) becomes the P(success) a classifier returns.

A decoder reads the frames of one episode in time order, either all at once
(`episode`) or one at a time in a live stream (`step`, which carries a state from
frame to frame, None before the first), and the two give the same numbers. Every
classifier keeps a threshold per registered decoder, and the classifier, its
stream, `adapt`, `evaluate` and the CLI read this registry; training/defaults.py
says which one `decoder="auto"` means.

Adding one: a class in this file (or a module imported by decision/__init__.py)
with `episode` and `step`, decorated with `@register_decoder("name")`;
tests/decision/test_decoders.py checks episode == step for every registered one.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from tasksuccess.decision.temporal_filter import TemporalFilter
from tasksuccess.core.errors import ConfigError
from tasksuccess.core.registry import Registry


class Decoder:
    name: str = ""
    needs_filter: bool = False  # reads the classifier's temporal filter
    description: str = ""

    def usable(self, temporal_filter: TemporalFilter | None) -> bool:
        return temporal_filter is not None or not self.needs_filter

    def check_usable(self, temporal_filter: TemporalFilter | None) -> None:
        if not self.usable(temporal_filter):
            raise ConfigError(f"decoder={self.name!r} needs a temporal filter, which this classifier does not have; "
                              "use decoder='frame'")

    def episode(self, probabilities: np.ndarray, temporal_filter: TemporalFilter | None) -> np.ndarray:
        raise NotImplementedError

    def step(self, state, probability: float, temporal_filter: TemporalFilter | None) -> tuple[object, float]:
        """(state after this frame, the frame's decoded P(success)); `state` is None before the first frame."""
        raise NotImplementedError


DECODERS = Registry[Decoder]("decoder")  # one instance of each registered class


def register_decoder(name: str) -> Callable[[type[Decoder]], type[Decoder]]:
    """Decorator for a `Decoder` subclass: one instance of it is registered as `name` (which the class carries)."""

    def register(kind: type[Decoder]) -> type[Decoder]:
        DECODERS.register(name, kind())  # a name registered twice is refused here, before the class is touched
        kind.name = name
        return kind

    return register


def decoder_names() -> tuple[str, ...]:
    return tuple(DECODERS.names())


def registered_decoder(name: str) -> Decoder:
    """The decoder `name` (an unknown one: `ConfigError` naming the registered decoders)."""
    return DECODERS.get(name)


def threshold_of(thresholds: dict[str, float], name: str) -> float:
    """The threshold a classifier keeps for decoder `name`; one saved before that decoder was registered has none."""
    registered_decoder(name)
    if name not in thresholds:
        raise ConfigError(f"this classifier has no threshold for decoder {name!r} (it was saved before that decoder "
                          f"existed); set classifier.thresholds[{name!r}], or adapt it to choose one")
    return thresholds[name]


@register_decoder("frame")
class EachFrame(Decoder):
    """Each frame on its own: the calibrated P(success) as it is."""

    description = "each frame on its own"

    def episode(self, probabilities, temporal_filter):
        return np.asarray(probabilities, dtype=np.float64)

    def step(self, state, probability, temporal_filter):
        return state, float(probability)


@register_decoder("filter")
class Filtered(Decoder):
    """P(succeeded | frames so far) from the causal two-state filter (decision/temporal_filter.py)."""

    needs_filter = True
    description = "causal two-state filter over the episode"

    def episode(self, probabilities, temporal_filter):
        return temporal_filter.filter(probabilities)

    def step(self, state, probability, temporal_filter):
        belief = temporal_filter.update(float("nan") if state is None else state, probability)
        return belief, belief
