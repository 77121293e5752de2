"""Training options: one dataclass, saved with the model; CLI flags mirror its fields."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields

from tasksuccess.decision.calibration import METHODS as CALIBRATION_METHODS
from tasksuccess.errors import ConfigError
from tasksuccess.preprocessing import MAX_IMAGE_SIZE, MIN_IMAGE_SIZE
from tasksuccess.training.threshold import RULES as THRESHOLD_RULES
from tasksuccess.training.threshold import parse_threshold

AUGMENTATIONS = ("off", "on", "strong")
DECODES = ("auto", "frame", "filter")
VALIDATIONS = ("folds", "holdout")
MAX_SEED = 2**32 - 1


def option(default, help: str, choices: tuple | None = None):
    """A field with the help text (and choices) that its CLI flag shows."""
    return field(default=default, metadata={"help": help, "choices": choices})


@dataclass
class TrainConfig:
    """What every training loop needs. Optimiser defaults are the paper's (Adam, 1e-3, batch 16)."""

    epochs: int = option(100, "most epochs per stage")
    batch_size: int = option(16, "frames per batch")
    learning_rate: float = option(1e-3, "Adam learning rate")
    patience: int = option(10, "epochs without a better validation score before stopping")
    validation: str = option("folds", "folds: out-of-fold validation over demos (every demo held out once); "
                                      "holdout: early stopping on held-out demos (one network)", VALIDATIONS)
    folds: int = option(3, "number of folds, at most the number of demos (0: one per demo, at most 10)")
    validation_fraction: float = option(0.2, "share of demos held out with validation=holdout")
    ensemble: str = option("folds", "the shipped model: 'folds' (the fold networks as an ensemble) or K "
                                    "(K networks retrained on all demos for the chosen epochs, seeds seed..seed+K-1)")
    image_size: int = option(160, f"frames are resized to this width and height ({MIN_IMAGE_SIZE} to {MAX_IMAGE_SIZE})")
    augment: str = option("on", "training-frame augmentation: off, on (shift/crop, colour jitter), strong "
                                 "(also hue, blur, noise, patches, larger shifts)", AUGMENTATIONS)
    class_balance: str = option("weight", "weight (weighted loss), sample (balanced sampling) or none",
                                ("weight", "sample", "none"))
    calibration: str = option("temperature", "probability calibration on out-of-fold logits", CALIBRATION_METHODS)
    threshold: str | float = option("auto", f"decision threshold: {', '.join(THRESHOLD_RULES)} or a number in (0, 1)")
    decode: str = option("auto", "frame: each frame on its own; filter: causal two-state filter over the episode; "
                                 "auto: as measured (frame for plain models, filter for domain adaptation)", DECODES)
    target_batch_norm: str = option("on", "BatchNorm statistics from the unlabelled target frames (AdaBN) when "
                                          "target demos are given (always on for domain-adaptation models)", ("on", "off"))
    target_calibration: str = option("off", "on: shift the calibration so that the target frames' mean P(success) "
                                            "is the training success share", ("off", "on"))
    ema_decay: float = option(0.0, "decay of an exponential moving average of the weights (0: off)")
    timing_weight: float = option(1.0, "weight of the timing MSE against cross-entropy (T-FCN)")
    domain_weight: float = option(2.0, "ADDA: weight of the loss for fooling the domain head")
    domain_lambda: float = option(1.0, "DANN: strength of the gradient reversal")
    domain_schedule: str = option("ramp", "ramp: domain terms grow as 2/(1+exp(-10p))-1 (Ganin); constant",
                                  ("ramp", "constant"))
    adaptation_epochs: int = option(20, "canonical ADDA: epochs of target-encoder adaptation")
    precision: str = option("auto", "auto, fp32 or bf16", ("auto", "fp32", "bf16"))
    device: str = option("auto", "auto, cpu, cuda or cuda:N")
    seed: int = option(0, f"seed of every random choice (0 to {MAX_SEED})")
    progress: bool = option(True, "show progress bars")

    def __post_init__(self) -> None:
        if isinstance(self.augment, bool):
            self.augment = "on" if self.augment else "off"
        self.ensemble = _parse_ensemble(self.ensemble)
        self.threshold = parse_threshold(self.threshold)
        for item in fields(self):  # types first, so that the range checks below compare numbers
            default, value = item.default, getattr(self, item.name)
            if isinstance(default, bool):
                valid = isinstance(value, bool)
            elif isinstance(default, int) and item.name != "ensemble":
                valid = isinstance(value, int) and not isinstance(value, bool)
            elif isinstance(default, float):
                valid = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
            else:
                valid = isinstance(value, (str, int, float))
            if not valid:
                kind = {bool: "true or false", int: "a whole number", float: "a finite number"}.get(type(default), "text")
                raise ConfigError(f"invalid training option {item.name}={value!r}; it must be {kind}")
        ranges = {
            "epochs": (self.epochs >= 1, "at least 1"),
            "batch_size": (self.batch_size >= 1, "at least 1"),
            "learning_rate": (self.learning_rate > 0, "above 0"),
            "patience": (self.patience >= 1, "at least 1"),
            "folds": (self.folds == 0 or self.folds >= 2, "0 or at least 2"),
            "validation_fraction": (0.0 < self.validation_fraction < 1.0, "between 0 and 1"),
            "image_size": (MIN_IMAGE_SIZE <= self.image_size <= MAX_IMAGE_SIZE, f"from {MIN_IMAGE_SIZE} to {MAX_IMAGE_SIZE}"),
            "ema_decay": (0.0 <= self.ema_decay < 1.0, "at least 0 and below 1"),
            "timing_weight": (self.timing_weight >= 0, "at least 0"),
            "domain_weight": (self.domain_weight >= 0, "at least 0"),
            "domain_lambda": (self.domain_lambda >= 0, "at least 0"),
            "adaptation_epochs": (self.adaptation_epochs >= 1, "at least 1"),
            "seed": (0 <= self.seed <= MAX_SEED, f"from 0 to {MAX_SEED}"),
            "device": (self.device in ("auto", "cpu", "cuda") or self.device.startswith("cuda:"),
                       "auto, cpu, cuda or cuda:N"),
        }
        for item in fields(self):
            choices = item.metadata.get("choices")
            if choices:
                ranges[item.name] = (getattr(self, item.name) in choices, "one of " + ", ".join(choices))
        for name, (valid, expected) in ranges.items():
            if not valid:
                raise ConfigError(f"invalid training option {name}={getattr(self, name)!r}; it must be {expected}")

    @property
    def augmentation(self) -> str | None:
        return None if self.augment == "off" else self.augment

    @classmethod
    def from_options(cls, **options) -> TrainConfig:
        known = {item.name for item in fields(cls)}
        unknown = sorted(set(options) - known)
        if unknown:
            raise ConfigError(f"unknown training option(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}")
        return cls(**options)

    def to_dict(self) -> dict:
        return asdict(self)


def _parse_ensemble(value) -> str | int:
    if value == "folds":
        return value
    try:
        count = int(value)
    except (TypeError, ValueError):
        count = 0
    if isinstance(value, bool) or count < 1 or str(count) != str(value).strip():
        raise ConfigError(f"invalid training option ensemble={value!r}; use 'folds' or a number of networks >= 1")
    return count
