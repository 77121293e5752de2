"""A causal two-state filter over an episode's frames, so one odd frame does not flip the reward.

The task is a hidden state, not-yet-succeeded or succeeded, that switches with
probabilities counted from the training labels (success, once reached, mostly
stays). Each frame's calibrated P(success) is turned into a likelihood ratio
against the training success share, and the forward algorithm of a hidden Markov
model gives P(succeeded | frames so far). It reads past frames only, so the
stream (`SuccessClassifier.stream`) and the whole-episode filter agree exactly.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from tasksuccess.core.errors import ConfigError

FLOOR = 1e-3  # no switch is impossible: an unseen 1 -> 0 switch may still happen
PROBABILITY_CLIP = 1e-4


@dataclass(frozen=True)
class TemporalFilter:
    to_success: float  # P(success at t+1 | not at t)
    to_failure: float  # P(not at t+1 | success at t)
    initial_success: float  # P(success at the first frame)
    prior: float  # share of success frames the calibrated probabilities were fitted on

    def __post_init__(self) -> None:
        for name in ("to_success", "to_failure", "initial_success", "prior"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and 0.0 < value < 1.0):
                raise ConfigError(f"temporal filter {name} must be a probability in (0, 1), got {value!r}")

    @classmethod
    def from_labels(cls, label_sequences: list[np.ndarray]) -> TemporalFilter:
        """Switching rates, first-frame success share and success share of labelled demos."""
        stays = {False: 0, True: 0}
        switches = {False: 0, True: 0}
        for labels in label_sequences:
            labels = np.asarray(labels, dtype=bool)
            for before, after in zip(labels[:-1], labels[1:]):
                (switches if before != after else stays)[bool(before)] += 1

        def rate(state: bool) -> float:
            total = stays[state] + switches[state]
            return float(np.clip(switches[state] / total if total else FLOOR, FLOOR, 1.0 - FLOOR))
        first = np.mean([bool(labels[0]) for labels in label_sequences])
        prior = np.concatenate([np.asarray(labels, dtype=bool) for labels in label_sequences]).mean()
        return cls(
            to_success=rate(False),
            to_failure=rate(True),
            initial_success=float(np.clip(first, FLOOR, 1.0 - FLOOR)),
            prior=float(np.clip(prior, FLOOR, 1.0 - FLOOR)),
        )

    def update(self, belief: float, probability: float) -> float:
        """Belief after one more frame whose calibrated P(success) is `probability`.

        `belief` is the previous frame's P(success) given the frames so far, or NaN
        before the first frame.
        """
        if np.isnan(belief):
            predicted = self.initial_success
        else:
            predicted = belief * (1.0 - self.to_failure) + (1.0 - belief) * self.to_success
        probability = float(np.clip(probability, PROBABILITY_CLIP, 1.0 - PROBABILITY_CLIP))
        success = predicted * probability / self.prior
        failure = (1.0 - predicted) * (1.0 - probability) / (1.0 - self.prior)
        return success / (success + failure)

    def filter(self, probabilities) -> np.ndarray:
        """P(success at t | frames 0..t) for every frame of one episode."""
        belief, filtered = float("nan"), []
        for probability in np.asarray(probabilities, dtype=np.float64).reshape(-1):
            belief = self.update(belief, probability)
            filtered.append(belief)
        return np.asarray(filtered, dtype=np.float64)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> TemporalFilter:
        return cls(**data)
