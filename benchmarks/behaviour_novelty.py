"""Does a frame's distance from every training frame mark the behaviour benchmark's false success calls?

The members' spread does not (behaviour.py's `spread_check`: ROC-AUC 0.45-0.63). Here,
per cell of behaviour.py with a default model, cached rollouts and a record, each
member network embeds (a) the frames the model trained on (the cell's 5 labelled
train-look demos and its 5 unlabelled target-look demos, reliability_data.py's
`load_cell`) and (b) the rollout frames the model called success (the record's
`called`: the only frames a demotion can change). Two embeddings of a frame, both
L2-normalised, from one pass of each member:

    head    both T-FCN paths' maps before their last conv (`embed()`, 128 values):
            what the model's own decision is read from
    trunk   the pretrained trunk's map, averaged over its positions (112 values)

A frame's novelty is its mean Euclidean distance to its k nearest training frames
(k = 1 and 5), per member, averaged over the members. Reported, per split and
policy group (as `spread_check` groups them):

1. among the frames called success, the ROC-AUC of novelty for "this call is false"
   (the simulator's truth 0), pooled over the cells and, per cell, its median;
2. a rule a user can run without labels: the threshold is a high quantile (0.99,
   0.95) of the training frames' own out-of-fold novelty (each demo's frames against
   the other 9 demos' frames), and a called frame above it is demoted to failure;
   recall and false calls before and after, the expert's included. The rule is fixed
   beforehand (k = 5, members averaged, both embeddings shown): the simulator's truth
   only scores it and chooses nothing.

Embeddings are cached per cell (runs/bench-behaviour/novelty/<cell>.npz), so a rerun
only computes the tables; rollouts are never generated here (a cell without its
rollouts, model, record or demos on disk is skipped).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/behaviour_novelty.py [--splits ...] [--tasks ...] [--looks ...]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch
from behaviour import AGENTS, POLICIES, RECORDS, _text, cell_name, cell_order, policy_figures, record_rollouts
from reliability_data import load_cell

import tasksuccess as ts
from tasksuccess.evaluation.text_tables import format_table
from tasksuccess.core.metrics import roc_auc
from tasksuccess.core.safe_outputs import write_text_atomically
from tasksuccess.core.preprocessing import Preprocessing

SPACES = ("head", "trunk")
NEIGHBOURS = (1, 5)
RULE_NEIGHBOURS = 5
QUANTILES = (0.99, 0.95)
BATCH = 64
GROUPS = (("agents", AGENTS), ("undone, moved-away", ("undone", "moved-away")), ("every policy", POLICIES))
REPORT = Path(__file__).parent / "behaviour-novelty-report.txt"


def on_disk(root: Path, data: Path, task: str, seed: int, look: str) -> bool:
    """Whether the cell's model, rollouts, record and demos all exist (nothing is trained or recorded here)."""
    cell = cell_name(task, seed, look)
    demos = data / task / f"seed{seed}"
    return ((root / "models" / "default" / cell / "model.json").exists()
            and (root / "rollouts" / f"{cell}.npz").exists() and (RECORDS / "default" / f"{cell}.json").exists()
            and all((demos / split.replace(":", "-") / ".complete").exists() for split in ("train", look)))


def embeddings(classifier, frames: np.ndarray) -> dict[str, np.ndarray]:
    """Per space, members x N x E, each row L2-normalised."""
    if not len(frames):
        return {space: np.zeros((len(classifier.networks), 0, 0), dtype=np.float32) for space in SPACES}
    found = {space: [[] for _ in classifier.networks] for space in SPACES}
    with torch.inference_mode():
        for start in range(0, len(frames), BATCH):
            images = Preprocessing.scale(classifier.preprocessing.resize(frames[start : start + BATCH]))
            for member, network in enumerate(classifier.networks):
                network.eval()
                trunk = network.trunk(images)
                head = torch.cat(network._stage2_maps(trunk), dim=1).flatten(1)  # embed()'s steps: one trunk pass
                found["head"][member].append(head)
                found["trunk"][member].append(trunk.mean(dim=(2, 3)))
    return {space: torch.nn.functional.normalize(torch.stack([torch.cat(rows) for rows in members]), dim=-1).numpy()
            for space, members in found.items()}


