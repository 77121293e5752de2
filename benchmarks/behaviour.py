"""The reward under an agent's own behaviour: the default classifier scores rollouts of non-expert policies.

Every other benchmark scores expert demonstrations; an RL agent does not move like
the expert. Per cell (a task of either reliability split, in its `unseen` look or
a `random:N` look, benchmarks/reliability_data.py), the classifier is trained as
`make demo` trains it (`t-fcn`, 96 px, 20 fps, up to 40 epochs, 5 train-look
demos and the look's 5 unlabelled target demos, every default left alone), then
scores rollouts in the target look (`make_env(task, look, size=96, fps=20)`, 250
steps, placements the demos never used) of these policies:

    expert      the scripted expert (the demos' demonstrator), for reference
    random      uniform random actions
    noisy-0.3   the expert with N(0, 0.3) added to each action
    noisy-1.0   the expert with N(0, 1.0) added to each action
    stopped     the expert, stopped (the arm held still) at a random step before its first success
    undone      the expert until 5 steps after success, then the task undone (the objects put back where the
                episode started, the arm left at the expert's pose) and the arm held still
    moved-away  the expert until 5 steps after success, then the arm moved to a random point elsewhere

Each frame is scored with the model's own decoder and threshold (the batch path,
which gives the stream's numbers) against the simulator's success of that frame,
which is used only to score. Per policy: recall on success frames, the share of
failure frames called success, the share of episodes with a false call (a failure
frame called success) and the detection delay (first call - first success, in
frames, over the episodes that succeed and are called). Rollouts (runs/, not
committed) and each cell's record (benchmarks/behaviour-records/, committed) are
kept, so a killed run resumes at the next unfinished cell; the held-out split
chooses nothing.

    .venv/bin/python benchmarks/behaviour.py                    # every cell, resumable
    .venv/bin/python benchmarks/behaviour.py --report-only      # tables from the records
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from reliability_data import FPS, SIZE, cells, load_cell

from tasksuccess.evaluation.report import format_table

POLICIES = ("expert", "random", "noisy-0.3", "noisy-1.0", "stopped", "undone", "moved-away")
EPISODES = 5  # per policy and cell
STEPS_AFTER_SUCCESS = 5  # before `undone` and `moved-away` leave the expert
ARM_JOINTS = 9  # Sawyer's 7 arm joints and 2 fingers come first in qpos; the task's objects follow
PLACEMENT_SEEDS = 10_000  # reset seeds from here: placements no demo of the reliability data used
MAX_PLACEMENTS = 20  # tried per cell for EPISODES from which the expert succeeds
NEAR_FRAMES = 2  # a false call this close to a success frame is counted apart, as the boundary's jitter
RECORDS = Path(__file__).parent / "behaviour-records"


def cell_order(splits: list[str]) -> list[tuple[str, str, int, str]]:
    """(split, task, seed, look), seed 0 only, the `unseen` looks of both splits first, the splits interleaved."""
    by_split = {split: [cell for cell in cells(split) if cell[1] == 0] for split in splits}
    ordered = []
    for look_kind in ("unseen", "random"):
        rows = [[(split, *cell) for cell in by_split[split] if cell[2].startswith(look_kind)] for split in splits]
        for index in range(max(map(len, rows))):
            ordered += [row[index] for row in rows if index < len(row)]
    return ordered


def cell_name(task: str, seed: int, look: str) -> str:
    return f"{task}-seed{seed}-{look.replace(':', '-')}"


class Policy:
    """One episode's behaviour: what to do at each step, given the observation and whether success was seen."""

    def __init__(self, name: str, env, rng: np.random.Generator, first_success: int | None) -> None:
        """Made right after the episode's reset: its objects' start is what `undone` puts back."""
        self.name, self.env, self.rng = name, env, rng
        self.start = env.simulator.environment.data.qpos.copy()
        self.stop_at = None
        if name == "stopped":
            end = first_success if first_success is not None else env.max_episode_steps
            self.stop_at = int(rng.integers(max(1, int(0.3 * end)), max(2, int(0.9 * end))))
        self.left_expert_at = None  # the step `undone` / `moved-away` left the expert
        self.target = np.array([rng.uniform(-0.3, 0.3), rng.uniform(0.4, 0.8), rng.uniform(0.15, 0.3)])
        self.gripper = 0.0

    def act(self, observation: dict, step: int, success_since: int | None) -> np.ndarray:
        expert = self.env.expert_action(observation)
        if self.name == "random":
            return self.rng.uniform(-1.0, 1.0, size=expert.shape)
        if self.name.startswith("noisy-"):
            return expert + self.rng.normal(0.0, float(self.name.split("-")[1]), size=expert.shape)
        if self.name == "stopped" and step >= self.stop_at:
            return np.zeros_like(expert)
        if self.name in ("undone", "moved-away"):
            if self.left_expert_at is None and success_since is not None and step - success_since >= STEPS_AFTER_SUCCESS:
                self.left_expert_at = step
                if self.name == "undone":
                    self._put_objects_back()
            if self.left_expert_at is not None:
                if self.name == "undone":
                    return np.zeros_like(expert)
                action = np.zeros_like(expert)
                action[:3] = np.clip(10.0 * (self.target - observation["state"][:3]), -1.0, 1.0)
                action[3] = self.gripper
                return action
        self.gripper = expert[3]
        return expert

    def _put_objects_back(self) -> None:
        environment = self.env.simulator.environment
        qpos, qvel = environment.data.qpos.copy(), environment.data.qvel.copy()
        qpos[ARM_JOINTS:], qvel[ARM_JOINTS:] = self.start[ARM_JOINTS:], 0.0
        environment.set_state(qpos, qvel)


