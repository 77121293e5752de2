"""Training speed of the default `t-fcn`: images per second through `fit`, fp32 against bf16, and where the time goes.

One recorded cell of the reliability benchmark (5 train-look demos, 5 unlabelled target
demos of the `unseen` look), fit's defaults (3 fold networks, batch 32) for `--epochs`
epochs without early stopping, at 96 px (`make demo`'s size) and 160 px. Images per
second is fit's own record (images through a network in training / training seconds).
"steps" is the share of fit's time in training steps (the rest: preparing the frames,
validation each epoch, finishing the classifier); "Adam" is PyTorch's for-loop step (the
library's) or its fused one. Every figure is the
median of `--rounds` rounds that visit every variant in turn.

    MUJOCO_GL=egl .venv/bin/python benchmarks/training_speed.py > benchmarks/training-speed-sixth.txt

`--busy N` instead times the fp32 fit at the first size alone and beside N processes that each keep a core busy
(inference_speed.py's `busy_cpu`), with fit's default threads (every core), `threads=1` and `threads="auto"`: the
"x alone" column is each fit's time over the default's alone (issue 40: at most 2.5 beside one other job).

    MUJOCO_GL=egl .venv/bin/python benchmarks/training_speed.py --busy 1 --sizes 96 --epochs 4
"""

from __future__ import annotations

import argparse
import functools
import time
from contextlib import ExitStack
from pathlib import Path
from unittest import mock

import numpy as np
import torch
from inference_speed import busy_cpu
from reliability_data import load_cell

import tasksuccess.training.loop as loop
import tasksuccess.training.objectives as objectives
from tasksuccess.evaluation.text_tables import format_table
from tasksuccess.core.hardware import cpu_has_fast_bf16


def adam(fused: bool):
    def make(parameters, config):
        kind = torch.optim.AdamW if config.optimizer == "adamw" else torch.optim.Adam
        return kind(parameters, lr=config.learning_rate, weight_decay=config.weight_decay, fused=fused)

    return make


def timed_fit(train, target, size: int, epochs: int, precision: str, fused: bool, threads=None) -> dict:
    steps = [0.0]
    original = loop.train_one_epoch

    @functools.wraps(original)
    def counted(*args, **kwargs):
        started = time.perf_counter()
        result = original(*args, **kwargs)
        steps[0] += time.perf_counter() - started
        return result

    with ExitStack() as patches:
        patches.enter_context(mock.patch.object(loop, "train_one_epoch", counted))
        patches.enter_context(mock.patch.object(objectives, "make_optimizer", adam(fused)))
        started = time.perf_counter()
        classifier = loop.fit("t-fcn", train, target=target, image_size=size, epochs=epochs, patience=epochs,
                              precision=precision, seed=0, progress=False, threads=threads)
        total = time.perf_counter() - started
    return {"images / s": classifier.training.image_passes / classifier.training.seconds,
            "steps share": steps[0] / total, "fit s": total}


def busy_table(train, target, args) -> str:
    """fit's seconds alone and beside `args.busy` busy processes, per threads setting, median of the rounds."""
    measured: dict[tuple, list[float]] = {}
    for _ in range(args.rounds):
        for busy, threads in [(0, None)] + [(args.busy, threads) for threads in (None, 1, "auto")]:
            with busy_cpu(busy):
                result = timed_fit(train, target, args.sizes[0], args.epochs, "fp32", False, threads)
            measured.setdefault((busy, threads), []).append(result["fit s"])
    alone = float(np.median(measured[(0, None)]))
    rows = [{"beside": f"{busy} busy" if busy else "alone", "threads": threads or "default (every core)",
             "fit s": float(np.median(seconds)), "x alone": float(np.median(seconds)) / alone}
            for (busy, threads), seconds in measured.items()]
    return (f"{torch.get_num_threads()} threads, t-fcn fp32 at {args.sizes[0]} px on {args.task}, {args.epochs} epochs, "
            f"median of {args.rounds} rounds\n" + format_table(rows, list(rows[0]), digits=2))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="drawer-open")
    parser.add_argument("--epochs", type=int, default=6)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--sizes", type=int, nargs="+", default=[96, 160])
    parser.add_argument("--data", default="runs/bench-reliability/data")
    parser.add_argument("--busy", type=int, default=0, help="time fit alone and beside this many busy processes")
    args = parser.parse_args()
    train, target, _ = load_cell(Path(args.data), args.task, 0, "unseen")
    if args.busy:
        print(busy_table(train, target, args))
        return
    precisions = ["fp32", "bf16"] if cpu_has_fast_bf16() else ["fp32"]
    variants = [(size, precision, fused) for size in args.sizes for precision in precisions for fused in (False, True)]
    measured: dict[tuple, list[dict]] = {}
    for _ in range(args.rounds):
        for variant in variants:
            measured.setdefault(variant, []).append(timed_fit(train, target, variant[0], args.epochs, *variant[1:]))
    rows = []
    for (size, precision, fused), results in measured.items():
        row = {"size": size, "precision": precision, "Adam": "fused" if fused else "for-loop"}
        row.update({key: float(np.median([result[key] for result in results])) for key in results[0]})
        baseline = np.median([result["images / s"] for result in measured[(size, "fp32", False)]])
        row["vs fp32"] = row["images / s"] / baseline
        rows.append(row)
    print(f"{torch.get_num_threads()} threads, t-fcn on {args.task} (unseen look), {args.epochs} epochs, "
          f"median of {args.rounds} rounds")
    print(format_table(rows, list(rows[0]), digits=2))


if __name__ == "__main__":
    main()