def cell_embeddings(root: Path, data: Path, task: str, seed: int, look: str, record: dict) -> dict:
    """The training frames' embeddings (and which demo each came from) and those of the rollout frames the record
    calls success, per policy and episode; cached, and computed again if the record's calls changed."""
    cell = cell_name(task, seed, look)
    path = root / "novelty" / f"{cell}.npz"
    called = np.concatenate([np.array(list(entry["called"])) == "1" for policy in POLICIES
                             for entry in record["policies"][policy]])
    if path.exists():
        stored = np.load(path)
        if np.array_equal(stored["called"], called):
            return {key: stored[key] for key in stored.files}
    classifier = ts.load(root / "models" / "default" / cell)
    train, target, _ = load_cell(data, task, seed, look)
    demos = train + target
    demo_of = np.concatenate([np.full(len(demo), index) for index, demo in enumerate(demos)])
    arrays = {"called": called, "demo_of": demo_of}
    for space, value in embeddings(classifier, np.concatenate([demo.frames for demo in demos])).items():
        arrays[f"train/{space}"] = value
    rollouts = record_rollouts(root, task, seed, look)
    for policy in POLICIES:
        for index, ((frames, _), entry) in enumerate(zip(rollouts[policy], record["policies"][policy])):
            for space, value in embeddings(classifier, frames[np.array(list(entry["called"])) == "1"]).items():
                arrays[f"{policy}/{index}/{space}"] = value
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".{path.name}.partial.npz")
    np.savez_compressed(partial, **arrays)
    partial.replace(path)
    return arrays


def nearest_distance(queries: np.ndarray, references: np.ndarray, k: int) -> np.ndarray:
    """Per query (members x N x E), the mean distance to its k nearest references (members x R x E), averaged over
    the members; rows are unit vectors, so the squared distance is 2 - 2 cos."""
    if not queries.shape[1]:
        return np.zeros(0)
    cosine = np.einsum("mne,mre->mnr", queries, references)
    distance = np.sqrt(np.clip(2.0 - 2.0 * cosine, 0.0, None))
    return np.sort(distance, axis=2)[:, :, :k].mean(axis=2).mean(axis=0)


def out_of_fold_novelty(train: np.ndarray, demo_of: np.ndarray, k: int) -> np.ndarray:
    """Each training frame's novelty against the other demos' frames only (against its own it would be 0)."""
    novelty = np.zeros(train.shape[1])
    for demo in np.unique(demo_of):
        own = demo_of == demo
        novelty[own] = nearest_distance(train[:, own], train[:, ~own], k)
    return novelty


def score_cell(arrays: dict, record: dict) -> dict:
    """Per policy and episode: truth, calls and each called frame's novelty per (space, k); per space, the rule's
    thresholds (the training frames' out-of-fold novelty at each quantile, k = RULE_NEIGHBOURS)."""
    scored = {"split": record["split"], "policies": {}, "thresholds": {}}
    for space in SPACES:
        held_out = out_of_fold_novelty(arrays[f"train/{space}"], arrays["demo_of"], RULE_NEIGHBOURS)
        scored["thresholds"][space] = {quantile: float(np.quantile(held_out, quantile)) for quantile in QUANTILES}
    for policy in POLICIES:
        scored["policies"][policy] = []
        for index, entry in enumerate(record["policies"][policy]):
            novelty = {(space, k): nearest_distance(arrays[f"{policy}/{index}/{space}"], arrays[f"train/{space}"], k)
                       for space in SPACES for k in NEIGHBOURS}
            scored["policies"][policy].append({"truth": entry["truth"], "called": entry["called"], "novelty": novelty})
    return scored


