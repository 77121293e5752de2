"""An experiment plan: which data, which models and which grid of demo counts and seeds.

A plan is a small TOML (or YAML) file, or the name of a preset (`quick`,
`paper`, in `experiments/presets/`). It expands into cells, one per model x task
x number of training demos x seed; each cell's settings are everything its result
depends on, so a cell finished under other settings is known to be stale.

    [data]
    source = "sim"            # "sim", "synthetic", or a folder with <task>/{train,target,test}
    tasks = ["drawer-close", "window-close"]
    unseen = "unseen"         # the test look (sim, synthetic)
    [grid]
    models = ["fcn", "t-fcn", "t-fcn-adda"]
    demos = [1, 2, 5, 10]     # training demos per cell (the sweep)
    seeds = [0, 1, 2]
    image_size = 96
    epochs = 40
    [options]                 # training or model options for every model
    [models.t-fcn]            # options for one model
    [run]
    threads = 1               # threads per cell
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field, fields
from importlib import resources
from pathlib import Path

import tomllib

from tasksuccess.core.errors import ConfigError
from tasksuccess.experiments.sources import data_source, is_recorded, source_names

PRESETS = ("quick", "paper")
SECTIONS = {
    "data": {"source", "tasks", "train", "unseen", "test_demos", "target_demos", "fps", "format"},
    "grid": {"models", "demos", "seeds", "image_size", "epochs"},
    "options": None,  # any training or model option, checked against the models
    "models": None,
    "report": {"main_demos", "title"},
    "run": {"threads"},
}


@dataclass(frozen=True)
class DataPlan:
    """Where every cell's demos come from.

    sim / synthetic: train demos recorded in the `train` look, test demos and
    unlabelled target demos (other episodes) in the `unseen` look, per task and
    seed. A folder: `<source>/<task>/train`, `test` and (for target data) `target`,
    read in `format`; its demos do not change with the seed.
    """

    source: str = "sim"
    tasks: tuple[str, ...] = ()
    train: str = "train"
    unseen: str = "unseen"
    test_demos: int = 5
    target_demos: int = 5
    fps: float = 20.0
    format: str = "auto"

    @property
    def generated(self) -> bool:
        """Whether the demos are recorded by a registered source (experiments/sources.py), not read from a folder."""
        return is_recorded(self.source)


@dataclass(frozen=True)
class Cell:
    """One model trained on `demos` training demos of one task with one seed, and its test."""

    model: str
    task: str
    demos: int
    seed: int

    @property
    def name(self) -> str:
        """A folder name a person can read: drawer-close__t-fcn__demos-5__seed-0."""
        return f"{self.task}__{self.model}__demos-{self.demos}__seed-{self.seed}"


@dataclass(frozen=True)
class Plan:
    data: DataPlan
    models: tuple[str, ...]
    demos: tuple[int, ...]
    seeds: tuple[int, ...]
    image_size: int = 96
    epochs: int = 40
    options: dict = field(default_factory=dict)  # for every model
    model_options: dict = field(default_factory=dict)  # model name -> its own options
    threads: int = 1
    main_demos: int | None = None  # the demo count of the paper's tables (default: 5, else the largest)
    title: str = ""
    text: str = ""  # the plan as written, kept beside the results
    syntax: str = "toml"  # of the text: toml or yaml

    def cells(self) -> list[Cell]:
        """Every cell, in the order they run: task, then demo count, seed and model."""
        return [Cell(model, task, demos, seed) for task in self.data.tasks for demos in self.demos
                for seed in self.seeds for model in self.models]

    @property
    def table_demos(self) -> int:
        if self.main_demos is not None:
            return self.main_demos
        return 5 if 5 in self.demos else max(self.demos)

    def cell_options(self, model: str) -> dict:
        """What `fit` gets for one model (besides the seed): the grid's size and epochs, the [options] that
        model has, and its own [models.NAME] table. A pretrained backbone (nasnet) keeps the input size
        its weights were trained at unless its own table sets image_size."""
        shared = {key: value for key, value in self.options.items() if key in _allowed(model)}
        grid = {"epochs": self.epochs} if _pretrained(model) else {"image_size": self.image_size, "epochs": self.epochs}
        return {**grid, **shared, **self.model_options.get(model, {})}

    def model_config(self, model: str):
        """The model's config with this plan's options for it (the training options left out)."""
        from tasksuccess.models.registry import model_spec
        from tasksuccess.training import TrainConfig

        options = self.cell_options(model)
        return model_spec(model).config(**{key: value for key, value in options.items()
                                           if key not in TrainConfig.field_names()})

    def data_settings(self) -> dict:
        """What a task's demos depend on (besides the task and the seed); the number recorded comes later."""
        settings = asdict(self.data)
        settings.pop("tasks")
        settings["image_size"] = self.image_size
        if not self.data.generated:
            settings["source"] = str(Path(self.data.source).expanduser().resolve())
        return settings

    def cell_settings(self, cell: Cell) -> dict:
        """Everything a cell's numbers depend on; a cell finished under other settings is stale."""
        return {"cell": asdict(cell), "options": self.cell_options(cell.model), "data": self.data_settings(),
                "test_demos": self.data.test_demos, "threads": self.threads}

    def to_dict(self) -> dict:
        """The plan in a plan's own sections: `plan_from_dict(plan.to_dict())` gives it back."""
        report = {"title": self.title, **({"main_demos": self.main_demos} if self.main_demos is not None else {})}
        return {"data": {**asdict(self.data), "tasks": list(self.data.tasks)},
                "grid": {"models": list(self.models), "demos": list(self.demos), "seeds": list(self.seeds),
                         "image_size": self.image_size, "epochs": self.epochs},
                "options": dict(self.options), "models": {name: dict(value) for name, value in self.model_options.items()},
                "report": report, "run": {"threads": self.threads}}


