"""Two groups in the new scene's frames, found without labels: a two-component Gaussian mixture over logits.

In a new look the networks often still rank the frames well while their outputs
sit as a whole on one side of the training look's threshold. The target frames
of whole episodes hold both non-success and success frames; if their logits form
two groups, the valley between the groups is a threshold that assumes no success
share, and the mixture's posterior is a calibration fitted to the new scene.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from tasksuccess.decision.calibration import PROBABILITY_CLIP, probability_logit

ITERATIONS = 200
MIN_WEIGHT = 0.03  # a component with fewer of the frames than this is no group
MIN_SEPARATION = 2.0  # component means at least this many (pooled) standard deviations apart


@dataclass(frozen=True)
class TwoGroups:
    """The fitted mixture over logits: the low (non-success) and the high (success) component."""

    weights: tuple[float, float]
    means: tuple[float, float]
    stds: tuple[float, float]

    @classmethod
    def fit(cls, probabilities) -> TwoGroups:
        """EM from the quartiles, deterministic."""
        x = probability_logit(probabilities)
        means = np.quantile(x, [0.25, 0.75]).astype(np.float64)
        variances = np.full(2, max(x.var() / 4, 1e-3))
        weights = np.array([0.5, 0.5])
        for _ in range(ITERATIONS):
            density = weights * np.exp(-0.5 * (x[:, None] - means) ** 2 / variances) / np.sqrt(variances)
            responsibility = density / np.maximum(density.sum(axis=1, keepdims=True), 1e-300)
            mass = responsibility.sum(axis=0) + 1e-12
            weights, means = mass / len(x), (responsibility * x[:, None]).sum(axis=0) / mass
            variances = np.maximum((responsibility * (x[:, None] - means) ** 2).sum(axis=0) / mass, 1e-3)
        order = np.argsort(means)
        return cls(tuple(map(float, weights[order])), tuple(map(float, means[order])),
                   tuple(map(float, np.sqrt(variances[order]))))

    @property
    def separation(self) -> float:
        """How far apart the two means are, in pooled standard deviations."""
        return float((self.means[1] - self.means[0]) / np.sqrt(0.5 * (self.stds[0] ** 2 + self.stds[1] ** 2)))

    @property
    def separated(self) -> bool:
        """Whether the frames form two groups: neither nearly empty, the means well apart."""
        return min(self.weights) >= MIN_WEIGHT and self.separation >= MIN_SEPARATION

    def _log_densities(self, x: np.ndarray) -> np.ndarray:
        weights, means, stds = (np.asarray(values) for values in (self.weights, self.means, self.stds))
        return np.log(weights) - 0.5 * ((x[..., None] - means) / stds) ** 2 - np.log(stds)

    def posterior(self, probabilities) -> np.ndarray:
        """P(high group | logit) of each probability."""
        log_density = self._log_densities(probability_logit(probabilities))
        return 1.0 / (1.0 + np.exp(np.clip(log_density[..., 0] - log_density[..., 1], -500, 500)))

    def valley(self) -> float:
        """The probability between the two means where a frame is as likely in either group."""
        grid = np.linspace(self.means[0], self.means[1], 2001)
        log_density = self._log_densities(grid)
        crossing = grid[np.flatnonzero(log_density[:, 1] >= log_density[:, 0])[0]]
        return float(np.clip(1.0 / (1.0 + np.exp(-crossing)), PROBABILITY_CLIP, 1.0 - PROBABILITY_CLIP))

    def to_dict(self) -> dict:
        return asdict(self)
