"""Training objectives: what one optimisation step does, keyed by the registry's `objective`.

Every objective owns its optimiser(s) and exposes `supervised_loss`, the loss on
labelled source frames that validation (early stopping) also uses. Domain-
adaptation objectives add a step on unlabelled target frames.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, ContextManager

import torch
import torch.nn.functional as F
from torch import nn

from tasksuccess.training.config import TrainConfig


@dataclass
class Batch:
    images: torch.Tensor  # float B x 3 x S x S on the training device
    labels: torch.Tensor  # int64 B
    progress: torch.Tensor  # float32 B


class SupervisedObjective:
    """Class-weighted cross-entropy on the class logits."""

    def __init__(
        self,
        network: nn.Module,
        config: TrainConfig,
        class_weights: torch.Tensor | None,
        autocast: Callable[[], ContextManager],
    ) -> None:
        self.network, self.config, self.autocast = network, config, autocast
        self.class_weights = class_weights
        self.optimizer = torch.optim.Adam(network.parameters(), lr=config.learning_rate)

    def supervised_loss(self, outputs: dict[str, torch.Tensor], batch: Batch) -> tuple[torch.Tensor, dict[str, float]]:
        class_loss = F.cross_entropy(outputs["logits"].float(), batch.labels, weight=self.class_weights)
        return class_loss, {"class_loss": class_loss.item()}

    def train_step(self, batch: Batch, target_images: torch.Tensor | None = None) -> dict[str, float]:
        with self.autocast():
            outputs = self.network(batch.images)
        loss, logs = self.supervised_loss(outputs, batch)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        return logs


class TimingObjective(SupervisedObjective):
    """T-FCN: cross-entropy plus MSE of the predicted task-completion proportion (1:1 by default)."""

    def supervised_loss(self, outputs: dict[str, torch.Tensor], batch: Batch) -> tuple[torch.Tensor, dict[str, float]]:
        class_loss, logs = super().supervised_loss(outputs, batch)
        timing_loss = F.mse_loss(outputs["timing"].float(), batch.progress)
        logs["timing_loss"] = timing_loss.item()
        return class_loss + self.config.timing_weight * timing_loss, logs


OBJECTIVES: dict[str, type[SupervisedObjective]] = {
    "supervised": SupervisedObjective,
    "timing": TimingObjective,
}
