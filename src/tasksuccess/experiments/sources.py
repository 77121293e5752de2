"""Experiment data sources: what records a plan's demos when its `data.source` names one ("sim", "synthetic").

A source is a function `(task, count, *, look, seed, size, fps, progress) -> list[Demo]` that records `count`
demos of one task in one look, registered by name with `@register_source(name, unseen_seed=...)`: the plan
checks `data.source` against the registry, and `experiments/data.py` records the train split with the cell's seed
and the unseen split (test, then target demos) with `seed + unseen_seed`, so that they are other episodes.
`check_tasks`, if given, refuses a plan's task names the source cannot record, before anything runs.
Anything else in `data.source` is a folder of `<task>/{train,test,target}` read where it lies (no code).

Adding a source is one such function, here or in a module imported by `experiments/__init__.py`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from tasksuccess.core.errors import ConfigError
from tasksuccess.core.registry import Registry


@dataclass(frozen=True)
class DataSource:
    name: str
    record: Callable[..., list]  # (task, count, *, look, seed, size, fps, progress) -> list[Demo]
    unseen_seed: int  # the unseen look's demos are recorded with the cell's seed + this
    check_tasks: Callable[[tuple[str, ...], str], None] | None = None  # (tasks, where the plan came from)


DATA_SOURCES = Registry[DataSource]("data source")


def register_source(name: str, *, unseen_seed: int, check_tasks: Callable[[tuple[str, ...], str], None] | None = None):
    """Decorator for a source's recording function (see the module)."""

    def register(record: Callable[..., list]) -> Callable[..., list]:
        DATA_SOURCES.register(name, DataSource(name, record, unseen_seed, check_tasks))
        return record

    return register


def source_names() -> list[str]:
    return DATA_SOURCES.names()


def data_source(name: str) -> DataSource:
    """The source `name` (an unknown one: `ConfigError` naming the registered sources)."""
    return DATA_SOURCES.get(name)


def is_recorded(source: str) -> bool:
    """Whether a plan's `data.source` names a registered source (else it is a folder)."""
    return source in DATA_SOURCES


def check_simulator_tasks(tasks: tuple[str, ...], where: str) -> None:
    from tasksuccess.sim.tasks import list_tasks

    unknown = [task for task in tasks if task not in list_tasks()]
    if unknown:
        raise ConfigError(f"{where}: data.tasks: no simulator task {', '.join(map(repr, unknown))}; "
                          f"tasks: {', '.join(list_tasks())}")


@register_source("sim", unseen_seed=1, check_tasks=check_simulator_tasks)
def simulator_demos(task: str, count: int, *, look: str, seed: int, size: int, fps: float, progress: bool) -> list:
    """Meta-World expert demos recorded in a scene condition (sim/)."""
    from tasksuccess import sim

    return sim.generate(task, count, condition=look, seed=seed, size=size, fps=fps, progress=progress)


@register_source("synthetic", unseen_seed=1000)
def synthetic_demos(task: str, count: int, *, look: str, seed: int, size: int, fps: float, progress: bool) -> list:
    """Synthetic demos in a synthetic look (demos/synthetic.py), for any task name; quick and with no simulator."""
    from tasksuccess.demos.synthetic import synthesize

    return synthesize(count, condition=look, seed=seed, size=size, fps=fps, task=task)
