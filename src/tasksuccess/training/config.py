"""Training options: one dataclass, saved with the model; CLI flags mirror its fields."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields

from tasksuccess.decision.calibration import METHODS as CALIBRATION_METHODS
from tasksuccess.errors import ConfigError
from tasksuccess.training.threshold import RULES as THRESHOLD_RULES
from tasksuccess.training.threshold import parse_threshold

AUGMENTATIONS = ("off", "on", "strong")
DECODES = ("auto", "frame", "filter")
VALIDATIONS = ("folds", "holdout")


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
    image_size: int = option(160, "frames are resized to this width and height")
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
    seed: int = option(0, "seed of every random choice")
    progress: bool = option(True, "show progress bars")

    def __post_init__(self) -> None:
        if isinstance(self.augment, bool):
            self.augment = "on" if self.augment else "off"
        self.ensemble = _parse_ensemble(self.ensemble)
        self.threshold = parse_threshold(self.threshold)
        checks = {
            "epochs": self.epochs >= 1,
            "batch_size": self.batch_size >= 1,
            "learning_rate": self.learning_rate > 0,
            "patience": self.patience >= 1,
            "folds": self.folds == 0 or self.folds >= 2,
            "validation_fraction": 0.0 < self.validation_fraction < 1.0,
            "image_size": self.image_size >= 64,
            "ema_decay": 0.0 <= self.ema_decay < 1.0,
            "timing_weight": self.timing_weight >= 0,
            "domain_weight": self.domain_weight >= 0,
            "domain_lambda": self.domain_lambda >= 0,
            "adaptation_epochs": self.adaptation_epochs >= 1,
            "device": self.device in ("auto", "cpu", "cuda") or self.device.startswith("cuda:"),
        }
        for item in fields(self):
            choices = item.metadata.get("choices")
            if choices:
                checks[item.name] = checks.get(item.name, True) and getattr(self, item.name) in choices
        for name, valid in checks.items():
            if not valid:
                choices = next(item.metadata.get("choices") for item in fields(self) if item.name == name)
                hint = f"; choose from {', '.join(choices)}" if choices else ""
                raise ConfigError(f"invalid training option {name}={getattr(self, name)!r}{hint}")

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
