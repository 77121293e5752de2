"""Training objectives: what one optimisation step does, each registered by the name models give it.

Every objective owns its optimiser(s) and exposes `supervised_loss`, the loss on
labelled source frames that validation (early stopping) also uses: cross-entropy
on the class logits, plus the timing MSE when the network predicts timing (T-FCN),
over the frames of expert demos (a labelled rollout's frames have no timing target).
Domain-adaptation objectives also take a batch of unlabelled target frames, and so
does a timing network with `target_timing` on: a target frame's timing t/(T-1)
needs no success label, so the timing path learns the new look too; with
`target_consistency`, P(success) of two augmentations of a target frame must agree;
with `target_pseudo_labels`, the frames the network itself classifies confidently
are learned as labelled by it (no target label is read anywhere).
Objectives trained in stages (canonical ADDA, the sequence models) list them in
`stages`; each stage says what its samples are (frames, a frozen backbone's features or windows).

To add one: a class here (or in its own file imported by training/__init__.py)
decorated with `@register_objective(name)`; a model whose `objective` names no
registered one fails when it registers, or when this module is imported.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass
from typing import Callable, ContextManager

import torch
import torch.nn.functional as F
from torch import nn

from tasksuccess.models.domain import SOURCE_DOMAIN, TARGET_DOMAIN, reverse_gradient
from tasksuccess.models.registry import ModelConfig, check_objectives_with
from tasksuccess.core.registry import Registry
from tasksuccess.training.config import TrainConfig
from tasksuccess.training.samplers import IGNORED, Batch, FeatureBatch, TargetBatch, WindowBatch

PSEUDO_LABEL_CONFIDENCE = 0.95  # softmax probability of its class a target frame needs to be learned as that class


OBJECTIVES = Registry[type]("objective")


def register_objective(name: str):
    """Decorator for an objective class; a model names its objective when it registers (models/registry.py)."""
    return OBJECTIVES.register(name)


def objective_class(name: str) -> type:
    """The objective registered as `name` (an unknown one: `ConfigError` naming the known objectives)."""
    return OBJECTIVES.get(name)


def objective_names() -> list[str]:
    return OBJECTIVES.names()


@dataclass(frozen=True)
class Stage:
    """A phase of training with its own epoch budget and model selection."""

    name: str
    selects_on_validation: bool = True  # False: keep the last epoch (no early stopping)
    epochs_option: str = "epochs"  # the TrainConfig or model option that sets its epoch budget
    samples: str = "frame"  # what its batches hold: "frame" (images), "features" (a frozen backbone's) or "window"


def make_optimizer(parameters, config: TrainConfig) -> torch.optim.Optimizer:
    """Adam (the paper's) or AdamW at the configured rate and weight decay; `parameters` may be groups with their own rates."""
    kind = torch.optim.AdamW if config.optimizer == "adamw" else torch.optim.Adam
    return kind(parameters, lr=config.learning_rate, weight_decay=config.weight_decay)


def domain_labels(source_count: int, target_count: int, device, inverted: bool = False) -> torch.Tensor:
    source, target = (TARGET_DOMAIN, SOURCE_DOMAIN) if inverted else (SOURCE_DOMAIN, TARGET_DOMAIN)
    return torch.cat([
        torch.full((source_count,), source, dtype=torch.int64, device=device),
        torch.full((target_count,), target, dtype=torch.int64, device=device),
    ])


def domain_ramp(training_fraction: float, schedule: str = "ramp") -> float:
    """How much of the domain term applies at the training fraction p in [0, 1] (epochs done / epochs).

    "ramp" is Ganin & Lempitsky's 2 / (1 + exp(-10 p)) - 1: 0 at the start, near 1
    at the end; "constant" is always 1.
    """
    if schedule == "constant":
        return 1.0
    return 2.0 / (1.0 + math.exp(-10.0 * training_fraction)) - 1.0


def domain_accuracy(logits: torch.Tensor, labels: torch.Tensor) -> float:
    return (logits.argmax(dim=1) == labels).float().mean().item()


def timed_mse(predicted: torch.Tensor, timing: torch.Tensor) -> torch.Tensor:
    """The timing MSE over the frames that have a timing target (NaN: a labelled rollout's frame has none); 0 when
    no frame of the batch has one."""
    timed = ~torch.isnan(timing)
    if not timed.any():
        return predicted.sum() * 0.0
    return F.mse_loss(predicted[timed], timing[timed])


@register_objective("supervised")
class SupervisedObjective:
    """Class-weighted cross-entropy, plus timing MSE (the model's `timing_weight`) for networks that predict timing,
    on the target frames too with the model's `target_timing`."""

    stages = (Stage("train"),)

    def __init__(
        self,
        network: nn.Module,
        config: TrainConfig,
        options: ModelConfig,
        class_weights: torch.Tensor | None,
        autocast: Callable[[], ContextManager],
    ) -> None:
        self.network, self.config, self.options, self.autocast = network, config, options, autocast
        self.class_weights = class_weights
        self.optimizer = make_optimizer(self.trained_parameters(), config)

    @property
    def target_timing(self) -> bool:
        return bool(getattr(self.options, "target_timing", False))

    @property
    def target_consistency(self) -> float:
        return float(getattr(self.options, "target_consistency", 0.0))

    @property
    def target_pseudo_labels(self) -> float:
        return float(getattr(self.options, "target_pseudo_labels", 0.0))

    @property
    def reads_target(self) -> bool:
        """Whether train_step takes a batch of unlabelled target frames."""
        return self.target_timing or self.target_consistency > 0 or self.target_pseudo_labels > 0

    def trained_parameters(self):
        return self.network.parameters()

    def begin_stage(self, stage: Stage) -> None:
        """Called before each stage's first epoch."""

    def forward(self, batch: Batch, network: nn.Module | None = None) -> dict[str, torch.Tensor]:
        """The outputs on a batch, by the trained network or another copy of it (its weight average)."""
        return (self.network if network is None else network)(batch.images)

    def supervised_loss(self, outputs: dict[str, torch.Tensor], batch: Batch) -> tuple[torch.Tensor, dict[str, float]]:
        loss = F.cross_entropy(outputs["logits"].float(), batch.labels, weight=self.class_weights)
        logs = {"class_loss": loss.item()}
        if "timing" in outputs:
            timing_loss = timed_mse(outputs["timing"].float(), batch.timing)
            logs["timing_loss"] = timing_loss.item()
            loss = loss + getattr(self.options, "timing_weight", 1.0) * timing_loss
        return loss, logs

    def step(self, optimizer: torch.optim.Optimizer, loss: torch.Tensor) -> None:
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if self.config.gradient_clip > 0:
            torch.nn.utils.clip_grad_norm_([parameter for group in optimizer.param_groups for parameter in group["params"]],
                                           self.config.gradient_clip)
        optimizer.step()

    def target_loss(self, target_outputs: dict[str, torch.Tensor], target: TargetBatch,
                    logs: dict[str, float], training_fraction: float = 0.0) -> torch.Tensor | float:
        """What the unlabelled target frames teach: their timing (known, unlike their success) with `target_timing`,
        with `target_consistency` the same P(success) for two augmentations of each frame, and with
        `target_pseudo_labels` the network's own confident classes, weighed in on Ganin's ramp over the fraction of
        training done, so that the labels come from a network that has learned the task first."""
        loss = 0.0
        if self.target_timing:
            timing_loss = F.mse_loss(target_outputs["timing"].float(), target.timing)
            logs["target_timing_loss"] = timing_loss.item()
            loss = loss + getattr(self.options, "timing_weight", 1.0) * timing_loss
        if self.target_consistency > 0:
            with self.autocast():
                again = self.network(target.second_view)
            first, second = (torch.softmax(outputs["logits"].float(), dim=1)[:, 1] for outputs in (target_outputs, again))
            consistency_loss = F.mse_loss(first, second)
            logs["target_consistency_loss"] = consistency_loss.item()
            loss = loss + self.target_consistency * consistency_loss
        if self.target_pseudo_labels > 0:
            logits = target_outputs["logits"].float()
            confidence, pseudo_labels = torch.softmax(logits.detach(), dim=1).max(dim=1)
            confident = confidence >= PSEUDO_LABEL_CONFIDENCE
            pseudo_label_loss = (F.cross_entropy(logits[confident], pseudo_labels[confident], weight=self.class_weights)
                                 if confident.any() else logits.sum() * 0.0)
            logs.update(target_pseudo_label_loss=pseudo_label_loss.item(), target_confident=confident.float().mean().item())
            loss = loss + self.target_pseudo_labels * domain_ramp(training_fraction) * pseudo_label_loss
        return loss

    def train_step(self, batch: Batch, target: TargetBatch | None = None, training_fraction: float = 0.0) -> dict[str, float]:
        if self.reads_target:
            outputs, target_outputs = source_and_target_outputs(self.network, batch.images, target.images, self.autocast)
        else:
            with self.autocast():
                outputs, target_outputs = self.forward(batch), None
        loss, logs = self.supervised_loss(outputs, batch)
        self.step(self.optimizer, loss + self.target_loss(target_outputs, target, logs, training_fraction))
        return logs


def source_and_target_outputs(network: nn.Module, source: torch.Tensor, target: torch.Tensor, autocast):
    """The outputs on source frames and on target frames.

    The domains pass separately, so BatchNorm normalises each with its own
    statistics, as inference does once the statistics are the target's (AdaBN).
    """
    with autocast():
        return network(source), network(target)


def both_domains_features(source_outputs: dict, target_outputs: dict) -> torch.Tensor:
    """Trunk features of the source then the target frames, what a domain head reads."""
    return torch.cat([source_outputs["features"], target_outputs["features"]])


@register_objective("dann")
class DannObjective(SupervisedObjective):
    """Ganin & Lempitsky: the domain head learns through a gradient reversal layer.

    The reversal strength is `domain_lambda` times Ganin's lambda_p = 2 / (1 + exp(-10 p)) - 1
    over the training fraction p, or `domain_lambda` alone with domain_schedule="constant".
    """

    reads_target = True

    def reversal_strength(self, training_fraction: float) -> float:
        return self.options.domain_lambda * domain_ramp(training_fraction, self.options.domain_schedule)

    def train_step(self, batch: Batch, target: TargetBatch | None = None, training_fraction: float = 0.0) -> dict[str, float]:
        count = len(batch.images)
        labels = domain_labels(count, len(target.images), batch.images.device)
        strength = self.reversal_strength(training_fraction)
        outputs, target_outputs = source_and_target_outputs(self.network, batch.images, target.images, self.autocast)
        features = both_domains_features(outputs, target_outputs)
        with self.autocast():
            domain_logits = self.network.domain_head(reverse_gradient(features, strength))
        loss, logs = self.supervised_loss(outputs, batch)
        domain_loss = F.cross_entropy(domain_logits.float(), labels)
        self.step(self.optimizer, loss + domain_loss + self.target_loss(target_outputs, target, logs, training_fraction))
        logs.update(domain_loss=domain_loss.item(), domain_accuracy=domain_accuracy(domain_logits, labels), reversal=strength)
        return logs


@register_objective("adda")
class AddaObjective(SupervisedObjective):
    """The paper's adversarial scheme, without a reversal layer; two updates per step.

    (1) Trunk and heads learn to classify the source frames and to fool the domain
    head, which is held fixed: it is not in this step's optimiser and runs in eval
    mode, so neither its weights nor its BatchNorm statistics move. The domain
    labels are inverted and the fooling loss weighs `domain_weight` (2), grown from 0
    with Ganin's schedule unless domain_schedule="constant" (the paper's code).
    (2) Only the domain head learns, with the true domain labels, on the features
    of step (1) detached from the trunk.
    """

    reads_target = True

    def __init__(self, network, config, options, class_weights, autocast) -> None:
        super().__init__(network, config, options, class_weights, autocast)
        self.domain_optimizer = make_optimizer(network.domain_head.parameters(), config)

    def trained_parameters(self):
        return self.network.classifier_parameters()

    def train_step(self, batch: Batch, target: TargetBatch | None = None, training_fraction: float = 0.0) -> dict[str, float]:
        count, device = len(batch.images), batch.images.device
        domain_head = self.network.domain_head
        domain_head.eval()
        outputs, target_outputs = source_and_target_outputs(self.network, batch.images, target.images, self.autocast)
        features = both_domains_features(outputs, target_outputs)
        with self.autocast():
            fooled_logits = domain_head(features)
        loss, logs = self.supervised_loss(outputs, batch)
        fooling_loss = F.cross_entropy(fooled_logits.float(), domain_labels(count, len(target.images), device, inverted=True))
        weight = self.options.domain_weight * domain_ramp(training_fraction, self.options.domain_schedule)
        self.step(self.optimizer, loss + weight * fooling_loss + self.target_loss(target_outputs, target, logs, training_fraction))

        domain_head.train()
        labels = domain_labels(count, len(target.images), device)
        with self.autocast():
            domain_logits = domain_head(features.detach())
        domain_loss = F.cross_entropy(domain_logits.float(), labels)
        self.step(self.domain_optimizer, domain_loss)
        logs.update(fooling_loss=fooling_loss.item(), domain_loss=domain_loss.item(), domain_accuracy=domain_accuracy(domain_logits, labels))
        return logs


@register_objective("adda-canonical")
class CanonicalAddaObjective(SupervisedObjective):
    """Tzeng et al. 2017: train a source FCN, freeze it, then adapt a separate target encoder.

    Stage "source" is plain supervised training with early stopping. Stage "adapt"
    copies the trunk into a frozen source encoder; the discriminator learns to tell
    source-encoder features of source frames from target-encoder features of target
    frames, and the target encoder (initialised from the source one) learns to fool
    it. The class head is reused unchanged. With no labelled target data the
    adaptation stage cannot be selected on, so it runs `adaptation_epochs` epochs.
    """

    reads_target = True

    stages = (Stage("source"), Stage("adapt", selects_on_validation=False, epochs_option="adaptation_epochs"))

    def __init__(self, network, config, options, class_weights, autocast) -> None:
        super().__init__(network, config, options, class_weights, autocast)
        self.adapting = False

    def trained_parameters(self):
        return self.network.classifier_parameters()

    def begin_stage(self, stage: Stage) -> None:
        if stage.name != "adapt":
            return
        self.adapting = True
        self.network.freeze_source_encoder()
        for parameter in self.network.classifier_parameters():
            parameter.requires_grad_(False)
        self.network.encoder.requires_grad_(True)
        self.optimizer = make_optimizer(self.network.encoder.parameters(), self.config)
        self.domain_optimizer = make_optimizer(self.network.domain_head.parameters(), self.config)

    def train_step(self, batch: Batch, target: TargetBatch | None = None, training_fraction: float = 0.0) -> dict[str, float]:
        if not self.adapting:
            return super().train_step(batch, target, training_fraction)
        target_images = target.images
        count, device = len(batch.images), batch.images.device
        network, domain_head = self.network, self.network.domain_head
        network.source_encoder.eval()
        with torch.no_grad(), self.autocast():
            source_features = network.source_encoder(batch.images)
        with self.autocast():
            target_features = network.encoder(target_images)

        domain_head.train()
        labels = domain_labels(count, len(target_images), device)
        with self.autocast():
            domain_logits = domain_head(torch.cat([source_features, target_features.detach()]))
        domain_loss = F.cross_entropy(domain_logits.float(), labels)
        self.step(self.domain_optimizer, domain_loss)

        domain_head.eval()
        with self.autocast():
            fooled_logits = domain_head(target_features)
        fooling_loss = F.cross_entropy(
            fooled_logits.float(), torch.full((len(target_images),), SOURCE_DOMAIN, dtype=torch.int64, device=device)
        )
        self.step(self.optimizer, fooling_loss)
        return {"fooling_loss": fooling_loss.item(), "domain_loss": domain_loss.item(),
                "domain_accuracy": domain_accuracy(domain_logits, labels)}


@register_objective("sequence")
class SequenceObjective(SupervisedObjective):
    """Two stages: the embedder learns on frames, then the sequence head on windows of its frozen embeddings.

    Stage "embedder" trains the frame network alone (class loss, and timing for a
    T-FCN embedder) with early stopping, as `fcn` trains. Stage "sequence" freezes
    it and trains the head on windows, with cross-entropy over every labelled step
    of a window; validation scores the last step. The head runs in fp32 (its
    inputs are cached embeddings, and LSTMs gain nothing from bf16 autocast).
    With an embedder from a trained classifier only stage "sequence" runs.
    """

    stages = (Stage("embedder"), Stage("sequence", samples="window"))

    def trained_parameters(self):
        return self.network.frame_network.parameters()

    def begin_stage(self, stage: Stage) -> None:
        if stage.name != "sequence":
            return
        self.network.frame_network.requires_grad_(False)
        self.optimizer = make_optimizer(self.network.head_parameters(), self.config)
        self.autocast = contextlib.nullcontext

    def forward(self, batch: Batch | WindowBatch, network: nn.Module | None = None) -> dict[str, torch.Tensor]:
        network = self.network if network is None else network
        if isinstance(batch, WindowBatch):
            return network(batch.embeddings, batch.padding)
        return network.frame_network(batch.images)

    def supervised_loss(self, outputs, batch):
        if not isinstance(batch, WindowBatch):
            return super().supervised_loss(outputs, batch)
        loss = F.cross_entropy(outputs["step_logits"].float().flatten(0, 1), batch.labels.flatten(),
                               weight=self.class_weights, ignore_index=IGNORED)
        return loss, {"class_loss": loss.item()}


@register_objective("backbone")
class BackboneObjective(SupervisedObjective):
    """A pretrained backbone and a head (models/backbone.py).

    Frozen (finetune="none"): one stage, "head", that reads the backbone's
    features, computed once per frame; the head runs in fp32, as at inference.
    Fine-tuned: the trainable backbone layers learn on augmented frames with the
    head, at `backbone_learning_rate` times the head's rate.
    """

    def __init__(self, network, config, options, class_weights, autocast) -> None:
        super().__init__(network, config, options, class_weights, autocast)
        self.stages = (Stage("head", samples="features"),) if network.frozen else (Stage("train"),)
        if network.frozen:
            self.autocast = contextlib.nullcontext

    def trained_parameters(self):
        return self.network.parameter_groups(self.config.learning_rate)

    def forward(self, batch: Batch | FeatureBatch, network: nn.Module | None = None) -> dict[str, torch.Tensor]:
        network = self.network if network is None else network
        return network.classify(batch.features) if isinstance(batch, FeatureBatch) else network(batch.images)


check_objectives_with(OBJECTIVES.__contains__)  # every model, registered before or after, names one of these
