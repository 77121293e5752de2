"""Every cell's demos, made once per task and seed and kept on disk beside the results.

Demos of a registered source (experiments/sources.py: the simulator, synthetic
demos) are recorded into `<out>/data/<task>/seed-<seed>/` as Kitchen folders
(`train`, `test`, `target`) with a `data.json` written last, so a folder without
it is an interrupted recording and is made again. The train folder holds the
largest number of training demos the grid asks for; a cell with fewer takes the
first ones (demo i is the same whatever the number recorded), so the demo-count
sweep nests. A folder source is read where it lies and never copied.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from tasksuccess.core.errors import DataError
from tasksuccess.experiments.plan import Plan, fingerprint
from tasksuccess.experiments.sources import data_source, is_recorded
from tasksuccess.core.safe_outputs import write_text_atomically

DATA_FILE = "data.json"


@dataclass(frozen=True)
class DataJob:
    """The demos of one task and seed: what to make (or find) and where."""

    task: str
    seed: int
    folder: str  # where the splits are
    settings: dict  # Plan.data_settings()
    train_demos: int  # how many training demos the grid needs
    test_demos: int
    target_demos: int

    @property
    def needs_recording(self) -> bool:
        return is_recorded(self.settings["source"])


def data_jobs(plan: Plan, out: Path) -> list[DataJob]:
    """One job per task and seed (a folder source's jobs record nothing: its demos are where they lie)."""
    return [DataJob(task, seed, str(data_folder(plan, out, task, seed)), plan.data_settings(), max(plan.demos),
                    plan.data.test_demos, plan.data.target_demos)
            for task in plan.data.tasks for seed in plan.seeds]


def data_folder(plan: Plan, out: Path, task: str, seed: int) -> Path:
    if plan.data.generated:
        return out / "data" / task / f"seed-{seed}"
    return Path(plan.data_settings()["source"]) / task


def is_ready(job: DataJob) -> bool:
    """Recorded under the same settings, with at least as many demos as needed."""
    if not job.needs_recording:
        return True
    try:
        record = json.loads((Path(job.folder) / DATA_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return (record.get("fingerprint") == fingerprint(job.settings) and record.get("train_demos", 0) >= job.train_demos
            and record.get("test_demos") == job.test_demos and record.get("target_demos", -1) >= job.target_demos)


def record_data(job: DataJob, progress: bool = False) -> dict:
    """Record the demos of one task and seed (a worker runs this); returns what data.json holds."""
    from tasksuccess.demos import write_demos

    settings, folder = job.settings, Path(job.folder)
    source = data_source(settings["source"])
    shared = {"size": settings["image_size"], "fps": settings["fps"], "progress": progress}
    train = source.record(job.task, job.train_demos, look=settings["train"], seed=job.seed, **shared)
    unseen = source.record(job.task, job.test_demos + job.target_demos, look=settings["unseen"],
                           seed=job.seed + source.unseen_seed, **shared)
    (folder / DATA_FILE).unlink(missing_ok=True)  # not ready until every split is written again
    splits = {"train": train, "test": unseen[:job.test_demos], "target": unseen[job.test_demos:]}
    for split, demos in splits.items():
        if demos:
            write_demos(demos, folder / split, overwrite=True)
    record = {"task": job.task, "seed": job.seed, "fingerprint": fingerprint(settings), "settings": settings,
              "train_demos": job.train_demos, "test_demos": job.test_demos, "target_demos": job.target_demos,
              "demos": {split: [demo.name for demo in demos] for split, demos in splits.items()}}
    write_text_atomically(folder / DATA_FILE, json.dumps(record, indent=1) + "\n")
    return record


def cell_demos(folder: Path, settings: dict, train_demos: int, target_demos: int | None, image_size: int | None):
    """The first `train_demos` training demos, every test demo and the first `target_demos` target demos (all of
    them for None; labels dropped), decoded at the model's size; test demos stay lazy (decoded while scored)."""
    from tasksuccess.demos import read_demos

    options = {} if is_recorded(settings["source"]) else {"format": settings["format"]}
    train = read_demos(folder / "train", lazy=True, image_size=image_size, **options)
    if len(train) < train_demos:
        raise DataError(f"{folder / 'train'}: holds {len(train)} demos; the grid asks for {train_demos}")
    train = [train[index] for index in range(train_demos)]
    target = None
    if target_demos != 0 and (folder / "target").is_dir():
        found = read_demos(folder / "target", lazy=True, image_size=image_size, **options)
        count = len(found) if target_demos is None else min(target_demos, len(found))
        target = [found[index].without_labels() for index in range(count)]
    test = read_demos(folder / "test", lazy=True, image_size=image_size, **options)
    return train, target, test
