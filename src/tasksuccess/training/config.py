"""Training options: one dataclass, saved with the model; CLI flags mirror its fields."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

from tasksuccess.decision.calibration import METHODS as CALIBRATION_METHODS
from tasksuccess.decision.decoders import decoder_names, registered_decoder
from tasksuccess.decision.threshold_rules import AUTO, parse_threshold, threshold_rule_names
from tasksuccess.core.errors import ConfigError
from tasksuccess.core.hardware import check_threads
from tasksuccess.models.registry import ModelSpec, model_names, model_spec
from tasksuccess.core.option_fields import MAX_SEED, check_options, option
from tasksuccess.training.defaults import DECODER_BY_EVIDENCE

AUGMENTATIONS = ("off", "on", "strong", "camera", "randconv", "erase", "mix")
VALIDATIONS = ("folds", "holdout")
OPTIMIZERS = ("adam", "adamw")


@dataclass
class TrainConfig:
    """What every training loop needs, whatever the model. Optimiser defaults are the paper's
    (Adam, 1e-3, batch 16) unless a model registers its own (spatial-mlp: LeRobot's). A model's own options (input size, widths, loss weights) live in its
    config (`tasksuccess.models`)."""

    epochs: int = option(100, "most epochs per stage", minimum=1)
    batch_size: int = option(16, "frames per batch", minimum=1)
    learning_rate: float = option(1e-3, "learning rate (of the head, for a fine-tuned backbone)", above=0)
    optimizer: str = option("adam", "adam (the paper's) or adamw", OPTIMIZERS)
    weight_decay: float = option(0.0, "weight decay (decoupled with adamw)", minimum=0)
    gradient_clip: float = option(0.0, "clip the gradient's norm to this (0: no clipping)", minimum=0)
    patience: int = option(10, "epochs without a better validation score before stopping", minimum=1)
    validate_every: int = option(1, "validate the fold networks every this many epochs, and at the last; the epoch is "
                                    "chosen among the validated ones", minimum=1)
    validation: str = option("folds", "folds: out-of-fold validation over demos (every demo held out once); "
                                      "holdout: early stopping on held-out demos (one network)", VALIDATIONS)
    folds: int = option(3, "number of folds, at most the number of demos (0: one per demo, at most 10)", minimum=0)
    validation_fraction: float = option(0.2, "share of demos held out with validation=holdout", above=0, below=1)
    ensemble: str = option("folds", "the shipped model: 'folds' (the fold networks as an ensemble) or K "
                                    "(K networks retrained on all demos for the chosen epochs, seeds seed..seed+K-1)")
    augment: str = option("on", "training-frame augmentation: off, on (shift/crop, colour jitter), strong "
                                 "(also hue, blur, noise, patches, larger shifts), camera (on, with small rotations "
                                 "and larger shifts), randconv (on, with random convolutions), erase (on, with up to "
                                 "two rectangles of noise per image), mix (on, with a rectangle of another frame of "
                                 "the batch pasted in, each frame keeping its label); erase and mix are aimed at the "
                                 "shortcut of judging by the arm's pose", AUGMENTATIONS)
    rewind: float = option(0.0, "models that read windows of frames (attention-rnn, transformer): the share of each "
                                "training batch's windows rewound (ReWiND): played forward to a later frame of the "
                                "demo and back to the window's frame, every step keeping its frame's own label, so "
                                "that success is no function of the position in a window; validation windows stay "
                                "forward; frame models refuse it (0: off)", minimum=0, maximum=1)
    class_balance: str = option("weight", "weight (weighted loss), sample (balanced sampling) or none",
                                ("weight", "sample", "none"))
    calibration: str = option("temperature", "probability calibration on out-of-fold logits", CALIBRATION_METHODS)
    threshold_rule: str | float = option("auto", f"decision threshold: {', '.join((AUTO, *threshold_rule_names()))} or a number "
                                                      "in (0, 1)")
    decoder: str = option("auto", "; ".join(f"{name}: {registered_decoder(name).description}" for name in decoder_names())
                         + "; auto: as measured (filter when target demos are given, frame otherwise); evidence: "
                           "per model, the one right on more out-of-fold frames at its own threshold (a tie: auto's)",
                         (AUTO, DECODER_BY_EVIDENCE, *decoder_names()))
    target_batch_norm: str = option("on", "BatchNorm statistics from the unlabelled target frames (AdaBN) when "
                                          "target demos are given (always on for domain-adaptation models)", ("on", "off"))
    target_calibration: str = option("on", "on: with target demos, shift the calibration so that the target frames' "
                                           "mean P(success) is the training success share", ("off", "on"))
    ema_decay: float = option(0.0, "decay of an exponential moving average of the weights (0: off)", minimum=0, below=1)
    feature_cache: str = option("", "frozen-backbone models: a folder that keeps backbone features per frame across "
                                    "runs (keyed by frame content, backbone and weights); empty: in memory only")
    precision: str = option("auto", "what training computes in, and the trained classifier's inference precision: "
                                    "auto (bf16 where the hardware is fast at it and, for inference, where it keeps "
                                    "fp32's decisions), fp32 or bf16", ("auto", "fp32", "bf16"))
    device: str = option("auto", "auto, cpu, cuda or cuda:N")
    threads: int | str | None = option(None, "CPU cores training computes on: every core (the default), auto (those "
                                             "other processes leave free when training starts) or a number")
    seed: int = option(0, "seed of every random choice", minimum=0, maximum=MAX_SEED)
    progress: bool = option(True, "show progress bars")

    def __post_init__(self) -> None:
        if isinstance(self.augment, bool):
            self.augment = "on" if self.augment else "off"
        self.ensemble = _parse_ensemble(self.ensemble)
        check_threads(self.threads)
        self.threshold_rule = parse_threshold(self.threshold_rule)
        check_options(self, "training option")
        if self.folds == 1:
            raise ConfigError("invalid training option folds=1; it must be 0 or at least 2")
        if not (self.device in ("auto", "cpu", "cuda") or self.device.startswith("cuda:")):
            raise ConfigError(f"invalid training option device={self.device!r}; it must be auto, cpu, cuda or cuda:N")

    def check_for_model(self, spec: ModelSpec) -> None:
        """Refuse an option that cannot change how this kind of model trains, rather than ignore it."""
        if self.rewind and spec.reads != "window":
            window_models = ", ".join(name for name in model_names() if model_spec(name).reads == "window")
            raise ConfigError(f"training option rewind={self.rewind} is for models that read windows of frames "
                              f"({window_models}); {spec.name} reads single frames, and a rewound clip holds exactly "
                              "the frames, labels and timing targets of a forward one")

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

    @classmethod
    def field_names(cls) -> set[str]:
        return {item.name for item in fields(cls)}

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
