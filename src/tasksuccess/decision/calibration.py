"""Calibrated probabilities: Platt or temperature scaling of the success logit.

A network trained with class weights on a few demos is confident where it should
not be and hedged where it need not be, so its P(success) is a ranking, not a
probability. A two-class softmax is a sigmoid of one number, the success logit
s = logit[1] - logit[0]; calibration maps it to sigmoid(scale * s + bias), fitted
on out-of-fold logits (frames no network saw in training) by maximum likelihood.
"temperature" fits the scale alone (bias 0), "platt" both. As Platt (1999)
advises, the labels are smoothed to (N+ + 1) / (N+ + 2) and 1 / (N- + 2), so
that perfectly separated folds give a finite scale rather than certainty.

A new scene moves the logits as a whole. With unlabelled frames of it, `shift`
moves them back so that the scene's mean P(success) is the training demos' share
of success frames (prior matching: no label read, and it assumes the new demos
are recorded like the training demos).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

from tasksuccess.core.errors import ConfigError

METHODS = ("platt", "temperature", "none")


def success_logits(logits) -> np.ndarray:
    """B x 2 class logits -> the success logit s, with softmax(logits)[:, 1] == sigmoid(s)."""
    logits = np.asarray(logits, dtype=np.float64)
    return logits[:, 1] - logits[:, 0]


def sigmoid(values) -> np.ndarray:
    values = np.asarray(values, dtype=np.float64)
    return 0.5 * (1.0 + np.tanh(0.5 * values))


PROBABILITY_CLIP = 1e-6


def probability_logit(probabilities) -> np.ndarray:
    """The inverse of `sigmoid`, probabilities clipped to [1e-6, 1 - 1e-6] so that 0 and 1 stay finite."""
    probabilities = np.clip(np.asarray(probabilities, dtype=np.float64), PROBABILITY_CLIP, 1.0 - PROBABILITY_CLIP)
    return np.log(probabilities) - np.log1p(-probabilities)


def log_loss(labels, probabilities, epsilon: float = 1e-7) -> float:
    labels = np.asarray(labels, dtype=np.float64)
    probabilities = np.clip(np.asarray(probabilities, dtype=np.float64), epsilon, 1.0 - epsilon)
    return float(-np.mean(labels * np.log(probabilities) + (1.0 - labels) * np.log(1.0 - probabilities)))


@dataclass(frozen=True)
class Calibration:
    """P(success) = sigmoid(scale * s + bias + shift) for the success logit s."""

    method: str = "none"
    scale: float = 1.0
    bias: float = 0.0
    shift: float = 0.0  # from a target scene's frames; 0 without one

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ConfigError(f"unknown calibration {self.method!r}; use one of {', '.join(METHODS)}")
        if not (np.isfinite(self.scale) and np.isfinite(self.bias) and np.isfinite(self.shift) and self.scale > 0):
            raise ConfigError(f"calibration scale must be positive and finite, got scale={self.scale}, "
                              f"bias={self.bias}, shift={self.shift}")

    def logit(self, success_logit) -> np.ndarray:
        return self.scale * np.asarray(success_logit, dtype=np.float64) + self.bias + self.shift

    def matched_to_prior(self, success_logit, prior: float) -> Calibration:
        """This calibration with the shift at which the mean P(success) of `success_logit` is `prior`."""
        values = self.scale * np.asarray(success_logit, dtype=np.float64).reshape(-1) + self.bias
        low, high = -40.0, 40.0
        for _ in range(80):  # the mean is increasing in the shift: bisect
            middle = 0.5 * (low + high)
            low, high = (middle, high) if sigmoid(values + middle).mean() < prior else (low, middle)
        return replace(self, shift=0.5 * (low + high))

    def probability(self, success_logit) -> np.ndarray:
        return sigmoid(self.logit(success_logit))

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> Calibration:
        return cls(**data)


def fit_calibration(success_logit, labels, method: str = "platt", iterations: int = 100) -> Calibration:
    """Maximum-likelihood scale (and bias, for "platt") by Newton's method on smoothed labels."""
    if method not in METHODS:
        raise ConfigError(f"unknown calibration {method!r}; use one of {', '.join(METHODS)}")
    if method == "none":
        return Calibration()
    s = np.asarray(success_logit, dtype=np.float64)
    labels = np.asarray(labels, dtype=bool)
    positives, negatives = int(labels.sum()), int((~labels).sum())
    if positives == 0 or negatives == 0:
        raise ConfigError("calibration needs out-of-fold frames of both classes")
    smoothed = np.where(labels, (positives + 1.0) / (positives + 2.0), 1.0 / (negatives + 2.0))
    design = np.stack([s, np.ones_like(s)], axis=1) if method == "platt" else s[:, None]
    weights = np.zeros(design.shape[1])
    weights[0] = 1.0

    def loss(w):
        z = design @ w
        return float(np.mean(np.logaddexp(0.0, z) - smoothed * z))

    current = loss(weights)
    for _ in range(iterations):
        p = sigmoid(design @ weights)
        gradient = design.T @ (p - smoothed) / len(s)
        hessian = (design.T * (p * (1.0 - p))) @ design / len(s) + 1e-9 * np.eye(design.shape[1])
        step = np.linalg.solve(hessian, gradient)
        size = 1.0  # backtracking keeps every Newton step a descent step
        while size > 1e-6 and loss(weights - size * step) > current:
            size /= 2.0
        if size <= 1e-6:
            break
        weights = weights - size * step
        previous, current = current, loss(weights)
        if previous - current < 1e-12:
            break
    scale = float(weights[0])
    bias = float(weights[1]) if method == "platt" else 0.0
    if not scale > 0 or not np.isfinite(scale):  # logits that rank backwards: keep them as they are
        return Calibration()
    return Calibration(method, scale, bias)
