"""Each candidate against the old defaults on the cells the candidate ran, at make demo's settings.

The old defaults (until 2026-12-18): `t-fcn` on the paper's trunk, threshold 0.5 with target
demos; their records are stored as `t-fcn-paper-trunk` and scored here at that policy. A
candidate is scored with today's default decision policy (reliability.py's DEFAULT_POLICY), so
`new t-fcn` reads as "old defaults -> today's". The old default's records of the first four
tasks of each split (run on 2026-12-16) were lost with runs/, so their per-cell scores are read
from the "every cell" table of reliability-demo-report.txt, which has no "ECE returned" column.

    PYTHONPATH=benchmarks .venv/bin/python benchmarks/reliability_candidates.py --out benchmarks/reliability-results
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import reliability
from reliability_data import SPLITS, split_of

CANDIDATES = (("new", "t-fcn"), ("target-timing", "t-fcn"))
BASELINE = "t-fcn-paper-trunk"
KEYS = ("accuracy", "f1", "roc_auc", "ece", "ece_returned")


def default_scores(root: Path, old_report: Path) -> dict[str, dict]:
    scores = {}
    for line in old_report.read_text().splitlines():
        parts = line.split()
        if len(parts) >= 8 and parts[0] in SPLITS and parts[1:3] == ["new", "t-fcn"]:
            scores[parts[3]] = dict(zip(KEYS, [*map(float, parts[4:8]), None]))
    calibration, _, decoder, batch_norm = reliability.policy_of("t-fcn", reliability.DEFAULT_POLICY)
    for path in sorted((root / "new" / BASELINE).glob("*.json")):
        scores[path.stem] = stored_score(path, (calibration, 0.5, decoder, batch_norm))
    return scores


def stored_score(path: Path, policy: tuple) -> dict:
    calibration, rule, decoder, batch_norm = policy
    entry = reliability.score(json.loads(path.read_text())[batch_norm], calibration, rule, decoder)
    return {key: entry[key] for key in KEYS}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/bench-reliability")
    parser.add_argument("--old-report", default="benchmarks/reliability-demo-report.txt")
    args = parser.parse_args()
    root = Path(args.out) / "results-demo"
    default = default_scores(root, Path(args.old_report))
    for variant, model in CANDIDATES:
        paths = sorted((root / variant / model).glob("*.json"))
        if not paths:
            continue
        print(f"{model}, {variant} (old defaults -> candidate at today's decision policy)")
        policy = reliability.policy_of(model, reliability.DEFAULT_POLICY)
        pairs = [(path.stem, default[path.stem], stored_score(path, policy)) for path in paths]
        for cell, before, after in pairs:
            returned = "" if after["ece_returned"] is None else f" (returned {after['ece_returned']:.3f})"
            print(f"  {cell:42s} {split_of(reliability.task_of(cell)):9s} ACC {before['accuracy']:.3f} -> "
                  f"{after['accuracy']:.3f}  F1 {before['f1']:.3f} -> {after['f1']:.3f}  "
                  f"ECE {before['ece']:.3f} -> {after['ece']:.3f}{returned}")
        for split in SPLITS:
            chosen = [(before, after) for cell, before, after in pairs if split_of(reliability.task_of(cell)) == split]
            if not chosen:
                continue
            table = {key: np.array([[before[key], after[key]] for before, after in chosen]) for key in KEYS[:4]}
            better = int((table["accuracy"][:, 1].round(3) > table["accuracy"][:, 0].round(3)).sum())
            print(f"  {split}: {len(chosen)} cells; mean ACC {table['accuracy'][:, 0].mean():.3f} -> "
                  f"{table['accuracy'][:, 1].mean():.3f}, worst {table['accuracy'][:, 0].min():.3f} -> "
                  f"{table['accuracy'][:, 1].min():.3f}, F1 {table['f1'][:, 0].mean():.3f} -> {table['f1'][:, 1].mean():.3f}, "
                  f"ECE {table['ece'][:, 0].mean():.3f} -> {table['ece'][:, 1].mean():.3f}; higher accuracy in "
                  f"{better} of {len(chosen)}")
        print()


if __name__ == "__main__":
    main()