def called_frames(scored: list[dict], policies: tuple[str, ...], key: tuple[str, int]) -> tuple[np.ndarray, np.ndarray]:
    """Over the cells' episodes of these policies: whether each called frame's call is false, and its novelty."""
    false, novelty = [], []
    for cell in scored:
        for policy in policies:
            for entry in cell["policies"][policy]:
                called = np.array(list(entry["called"])) == "1"
                truth = np.array(list(entry["truth"])) == "1"
                false.append(~truth[called])
                novelty.append(entry["novelty"][key])
    return np.concatenate(false), np.concatenate(novelty)


def auc(false: np.ndarray, novelty: np.ndarray) -> float | None:
    return roc_auc(false, novelty) if false.any() and not false.all() else None


def auc_table(scored: list[dict], splits: list[str]) -> str:
    keys = [(space, k) for space in SPACES for k in NEIGHBOURS]
    rows = []
    for split in splits:
        cells = [cell for cell in scored if cell["split"] == split]
        if not cells:
            continue
        for name, policies in GROUPS:
            false, _ = called_frames(cells, policies, keys[0])
            pooled = [auc(*called_frames(cells, policies, key)) for key in keys]
            rule_key = (SPACES[0], RULE_NEIGHBOURS)
            per_cell = [value for cell in cells if (value := auc(*called_frames([cell], policies, rule_key))) is not None]
            rows.append([split, name, len(cells), int(len(false)), int(false.sum()), *map(_text, pooled),
                         _text(float(np.median(per_cell)) if per_cell else None), len(per_cell)])
    columns = ["split", "policies", "cells", "frames called success", "false calls",
               *(f"{space} k={k}" for space, k in keys), f"head k={RULE_NEIGHBOURS}: median per cell", "cells with both"]
    return ("Among the frames called success, the ROC-AUC of novelty for \"this call is false\" (0.5: chance), pooled "
            "over the cells\n" + format_table(rows, columns))


def demoted(scored: list[dict], space: str | None, quantile: float | None) -> list[dict]:
    """The cells' episodes with every called frame above the cell's threshold demoted to failure (None: as called)."""
    cells = []
    for cell in scored:
        policies = {}
        for policy, episodes in cell["policies"].items():
            policies[policy] = []
            for entry in episodes:
                called = np.array(list(entry["called"])) == "1"
                if space is not None:
                    novel = entry["novelty"][(space, RULE_NEIGHBOURS)] > cell["thresholds"][space][quantile]
                    called[np.flatnonzero(called)[novel]] = False
                policies[policy].append({"truth": entry["truth"], "called": "".join("1" if c else "0" for c in called)})
        cells.append({"policies": policies})
    return cells


def demotion_counts(cells: list[dict], episodes: list[dict]) -> tuple[int, int]:
    """Over every policy: how many called frames the rule demoted, and how many of those were false calls."""
    demotions = false_demotions = 0
    for cell, after in zip(cells, episodes):
        for policy in POLICIES:
            for entry, changed in zip(cell["policies"][policy], after["policies"][policy]):
                gone = (np.array(list(entry["called"])) == "1") & (np.array(list(changed["called"])) == "0")
                demotions += int(gone.sum())
                false_demotions += int((gone & (np.array(list(entry["truth"])) == "0")).sum())
    return demotions, false_demotions


