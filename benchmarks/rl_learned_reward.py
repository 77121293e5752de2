"""Does an agent learn from the learned reward? SAC on a Meta-World task with the simulator's reward or the classifier's.

Rewards, the same seeds and the same number of environment steps for each (every step also costs 1, see
`StepCost`):

- `dense`: Meta-World's own hand-shaped reward, the one its users train SAC on (per control step in [0, 10], here
  the mean over the held control steps / 10, so in [0, 1]; episodes run their length): the anchor;
- `sim`: the simulator's own sparse success (1 on the step it succeeds, which ends the episode);
- `learned-binary`: the classifier's call through `SuccessReward` (1 when it calls success, which ends the episode);
- `learned-probability`: the classifier's P(success) every step (`reward="probability"`; episodes run their length);
- `learned-progress`, `learned-progress+success`: the timing path's progress every step, and the same taken to 1
  where the classifier calls success (`reward="progress"`, `"progress+success"`; episodes run their length);
- `unseen-*`: as `learned-*`, with the environment rendered in an `unseen` look and the classifier adapted to it
  with 5 unlabelled demos of that look (`adapt_to_target`).

Per task (`--tasks`), the classifier is the default `t-fcn` trained on 5 expert demos of the train look (96 px, 40 epochs, as `make demo`
trains) recorded at the environment's 5 frames/s: each action is held for 16 control steps, so an episode is 62
steps (at 10 frames/s, 125 steps an episode, 12,000 steps taught SAC nothing even with the simulator's reward). The
agent reads `make_env`'s `"state"` vector, never the image; the image is only the classifier's. The score is the
simulator's success (`info["success"]`, never the classifier) of the deterministic policy over `--eval-episodes`
episodes every `--eval-every` steps. During training each run also counts the classifier's false rewards: steps it
called success while the simulator did not, and episodes the simulator succeeded in that the classifier never called.

Each run is one process on one thread (`torch.set_num_threads(1)`, the classifier loaded with `threads=1`, as the
README advises beside a learner); `--workers` runs go at once. Finished runs are kept in `--out`/records/TASK/*.json,
so a rerun does only what is missing. Needs `pip install 'tasksuccess[rl]'` (stable-baselines3).

    MUJOCO_GL=egl .venv/bin/python benchmarks/rl_learned_reward.py --out benchmarks/rl-learned-reward
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import gymnasium
import numpy as np

import tasksuccess  # noqa: F401 - first, so that PyTorch's OpenMP threads wait passively (tasksuccess/__init__.py)

REWARDS = ("dense", "sim", "learned-binary", "learned-probability", "learned-progress", "learned-progress+success",
           "unseen-binary", "unseen-probability", "unseen-progress", "unseen-progress+success")
LEARNED_SHAPES = ("binary", "probability", "progress+success", "progress")  # the suffix a learned reward's name ends in
SIZE, FPS, EPOCHS, DEMOS, UNSEEN_SEED = 96, 5.0, 40, 5, 1


def classifier_folder(out: Path, task: str, look: str) -> Path:
    return out / "classifiers" / task / look


def prepare_classifiers(out: Path, task: str) -> None:
    """The train-look classifier of `task` and its copy adapted to the unseen look, saved once in `out`/classifiers."""
    from tasksuccess import sim
    from tasksuccess.classifier import load
    from tasksuccess.training import adapt_to_target, fit

    train_dir, unseen_dir = classifier_folder(out, task, "train"), classifier_folder(out, task, "unseen")
    if not train_dir.exists():
        demos = sim.generate(task, DEMOS, condition="train", seed=0, size=SIZE, fps=FPS)
        fit("t-fcn", demos, image_size=SIZE, epochs=EPOCHS, seed=0).save(train_dir)
    if not unseen_dir.exists():
        target = sim.generate(task, DEMOS, condition="unseen", seed=UNSEEN_SEED, size=SIZE, fps=FPS)
        adapt_to_target(load(train_dir), [demo.without_labels() for demo in target]).save(unseen_dir)


def learned_shape(reward: str) -> str:
    return next(shape for shape in LEARNED_SHAPES if reward.endswith("-" + shape))


def make_training_env(reward: str, task: str, out: Path):
    from tasksuccess.classifier import load
    from tasksuccess.reward import SuccessReward
    from tasksuccess.sim import make_env

    unseen = reward.startswith("unseen")
    env = make_env(task, condition="unseen" if unseen else "train", size=SIZE, fps=FPS, seed=UNSEEN_SEED)
    if reward == "sim":
        env = SimSuccessReward(env)
    elif reward == "dense":
        env = DenseReward(env)
    else:
        classifier = load(classifier_folder(out, task, "unseen" if unseen else "train"), threads=1)
        kind = learned_shape(reward)
        env = SuccessReward(env, classifier, reward=kind, terminate_on_success=kind == "binary")
    env = FalseRewardCounter(env)
    return StepCost(gymnasium.wrappers.TimeLimit(StateObservation(env), env.unwrapped.max_episode_steps))


class SimSuccessReward(gymnasium.Wrapper):
    """The simulator's sparse success: 1 on the step it succeeds, which ends the episode."""

    def step(self, action):
        observation, _, terminated, truncated, info = self.env.step(action)
        success = bool(info["success"])
        return observation, float(success), terminated or success, truncated, {**info, "env_success": success}


