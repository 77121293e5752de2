"""`make demo`: the main job end to end on built-in data.

Generate train-condition demos and unseen-condition test demos, train a
classifier on the train demos, evaluate it on the unseen ones, print the
results table and write the report (metrics.json, plots) next to the data and
the model, so a newcomer can open every step's output.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path

from tasksuccess.classifier import SuccessClassifier
from tasksuccess.demos import write_demos
from tasksuccess.demos.synthetic import synthesize
from tasksuccess.errors import DataError, TaskSuccessError
from tasksuccess.evaluation import evaluate
from tasksuccess.training import fit

MARKER = ".tasksuccess-demo"


def prepare_output(out: Path) -> None:
    """Start afresh in a folder this job made before; never touch a folder someone else made."""
    if out.exists() and any(out.iterdir()):
        if not (out / MARKER).exists():
            raise DataError(f"{out}: exists and was not made by `make demo`; choose another --out")
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / MARKER).write_text("made by tasksuccess.experiments.demo; rerunning replaces this folder\n")


def run(out: Path, model: str, demos: int, image_size: int, epochs: int, seed: int) -> SuccessClassifier:
    started = time.perf_counter()
    prepare_output(out)
    train = synthesize(demos, condition="train", seed=seed)
    test = synthesize(demos, condition="unseen", seed=seed + 1)
    write_demos(train, out / "data" / "train")
    write_demos(test, out / "data" / "unseen-test")
    print(f"{len(train)} train-condition demos and {len(test)} unseen-condition test demos in {out / 'data'}")

    classifier = fit(model, train, image_size=image_size, epochs=epochs, seed=seed)
    classifier.save(out / "model")
    report = evaluate(classifier, test, report_dir=out / "report")
    print()
    print(report.table())
    print(f"\nmodel: {out / 'model'}   report: {out / 'report'}   ({time.perf_counter() - started:.0f} s in all)")
    return classifier


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/demo", help="folder for data, model and report (default: runs/demo)")
    parser.add_argument("--model", default="t-fcn")
    parser.add_argument("--demos", type=int, default=5, help="demos per split (default: 5, as the paper)")
    parser.add_argument("--image-size", type=int, default=96)
    parser.add_argument("--epochs", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    try:
        run(Path(args.out), args.model, args.demos, args.image_size, args.epochs, args.seed)
    except TaskSuccessError as error:
        print(f"tasksuccess demo: error: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