def roll_out(env, policy_name: str, placement: int, rng: np.random.Generator,
             first_success: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """One episode's frames (one per step, after the step) and the simulator's success of each."""
    observation, _ = env.reset(seed=placement)
    policy = Policy(policy_name, env, rng, first_success)
    frames, truth, success_since = [], [], None
    for step in range(env.max_episode_steps):
        observation, _, _, _, info = env.step(policy.act(observation, step, success_since))
        frames.append(observation["image"])
        truth.append(info["success"])
        if info["success"] and success_since is None:
            success_since = step
    return np.stack(frames), np.array(truth)


def record_rollouts(root: Path, task: str, seed: int, look: str) -> dict[str, list[tuple[np.ndarray, np.ndarray]]]:
    """Every policy's episodes in the cell's look, recorded once (runs/.../rollouts/<cell>.npz)."""
    from tasksuccess.sim import make_env

    path = root / "rollouts" / f"{cell_name(task, seed, look)}.npz"
    if path.exists():
        stored = np.load(path)
        count = int(stored["episodes"])
        return {policy: [(stored[f"{policy}/{index}/frames"], stored[f"{policy}/{index}/truth"])
                         for index in range(count)] for policy in POLICIES}
    rollouts = {policy: [] for policy in POLICIES}
    with make_env(task, condition=look, size=SIZE, fps=FPS, seed=seed + 1) as env:
        starts = []  # (placement, the expert's first success step) of placements the expert succeeds from
        for placement in range(PLACEMENT_SEEDS, PLACEMENT_SEEDS + MAX_PLACEMENTS):
            frames, truth = roll_out(env, "expert", placement, np.random.default_rng(0))
            if truth.any():  # every policy starts where the expert can succeed; its episodes are the expert's rows
                rollouts["expert"].append((frames, truth))
                starts.append((placement, int(np.argmax(truth))))
            if len(starts) == EPISODES:
                break
        for number, policy in enumerate(POLICIES[1:], start=1):
            for index, (placement, first) in enumerate(starts):
                rollouts[policy].append(roll_out(env, policy, placement, np.random.default_rng([seed, number, index]),
                                                 first))
    arrays = {f"{policy}/{index}/{part}": value for policy, episodes in rollouts.items()
              for index, episode in enumerate(episodes) for part, value in zip(("frames", "truth"), episode)}
    arrays["episodes"] = np.array(len(starts))
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".{path.name}.partial.npz")
    np.savez_compressed(partial, **arrays)
    partial.replace(path)
    return rollouts


def trained(root: Path, data: Path, task: str, seed: int, look: str):
    """The classifier `make demo` would train for the cell (kept in runs/.../models/<cell>)."""
    import tasksuccess as ts
    from tasksuccess.training import fit

    folder = root / "models" / cell_name(task, seed, look)
    if (folder / "model.json").exists():
        return ts.load(folder)
    train, target, _ = load_cell(data, task, seed, look)
    classifier = fit("t-fcn", train, target=[demo.without_labels() for demo in target], image_size=SIZE, epochs=40,
                     seed=seed, progress=False)
    classifier.save(folder)
    return classifier