class DenseReward(gymnasium.Wrapper):
    """Meta-World's shaped reward, the anchor: the environment's sum over the held control steps (each in [0, 10])
    as a mean per control step / 10, in [0, 1]; episodes run their length, as in Meta-World."""

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        scaled = reward / (10.0 * self.env.unwrapped.simulator.stride)
        return observation, scaled, terminated, truncated, {**info, "env_success": bool(info["success"])}


class StepCost(gymnasium.RewardWrapper):
    """Every step costs 1 (reward - 1), whichever reward: with SAC's entropy bonus a step that earns nothing is
    still worth more than ending the episode, so without a cost the agent learns to avoid the success that ends it."""

    def reward(self, reward):
        return reward - 1.0


class StateObservation(gymnasium.ObservationWrapper):
    """The agent reads the simulator's state vector; the image stays the classifier's."""

    def __init__(self, env):
        super().__init__(env)
        self.observation_space = env.observation_space["state"]

    def observation(self, observation):
        return observation["state"].astype(np.float32)


class FalseRewardCounter(gymnasium.Wrapper):
    """Per episode: steps called success that the simulator did not see, and whether each ever saw success."""

    def __init__(self, env):
        super().__init__(env)
        self.episodes = []

    def reset(self, **kwargs):
        self.episode = {"false_success_steps": 0, "env_success": False, "called": False}
        self.episodes.append(self.episode)
        return self.env.reset(**kwargs)

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        called = bool(info["success"]) if "success_probability" in info else bool(info["env_success"])
        self.episode["false_success_steps"] += int(called and not info["env_success"])
        self.episode["env_success"] |= bool(info["env_success"])
        self.episode["called"] |= called
        return observation, reward, terminated, truncated, info


def evaluate_policy(model, task: str, episodes: int, seed: int) -> float:
    """The simulator's success rate of the deterministic policy (train look: the state is the same in any look)."""
    from tasksuccess.sim import make_env

    wins = 0
    with make_env(task, size=32, fps=FPS) as env:
        for episode in range(episodes):
            observation, _ = env.reset(seed=10_000 * (seed + 1) + episode)
            for _ in range(env.max_episode_steps):
                action, _ = model.predict(observation["state"].astype(np.float32), deterministic=True)
                observation, _, _, truncated, info = env.step(action)
                if info["success"]:
                    wins += 1
                    break
                if truncated:
                    break
    return wins / episodes


