"""`make demo`: the main job end to end on the built-in simulator.

Record Meta-World expert demos of one task: train-condition demos to learn from,
and unseen-condition demos (a new look: textures, colours, lights, camera,
distractors) split into test demos and different unlabelled target episodes of
the same scene, which every model reads (BatchNorm statistics and threshold;
domain-adaptation models also train on them). Train with the library's defaults
on the train demos, evaluate on the unseen test demos, print the results table
(with calibration and uncertainty figures) and write the evaluation report next to the data
and the model, so a newcomer can open every step's output.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path

from tasksuccess.demos import write_demos
from tasksuccess.core.errors import DataError, TaskSuccessError
from tasksuccess.evaluation import evaluate
from tasksuccess.models.registry import model_spec
from tasksuccess.core.safe_outputs import write_text_atomically
from tasksuccess.scoring.classifier import SuccessClassifier
from tasksuccess.training import fit

MARKER = ".tasksuccess-demo"


PARTS = ("data", "model", "report")


def prepare_output(out: Path) -> None:
    """Start afresh in a folder this job made before (removing only what it writes there);
    never touch a folder someone else made."""
    if out.exists() and any(out.iterdir()):
        if not (out / MARKER).exists():
            raise DataError(f"{out}: exists and was not made by `make demo`; choose another --out")
        for part in PARTS:
            shutil.rmtree(out / part, ignore_errors=True)
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomically(out / MARKER, "made by tasksuccess.experiments.make_demo; rerunning replaces this folder\n")


def run(out: Path, task: str, model: str, demos: int, size: int, fps: float, epochs: int, seed: int) -> SuccessClassifier:
    from tasksuccess import sim

    started = time.perf_counter()
    prepare_output(out)
    model_spec(model)  # an unknown name fails before anything is recorded
    train = sim.generate(task, demos, condition="train", seed=seed, size=size, fps=fps)
    unseen = sim.generate(task, 2 * demos, condition="unseen", seed=seed + 1, size=size, fps=fps)
    test, target = unseen[:demos], unseen[demos:]
    write_demos(train, out / "data" / "train")
    write_demos(test, out / "data" / "unseen-test")
    write_demos(target, out / "data" / "unseen-target")
    print(f"{task}: {len(train)} train-condition demos, {len(test)} unseen-condition test demos and {len(target)} "
          f"unlabelled unseen-condition target demos (other episodes) in {out / 'data'}")

    target = [demo.without_labels() for demo in target]
    classifier = fit(model, train, target=target, image_size=size, epochs=epochs, seed=seed)
    classifier.save(out / "model")
    evaluation_report = evaluate(classifier, test, report_dir=out / "report")
    print()
    print(evaluation_report.table())
    print(f"\nmodel: {out / 'model'}   report: {out / 'report'}   ({time.perf_counter() - started:.0f} s in all)")
    return classifier


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/demo", help="folder for data, model and report (default: runs/demo)")
    parser.add_argument("--task", default="drawer-close", help="simulator task (default: drawer-close)")
    parser.add_argument("--model", default="t-fcn", help="model name (default: t-fcn)")
    parser.add_argument("--demos", type=int, default=5, help="demos per split (default: 5, as the paper)")
    parser.add_argument("--size", type=int, default=96, help="rendered and trained image size (default: 96)")
    parser.add_argument("--fps", type=float, default=20.0, help="recorded frames per second (default: 20)")
    parser.add_argument("--epochs", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    try:
        run(Path(args.out), args.task, args.model, args.demos, args.size, args.fps, args.epochs, args.seed)
    except TaskSuccessError as error:
        print(f"tasksuccess demo: error: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
