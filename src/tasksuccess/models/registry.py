"""The model registry (`MODELS`, a `tasksuccess.core.registry.Registry`): model name to how to build and train it;
models register themselves.

A model is one file under `models/`: its network, a config dataclass with its own
hyper-parameters (a `ModelConfig` subclass: input size, widths, loss weights, ...)
and a build function registered with `@register_model(name, config=..., objective=...)`.
The saved `model.json` stores the config, so `load` rebuilds the network from it
alone; CLI flags are generated from the configs' fields, with their help and choices.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from typing import Callable, ClassVar

from torch import nn

from tasksuccess.core.errors import ConfigError
from tasksuccess.core.option_fields import check_options, option
from tasksuccess.core.preprocessing import MAX_IMAGE_SIZE, MIN_IMAGE_SIZE
from tasksuccess.core.registry import Registry


@dataclass
class ModelConfig:
    """What every model has: its input size. `reads` says whether it reads single frames or windows."""

    reads: ClassVar[str] = "frame"
    has_embedder: ClassVar[bool] = False  # reads the embeddings of a frame network it trains first (or is given)
    predicts_timing: ClassVar[bool] = False  # its network's forward also returns `timing` (models/network.py)
    # What a model.json written before an option existed meant by leaving it out, where that is not today's default.
    absent_in_older_files: ClassVar[dict] = {}

    image_size: int = option(160, "frames are resized to this width and height", minimum=MIN_IMAGE_SIZE,
                             maximum=MAX_IMAGE_SIZE)

    def __post_init__(self) -> None:
        check_options(self, "model option")

    def to_dict(self) -> dict:
        return asdict(self)

    def camera_names(self) -> list[str] | None:
        """The camera views the model reads, in order; None: the demos' main frames only."""
        return None

    def resolve_cameras(self, demos) -> None:
        """Fix the cameras a model reads from its training demos (for models that read several views)."""

    @property
    def learns_from_target(self) -> bool:
        """Whether an option of this model trains on unlabelled target frames (so `fit` needs target demos)."""
        return False

    def shared_backbone(self) -> tuple[nn.Module | None, dict | None]:
        """A pretrained network every member starts from (built once), with the record of its weights; none here."""
        return None, None


@dataclass(frozen=True)
class ModelSpec:
    name: str
    build: Callable[[ModelConfig], nn.Module]
    config: type[ModelConfig]
    objective: str  # the name of an objective registered in training/objectives.py
    adapts_to_target: bool = False
    description: str = ""
    training_defaults: dict = field(default_factory=dict)  # TrainConfig fields this model trains with unless told

    @property
    def reads(self) -> str:
        return self.config.reads

    def check_target(self, config: ModelConfig, given: bool) -> None:
        """Refuse to train without target demos a model (or model option) that learns from them."""
        if self.adapts_to_target and not given:
            raise ConfigError(f"{self.name} adapts to a target domain: pass unlabelled target demos "
                              "(target=... / --target DIR)")
        if config.learns_from_target and not given:
            raise ConfigError(f"{self.name} with target_timing, target_consistency or target_pseudo_labels trains on "
                              "target frames: pass unlabelled target demos (target=... / --target DIR) or turn them off")

    def make_config(self, **options) -> ModelConfig:
        known = {item.name for item in fields(self.config)}
        unknown = sorted(set(options) - known)
        if unknown:
            raise ConfigError(f"{self.name} has no option(s) {', '.join(unknown)}; its options: {', '.join(sorted(known))}")
        return self.config(**options)


MODELS = Registry[ModelSpec]("model")
_objective_exists: Callable[[str], bool] | None = None  # set by training/objectives.py, which models may not import


def check_objectives_with(exists: Callable[[str], bool]) -> None:
    """From now on every model must name a registered objective: those registered so far are checked now, later
    ones when they register (a typo fails on import, not deep in training)."""
    global _objective_exists
    _objective_exists = exists
    for _, spec in MODELS.items():
        _check_objective(spec)


def _check_objective(spec: ModelSpec) -> None:
    if _objective_exists is not None and not _objective_exists(spec.objective):
        raise ConfigError(f"model {spec.name!r} names objective {spec.objective!r}, which is not registered")


def register_model(name: str, *, config: type[ModelConfig], objective: str, adapts_to_target: bool = False,
                   description: str = "", training_defaults: dict | None = None):
    """Decorator for a model file's build function: `config -> network`."""

    def register(build: Callable[[ModelConfig], nn.Module]):
        spec = ModelSpec(name, build, config, objective, adapts_to_target, description, dict(training_defaults or {}))
        _check_objective(spec)
        MODELS.register(name, spec)
        return build

    return register


def model_spec(name: str) -> ModelSpec:
    """The registered model `name` (an unknown one: `ConfigError` naming the known models)."""
    return MODELS.get(name)


def model_names() -> list[str]:
    return MODELS.names()


def model_option_fields() -> dict[str, object]:
    """Every model option of every registered model, by name (the first model's field wins the help)."""
    found: dict[str, object] = {}
    for _, spec in MODELS.items():
        for item in fields(spec.config):
            found.setdefault(item.name, item)
    return found


def build_network(name: str, image_size: int | None = None, config: ModelConfig | None = None, **options) -> nn.Module:
    """The network of model `name`, from its config (or the default config with these options)."""
    spec = model_spec(name)
    if config is None:
        config = spec.make_config(**({"image_size": image_size} if image_size is not None else {}), **options)
    return spec.build(config)
