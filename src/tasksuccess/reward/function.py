"""`RewardFunction`: a classifier's P(success) as a reward, one frame per control step, for any RL loop.

What a frame's P(success) is worth is a reward shape, registered by name in `REWARDS`: a function
`(probability, threshold, success_reward) -> reward` decorated with `@register_reward("name")`, whose
docstring's first line is its help (`--reward` in `tasksuccess relabel`). Adding one is one such function, in
this file or a module imported by `reward/__init__.py`; `SuccessReward`, `SuccessRewardVector`, `relabel` and the
CLI read the registry, and tests/reward/test_reward.py checks every registered shape.
"""

from __future__ import annotations

import math
from numbers import Real
from typing import Callable

from tasksuccess.core.errors import ConfigError
from tasksuccess.core.registry import Registry

LOG_FLOOR = 1e-6  # log-probability rewards stay finite

RewardShape = Callable[[float, float, float], float]  # (P(success), threshold, success_reward) -> reward
REWARDS = Registry[RewardShape]("reward")


def register_reward(name: str):
    """Decorator for a reward shape `(probability, threshold, success_reward) -> reward`."""
    return REWARDS.register(name)


def reward_names() -> list[str]:
    return REWARDS.names()


def reward_shape(name: str) -> RewardShape:
    """The reward shape `name` (an unknown one: `ConfigError` naming the registered shapes)."""
    return REWARDS.get(name)


def reward_description(name: str) -> str:
    """The first line of a shape's docstring: what it gives."""
    return (reward_shape(name).__doc__ or name).strip().splitlines()[0]


@register_reward("binary")
def binary_reward(probability: float, threshold: float, success_reward: float) -> float:
    """success_reward on the frames called success at the threshold, else 0"""
    return success_reward if probability >= threshold else 0.0


@register_reward("probability")
def probability_reward(probability: float, threshold: float, success_reward: float) -> float:
    """success_reward x P(success)"""
    return success_reward * probability


@register_reward("log-probability")
def log_probability_reward(probability: float, threshold: float, success_reward: float) -> float:
    """success_reward x log P(success), P floored at 1e-6"""
    return success_reward * math.log(max(probability, LOG_FLOOR))


class RewardFunction:
    """Call it with each frame of an episode (a dict of camera -> frame for a multi-camera model); `reset()` between.

    `reward`: a registered shape (`REWARDS`): `binary` (success_reward when the frame is called
    success, else 0), `probability` (success_reward x P(success)) or `log-probability`
    (success_reward x log P(success)). The call is decided at `threshold`
    (default: the classifier's own for its decoder). The classifier's stream keeps
    the episode's history (sequence models) and the temporal filter's belief.
    """

    def __init__(self, classifier, reward: str = "binary", success_reward: float = 1.0,
                 threshold: float | None = None) -> None:
        self.shape = reward_shape(reward)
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
        return self.shape(probability, self.threshold, self.success_reward)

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