def score(classifier, rollouts: dict) -> dict:
    """Per policy and episode: the simulator's success per frame and the model's call per frame."""
    threshold = classifier.threshold_for(classifier.decoder)
    record = {"threshold": threshold, "decoder": classifier.decoder, "policies": {}}
    for policy, episodes in rollouts.items():
        record["policies"][policy] = [
            {"truth": "".join("1" if value else "0" for value in truth),
             "called": "".join("1" if p >= threshold else "0" for p in classifier.predict_proba(frames))}
            for frames, truth in episodes]
    return record


def policy_figures(episodes: list[dict]) -> dict:
    """Recall on success frames, share of failure frames called success, episodes with a false call, delay."""
    truth = np.concatenate([np.array(list(entry["truth"])) == "1" for entry in episodes])
    called = np.concatenate([np.array(list(entry["called"])) == "1" for entry in episodes])
    false_episodes, far_episodes, delays = 0, 0, []
    for entry in episodes:
        each_truth, each_call = np.array(list(entry["truth"])) == "1", np.array(list(entry["called"])) == "1"
        false = each_call & ~each_truth
        false_episodes += bool(false.any())
        far_episodes += bool((false & ~_near(each_truth, NEAR_FRAMES)).any())
        if each_truth.any() and each_call.any():
            delays.append(int(np.argmax(each_call)) - int(np.argmax(each_truth)))
    return {"success frames": int(truth.sum()), "failure frames": int((~truth).sum()),
            "recall": float(called[truth].mean()) if truth.any() else None,
            "false calls": float(called[~truth].mean()) if (~truth).any() else None,
            "false episodes": false_episodes, "far episodes": far_episodes, "episodes": len(episodes),
            "delay": float(np.mean(delays)) if delays else None}


def _near(truth: np.ndarray, frames: int) -> np.ndarray:
    """Frames within `frames` of a success frame (a call there is the boundary's jitter, not a success invented)."""
    near = truth.copy()
    for shift in range(1, frames + 1):
        near[shift:] |= truth[:-shift]
        near[:-shift] |= truth[shift:]
    return near


def report(splits: list[str]) -> str:
    lines = []
    for split in splits:
        records = [json.loads(path.read_text()) for path in sorted(RECORDS.glob("*.json"))]
        records = [record for record in records if record["split"] == split]
        if not records:
            continue
        for look_kind in ("unseen", "random"):
            chosen = [record for record in records if record["look"].startswith(look_kind)]
            if not chosen:
                continue
            rows = []
            for policy in POLICIES:
                episodes = [entry for record in chosen for entry in record["policies"][policy]]
                if not episodes:
                    continue
                figures = policy_figures(episodes)
                rows.append([policy, figures["success frames"], figures["failure frames"],
                             _text(figures["recall"]), _text(figures["false calls"], 4),
                             f"{figures['false episodes']} of {figures['episodes']}",
                             f"{figures['far episodes']} of {figures['episodes']}", _text(figures["delay"], 1)])
            tasks = ", ".join(record["task"] for record in chosen)
            lines.append(f"{split} split, {look_kind} looks: {len(chosen)} cells ({tasks})")
            lines.append(format_table(rows, ["policy", "success frames", "failure frames", "recall",
                                             "failure frames called success", "episodes with a false call",
                                             f"... more than {NEAR_FRAMES} frames from a success frame",
                                             "delay (frames)"]))
            lines.append("")
    return "\n".join(lines)


def _text(value, digits: int = 3) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/bench-behaviour", help="rollouts, models and demos (not committed)")
    parser.add_argument("--data", default="runs/bench-reliability/data", help="reliability_data.py's demos")
    parser.add_argument("--splits", nargs="+", default=["chosen-on", "held-out"])
    parser.add_argument("--report-only", action="store_true")
    args = parser.parse_args()
    root = Path(args.out)
    RECORDS.mkdir(exist_ok=True)
    if not args.report_only:
        for split, task, seed, look in cell_order(args.splits):
            path = RECORDS / f"{cell_name(task, seed, look)}.json"
            if path.exists():
                continue
            started = time.time()
            rollouts = record_rollouts(root, task, seed, look)
            classifier = trained(root, Path(args.data), task, seed, look)
            record = {"split": split, "task": task, "seed": seed, "look": look, **score(classifier, rollouts)}
            partial = path.with_name(f".{path.name}.partial")
            partial.write_text(json.dumps(record) + "\n")
            partial.replace(path)
            print(f"{split} {task} {look}: {time.time() - started:.0f} s", flush=True)
    print(report(args.splits))


if __name__ == "__main__":
    main()
