"""`RewardFunction`: a classifier's P(success) as a reward, one frame per control step, for any RL loop."""

from __future__ import annotations

import math
from numbers import Real

from tasksuccess.errors import ConfigError

REWARDS = ("binary", "probability", "log-probability")
LOG_FLOOR = 1e-6  # log-probability rewards stay finite


class RewardFunction:
    """Call it with each frame of an episode (a dict of camera -> frame for a multi-camera model); `reset()` between.

    `reward`: `binary` (success_reward when the frame is called success, else 0),
    `probability` (success_reward x P(success)) or `log-probability`
    (success_reward x log P(success)). The call is decided at `threshold`
    (default: the classifier's own for its decoder). The classifier's stream keeps
    the episode's history (sequence models) and the temporal filter's belief.
    """

    def __init__(self, classifier, reward: str = "binary", success_reward: float = 1.0,
                 threshold: float | None = None) -> None:
        if reward not in REWARDS:
            raise ConfigError(f"unknown reward {reward!r}; choose one of: {', '.join(REWARDS)}")
        if threshold is not None and not 0.0 <= finite_number("threshold", threshold) <= 1.0:
            raise ConfigError(f"threshold must be within [0, 1], got {threshold!r}")
        self.classifier = classifier
        self.reward = reward
        self.success_reward = finite_number("success_reward", success_reward)
        self.threshold = float(classifier.threshold if threshold is None else threshold)
        self.stream = classifier.stream()
        self.probability: float | None = None

    def reset(self) -> None:
        self.stream.reset()
        self.probability = None

    def __call__(self, frame) -> float:
        return self.advance(self.stream.member_probabilities(frame))

    def advance(self, members) -> float:
        """The reward of the episode's next frame from its members' P(success) (scored here or in a batch)."""
        self.probability = self.stream.advance(members)
        return self.reward_of(self.probability)

    def reward_of(self, probability: float) -> float:
        if self.reward == "binary":
            return self.success_reward if probability >= self.threshold else 0.0
        if self.reward == "probability":
            return self.success_reward * probability
        return self.success_reward * math.log(max(probability, LOG_FLOOR))

    @property
    def success(self) -> bool | None:
        """Whether the last frame was called success (None before the first frame)."""
        return None if self.probability is None else self.probability >= self.threshold

    @property
    def uncertainty(self) -> float | None:
        """The ensemble members' spread on the last frame (None for a single network)."""
        return self.stream.uncertainty if len(self.classifier.networks) > 1 else None

    def info(self) -> dict:
        info = {"success_probability": self.probability, "success": self.success}
        if self.uncertainty is not None:
            info["success_uncertainty"] = self.uncertainty
        return info


def finite_number(option: str, value) -> float:
    """`value` as a float, refused when the wrapper is made unless it is a finite number (NaN or inf would be every
    reward; a string or a bool is a mistake, not a number)."""
    number = float(value) if isinstance(value, Real) and not isinstance(value, bool) else math.nan
    if not math.isfinite(number):
        raise ConfigError(f"{option} must be a finite number, got {value!r}")
    return number
