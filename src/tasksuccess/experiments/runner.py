"""`run_experiment`: every cell of a plan, resumable, serially, in local processes or on a Ray cluster.

The output folder holds the plan (`plan.toml` or `plan.yaml` as written, `plan.json` as read),
the demos (`data/`), one folder per finished cell (`cells/<name>/`, written
completely or not at all) and the experiment report. A rerun skips every cell whose record
matches its settings and runs the rest, so a killed run loses at most the cells
that were running. A plan that changed under finished cells stops the run with
the list of what changed, unless `overwrite` says to recompute them.

A cell's numbers depend on its settings and on its number of threads only (the
plan's `run.threads`), never on how many cells run beside it, so `workers=4`
or a Ray cluster give the numbers of a serial run.
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from tasksuccess.compute.pools import Inline, Processes, cores
from tasksuccess.core.errors import ConfigError, DataError, TaskSuccessError, TaskSuccessWarning
from tasksuccess.experiments.cell import CellJob, read_record, run_cell, set_threads
from tasksuccess.experiments.data import DataJob, data_folder, data_jobs, is_ready, record_data
from tasksuccess.experiments.estimate import estimate_seconds, format_duration
from tasksuccess.experiments.plan import Plan, fingerprint
from tasksuccess.core.safe_outputs import folder_kind, open_lock_file, write_text_atomically
from tasksuccess.core.progress import progress_bar

EXPERIMENT_FILE = "experiment.json"  # says this folder is an experiment of ours
PLAN_SYNTAXES = ("toml", "yaml")  # the plan as written: plan.toml or plan.yaml
PLAN_FILE = "plan.json"  # the plan as read
LOCK_FILE = ".lock"
CELLS = "cells"
DATA = "data"
REPORT = "report"


class ExperimentError(TaskSuccessError):
    """Cells failed; the message names each with its error. The others finished and are kept."""


@dataclass
class ExperimentRun:
    """What a run did: the records of every cell of the plan (finished before or now)."""

    out: Path
    plan: Plan
    records: list[dict]
    ran: list[str] = field(default_factory=list)  # names of the cells computed in this run
    skipped: list[str] = field(default_factory=list)  # finished before, still valid


def default_workers(plan: Plan) -> int:
    """As many cells at once as the cores hold at the plan's threads per cell."""
    return max(1, cores() // plan.threads)


def cell_job(plan: Plan, out: Path, cell) -> CellJob:
    settings = plan.cell_settings(cell)
    return CellJob(cell=cell, settings=settings, fingerprint=fingerprint(settings), options=plan.cell_options(cell.model),
                   data_folder=str(data_folder(plan, out, cell.task, cell.seed)), data_settings=plan.data_settings(),
                   folder=str(out / CELLS / cell.name), threads=plan.threads,
                   target_demos=plan.data.target_demos if plan.data.generated else None)


def run_experiment(plan: Plan, out: str | Path, *, workers: int | None = None, ray_address: str | None = None,
                   overwrite: bool = False, progress: bool = True, log: Callable[[str], None] | None = None) -> ExperimentRun:
    """Run every cell of `plan` not yet finished under its settings; write the report; return every record."""
    log = log or (lambda line: print(line, file=sys.stderr, flush=True))
    out = Path(out).absolute()
    workers = default_workers(plan) if workers is None else workers
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"workers must be a whole number of at least 1, got {workers!r}")
    _check_models_can_train(plan)
    with _held(out):
        jobs = [cell_job(plan, out, cell) for cell in plan.cells()]
        finished, stale = _finished_cells(jobs)
        if stale and not overwrite:
            raise ConfigError(_stale_message(out, stale))
        _write_plan(plan, out)
        _remove_partial_files(out)
        for job, _ in stale:
            _remove_cell(Path(job.folder))
        others = _cells_not_in_plan(out, jobs)
        if others:
            log(f"{len(others)} finished cell(s) in {out / CELLS} are not in this plan; kept, not reported")
        pending = [job for job in jobs if job.cell.name not in finished]
        _warn_oversubscribed(workers, plan.threads, ray_address)
        where = f"on the Ray cluster at {ray_address}" if ray_address else (
            f"in {workers} worker processes x {plan.threads} thread(s)" if workers > 1 else f"in this process, {plan.threads} thread(s)")
        estimate = estimate_seconds(plan, [job.cell for job in pending]) / (1 if ray_address else workers)
        log(f"{len(jobs)} cells: {len(finished)} finished before, {len(pending)} to run {where}"
            + (f"; estimated {format_duration(estimate)} on this machine" if pending else ""))
        ran, failed = [], []
        if pending:
            with _executor(workers, plan.threads, ray_address) as executor:
                needed = {(job.cell.task, job.cell.seed) for job in pending}
                recordings = [job for job in data_jobs(plan, out) if (job.task, job.seed) in needed and not is_ready(job)]
                _record_data(executor, recordings, progress, log)
                ran, failed = _run_cells(executor, pending, len(jobs), estimate, progress, log)
        records = write_experiment_report(out, plan)
        if failed:
            raise ExperimentError(f"{len(failed)} of {len(pending)} cells failed (the others are kept and reported; "
                                  f"a rerun retries the failed ones):\n  " + "\n  ".join(failed))
        return ExperimentRun(out, plan, records, ran, sorted(finished))