def run(task: str, reward: str, seed: int, steps: int, eval_every: int, eval_episodes: int, out: Path, sac: dict) -> dict:
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback

    torch.set_num_threads(1)
    env = make_training_env(reward, task, out)
    counter = env.env.env.env  # StepCost -> TimeLimit -> StateObservation -> FalseRewardCounter
    curve = []

    class Evaluate(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps % eval_every == 0:
                curve.append((self.num_timesteps, evaluate_policy(self.model, task, eval_episodes, seed)))
                print(f"{task} {reward} seed {seed}: {self.num_timesteps} steps, success {curve[-1][1]:.2f}", flush=True)
            return True

    started = time.perf_counter()
    model = SAC("MlpPolicy", env, seed=seed, verbose=0, device="cpu", **sac)
    model.learn(total_timesteps=steps, callback=Evaluate())
    episodes = counter.episodes[:-1]  # the last one was cut short by the step budget
    env.close()
    return {"task": task, "reward": reward, "seed": seed, "steps": steps, "sac": sac, "curve": curve, "seconds": time.perf_counter() - started,
            "episodes": len(episodes),
            "false_success_steps_per_episode": float(np.mean([e["false_success_steps"] for e in episodes])),
            "missed_success_episodes": int(sum(e["env_success"] and not e["called"] for e in episodes)),
            "env_success_episodes": int(sum(e["env_success"] for e in episodes))}


def record_path(out: Path, task: str, reward: str, seed: int) -> Path:
    return out / "records" / task / f"{reward}-seed{seed}.json"


def run_and_save(task: str, reward: str, seed: int, steps: int, eval_every: int, eval_episodes: int, out: Path,
                 sac: dict) -> str:
    path = record_path(out, task, reward, seed)
    path.parent.mkdir(parents=True, exist_ok=True)
    record = run(task, reward, seed, steps, eval_every, eval_episodes, out, sac)
    temporary = path.with_suffix(".partial")
    temporary.write_text(json.dumps(record, indent=1))
    os.replace(temporary, path)
    return str(path)


def summarise(out: Path, steps: int) -> str:
    """One table of every task's finished runs at `steps`, and each task's learning curves (`out`/curves-TASK.png)."""
    from tasksuccess.evaluation.text_tables import format_table

    records = [json.loads(path.read_text()) for path in sorted((out / "records").glob("*/*.json"))]
    records = [record for record in records if record["steps"] == steps]
    rows = []
    for task in sorted({record["task"] for record in records}):
        mine_of_task = [record for record in records if record["task"] == task]
        for reward in REWARDS:
            mine = [record for record in mine_of_task if record["reward"] == reward]
            if not mine:
                continue
            final = [record["curve"][-1][1] for record in mine]
            best = [max(score for _, score in record["curve"]) for record in mine]
            rows.append({"task": task, "reward": reward, "seeds": len(mine), "final success": f"{np.mean(final):.2f}",
                         "per seed": " ".join(f"{value:.1f}" for value in final), "best": f"{np.mean(best):.2f}",
                         "false success steps / episode":
                             f"{np.mean([r['false_success_steps_per_episode'] for r in mine]):.2f}",
                         "sim successes never called": f"{sum(r['missed_success_episodes'] for r in mine)} of "
                                                       f"{sum(r['env_success_episodes'] for r in mine)}",
                         "minutes / run": f"{np.mean([r['seconds'] for r in mine]) / 60:.1f}"})
        plot(task, mine_of_task, out / f"curves-{task}.png")
    return format_table(rows, list(rows[0])) if rows else "no finished runs"


def plot(task: str, records: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(7, 4))
    for place, reward in enumerate(REWARDS):
        curves = [np.array(record["curve"]) for record in records if record["reward"] == reward]
        if not curves:
            continue
        length = min(len(curve) for curve in curves)
        stacked = np.stack([curve[:length] for curve in curves])
        apart = 0.015 * (place - len(REWARDS) // 2)  # equal curves drawn a little apart, so each stays visible
        axes.plot(stacked[0, :, 0], stacked[:, :, 1].mean(axis=0) + apart, marker="o",
                  label=f"{reward} ({len(curves)} seeds)")
        axes.fill_between(stacked[0, :, 0], stacked[:, :, 1].min(axis=0) + apart, stacked[:, :, 1].max(axis=0) + apart,
                          alpha=0.15)
    axes.set_xlabel("environment steps")
    axes.set_ylabel("simulator success rate\n(deterministic policy; curves offset by 0.015)")
    axes.set_ylim(-0.05, 1.05)
    axes.set_title(f"SAC on {task}: Meta-World's rewards or the learned ones")
    axes.legend(loc="lower right", fontsize=7)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("benchmarks/rl-learned-reward"))
    parser.add_argument("--tasks", default="drawer-close")
    parser.add_argument("--steps", type=int, default=8_000, help="environment steps per run")
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--rewards", default=",".join(REWARDS))
    parser.add_argument("--eval-every", type=int, default=2_000)
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--workers", type=int, default=2, help="runs at once, one thread each")
    parser.add_argument("--learning-starts", type=int, default=1000, help="SAC: random steps before learning")
    parser.add_argument("--gamma", type=float, default=0.99, help="SAC's discount")
    parser.add_argument("--report-only", action="store_true", help="the table and curves of the stored runs")
    args = parser.parse_args()
    sac = {"learning_starts": args.learning_starts, "gamma": args.gamma}
    tasks, rewards = args.tasks.split(","), args.rewards.split(",")
    unknown = sorted(set(rewards) - set(REWARDS))
    if unknown:
        parser.error(f"unknown rewards {unknown}; choose from {', '.join(REWARDS)}")
    jobs = [(task, reward, int(seed)) for task in tasks for seed in args.seeds.split(",") for reward in rewards
            if not record_path(args.out, task, reward, int(seed)).exists()]
    if not args.report_only:
        for task in tasks:
            if any(job[0] == task and job[1] not in ("dense", "sim") for job in jobs):
                prepare_classifiers(args.out, task)
        print(f"{len(jobs)} runs to do, {args.workers} at once", flush=True)
        with ProcessPoolExecutor(args.workers, mp_context=multiprocessing.get_context("spawn")) as pool:  # fork after torch hangs
            for path in pool.map(run_and_save, *zip(*jobs), *[[value] * len(jobs) for value in
                                                             (args.steps, args.eval_every, args.eval_episodes, args.out,
                                                              sac)]):
                print("wrote", path, flush=True)
    table = summarise(args.out, args.steps)
    (args.out / "table.md").write_text(table + "\n")
    print(table)


if __name__ == "__main__":
    main()
