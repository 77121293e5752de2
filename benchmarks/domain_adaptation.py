"""Unseen-condition accuracy of every image model, with and without domain adaptation.

For each simulator task: 5 train-condition demos to learn from, and 10 demos of
one unseen condition (new textures, colours, lights, camera, distractors), of
which 5 are unlabelled target demos for the domain-adaptation models and 5 other
episodes are the test set. Test labels are only used for the scores printed.

    .venv/bin/python benchmarks/domain_adaptation.py [--tasks drawer-close window-close ...] [--out runs/bench-da]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from tasksuccess import sim
from tasksuccess.evaluation import evaluate
from tasksuccess.evaluation.report import format_table, write_json
from tasksuccess.models.registry import model_spec
from tasksuccess.training import fit

MODELS = ("fcn", "t-fcn", "dann", "adda", "adda-canonical", "t-fcn-adda")
TASKS = ("drawer-close", "window-close", "button-press-topdown")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(TASKS))
    parser.add_argument("--models", nargs="+", default=list(MODELS))
    parser.add_argument("--demos", type=int, default=5)
    parser.add_argument("--size", type=int, default=96)
    parser.add_argument("--fps", type=float, default=20.0)
    parser.add_argument("--epochs", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="runs/bench-domain-adaptation")
    args = parser.parse_args()

    rows, results = [], {}
    for task in args.tasks:
        train = sim.generate(task, args.demos, condition="train", seed=args.seed, size=args.size, fps=args.fps, progress=False)
        unseen = sim.generate(task, 2 * args.demos, condition="unseen", seed=args.seed + 1, size=args.size, fps=args.fps,
                              progress=False)
        test, target = unseen[: args.demos], [demo.without_labels() for demo in unseen[args.demos :]]
        for model in args.models:
            started = time.perf_counter()
            options = {"target": target} if model_spec(model).needs_target else {}
            classifier = fit(model, train, image_size=args.size, epochs=args.epochs, seed=args.seed, augment=True,
                             progress=False, **options)
            pooled = evaluate(classifier, test, progress=False).pooled
            seconds = time.perf_counter() - started
            results.setdefault(task, {})[model] = {**pooled, "seconds": seconds}
            rows.append({"task": task, "model": model, "ACC": pooled["accuracy"], "F1": pooled["f1"],
                         "ROC-AUC": pooled["roc_auc"], "AP (PR-AUC)": pooled["average_precision"], "seconds": seconds})
            print(format_table(rows[-1:], list(rows[-1])), flush=True)
    for model in args.models:
        scores = [results[task][model] for task in args.tasks]
        rows.append({"task": "mean", "model": model, "ACC": np.mean([s["accuracy"] for s in scores]),
                     "F1": np.mean([s["f1"] for s in scores]),
                     "ROC-AUC": np.mean([s["roc_auc"] for s in scores if s["roc_auc"] is not None]),
                     "AP (PR-AUC)": np.mean([s["average_precision"] for s in scores if s["average_precision"] is not None]),
                     "seconds": np.mean([s["seconds"] for s in scores])})
    print()
    print(format_table(rows, list(rows[0]), title="Unseen-condition test demos, 5 train demos, 5 unlabelled target demos"))
    Path(args.out).mkdir(parents=True, exist_ok=True)
    write_json({"arguments": vars(args), "results": results}, Path(args.out) / "results.json")


if __name__ == "__main__":
    main()
