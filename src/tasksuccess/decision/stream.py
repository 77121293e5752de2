"""The decision half of a live stream: the decoder's state over an episode, frame by frame, and the last call.

A stream of one classifier (`SuccessStream`) and one of an ensemble of models
(`EnsembleStream`) compute a frame's members' calibrated P(success) (and, for networks
with a timing path, their timing) each in its own way; both hand them to `advance`, which
decodes them as `predict_proba` does over the whole episode, with the decoder, its fitted
state and the threshold of what they stream, and keeps the frame's progress as
`predict_progress` gives it.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from tasksuccess.decision.decoders import registered_decoder
from tasksuccess.decision.member_scores import MemberScores


class Decides(Protocol):
    """What a stream's decision reads of the classifier or ensemble it streams."""

    decoder: str
    decoder_states: dict[str, object]  # decoder name -> its fitted state

    @property
    def threshold(self) -> float: ...

    def check_progress(self) -> None:
        """Raise a `ConfigError` naming the model unless its networks have a timing path."""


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
        self.last_progress: float | None = None
        self.frames_seen = 0

    def member_scores(self, frame) -> MemberScores:
        """Every member's calibrated P(success) (and timing) of this frame, the episode's next (each kind of stream
        computes them)."""
        raise NotImplementedError

    def member_probabilities(self, frame) -> np.ndarray:
        """Every member's calibrated P(success) of this frame, the episode's next."""
        return self.member_scores(frame).probabilities

    def batch_member_scores(self, streams: list, frames: list) -> MemberScores:
        """Members x N: each stream's next frame (`frames[i]` for `streams[i]`, streams of what this one streams) in
        one network call, the numbers each stream's `member_scores` gives (each kind of stream computes them)."""
        raise NotImplementedError

    def batch_member_probabilities(self, streams: list, frames: list) -> np.ndarray:
        """Members x N: the calibrated P(success) of `batch_member_scores`."""
        return self.batch_member_scores(streams, frames).probabilities

    def update(self, frame) -> float:
        return self.advance(self.member_scores(frame))

    def advance(self, scores: MemberScores) -> float:
        """The episode's next frame, given its members' scores (computed here or in a batch)."""
        decides, members = self.decides, scores.probabilities
        decoder = registered_decoder(decides.decoder)
        self.decoder_state, probability = decoder.step(self.decoder_state, float(members.mean()),
                                                       decides.decoder_states.get(decoder.name))
        self.probability, self.uncertainty = probability, float(members.std())
        self.last_progress = None if scores.timing is None else float(scores.progress)
        self.frames_seen += 1
        return probability

    @property
    def progress(self) -> float | None:
        """The last frame's progress in [0, 1], the members' mean timing (None before the first frame); a
        `ConfigError` for a model without a timing path."""
        self.decides.check_progress()
        return self.last_progress

    @property
    def success(self) -> bool | None:
        """Whether the last frame was called success (None before the first frame)."""
        return None if self.probability is None else self.probability >= self.decides.threshold
