"""The decision half of a live stream: the decoder's state over an episode, frame by frame, and the last call.

A stream of one classifier (`SuccessStream`) and one of an ensemble of models
(`EnsembleStream`) compute a frame's members' calibrated P(success) each in its own
way; both hand them to `advance`, which decodes them as `predict_proba` does over the
whole episode, with the decoder, its fitted state and the threshold of what they stream.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from tasksuccess.decision.decoders import registered_decoder


class Decides(Protocol):
    """What a stream's decision reads of the classifier or ensemble it streams."""

    decoder: str
    decoder_states: dict[str, object]  # decoder name -> its fitted state

    @property
    def threshold(self) -> float: ...


class DecodedStream:
    """P(success) of a live episode, decoded frame by frame; `reset()` at the start of each episode."""

    def __init__(self, decides: Decides) -> None:
        self.decides = decides
        self.reset()

    def reset(self) -> None:
        self.clear()

    def clear(self) -> None:
        """Forget the episode's decision state: the decoder's (the filter's belief) and the last frame's numbers."""
        self.decoder_state = None
        self.probability: float | None = None
        self.uncertainty: float | None = None
        self.frames_seen = 0

    def member_probabilities(self, frame) -> np.ndarray:
        """Every member's calibrated P(success) of this frame, the episode's next (each kind of stream computes them)."""
        raise NotImplementedError

    def update(self, frame) -> float:
        return self.advance(self.member_probabilities(frame))

    def advance(self, members: np.ndarray) -> float:
        """The episode's next frame, given its members' calibrated P(success) (computed here or in a batch)."""
        decides = self.decides
        decoder = registered_decoder(decides.decoder)
        self.decoder_state, probability = decoder.step(self.decoder_state, float(members.mean()),
                                                       decides.decoder_states.get(decoder.name))
        self.probability, self.uncertainty = probability, float(members.std())
        self.frames_seen += 1
        return probability

    @property
    def success(self) -> bool | None:
        """Whether the last frame was called success (None before the first frame)."""
        return None if self.probability is None else self.probability >= self.decides.threshold
