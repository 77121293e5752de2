"""Progress as a dense reward (issue 41, part 2): VOC on expert demos, and whether failing or undone rollouts rank
below successful ones.

Per cell (benchmarks/behaviour.py's: seed 0 of both reliability splits, the `unseen` looks first), the default
classifier trained as `make demo` trains it (`t-fcn`, 96 px, 5 train-look demos, the look's 5 unlabelled target
demos; behaviour.py's `trained`, so its saved models are shared) is evaluated with `evaluate` on:

- the cell's 5 test demos of the look (expert demos): VOC, the value-order correlation (GVL, Ma et al. 2024), the
  mean over demos of Spearman's rank correlation between the progress and the frame index;
- the behaviour benchmark's rollouts in the look (behaviour.py's `record_rollouts`: expert, random, noisy, stopped,
  undone, moved-away; 250 steps, placements no demo used), labelled with the simulator's success: the share of
  (successful, unsuccessful) episode pairs ranked right by final progress and by return (the sum of the
  `progress` reward), an episode being successful when its final frame is.

The simulator's success is read for scoring only. Records go to benchmarks/progress-records/ (one per cell, so a
killed run resumes); the held-out split chooses nothing.

    MUJOCO_GL=egl .venv/bin/python benchmarks/progress_measures.py --looks unseen
    .venv/bin/python benchmarks/progress_measures.py --report-only
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from behaviour import POLICIES, cell_name, cell_order, record_rollouts, trained
from reliability_data import FPS, load_cell

from tasksuccess.demos.demo import Demo
from tasksuccess.evaluation import evaluate
from tasksuccess.evaluation.text_tables import format_table

RECORDS = Path(__file__).parent / "progress-records"


def measured(root: Path, data: Path, task: str, seed: int, look: str) -> dict:
    classifier = trained(root, data, "default", task, seed, look)
    _, _, test = load_cell(data, task, seed, look)
    rollouts = record_rollouts(root, task, seed, look)
    demos = [Demo(frames, success=np.asarray(truth, dtype=bool), fps=FPS, name=f"{policy}-{index}")
             for policy in POLICIES for index, (frames, truth) in enumerate(rollouts[policy])]
    on_test = evaluate(classifier, test, progress=False).progress
    on_rollouts = evaluate(classifier, demos, progress=False)
    by_policy = {}
    for demo, row in zip(demos, on_rollouts.per_demo):
        entry = by_policy.setdefault(demo.name.rsplit("-", 1)[0], {"final_progress": [], "ends_in_success": []})
        entry["final_progress"].append(row["final_progress"])
        entry["ends_in_success"].append(row["ends_in_success"])
    return {"test": on_test, "rollouts": on_rollouts.progress, "by_policy": by_policy}


def rows_of(records: dict[str, dict]) -> list[dict]:
    rows = []
    for name, record in records.items():
        rollouts = record["rollouts"]
        rows.append({"cell": name, "split": record["split"], "VOC (test demos)": record["test"]["voc"],
                     "successful / unsuccessful rollouts": f"{rollouts['successful']} / {rollouts['unsuccessful']}",
                     "ranked right, final progress": rollouts["final_progress_ranked_right"],
                     "ranked right, return": rollouts["return_ranked_right"],
                     **{f"final progress, {policy}": float(np.mean(record["by_policy"][policy]["final_progress"]))
                        for policy in ("expert", "random", "stopped", "undone")}})
    return rows


def summary(rows: list[dict]) -> list[dict]:
    keys = ("VOC (test demos)", "ranked right, final progress", "ranked right, return")
    found = []
    for split in sorted({row["split"] for row in rows}):
        chosen = [row for row in rows if row["split"] == split]
        found.append({"split": split, "cells": len(chosen),
                      **{f"mean {key}": float(np.mean([row[key] for row in chosen if row[key] is not None]))
                         for key in keys},
                      **{f"worst {key}": float(np.min([row[key] for row in chosen if row[key] is not None]))
                         for key in keys}})
    return found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/bench-behaviour", help="behaviour.py's folder: models and rollouts")
    parser.add_argument("--data", default="runs/bench-reliability/data")
    parser.add_argument("--splits", nargs="+", default=["chosen-on", "held-out"])
    parser.add_argument("--looks", nargs="+", default=["unseen", "random"])
    parser.add_argument("--report-only", action="store_true")
    args = parser.parse_args()
    started = time.perf_counter()
    if not args.report_only:
        for split, task, seed, look in cell_order(args.splits):
            path = RECORDS / f"{cell_name(task, seed, look)}.json"
            if path.exists() or look.split(":")[0] not in args.looks:
                continue
            record = {"split": split, **measured(Path(args.out), Path(args.data), task, seed, look)}
            RECORDS.mkdir(exist_ok=True)
            path.with_suffix(".partial").write_text(json.dumps(record, indent=1))
            path.with_suffix(".partial").replace(path)
            print(f"[{(time.perf_counter() - started) / 60:5.1f} min] {cell_name(task, seed, look)}", flush=True)
    records = {path.stem: json.loads(path.read_text()) for path in sorted(RECORDS.glob("*.json"))}
    rows = [row for row in rows_of(records) if any(row["cell"].endswith(look.replace(":", "-")) or look in row["cell"]
                                                   for look in args.looks)]
    if rows:
        print(format_table(rows, list(rows[0]), title="Progress per cell: the default t-fcn at make demo's settings, "
                                                      "threshold of its own decoder"))
        print()
        print(format_table(summary(rows), list(summary(rows)[0]), title="Per split"))


if __name__ == "__main__":
    main()
