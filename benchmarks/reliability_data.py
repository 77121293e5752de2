"""Demonstrations for `reliability.py`, recorded once and kept on disk (resumable).

Per (task, seed): 5 train-condition demos; per look: 10 demos of that look
(seed + 1), the first 5 the test set and the other 5 unlabelled target demos.
Each split is written in the folder format under <out>/<task>/seed<k>/ and a
finished split is never recorded again.

    .venv/bin/python benchmarks/reliability_data.py [--out runs/bench-reliability/data]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from tasksuccess.demos import read_demos, write_demos

TASKS = ("drawer-open", "drawer-close", "window-open", "window-close", "button-press-topdown", "bin-picking", "soccer")
SEEDED_TASKS = ("drawer-close", "window-open", "button-press-topdown")  # also run with seed 2
# Issue 22: tasks that never choose a default; their cells are reported beside the others.
HELD_OUT_TASKS = ("button-press", "button-press-topdown-wall", "dial-turn", "assembly", "coffee-pull", "coffee-push",
                  "hammer")
# Issue 38, part 1: every task of both splits with two seeds of demos (seed 1 on every task since 2026-12-22)
WIDE_SEEDS = (0, 1)
SPLITS = ("chosen-on", "held-out")
DEMOS = 5
SIZE = 96
FPS = 20.0


def looks(seed: int) -> tuple[str, str]:
    """The two unseen looks of a seed: the task's `unseen` look and one random look."""
    return "unseen", f"random:{11 + seed}"


def cells(split: str = "chosen-on") -> list[tuple[str, int, str]]:
    """(task, seed, look) of every cell of a split: "chosen-on" (defaults are chosen here) or "held-out"."""
    if split == "held-out":
        pairs = [(task, seed) for seed in WIDE_SEEDS for task in HELD_OUT_TASKS]
    else:
        pairs = ([(task, seed) for seed in WIDE_SEEDS for task in TASKS]
                 + [(task, 2) for task in SEEDED_TASKS])
    return [(task, seed, look) for task, seed in pairs for look in looks(seed)]


def split_of(task: str) -> str:
    return "held-out" if task in HELD_OUT_TASKS else "chosen-on"


def _split_folder(root: Path, task: str, seed: int, split: str) -> Path:
    return root / task / f"seed{seed}" / split.replace(":", "-")


def _recorded(folder: Path, make) -> list:
    if (folder / ".complete").exists():
        return read_demos(folder)
    demos = make()
    partial = folder.with_name(folder.name + ".partial")
    if partial.exists():
        import shutil

        shutil.rmtree(partial)
    write_demos(demos, partial)
    (partial / ".complete").write_text("")
    os.replace(partial, folder)
    return demos


def load_cell(root: Path, task: str, seed: int, look: str):
    """(train, target, test) demos of one cell, recording what is not on disk yet."""
    from tasksuccess import sim

    train = _recorded(_split_folder(root, task, seed, "train"),
                      lambda: sim.generate(task, DEMOS, condition="train", seed=seed, size=SIZE, fps=FPS, progress=False))
    unseen = _recorded(_split_folder(root, task, seed, look),
                       lambda: sim.generate(task, 2 * DEMOS, condition=look, seed=seed + 1, size=SIZE, fps=FPS,
                                            progress=False))
    return train, unseen[DEMOS:], unseen[:DEMOS]


FAILURE_SEED = 100  # failure demos' placements are drawn apart from the train demos'


def load_failures(root: Path, task: str, seed: int, count: int):
    """`count` (<= DEMOS) train-look failure demos (the expert stopped part-way), recorded once; fewer are a prefix."""
    from tasksuccess import sim

    if count > DEMOS:
        raise ValueError(f"at most {DEMOS} failure demos are recorded, asked for {count}")
    failures = _recorded(_split_folder(root, task, seed, "train-failures"),
                         lambda: sim.generate(task, 0, condition="train", seed=seed + FAILURE_SEED, size=SIZE, fps=FPS,
                                              failures=DEMOS, progress=False))
    return failures[:count]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/bench-reliability/data")
    parser.add_argument("--splits", nargs="+", default=list(SPLITS), choices=SPLITS)
    args = parser.parse_args()
    for task, seed, look in [cell for split in args.splits for cell in cells(split)]:
        train, target, test = load_cell(Path(args.out), task, seed, look)
        print(f"{task} seed {seed} {look}: {sum(map(len, train))} train, {sum(map(len, target))} target, "
              f"{sum(map(len, test))} test frames", flush=True)


if __name__ == "__main__":
    main()
