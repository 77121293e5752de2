"""`RewardFunction`: a classifier's P(success) (or its progress) as a reward, one frame per control step, for any RL
loop.

What a frame is worth is a reward shape, registered by name in `REWARDS`: a function
`(probability, progress, threshold, success_reward) -> reward` decorated with `@register_reward("name")`, whose
docstring's first line is its help (`--reward` in `tasksuccess relabel`). `progress` is the frame's progress in
[0, 1] (the timing path's output, `predict_progress`); a shape that reads it registers with
`needs_progress=True`, and is refused for a model without a timing path, which gets None. Adding one is one such
function, in this file or a module imported by `reward/__init__.py`; `SuccessReward`, `SuccessRewardVector`,
`relabel` and the CLI read the registry, and tests/reward/test_reward.py checks every registered shape.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real
from typing import Callable

from tasksuccess.core.errors import ConfigError
from tasksuccess.core.registry import Registry
from tasksuccess.decision.member_scores import progress_or_success

LOG_FLOOR = 1e-6  # log-probability rewards stay finite


@dataclass(frozen=True)
class RewardShape:
    """A registered reward shape: `reward(probability, progress, threshold, success_reward)`, and whether it reads the
    progress (so only a model with a timing path can give it)."""

    reward: Callable[[float, float | None, float, float], float]
    needs_progress: bool = False


REWARDS = Registry[RewardShape]("reward")


def register_reward(name: str, *, needs_progress: bool = False):
    """Decorator for a reward shape `(probability, progress, threshold, success_reward) -> reward`."""

    def register(reward):
        REWARDS.register(name, RewardShape(reward, needs_progress))
        return reward

    return register


def reward_names() -> list[str]:
    return REWARDS.names()


def reward_shape(name: str) -> RewardShape:
    """The reward shape `name` (an unknown one: `ConfigError` naming the registered shapes)."""
    return REWARDS.get(name)


def reward_description(name: str) -> str:
    """The first line of a shape's docstring: what it gives."""
    return (reward_shape(name).reward.__doc__ or name).strip().splitlines()[0]


@register_reward("binary")
def binary_reward(probability: float, progress: float | None, threshold: float, success_reward: float) -> float:
    """success_reward on the frames called success at the threshold, else 0"""
    return success_reward if probability >= threshold else 0.0


@register_reward("probability")
def probability_reward(probability: float, progress: float | None, threshold: float, success_reward: float) -> float:
    """success_reward x P(success)"""
    return success_reward * probability


@register_reward("log-probability")
def log_probability_reward(probability: float, progress: float | None, threshold: float,
                           success_reward: float) -> float:
    """success_reward x log P(success), P floored at 1e-6"""
    return success_reward * math.log(max(probability, LOG_FLOOR))


@register_reward("progress", needs_progress=True)
def progress_reward(probability: float, progress: float | None, threshold: float, success_reward: float) -> float:
    """success_reward x progress in [0, 1] (the timing path's), taken to 1 on the frames called success

    A dense reward: how far into the task the frame looks, learned from the demos' timing t/(T-1), with success
    taking it to its top. Models with a timing path only (t-fcn, t-fcn-adda).
    """
    return success_reward * float(progress_or_success(progress, probability, threshold))


@register_reward("progress+success", needs_progress=True)
def progress_and_success_reward(probability: float, progress: float | None, threshold: float,
                                success_reward: float) -> float:
    """progress in [0, 1], plus success_reward on the frames called success

    The dense progress with a success bonus on top. It ends episodes as every shape does, `binary` included: the
    wrappers' terminate_on_success (their default) ends one at its first frame called success, so the bonus is
    earned once; with it off (and in relabel) every frame called success earns it. Models with a timing path only.
    """
    return float(progress) + (success_reward if probability >= threshold else 0.0)


class RewardFunction:
    """Call it with each frame of an episode (a dict of camera -> frame for a multi-camera model); `reset()` between.

    `reward`: a registered shape (`REWARDS`): `binary` (success_reward when the frame is called
    success, else 0), `probability` (success_reward x P(success)), `log-probability`
    (success_reward x log P(success)), and for a model with a timing path `progress`
    (success_reward x the frame's progress, 1 when called success) and `progress+success`
    (the progress plus success_reward when called success). The call is decided at `threshold`
    (default: the classifier's own for its decoder). The classifier's stream keeps
    the episode's history (sequence models) and the temporal filter's belief, and gives the
    P(success) and the progress of a frame from one pass of the networks.
    """

    def __init__(self, classifier, reward: str = "binary", success_reward: float = 1.0,
                 threshold: float | None = None) -> None:
        self.shape = reward_shape(reward)
        if self.shape.needs_progress:
            classifier.check_progress()  # a model without a timing path: refused here, naming it
        if threshold is not None and not 0.0 <= finite_number("threshold", threshold) <= 1.0:
            raise ConfigError(f"threshold must be within [0, 1], got {threshold!r}")
        self.classifier = classifier
        self.reward = reward
        self.success_reward = finite_number("success_reward", success_reward)
        self.threshold = float(classifier.threshold if threshold is None else threshold)
        self.stream = classifier.stream()
        self.gives_progress = classifier.has_progress
        self.probability: float | None = None
        self.progress: float | None = None

    def reset(self) -> None:
        self.stream.reset()
        self.probability = self.progress = None

    def __call__(self, frame) -> float:
        return self.advance(self.stream.member_scores(frame))

    def advance(self, scores) -> float:
        """The reward of the episode's next frame from its members' scores (`MemberScores`, scored here or in a
        batch)."""
        self.probability = self.stream.advance(scores)
        self.progress = self.stream.progress if self.gives_progress else None
        return self.reward_of(self.probability, self.progress)

    def reward_of(self, probability: float, progress: float | None = None) -> float:
        """What a frame of this P(success) (and progress, for a shape that reads it) is worth."""
        return self.shape.reward(probability, progress, self.threshold, self.success_reward)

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
        if self.gives_progress:
            info["progress"] = self.progress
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
