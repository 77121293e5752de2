"""One cell of the grid: train one model on one task's first N demos with one seed, then test it.

`run_cell` is what a worker process or a Ray task runs. It takes only plain
data (a `CellJob`), writes the cell's folder completely or not at all
(`cells/<name>/`: record.json, the saved model, the evaluation report) and
returns the record. The record holds the cell's settings and their fingerprint,
so a later run knows whether the cell is still valid for its plan. The cell also
draws its first test demo as an animated overlay preview (preview.webp) for the
experiment report, since only here is the model at hand.
"""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from pathlib import Path

from tasksuccess.experiments.plan import Cell

RECORD_FILE = "record.json"
PREVIEW_FILE = "preview.webp"
# The metrics a cell keeps from its evaluation (pooled over every test frame, as the paper reports them); beside them
# its record's metrics hold PROGRESS_MEASURES (evaluation/evaluate.py), None for a model without a timing path.
METRICS = ("accuracy", "precision", "recall", "f1", "average_precision", "roc_auc", "tpr", "tnr")


@dataclass(frozen=True)
class CellJob:
    cell: Cell
    settings: dict  # Plan.cell_settings(cell)
    fingerprint: str
    options: dict  # what fit gets besides the seed
    data_folder: str
    data_settings: dict
    folder: str  # the cell's folder, made by run_cell
    threads: int
    target_demos: int | None  # None: every demo of the target folder


def set_threads(threads: int) -> None:
    """The same number of threads for a cell wherever it runs: the numbers depend on it (reductions
    split over threads add up in another order), so a parallel run matches a serial one."""
    import torch

    os.environ["OMP_NUM_THREADS"] = str(threads)
    torch.set_num_threads(threads)


@contextmanager
def using_threads(threads: int) -> Iterator[None]:
    """`set_threads` for a while; the caller's threads (and OMP_NUM_THREADS) come back after."""
    import torch

    previous, variable = torch.get_num_threads(), os.environ.get("OMP_NUM_THREADS")
    set_threads(threads)
    try:
        yield
    finally:
        torch.set_num_threads(previous)
        if variable is None:
            os.environ.pop("OMP_NUM_THREADS", None)
        else:
            os.environ["OMP_NUM_THREADS"] = variable


def run_cell(job: CellJob) -> dict:
    """Train, save, evaluate and record one cell, with the plan's threads; returns its record."""
    with using_threads(job.threads):
        return _run_cell(job)


def _run_cell(job: CellJob) -> dict:
    from tasksuccess.evaluation import evaluate
    from tasksuccess.evaluation.evaluate import PROGRESS_MEASURES
    from tasksuccess.evaluation.text_tables import json_safe, write_json
    from tasksuccess.experiments.data import cell_demos
    from tasksuccess.label.overlay import write_preview
    from tasksuccess.core.safe_outputs import output_folder
    from tasksuccess.training import fit

    started_at, started = _now(), time.perf_counter()
    cell = job.cell
    train, target, test = cell_demos(Path(job.data_folder), job.data_settings, cell.demos, job.target_demos,
                                     job.options.get("image_size"))
    classifier = fit(cell.model, train, target=target, seed=cell.seed, progress=False, **job.options)
    with output_folder(job.folder, "cell", overwrite=True) as staging:
        classifier.save(staging / "model")
        evaluation_report = evaluate(classifier, test, report_dir=staging / "report", progress=False)
        write_preview(staging / PREVIEW_FILE, test.at_size(None)[0], evaluation_report.probabilities[0],
                      evaluation_report.threshold)
        record = {
            "cell": asdict(cell),
            "name": cell.name,
            "fingerprint": job.fingerprint,
            "settings": job.settings,
            "metrics": {**{key: evaluation_report.pooled[key] for key in METRICS},
                        **{key: evaluation_report.progress.get(key) for key in PROGRESS_MEASURES}},
            "test_frames": evaluation_report.pooled["n_frames"],
            "calibration": {key: evaluation_report.calibration[key] for key in ("ece", "brier")},
            "threshold": {"value": float(classifier.threshold), "rule": classifier.training.threshold.rule,
                          "decoder": classifier.decoder},
            "timing": {**{key: evaluation_report.timing[key]
                          for key in ("train_seconds", "train_seconds_per_image", "test_seconds_per_image",
                                      "train_image_passes")},
                       "cell_seconds": time.perf_counter() - started},
            "data": {"folder": job.data_folder, "train": [demo.name for demo in train],
                     "target": [demo.name for demo in target or []], "test": list(evaluation_report.demo_names)},
            "model_folder": "model",
            "report_folder": "report",
            "preview": PREVIEW_FILE,  # records from before previews have none
            "best_epoch": classifier.training.best_epoch,
            "started_at": started_at,
            "finished_at": _now(),
            "host": platform.node(),
            "process": os.getpid(),
            "threads": job.threads,
            "version": _version(),
        }
        write_json(record, staging / RECORD_FILE)
    return json_safe(record)


def read_record(folder: Path) -> dict | None:
    """A finished cell's record, or None when the cell has not finished."""
    try:
        record = json.loads((folder / RECORD_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or "fingerprint" not in record:
        return None
    threshold = record.get("threshold")
    if isinstance(threshold, dict) and "decode" in threshold:  # a record written before decode was named decoder
        threshold["decoder"] = threshold.pop("decode")
    return record


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


def _version() -> str:
    from tasksuccess.core.version import __version__

    return __version__