def fingerprint(settings: dict) -> str:
    """A short hash of settings, stable across runs and machines."""
    return hashlib.sha256(json.dumps(settings, sort_keys=True, default=str).encode()).hexdigest()[:16]


def preset_text(name: str) -> str:
    if name not in PRESETS:
        raise ConfigError(f"no preset named {name!r}; presets: {', '.join(PRESETS)}")
    return resources.files("tasksuccess.experiments").joinpath("presets", f"{name}.toml").read_text(encoding="utf-8")


def load_plan(source: str | Path) -> Plan:
    """A plan from a preset name (`quick`, `paper`) or a .toml / .yaml file."""
    path = Path(source)
    if str(source) in PRESETS and not path.exists():
        return plan_from_text(preset_text(str(source)), f"preset {source}")
    if not path.is_file():
        raise ConfigError(f"{path}: no such plan file (and not a preset: {', '.join(PRESETS)})")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise ConfigError(f"{path}: cannot be read as text ({error})") from None
    return plan_from_text(text, str(path), "yaml" if path.suffix.lower() in (".yaml", ".yml") else "toml")


def plan_from_text(text: str, where: str, syntax: str = "toml") -> Plan:
    raw = _parse_yaml(text, where) if syntax == "yaml" else _parse_toml(text, where)
    return plan_from_dict(raw, where, text, syntax)


def _parse_toml(text: str, where: str) -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{where}: not a valid TOML plan ({error})") from None


def _parse_yaml(text: str, where: str) -> dict:
    try:
        import yaml
    except ImportError:
        raise ConfigError(f"{where}: a YAML plan needs PyYAML (pip install pyyaml), or write the plan as TOML") from None
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise ConfigError(f"{where}: not a valid YAML plan ({error})") from None
    if not isinstance(raw, dict):
        raise ConfigError(f"{where}: a plan is a mapping with [data] and [grid] sections")
    return raw


