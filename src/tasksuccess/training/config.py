"""Training options: one dataclass, saved with the model; CLI flags mirror its fields."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

from tasksuccess.errors import ConfigError
from tasksuccess.training.threshold import parse_threshold


@dataclass
class TrainConfig:
    """The paper's defaults: Adam, learning rate 1e-3, batch 16, up to 100 epochs."""

    epochs: int = 100
    batch_size: int = 16
    learning_rate: float = 1e-3
    patience: int = 10  # epochs without a lower validation loss before stopping
    validation_fraction: float = 0.2
    image_size: int = 160
    augment: bool = False  # random shift/crop and colour jitter of training frames
    class_balance: str = "weight"  # "weight" (weighted loss), "sample" (balanced sampling) or "none"
    timing_weight: float = 1.0  # weight of the timing MSE against cross-entropy (T-FCN)
    domain_weight: float = 2.0  # ADDA: weight of the loss for fooling the domain head
    domain_lambda: float = 1.0  # DANN: strength of the gradient reversal
    domain_schedule: str = "ramp"  # "ramp": domain terms grow as 2/(1+exp(-10p))-1 (Ganin); "constant"
    adaptation_epochs: int = 20  # canonical ADDA: epochs of target-encoder adaptation
    threshold: str | float = "auto"  # "target-prior" (match the training success share on target frames), a number, or
    # "auto": target-prior for domain-adaptation models, 0.5 for the others (training/threshold.py)
    precision: str = "auto"  # "auto", "fp32" or "bf16"
    device: str = "auto"  # "auto", "cpu" or "cuda"
    seed: int = 0
    progress: bool = True

    def __post_init__(self) -> None:
        checks = {
            "epochs": self.epochs >= 1,
            "batch_size": self.batch_size >= 1,
            "learning_rate": self.learning_rate > 0,
            "patience": self.patience >= 1,
            "validation_fraction": 0.0 < self.validation_fraction < 1.0,
            "image_size": self.image_size >= 64,
            "class_balance": self.class_balance in ("weight", "sample", "none"),
            "timing_weight": self.timing_weight >= 0,
            "domain_weight": self.domain_weight >= 0,
            "domain_lambda": self.domain_lambda >= 0,
            "domain_schedule": self.domain_schedule in ("ramp", "constant"),
            "adaptation_epochs": self.adaptation_epochs >= 1,
            "precision": self.precision in ("auto", "fp32", "bf16"),
            "device": self.device in ("auto", "cpu", "cuda") or self.device.startswith("cuda:"),
        }
        self.threshold = parse_threshold(self.threshold)
        for name, valid in checks.items():
            if not valid:
                raise ConfigError(f"invalid training option {name}={getattr(self, name)!r}")

    @classmethod
    def from_options(cls, **options) -> TrainConfig:
        known = {field.name for field in fields(cls)}
        unknown = sorted(set(options) - known)
        if unknown:
            raise ConfigError(f"unknown training option(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}")
        return cls(**options)

    def to_dict(self) -> dict:
        return asdict(self)
