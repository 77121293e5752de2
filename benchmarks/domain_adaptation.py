"""Unseen-condition accuracy of every image model, with and without domain adaptation.

Simulator (the default): for each task, 5 train-condition demos to learn from, and
10 demos of one unseen condition (new textures, colours, lights, camera,
distractors), of which 5 are unlabelled target demos for the domain-adaptation
models and 5 other episodes are the test set; augmentation on.
Synthetic (`--data synthetic`): the numpy push-block scene, whose unseen look
changes the table, light and distractors but not the task objects (the paper's
unseen split); 5 train, 5 target and 5 test demos of different episodes per seed,
64x64, augmentation off (the paper's setting), one row per seed.

Test labels are only used for the scores printed. This benchmark keeps the
selection it was first run with (early stopping on held-out demos, one network,
raw outputs): domain-adaptation models decide at the target-prior threshold
(decision/threshold_rules.py), the others at 0.5; ROC-AUC and AP do not depend on the
threshold. `reliability.py` compares that selection with today's defaults.

    .venv/bin/python benchmarks/domain_adaptation.py [--tasks drawer-close window-close ...] [--out runs/bench-da]
    .venv/bin/python benchmarks/domain_adaptation.py --data synthetic --seeds 0 1 2
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from tasksuccess.demos.synthetic import synthesize
from tasksuccess.evaluation import evaluate
from tasksuccess.evaluation.text_tables import format_table, write_json
from tasksuccess.models.registry import model_spec
from tasksuccess.training import fit

MODELS = ("fcn", "t-fcn", "dann", "adda", "adda-canonical", "t-fcn-adda")
TASKS = ("drawer-close", "window-close", "button-press-topdown")


def simulator_cases(args):
    """(name, train, target, test, fit options) per simulator task."""
    from tasksuccess import sim

    for task in args.tasks:
        train = sim.generate(task, args.demos, condition="train", seed=args.seed, size=args.size, fps=args.fps, progress=False)
        unseen = sim.generate(task, 2 * args.demos, condition="unseen", seed=args.seed + 1, size=args.size, fps=args.fps,
                              progress=False)
        options = dict(image_size=args.size, epochs=args.epochs, seed=args.seed, augment=True)
        yield task, train, unseen[args.demos :], unseen[: args.demos], options


def synthetic_cases(args):
    """(name, train, target, test, fit options) per seed of the synthetic push-block scene."""
    for seed in args.seeds:
        train = synthesize(args.demos, "train", seed=seed, size=64)
        target = synthesize(args.demos, "unseen", seed=50 + seed, size=64)
        test = synthesize(args.demos, "unseen", seed=100 + seed, size=64)
        yield f"synthetic seed {seed}", train, target, test, dict(image_size=64, epochs=30, seed=seed, augment=False)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", choices=("simulator", "synthetic"), default="simulator")
    parser.add_argument("--tasks", nargs="+", default=list(TASKS), help="simulator tasks")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2], help="synthetic data and training seeds")
    parser.add_argument("--models", nargs="+", default=list(MODELS))
    parser.add_argument("--demos", type=int, default=5)
    parser.add_argument("--size", type=int, default=96, help="simulator image size")
    parser.add_argument("--fps", type=float, default=20.0, help="simulator frames per second")
    parser.add_argument("--epochs", type=int, default=40, help="simulator epochs")
    parser.add_argument("--seed", type=int, default=0, help="simulator seed")
    parser.add_argument("--out", default="runs/bench-domain-adaptation")
    args = parser.parse_args()

    cases = simulator_cases(args) if args.data == "simulator" else synthetic_cases(args)
    rows, results = [], {}
    for name, train, target, test, options in cases:
        target = [demo.without_labels() for demo in target]
        for model in args.models:
            started = time.perf_counter()
            adapts = model_spec(model).adapts_to_target
            classifier = fit(model, train, progress=False, validation="holdout", calibration="none",
                             threshold_rule="target-prior" if adapts else 0.5, **options, **({"target": target} if adapts else {}))
            pooled = evaluate(classifier, test, progress=False).pooled
            seconds = time.perf_counter() - started
            results.setdefault(name, {})[model] = {**pooled, "threshold": classifier.threshold, "seconds": seconds}
            rows.append({"data": name, "model": model, "ACC": pooled["accuracy"], "F1": pooled["f1"],
                         "ROC-AUC": pooled["roc_auc"], "AP (PR-AUC)": pooled["average_precision"],
                         "threshold": classifier.threshold, "seconds": seconds})
            print(format_table(rows[-1:], list(rows[-1])), flush=True)
    for model in args.models:
        scores = [cases_of_model[model] for cases_of_model in results.values()]

        def mean(key):
            return np.mean([score[key] for score in scores if score[key] is not None])

        rows.append({"data": "mean", "model": model, "ACC": mean("accuracy"), "F1": mean("f1"), "ROC-AUC": mean("roc_auc"),
                     "AP (PR-AUC)": mean("average_precision"), "threshold": None, "seconds": mean("seconds")})
    print()
    print(format_table(rows, list(rows[0]), title=f"Unseen-condition test demos ({args.data}), 5 train demos, "
                                                  "5 unlabelled target demos"))
    Path(args.out).mkdir(parents=True, exist_ok=True)
    write_json({"arguments": vars(args), "results": results}, Path(args.out) / f"results-{args.data}.json")


if __name__ == "__main__":
    main()