def per_cell_table(scored: list[dict], names: list[str], space: str, quantile: float) -> str:
    """One rule's before -> after per cell: is the change alike across cells, or a few cells' doing?"""
    rows = []
    for name, cell in zip(names, scored):
        before, after = demoted([cell], None, None)[0], demoted([cell], space, quantile)[0]

        def change(policies: tuple[str, ...], figure: str, digits: int = 3) -> str:
            figures = [policy_figures([entry for policy in policies for entry in episodes["policies"][policy]])[figure]
                       for episodes in (before, after)]
            return " -> ".join(_text(value, digits) for value in figures)
        rows.append([cell["split"], name, _text(cell["thresholds"][space][quantile]), change(AGENTS, "recall"),
                     change(AGENTS, "false calls", 4), change(("undone",), "false calls"),
                     change(("moved-away",), "recall"), change(("expert",), "recall")])
    return (f"Per cell, before -> after demoting the called frames with {space} k={RULE_NEIGHBOURS} novelty above "
            f"q{quantile:.2f}\n" + format_table(rows, ["split", "cell", "threshold", "agents: recall",
                                                       "agents: failure frames called", "undone: failure frames called",
                                                       "moved-away: recall", "expert: recall"]))


def rule_table(scored: list[dict], splits: list[str]) -> str:
    rules = [(None, None)] + [(space, quantile) for space in SPACES for quantile in QUANTILES]
    rows = []
    for split in splits:
        cells = [cell for cell in scored if cell["split"] == split]
        if not cells:
            continue
        for space, quantile in rules:
            episodes = demoted(cells, space, quantile)

            def pooled(*policies: str) -> dict:
                return policy_figures([entry for cell in episodes for policy in policies
                                       for entry in cell["policies"][policy]])
            agents, undone, moved, expert, every = (pooled(*AGENTS), pooled("undone"), pooled("moved-away"),
                                                    pooled("expert"), pooled(*POLICIES))
            rule = "as called" if space is None else f"{space} k={RULE_NEIGHBOURS} > q{quantile:.2f}"
            demotions, false_demotions = demotion_counts(cells, episodes)
            rows.append([split, rule, demotions, _text(false_demotions / demotions if demotions else None),
                         _text(agents["recall"]), _text(agents["false calls"], 4),
                         f"{agents['false episodes']} of {agents['episodes']}", _text(undone["false calls"]),
                         _text(moved["recall"]), _text(moved["false calls"], 4), _text(expert["recall"]),
                         _text(every["recall"]), _text(every["false calls"], 4)])
    columns = ["split", "rule", "frames demoted", "of them false calls", "agents: recall",
               "agents: failure frames called success", "agents: episodes with a false call",
               "undone: failure frames called", "moved-away: recall", "moved-away: failure frames called",
               "expert: recall", "every policy: recall", "every policy: failure frames called"]
    return ("A called frame whose novelty is above a quantile of the training frames' out-of-fold novelty is demoted to "
            "failure (no labels)\n" + format_table(rows, columns))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/bench-behaviour", help="behaviour.py's rollouts and models")
    parser.add_argument("--data", default="runs/bench-reliability/data", help="reliability_data.py's demos")
    parser.add_argument("--splits", nargs="+", default=["chosen-on", "held-out"])
    parser.add_argument("--tasks", nargs="+", help="only these tasks' cells (default: every task of the splits)")
    parser.add_argument("--looks", nargs="+", default=["unseen", "random"], choices=["unseen", "random"])
    args = parser.parse_args()
    torch.set_num_threads(1)
    root, data = Path(args.out), Path(args.data)
    scored, names = [], []
    for split, task, seed, look in cell_order(args.splits):
        if (args.tasks and task not in args.tasks) or look.split(":")[0] not in args.looks:
            continue
        if not on_disk(root, data, task, seed, look):
            continue
        started = time.time()
        record = json.loads((RECORDS / "default" / f"{cell_name(task, seed, look)}.json").read_text())
        scored.append(score_cell(cell_embeddings(root, data, task, seed, look, record), record))
        names.append(cell_name(task, seed, look))
        print(f"{split} {task} {look}: {time.time() - started:.0f} s", flush=True)
    text = "\n\n".join([f"{len(names)} cells: {', '.join(names)}", auc_table(scored, args.splits),
                        rule_table(scored, args.splits), per_cell_table(scored, names, "head", QUANTILES[0])]) + "\n"
    print(text)
    write_text_atomically(REPORT, text)


if __name__ == "__main__":
    main()