def plan_from_dict(raw: dict, where: str = "plan", text: str = "", syntax: str = "toml") -> Plan:
    """Check every key and value, naming the plan and the key when one is wrong."""
    unknown = sorted(set(raw) - set(SECTIONS))
    if unknown:
        raise ConfigError(f"{where}: unknown section(s) {', '.join(unknown)}; sections: {', '.join(SECTIONS)}")
    for section, keys in SECTIONS.items():
        value = raw.get(section, {})
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: [{section}] must be a table of keys")
        if keys is not None and set(value) - keys:
            raise ConfigError(f"{where}: unknown key(s) {', '.join(sorted(set(value) - keys))} in [{section}]; "
                              f"keys: {', '.join(sorted(keys))}")
    for section in ("data", "grid"):
        if section not in raw:
            raise ConfigError(f"{where}: needs a [{section}] section")
    data_raw, grid = raw["data"], raw["grid"]
    data = _data_plan(data_raw, where)
    models = _names(grid.get("models"), "grid.models", where)
    from tasksuccess.models.registry import model_names, model_spec

    for model in models:
        if model not in model_names():
            raise ConfigError(f"{where}: grid.models: no model named {model!r}; models: {', '.join(model_names())}")
    model_options = raw.get("models", {})
    for model, options in model_options.items():
        if model not in models:
            raise ConfigError(f"{where}: [models.{model}] is not one of grid.models ({', '.join(models)})")
        if not isinstance(options, dict):
            raise ConfigError(f"{where}: [models.{model}] must be a table of options")
    if not data.generated:
        needing = [model for model in models if model_spec(model).adapts_to_target]
        if needing and not _has_target_folders(data):
            raise ConfigError(f"{where}: {', '.join(needing)} train on unlabelled target demos; give each task "
                              f"a target folder ({data.source}/<task>/target)")
    demos = _whole_numbers(grid.get("demos"), "grid.demos", where, minimum=1)
    seeds = _whole_numbers(grid.get("seeds", [0]), "grid.seeds", where, minimum=0)
    image_size = _whole_number(grid.get("image_size", 96), "grid.image_size", where, minimum=32)
    epochs = _whole_number(grid.get("epochs", 40), "grid.epochs", where, minimum=1)
    threads = _whole_number(raw.get("run", {}).get("threads", 1), "run.threads", where, minimum=1)
    report = raw.get("report", {})
    main_demos = report.get("main_demos")
    if main_demos is not None and main_demos not in demos:
        raise ConfigError(f"{where}: report.main_demos = {main_demos!r} is not one of grid.demos {list(demos)}")
    plan = Plan(data=data, models=models, demos=demos, seeds=seeds, image_size=image_size, epochs=epochs,
                options=dict(raw.get("options", {})), model_options={key: dict(value) for key, value in model_options.items()},
                threads=threads, main_demos=main_demos, title=str(report.get("title", "")), text=text,
                syntax=syntax)
    _check_options(plan, where)
    return plan


def _data_plan(raw: dict, where: str) -> DataPlan:
    source = raw.get("source", "sim")
    if not isinstance(source, str) or not source:
        named = ", ".join(f'"{name}"' for name in source_names())
        raise ConfigError(f"{where}: data.source must be {named} or a folder")
    if is_recorded(source):
        tasks = _names(raw.get("tasks"), "data.tasks", where)
        if data_source(source).check_tasks is not None:
            data_source(source).check_tasks(tasks, where)
    else:
        folder = Path(source).expanduser()
        if not folder.is_dir():
            raise ConfigError(f"{where}: data.source {source!r} is neither {', '.join(source_names())} nor a folder")
        found = sorted(path.name for path in folder.iterdir() if (path / "train").is_dir() and (path / "test").is_dir())
        tasks = _names(raw["tasks"], "data.tasks", where) if "tasks" in raw else tuple(found)
        if not tasks:
            raise ConfigError(f"{folder}: no task folders with train/ and test/ inside; a folder source holds "
                              f"<task>/train, <task>/test and (for target data) <task>/target")
        for task in tasks:
            for split in ("train", "test"):
                if not (folder / task / split).is_dir():
                    raise ConfigError(f"{folder / task / split}: no such folder (data.tasks names {task!r})")
    data = DataPlan(source=source, tasks=tasks,
                    train=_text(raw.get("train", "train"), "data.train", where),
                    unseen=_text(raw.get("unseen", "unseen"), "data.unseen", where),
                    test_demos=_whole_number(raw.get("test_demos", 5), "data.test_demos", where, minimum=1),
                    target_demos=_whole_number(raw.get("target_demos", 5), "data.target_demos", where, minimum=0),
                    fps=_positive(raw.get("fps", 20.0), "data.fps", where),
                    format=_text(raw.get("format", "auto"), "data.format", where))
    return data