def write_experiment_report(out: str | Path, plan: Plan | None = None) -> list[dict]:
    """(Re)write <out>/report/ from the finished cells of the plan (by default the one the run used)."""
    from tasksuccess.experiments.html_report import write_report

    out = Path(out).absolute()
    plan = plan or read_plan(out)
    finished, _ = _finished_cells([cell_job(plan, out, cell) for cell in plan.cells()])
    records = list(finished.values())  # a record of other settings (a cell the plan changed) is not this plan's
    write_report(out, plan, records)
    return records


def _check_models_can_train(plan: Plan) -> None:
    """A model that cannot get its pretrained weights here fails now, not after hours of other cells."""
    from tasksuccess.models.backbone import BackboneConfig, check_weights_available

    for model in plan.models:
        config = plan.model_config(model)
        if isinstance(config, BackboneConfig):
            try:
                check_weights_available(config)
            except ConfigError as error:
                raise ConfigError(f"{model}: {error}; in a plan, set backbone_weights or random_init under "
                                  f"[models.{model}], or take {model} out of grid.models") from None


# ---- the output folder -----------------------------------------------------------------------------


@contextmanager
def _held(out: Path) -> Iterator[Path]:
    """The output folder, checked to be ours (or new) and held by this run alone while it runs."""
    if out.exists() and not out.is_dir():
        raise DataError(f"{out}: exists and is not a folder; choose another --out")
    if out.is_dir() and any(out.iterdir()) and not (out / EXPERIMENT_FILE).is_file():
        raise DataError(f"{out}: is not empty and is not an experiment folder of tasksuccess; choose another "
                        f"--out (nothing was written)")
    out.mkdir(parents=True, exist_ok=True)
    with os.fdopen(open_lock_file(out / LOCK_FILE), "a+") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)  # released when this process ends, however it ends
        except BlockingIOError:
            raise DataError(f"{out}: another run is using this experiment folder; wait for it to end") from None
        if not (out / EXPERIMENT_FILE).is_file():
            write_text_atomically(out / EXPERIMENT_FILE, json.dumps({"kind": "tasksuccess experiment"}) + "\n")
        yield out


def _write_plan(plan: Plan, out: Path) -> None:
    write_text_atomically(out / PLAN_FILE, json.dumps(plan.to_dict(), indent=1) + "\n")
    if plan.text:
        for syntax in PLAN_SYNTAXES:  # one copy of the plan as written, in its own syntax
            (out / f"plan.{syntax}").unlink(missing_ok=True)
        write_text_atomically(out / f"plan.{plan.syntax}", plan.text)


def read_plan(out: Path) -> Plan:
    """The plan the last run in `out` used."""
    from tasksuccess.experiments.plan import plan_from_dict

    path = out / PLAN_FILE
    if not (out / EXPERIMENT_FILE).is_file() or not path.is_file():
        raise DataError(f"{out}: not an experiment folder (no {EXPERIMENT_FILE} and {PLAN_FILE}); "
                        f"run `tasksuccess experiment run PLAN --out {out}` first")
    texts = [(out / f"plan.{syntax}", syntax) for syntax in PLAN_SYNTAXES if (out / f"plan.{syntax}").is_file()]
    text, syntax = (texts[0][0].read_text(encoding="utf-8"), texts[0][1]) if texts else ("", "toml")
    return plan_from_dict(json.loads(path.read_text(encoding="utf-8")), str(path), text, syntax)


def _finished_cells(jobs: list[CellJob]) -> tuple[dict[str, dict], list[tuple[CellJob, dict]]]:
    """Records of the cells finished under their current settings (by name), and finished cells whose
    settings changed, with their records."""
    finished, stale = {}, []
    for job in jobs:
        record = read_record(Path(job.folder))
        if record is None:
            continue
        if record["fingerprint"] == job.fingerprint:
            finished[job.cell.name] = record
        else:
            stale.append((job, record))
    return finished, stale


