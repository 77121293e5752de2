"""Decoders: how an episode's calibrated per-frame P(success) becomes the P(success) a classifier returns.

A decoder reads the frames of one episode in time order, either all at once
(`episode`) or one at a time in a live stream (`step`, which carries a stream state
from frame to frame, None before the first), and the two give the same numbers. A
decoder may keep state fitted from the training labels (the filter's switching rates):
`fit` makes it, `state_to_dict` / `state_from_dict` write it into model.json's
"decoder_states" and read it back, and `episode` and `step` are given it. Every
classifier keeps a threshold per registered decoder and the fitted state of each that
has one; the classifier, its stream, `adapt`, `evaluate` and the CLI read this registry;
training/defaults.py says which one `decoder="auto"` means.

Adding one: a class in this file (or a module imported by decision/__init__.py)
with `episode` and `step` (and, with fitted state, `state_name`, `fit`, `state_to_dict` and
`state_from_dict`), decorated with `@register_decoder("name")`;
tests/decision/test_decoders.py checks episode == step and the state's round trip for every registered one.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from tasksuccess.decision.temporal_filter import TemporalFilter
from tasksuccess.core.errors import ConfigError
from tasksuccess.core.registry import Registry


class Decoder:
    """A stateless decoder as it is; one with fitted state names it in `state_name` and overrides the state methods."""

    name: str = ""
    description: str = ""
    state_name: str = ""  # what `fit` fits, in words for messages ("a temporal filter"); "" for a stateless decoder

    def fit(self, label_sequences: list[np.ndarray]) -> object | None:
        """The state fitted from the training episodes' per-frame labels (None for a stateless decoder)."""
        return None

    def state_to_dict(self, state) -> dict:
        raise NotImplementedError

    def state_from_dict(self, data: dict) -> object:
        raise NotImplementedError

    def usable(self, state) -> bool:
        """Whether it can decode with `state`, the classifier's fitted state of it (None: the classifier has none,
        as one saved before this decoder existed)."""
        return state is not None or not self.state_name

    def check_usable(self, state) -> None:
        if not self.usable(state):
            raise ConfigError(f"decoder={self.name!r} needs {self.state_name}, which this classifier does not have; "
                              "use decoder='frame'")

    def episode(self, probabilities: np.ndarray, state) -> np.ndarray:
        raise NotImplementedError

    def step(self, stream_state, probability: float, state) -> tuple[object, float]:
        """(stream state after this frame, the frame's decoded P(success)); `stream_state` is None before the first
        frame, `state` is the decoder's fitted state."""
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


def fit_decoders(label_sequences: list[np.ndarray]) -> dict[str, object]:
    """The fitted state of every registered decoder that has one, by name, from the training episodes' labels."""
    return {name: decoder.fit(label_sequences) for name, decoder in DECODERS.items() if decoder.state_name}


@register_decoder("frame")
class EachFrame(Decoder):
    """Each frame on its own: the calibrated P(success) as it is."""

    description = "each frame on its own"

    def episode(self, probabilities, state):
        return np.asarray(probabilities, dtype=np.float64)

    def step(self, stream_state, probability, state):
        return stream_state, float(probability)


@register_decoder("filter")
class Filtered(Decoder):
    """P(succeeded | frames so far) from the causal two-state filter (decision/temporal_filter.py), fitted from the
    training labels' switching rates."""

    description = "causal two-state filter over the episode"
    state_name = "a temporal filter"

    def fit(self, label_sequences):
        return TemporalFilter.from_labels(label_sequences)

    def state_to_dict(self, state):
        return state.to_dict()

    def state_from_dict(self, data):
        return TemporalFilter.from_dict(data)

    def episode(self, probabilities, state):
        return state.filter(probabilities)

    def step(self, stream_state, probability, state):
        belief = state.update(float("nan") if stream_state is None else stream_state, probability)
        return belief, belief
