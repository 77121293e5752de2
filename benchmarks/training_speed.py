"""Training speed of the default `t-fcn`: images per second through `fit`, before and after issue 40's changes.

One recorded cell of the reliability benchmark (5 train-look demos, 5 unlabelled target
demos of the `unseen` look), fit's defaults (3 fold networks) for `--epochs` epochs
without early stopping, at 96 px (`make demo`'s size) and 160 px, fp32 and (where the CPU
computes it fast) bf16. Images per second is fit's own record (images through a network
in training / training seconds). "steps" is the share of fit's time in training steps
(the rest: preparing the frames, validation, finishing the classifier). The settings,
each adding one change to the one above:

- `before`: what fit did before issue 40, part 4: PyTorch's for-loop Adam (the library's),
  validation every epoch, every trunk stage trained;
- `fused Adam`: PyTorch's fused step instead;
- `validate every 2`: also `validate_every=2`;
- `2 stages frozen`: also `frozen_trunk_stages=3` (the stem and two blocks);
- `defaults`: the library's own (since issue 40, part 4: the for-loop step, t-fcn's
  `validate_every=2` and `frozen_trunk_stages=3`).

Every figure is the median of `--rounds` rounds that visit every setting in turn.

    MUJOCO_GL=egl .venv/bin/python benchmarks/training_speed.py --sizes 96 160 > benchmarks/training-speed-defaults.txt

`--steps` instead times one training step (forward, backward, Adam; batch 16, channels_last as fit runs it) of an
untrained t-fcn network per number of frozen trunk stages.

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

import tasksuccess  # noqa: F401 - first, as a user's program imports it: PyTorch's OpenMP then waits passively

import numpy as np
import torch
from inference_speed import busy_cpu
from reliability_data import load_cell

import tasksuccess.training.loop as loop
import tasksuccess.training.objectives as objectives
from tasksuccess.evaluation.text_tables import format_table
from tasksuccess.core.hardware import cpu_has_fast_bf16
from tasksuccess.training.config import TrainConfig


SETTINGS = {  # name -> (PyTorch's fused Adam step instead of the library's for-loop one, fit options)
    "before": (False, {"validate_every": 1, "frozen_trunk_stages": 0}),
    "fused Adam": (True, {"validate_every": 1, "frozen_trunk_stages": 0}),
    "validate every 2": (True, {"validate_every": 2, "frozen_trunk_stages": 0}),
    "2 stages frozen": (True, {"validate_every": 2, "frozen_trunk_stages": 3}),
    "defaults": (False, {}),  # the library's own, whatever they are
}


def timed_fit(train, target, size: int, epochs: int, precision: str, setting: str = "defaults", threads=None) -> dict:
    fused, options = SETTINGS[setting]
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
        if fused:
            patches.enter_context(mock.patch.object(objectives, "make_optimizer", fused_adam))
        started = time.perf_counter()
        classifier = loop.fit("t-fcn", train, target=target, image_size=size, epochs=epochs, patience=epochs,
                              precision=precision, seed=0, progress=False, threads=threads, **options)
        total = time.perf_counter() - started
    return {"images / s": classifier.training.image_passes / classifier.training.seconds,
            "steps share": steps[0] / total, "fit s": total}


def fused_adam(parameters, config):
    kind = torch.optim.AdamW if config.optimizer == "adamw" else torch.optim.Adam
    return kind(parameters, lr=config.learning_rate, weight_decay=config.weight_decay, fused=True)


def step_table(sizes: list[int], rounds: int) -> str:
    """Milliseconds of one training step per number of frozen trunk stages, median of the rounds' 10 steps each."""
    from tasksuccess.models import build_network
    from tasksuccess.models.pretrained_trunk import MAX_FROZEN_STAGES, load_pretrained_trunks

    rows = []
    for size in sizes:
        images, labels = torch.rand(16, 3, size, size).contiguous(memory_format=torch.channels_last), torch.arange(16) % 2
        for frozen in range(MAX_FROZEN_STAGES + 1):
            torch.manual_seed(0)
            network = build_network("t-fcn", size, frozen_trunk_stages=frozen).to(memory_format=torch.channels_last)
            load_pretrained_trunks(network)
            optimizer = objectives.make_optimizer([p for p in network.parameters() if p.requires_grad],
                                                  TrainConfig())
            seconds = []
            for step in range(2 + 10 * rounds):
                started = time.perf_counter()
                outputs = network.train()(images)
                loss = torch.nn.functional.cross_entropy(outputs["logits"], labels) + outputs["timing"].mean()
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
                if step >= 2:
                    seconds.append(time.perf_counter() - started)
            rows.append({"size": size, "frozen stages": frozen, "ms / step": 1000 * float(np.median(seconds))})
    for row in rows:
        row["x none frozen"] = next(other["ms / step"] for other in rows
                                    if other["size"] == row["size"] and other["frozen stages"] == 0) / row["ms / step"]
    return (f"{torch.get_num_threads()} threads, one t-fcn training step, batch 16\n"
            + format_table(rows, list(rows[0]), digits=2))


def busy_table(train, target, args) -> str:
    """fit's seconds alone and beside `args.busy` busy processes, per threads setting, median of the rounds."""
    measured: dict[tuple, list[float]] = {}
    for _ in range(args.rounds):
        for busy, threads in [(0, None)] + [(args.busy, threads) for threads in (None, 1, "auto")]:
            with busy_cpu(busy):
                result = timed_fit(train, target, args.sizes[0], args.epochs, "fp32", threads=threads)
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
    parser.add_argument("--steps", action="store_true", help="time one training step per number of frozen stages")
    args = parser.parse_args()
    if args.steps:
        print(step_table(args.sizes, args.rounds))
        return
    train, target, _ = load_cell(Path(args.data), args.task, 0, "unseen")
    if args.busy:
        print(busy_table(train, target, args))
        return
    precisions = ["fp32", "bf16"] if cpu_has_fast_bf16() else ["fp32"]
    variants = [(size, precision, setting) for size in args.sizes for precision in precisions for setting in SETTINGS]
    measured: dict[tuple, list[dict]] = {}
    for _ in range(args.rounds):
        for variant in variants:
            measured.setdefault(variant, []).append(timed_fit(train, target, variant[0], args.epochs, *variant[1:]))
    rows = []
    for (size, precision, setting), results in measured.items():
        row = {"size": size, "precision": precision, "setting": setting}
        row.update({key: float(np.median([result[key] for result in results])) for key in results[0]})
        baseline = np.median([result["images / s"] for result in measured[(size, precision, "before")]])
        row["x before"] = row["images / s"] / baseline
        rows.append(row)
    print(f"{torch.get_num_threads()} threads, t-fcn on {args.task} (unseen look), {args.epochs} epochs, "
          f"median of {args.rounds} rounds")
    print(format_table(rows, list(rows[0]), digits=2))


if __name__ == "__main__":
    main()