def _stale_message(out: Path, stale: list[tuple[CellJob, dict]]) -> str:
    lines = [f"{out}: the plan changed under {len(stale)} finished cell(s):"]
    for job, record in stale[:10]:
        changes = _differences(record.get("settings", {}), job.settings)
        lines.append(f"  {job.cell.name}: {'; '.join(changes[:4]) or 'settings changed'}")
    if len(stale) > 10:
        lines.append(f"  ... and {len(stale) - 10} more")
    lines.append("rerun with --overwrite to recompute them, or choose another --out (nothing was changed)")
    return "\n".join(lines)


def _differences(old, new, prefix: str = "") -> list[str]:
    """"options.epochs: 1 -> 2" for each setting that differs."""
    if isinstance(old, dict) and isinstance(new, dict):
        changes = []
        for key in sorted(set(old) | set(new)):
            changes += _differences(old.get(key), new.get(key), f"{prefix}{key}.")
        return changes
    return [] if old == new else [f"{prefix[:-1]}: {json.dumps(old)} -> {json.dumps(new)}"]


def _remove_partial_files(out: Path) -> None:
    """What an interrupted run left half-written (staging folders and temporary files, named .NAME.partial-...);
    this run holds the folder's lock, so nothing else is writing them."""
    for folder in (out / CELLS, out / DATA, out / REPORT):
        if folder.is_dir():
            for path in sorted(folder.rglob(".*.partial*"), reverse=True):
                if path.is_dir():
                    shutil.rmtree(path, ignore_errors=True)
                else:
                    path.unlink(missing_ok=True)


def _remove_cell(folder: Path) -> None:
    if folder_kind(folder) != "cell":
        raise DataError(f"{folder}: not a cell folder of tasksuccess; not removed")
    shutil.rmtree(folder)


def _cells_not_in_plan(out: Path, jobs: list[CellJob]) -> list[str]:
    names = {job.cell.name for job in jobs}
    folder = out / CELLS
    return sorted(path.name for path in folder.iterdir() if path.is_dir() and not path.name.startswith(".")
                  and path.name not in names) if folder.is_dir() else []


def _warn_oversubscribed(workers: int, threads: int, ray_address: str | None) -> None:
    import warnings

    if ray_address is None and workers * threads > cores():
        warnings.warn(f"{workers} workers x {threads} thread(s) per cell is more threads than the {cores()} cores; "
                      f"the numbers stay the same, the run is slower (use --workers {max(1, cores() // threads)})",
                      TaskSuccessWarning, stacklevel=3)


# ---- running -----------------------------------------------------------------------------------------


def _executor(workers: int, threads: int, ray_address: str | None):
    """Where the cells run (compute/): in this process (each cell sets the plan's threads, run_cell), in local
    worker processes started with the plan's threads, or as Ray tasks."""
    if ray_address:
        from tasksuccess.experiments.ray_cluster import RayCluster

        return RayCluster(ray_address, threads)
    return Inline() if workers == 1 else Processes(workers, initializer=set_threads, initargs=(threads,))


def _record_data(executor, jobs: list[DataJob], progress: bool, log) -> None:
    if not jobs:
        return
    log(f"recording demos: {len(jobs)} task x seed folder(s)")
    bar = progress_bar(total=len(jobs), desc="Recording demos", unit="folder", enabled=progress)
    failed = []
    with bar:
        for job, _, error in executor.map(record_data, jobs):
            bar.update(1)
            if error is not None:
                failed.append(f"{job.task} seed {job.seed}: {error}")
    if failed:
        raise ExperimentError("recording demos failed:\n  " + "\n  ".join(failed))


def _run_cells(executor, jobs: list[CellJob], total: int, estimate: float, progress: bool,
               log) -> tuple[list[str], list[str]]:
    started, done, ran, failed = time.perf_counter(), 0, [], []
    bar = progress_bar(total=total, desc="Cells", unit="cell", enabled=progress, initial=total - len(jobs))
    bar.set_postfix_str(f"about {format_duration(estimate)} left (estimate)")
    with bar:
        for job, record, error in executor.map(run_cell, jobs):
            done += 1
            if error is not None:
                message = str(error) if isinstance(error, TaskSuccessError) else f"{type(error).__name__}: {error}"
                failed.append(f"{job.cell.name}: {message}")
                log(f"cell {job.cell.name} failed: {message}")
            else:
                ran.append(job.cell.name)
            left = (time.perf_counter() - started) / done * (len(jobs) - done)
            bar.set_postfix_str(f"about {format_duration(left)} left" if done < len(jobs) else "")
            bar.update(1)
    return ran, failed