def _has_target_folders(data: DataPlan) -> bool:
    return all((Path(data.source).expanduser() / task / "target").is_dir() for task in data.tasks)


def _check_options(plan: Plan, where: str) -> None:
    """Every option known and valid for the models it goes to, before anything runs."""
    from tasksuccess.training import TrainConfig

    for reserved in ("seed", "progress"):
        for options in (plan.options, *plan.model_options.values()):
            if reserved in options:
                raise ConfigError(f"{where}: {reserved!r} is set per cell by the grid; remove it from the options")
    unused = set(plan.options) - set().union(*(_allowed(model) for model in plan.models))
    if unused:
        raise ConfigError(f"{where}: [options]: {', '.join(sorted(unused))} is an option of none of grid.models")
    for model in plan.models:
        unknown = sorted(set(plan.model_options.get(model, {})) - _allowed(model))
        if unknown:
            raise ConfigError(f"{where}: [models.{model}]: unknown option(s) {', '.join(unknown)} for {model} "
                              f"(see `tasksuccess models`)")
        options = plan.cell_options(model)
        try:
            TrainConfig.from_options(**{key: value for key, value in options.items() if key in TrainConfig.field_names()})
            plan.model_config(model)
        except (ConfigError, TypeError) as error:
            raise ConfigError(f"{where}: {model}: {error}") from None


def _pretrained(model: str) -> bool:
    from tasksuccess.models.backbone import BackboneConfig
    from tasksuccess.models.registry import model_spec

    return issubclass(model_spec(model).config, BackboneConfig)


def _allowed(model: str) -> set[str]:
    """The options a model's cells take: every training option and the model's own."""
    from tasksuccess.models.registry import model_spec
    from tasksuccess.training import TrainConfig

    return TrainConfig.field_names() | {item.name for item in fields(model_spec(model).config)}


def _names(value, key: str, where: str) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value or not all(isinstance(item, str) and item for item in value):
        raise ConfigError(f"{where}: {key} must be a non-empty list of names, got {value!r}")
    if len(set(value)) != len(value):
        raise ConfigError(f"{where}: {key} names something twice: {value!r}")
    return tuple(value)


def _whole_number(value, key: str, where: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ConfigError(f"{where}: {key} must be a whole number of at least {minimum}, got {value!r}")
    return value


def _whole_numbers(value, key: str, where: str, minimum: int) -> tuple[int, ...]:
    if isinstance(value, int) and not isinstance(value, bool):
        value = [value]
    if not isinstance(value, list) or not value:
        raise ConfigError(f"{where}: {key} must be a non-empty list of whole numbers, got {value!r}")
    numbers = tuple(_whole_number(item, key, where, minimum) for item in value)
    if len(set(numbers)) != len(numbers):
        raise ConfigError(f"{where}: {key} names a number twice: {list(numbers)}")
    return numbers


def _positive(value, key: str, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
        raise ConfigError(f"{where}: {key} must be a positive number, got {value!r}")
    return float(value)


def _text(value, key: str, where: str) -> str:
    if not isinstance(value, str) or not value:
        raise ConfigError(f"{where}: {key} must be a non-empty string, got {value!r}")
    return value
