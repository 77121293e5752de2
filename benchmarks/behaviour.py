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

Variants (`--variants`, VARIANTS below) are measured on the same rollouts: another
decision on the default's networks (no training), another training option, failure
demos, or the labelling loop: a pool of 30 more rollouts per cell (other placements,
never scored), of which 10 (or 5) are labelled with the simulator's success as a
person marks it on the label page (where success starts and first ends), picked by
the page's ranking (label/ranking.py) or at random, and added with fit(extra=...).

    .venv/bin/python benchmarks/behaviour.py                    # every cell, resumable
    .venv/bin/python benchmarks/behaviour.py --report-only      # tables from the records
    .venv/bin/python benchmarks/behaviour.py --looks unseen --variants default loop-10-ranked   # side by side
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from reliability_data import FPS, SIZE, cells, load_cell, load_failures

from tasksuccess.evaluation.text_tables import format_table

POLICIES = ("expert", "random", "noisy-0.3", "noisy-1.0", "stopped", "undone", "moved-away")
EPISODES = 5  # per policy and cell
STEPS_AFTER_SUCCESS = 5  # before `undone` and `moved-away` leave the expert
ARM_JOINTS = 9  # Sawyer's 7 arm joints and 2 fingers come first in qpos; the task's objects follow
PLACEMENT_SEEDS = 10_000  # reset seeds from here: placements no demo of the reliability data used
POOL_PLACEMENT_SEEDS = 20_000  # the labelling loop's rollouts: placements apart from the scored ones
LABELLED_STRIDE = 10  # a labelled rollout trains on every 10th frame: 25 of 250, near a demo's length, so that
                      # 10 of them do not make training 15 times longer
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


def record_rollouts(root: Path, task: str, seed: int, look: str, pool: bool = False) -> dict[str, list]:
    """Every policy's episodes in the cell's look, recorded once (runs/.../rollouts/<cell>.npz). The `pool` is
    another set of placements and no expert: the rollouts a user labels in the loop, never scored."""
    from tasksuccess.sim import make_env

    policies = POLICIES[1:] if pool else POLICIES
    path = root / "rollouts" / f"{cell_name(task, seed, look)}{'-pool' if pool else ''}.npz"
    if path.exists():
        stored = np.load(path)
        count = int(stored["episodes"])
        return {policy: [(stored[f"{policy}/{index}/frames"], stored[f"{policy}/{index}/truth"])
                         for index in range(count)] for policy in policies}
    rollouts = {policy: [] for policy in POLICIES}
    first_placement = POOL_PLACEMENT_SEEDS if pool else PLACEMENT_SEEDS
    with make_env(task, condition=look, size=SIZE, fps=FPS, seed=seed + 1) as env:
        starts = []  # (placement, the expert's first success step) of placements the expert succeeds from
        for placement in range(first_placement, first_placement + MAX_PLACEMENTS):
            frames, truth = roll_out(env, "expert", placement, np.random.default_rng(0))
            if truth.any():  # every policy starts where the expert can succeed; its episodes are the expert's rows
                rollouts["expert"].append((frames, truth))
                starts.append((placement, int(np.argmax(truth))))
            if len(starts) == EPISODES:
                break
        for number, policy in enumerate(POLICIES[1:], start=1):
            for index, (placement, first) in enumerate(starts):
                drawn = [seed, number, index, 1] if pool else [seed, number, index]  # the scored ones as first drawn
                rollouts[policy].append(roll_out(env, policy, placement, np.random.default_rng(drawn), first))
    arrays = {f"{policy}/{index}/{part}": value for policy in policies for index, episode in enumerate(rollouts[policy])
              for part, value in zip(("frames", "truth"), episode)}
    arrays["episodes"] = np.array(len(starts))
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".{path.name}.partial.npz")
    np.savez_compressed(partial, **arrays)
    partial.replace(path)
    return {policy: rollouts[policy] for policy in policies}


def labelled_rollouts(root: Path, data: Path, variant: str, task: str, seed: int, look: str) -> list:
    """The pool's episodes the loop labels: the first `labelled` by the label page's ranking under the model the
    user had (the default), or at random; the simulator's success of each frame stands in for the person (a
    start and an end of success, as labels.csv can say)."""
    from tasksuccess.demos.demo import Demo

    chosen = VARIANTS[variant]
    pool = record_rollouts(root, task, seed, look, pool=True)
    episodes = [(f"{policy}-{index}", frames, truth) for policy, found in pool.items()
                for index, (frames, truth) in enumerate(found)]
    demos = [Demo(frames=frames, success=truth.astype(bool), fps=FPS, task=task, condition=look, name=name)
             for name, frames, truth in episodes]
    if chosen.picked == "ranked":
        from tasksuccess.label.ranking import rank_episodes

        order = [doubt.index for doubt in rank_episodes(trained(root, data, "default", task, seed, look),
                                                        [demo.without_labels() for demo in demos])]
    else:
        order = np.random.default_rng([seed, 37]).permutation(len(demos)).tolist()
    return [Demo(frames=demo.frames[::LABELLED_STRIDE], success=as_marked(demo.success)[::LABELLED_STRIDE],
                 fps=FPS / LABELLED_STRIDE, task=task, condition=look, name=demo.name)
            for demo in (demos[index] for index in order[:chosen.labelled])]


def as_marked(truth: np.ndarray) -> np.ndarray:
    """What a person marks on the label page: where success starts and where it ends (its first span only)."""
    marked = np.zeros_like(truth, dtype=bool)
    if truth.any():
        start = int(np.argmax(truth))
        after = np.flatnonzero(~truth[start:])
        marked[start:start + int(after[0]) if len(after) else len(truth)] = True
    return marked


@dataclass(frozen=True)
class Variant:
    """One way of training or deciding, measured on the same rollouts as every other."""

    description: str
    model: str = "t-fcn"
    options: dict = field(default_factory=dict)  # fit's keyword options beyond make demo's
    failures: int = 0  # train-look failure demos (the expert stopped part-way) added to the 5 demos
    decided_from: str | None = None  # another variant's networks, only the decision changed (no training)
    to_failure: float | None = None  # the temporal filter's P(success -> failure) per frame, at least this
    decoder: str | None = None
    thresholds_from_demos: bool = False  # thresholds chosen again on the demos' out-of-fold frames alone
    filter_at_full_rate: bool = False  # the filter counted again from the labelled rollouts' every frame (they train
                                       # on every 10th, which makes their switches look ten times as frequent)
    labelled: int = 0  # rollout episodes of the pool labelled and added (`fit(extra=...)`), the labelling loop
    picked: str = "ranked"  # how the loop picks them: the label page's ranking, or "random"


VARIANTS = {
    "default": Variant("t-fcn as make demo trains it, every default"),
    "frame-decoder": Variant("the default's networks, each frame on its own (decoder=frame)", decided_from="default",
                             decoder="frame"),
    "filter-leaves-0.02": Variant("the default's networks; the filter's success -> failure rate at least 0.02 per "
                                  "frame, thresholds chosen again", decided_from="default", to_failure=0.02),
    "filter-leaves-0.05": Variant("the default's networks; the filter's success -> failure rate at least 0.05 per "
                                  "frame, thresholds chosen again", decided_from="default", to_failure=0.05),
    "filter-leaves-0.1": Variant("the default's networks; the filter's success -> failure rate at least 0.1 per "
                                 "frame, thresholds chosen again", decided_from="default", to_failure=0.1),
    "timing-weight-0": Variant("t-fcn without its timing loss (timing_weight=0)", options={"timing_weight": 0.0}),
    "fcn": Variant("fcn: no timing path at all", model="fcn"),
    "erase": Variant("augment=erase (random erasing)", options={"augment": "erase"}),
    "mix": Variant("augment=mix (a patch of another demo's moment)", options={"augment": "mix"}),
    "failures-1": Variant("1 failure demo (the expert stopped part-way) with the 5 demos", failures=1),
    "failures-2": Variant("2 failure demos with the 5 demos", failures=2),
    "failures-5": Variant("5 failure demos with the 5 demos", failures=5),
    "loop-5-ranked": Variant("the default retrained with 5 rollouts the label page ranks first, labelled", labelled=5),
    "loop-10-ranked": Variant("the default retrained with the 10 rollouts the label page ranks first", labelled=10),
    "loop-10-ranked+demo-thresholds": Variant("loop-10-ranked's networks, thresholds chosen on the demos' "
                                              "out-of-fold frames alone (not the labelled rollouts')",
                                              decided_from="loop-10-ranked", thresholds_from_demos=True),
    "loop-10-random+demo-thresholds": Variant("loop-10-random's networks, thresholds chosen on the demos' "
                                              "out-of-fold frames alone", decided_from="loop-10-random",
                                              thresholds_from_demos=True),
    "loop-10-ranked+full-rate-filter": Variant("loop-10-ranked's networks, the filter's rates counted on every "
                                               "frame of the labelled rollouts, thresholds chosen again",
                                               decided_from="loop-10-ranked", filter_at_full_rate=True),
    "loop-10-random+full-rate-filter": Variant("loop-10-random's networks, the filter's rates counted on every "
                                               "frame of the labelled rollouts, thresholds chosen again",
                                               decided_from="loop-10-random", filter_at_full_rate=True),
    "failures-2+loop-10-ranked": Variant("the best of each part together: 2 failure demos and the 10 rollouts the "
                                         "label page ranks first, labelled", failures=2, labelled=10),
    "failures-2+loop-10-ranked+demo-thresholds": Variant("failures-2+loop-10-ranked's networks, thresholds chosen on "
                                                         "the demos' out-of-fold frames alone",
                                                         decided_from="failures-2+loop-10-ranked",
                                                         thresholds_from_demos=True),
    "loop-5-random": Variant("the default retrained with 5 rollouts picked at random", labelled=5, picked="random"),
    "loop-10-random": Variant("the default retrained with 10 rollouts picked at random", labelled=10,
                              picked="random"),
}


def trained(root: Path, data: Path, variant: str, task: str, seed: int, look: str):
    """The classifier of a training variant for the cell (kept in runs/.../models/<variant>/<cell>)."""
    import tasksuccess as ts
    from tasksuccess.training import fit

    folder = root / "models" / variant / cell_name(task, seed, look)
    if (folder / "model.json").exists():
        return ts.load(folder)
    chosen = VARIANTS[variant]
    train, target, _ = load_cell(data, task, seed, look)
    train = train + load_failures(data, task, seed, chosen.failures) if chosen.failures else train
    extra = {"extra": labelled_rollouts(root, data, variant, task, seed, look)} if chosen.labelled else {}
    classifier = fit(chosen.model, train, target=[demo.without_labels() for demo in target], image_size=SIZE,
                     epochs=40, seed=seed, progress=False, **chosen.options, **extra)
    classifier.save(folder)
    return classifier


def decided(root: Path, data: Path, variant: str, task: str, seed: int, look: str):
    """The variant's classifier: its own networks, or another variant's with the decision changed."""
    from tasksuccess.decision.temporal_filter import TemporalFilter
    from tasksuccess.training.adapt import choose_thresholds

    chosen = VARIANTS[variant]
    if chosen.decided_from is None:
        return trained(root, data, variant, task, seed, look)
    classifier = trained(root, data, chosen.decided_from, task, seed, look)
    if chosen.to_failure is None and not chosen.thresholds_from_demos and not chosen.filter_at_full_rate:
        classifier.decoder = chosen.decoder or classifier.decoder
        return classifier
    train, target, _ = load_cell(data, task, seed, look)
    if chosen.to_failure is not None:
        settings = classifier.decoder_states["filter"].to_dict()
        settings["to_failure"] = max(settings["to_failure"], chosen.to_failure)
        classifier.decoder_states["filter"] = TemporalFilter.from_dict(settings)
    if chosen.thresholds_from_demos:
        held_out = classifier.training["out_of_fold"]
        demo_frames = np.asarray(held_out["demos"]) < classifier.training.data.demos  # extras come after
        classifier.training["out_of_fold"] = {key: np.asarray(value)[demo_frames].tolist()
                                              if key in ("logits", "labels", "demos") else value
                                              for key, value in held_out.items()}
    if chosen.filter_at_full_rate:
        pool = record_rollouts(root, task, seed, look, pool=True)
        marked = [as_marked(pool[policy][int(index)][1])
                  for policy, index in (name.rsplit("-", 1) for name in classifier.training.extra_data.names)]
        classifier.decoder_states["filter"] = TemporalFilter.from_labels([demo.success for demo in train] + marked)
    choose_thresholds(classifier, classifier.training.config["threshold_rule"],
                      [demo.without_labels() for demo in target])
    if chosen.decoder is not None:
        classifier.decoder = chosen.decoder
    return classifier


def member_probabilities(root: Path, variant: str, cell: str, classifier, rollouts: dict) -> dict:
    """Each episode's calibrated P(success) per member (members x T), computed once per set of networks."""
    networks = VARIANTS[variant].decided_from or variant
    path = root / "probabilities" / networks / f"{cell}.npz"
    if path.exists():
        stored = np.load(path)
        return {policy: [stored[f"{policy}/{index}"] for index in range(len(episodes))]
                for policy, episodes in rollouts.items()}
    found = {policy: [classifier.member_probabilities(frames) for frames, _ in episodes]
             for policy, episodes in rollouts.items()}
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".{path.name}.partial.npz")
    np.savez_compressed(partial, **{f"{policy}/{index}": value for policy, episodes in found.items()
                                    for index, value in enumerate(episodes)})
    partial.replace(path)
    return found


def score(classifier, rollouts: dict, probabilities: dict, with_spread: bool) -> dict:
    """Per policy and episode: the simulator's success per frame and the model's call per frame (its own decoder
    and threshold, as its stream decides), and `with_spread` the members' spread of P(success) per frame."""
    from tasksuccess.decision.decoders import registered_decoder

    threshold = classifier.threshold_for(classifier.decoder)
    decoder = registered_decoder(classifier.decoder)
    record = {"threshold": threshold, "decoder": classifier.decoder, "policies": {}}
    for policy, episodes in rollouts.items():
        record["policies"][policy] = []
        for (_, truth), members in zip(episodes, probabilities[policy]):
            decoded = decoder.episode(members.mean(axis=0), classifier.decoder_states.get(decoder.name))
            entry = {"truth": "".join("1" if value else "0" for value in truth),
                     "called": "".join("1" if p >= threshold else "0" for p in decoded)}
            if with_spread:
                entry["spread"] = [round(float(value), 2) for value in members.std(axis=0)]
            record["policies"][policy].append(entry)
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


AGENTS = ("random", "noisy-0.3", "noisy-1.0")  # the policies the targets are about


def records_of(variant: str, split: str, tasks: list[str] | None = None) -> dict[str, dict]:
    return {path.stem: record for path in sorted((RECORDS / variant).glob("*.json"))
            if (record := json.loads(path.read_text()))["split"] == split and (not tasks or record["task"] in tasks)}


def report(variant: str, splits: list[str], tasks: list[str] | None = None) -> str:
    """Per split and kind of look, every policy's figures for one variant."""
    lines = [f"variant {variant}: {VARIANTS[variant].description}"]
    for split in splits:
        records = list(records_of(variant, split, tasks).values())
        for look_kind in ("unseen", "random"):
            chosen = [record for record in records if record["look"].startswith(look_kind)]
            if not chosen:
                continue
            rows = []
            for policy in POLICIES:
                figures = policy_figures([entry for record in chosen for entry in record["policies"][policy]])
                rows.append([policy, figures["success frames"], figures["failure frames"],
                             _text(figures["recall"]), _text(figures["false calls"], 4),
                             f"{figures['false episodes']} of {figures['episodes']}",
                             f"{figures['far episodes']} of {figures['episodes']}", _text(figures["delay"], 1)])
            names = ", ".join(record["task"] for record in chosen)
            lines.append(f"{split} split, {look_kind} looks: {len(chosen)} cells ({names})")
            lines.append(format_table(rows, ["policy", "success frames", "failure frames", "recall",
                                             "failure frames called success", "episodes with a false call",
                                             f"... more than {NEAR_FRAMES} frames from a success frame",
                                             "delay (frames)"]))
            lines.append("")
    return "\n".join(lines)


def comparison(variants: list[str], splits: list[str], tasks: list[str] | None = None) -> str:
    """The variants side by side on the cells every one of them has, per split: the agents' policies pooled
    (random, noisy-0.3, noisy-1.0: the issue's targets), then undone, moved-away and the expert."""
    lines = []
    for split in splits:
        by_variant = {variant: records_of(variant, split, tasks) for variant in variants}
        common = sorted(set.intersection(*(set(records) for records in by_variant.values())))
        if not common:
            continue
        rows = []
        for variant in variants:
            records = [by_variant[variant][cell] for cell in common]

            def pooled(*policies: str) -> dict:
                return policy_figures([entry for record in records for policy in policies
                                       for entry in record["policies"][policy]])
            agents, undone, moved, expert = pooled(*AGENTS), pooled("undone"), pooled("moved-away"), pooled("expert")
            rows.append([variant, _text(agents["recall"]), _text(agents["false calls"], 4),
                         f"{agents['false episodes']} of {agents['episodes']}",
                         f"{agents['far episodes']} of {agents['episodes']}",
                         _text(undone["false calls"]), _text(moved["recall"]), _text(expert["recall"]),
                         _text(expert["false calls"], 4)])
        lines.append(f"{split} split: {len(common)} cells ({', '.join(common)})")
        lines.append(format_table(rows, ["variant", "agents: recall", "agents: failure frames called success",
                                         "agents: episodes with a false call", f"... more than {NEAR_FRAMES} frames away",
                                         "undone: failure frames called", "moved-away: recall", "expert: recall",
                                         "expert: failure frames called"]))
        lines.append("")
    return "\n".join(lines)


def spread_check(variant: str, splits: list[str], tasks: list[str] | None = None) -> str:
    """Would the members' spread catch false calls? Among the frames called success, per policy group, the
    ROC-AUC of the spread for "this call is false" (0.5: no better than chance; the spread is of the frame's
    members before the decoder)."""
    from tasksuccess.core.metrics import roc_auc

    rows = []
    for split in splits:
        records = list(records_of(variant, split, tasks).values())
        if not records or "spread" not in records[0]["policies"]["expert"][0]:
            continue
        for name, policies in (("agents", AGENTS), ("undone, moved-away", ("undone", "moved-away")),
                               ("every policy", POLICIES)):
            false, spread = [], []
            for record in records:
                for policy in policies:
                    for entry in record["policies"][policy]:
                        called = np.array(list(entry["called"])) == "1"
                        truth = np.array(list(entry["truth"])) == "1"
                        false.append((called & ~truth)[called])
                        spread.append(np.asarray(entry["spread"])[called])
            false, spread = np.concatenate(false), np.concatenate(spread)
            auc = roc_auc(false, spread) if false.any() and not false.all() else None
            rows.append([split, name, int(len(false)), int(false.sum()), _text(auc)])
    if not rows:
        return ""
    return (f"variant {variant}: does the members' spread mark the false calls?\n"
            + format_table(rows, ["split", "policies", "frames called success", "false calls",
                                  "ROC-AUC of spread for a false call"]) + "\n")


def _text(value, digits: int = 3) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/bench-behaviour", help="rollouts, models and demos (not committed)")
    parser.add_argument("--data", default="runs/bench-reliability/data", help="reliability_data.py's demos")
    parser.add_argument("--splits", nargs="+", default=["chosen-on", "held-out"])
    parser.add_argument("--variants", nargs="+", default=["default"], choices=list(VARIANTS))
    parser.add_argument("--tasks", nargs="+", help="only these tasks' cells (default: every task of the splits)")
    parser.add_argument("--looks", nargs="+", default=["unseen", "random"], choices=["unseen", "random"])
    parser.add_argument("--report-only", action="store_true")
    args = parser.parse_args()
    root = Path(args.out)
    cells_to_run = [cell for cell in cell_order(args.splits) if (not args.tasks or cell[1] in args.tasks)
                    and cell[3].split(":")[0] in args.looks]
    if not args.report_only:
        for variant in args.variants:
            (RECORDS / variant).mkdir(parents=True, exist_ok=True)
            for split, task, seed, look in cells_to_run:
                cell = cell_name(task, seed, look)
                path = RECORDS / variant / f"{cell}.json"
                if path.exists():
                    continue
                started = time.time()
                rollouts = record_rollouts(root, task, seed, look)
                classifier = decided(root, Path(args.data), variant, task, seed, look)
                probabilities = member_probabilities(root, variant, cell, classifier, rollouts)
                record = {"split": split, "task": task, "seed": seed, "look": look, "variant": variant,
                          **score(classifier, rollouts, probabilities, VARIANTS[variant].decided_from is None)}
                partial = path.with_name(f".{path.name}.partial")
                partial.write_text(json.dumps(record) + "\n")
                partial.replace(path)
                print(f"{variant} {split} {task} {look}: {time.time() - started:.0f} s", flush=True)
    for variant in args.variants:
        print(report(variant, args.splits, args.tasks))
        print(spread_check(variant, args.splits, args.tasks))
    if len(args.variants) > 1:
        print(comparison(args.variants, args.splits, args.tasks))


if __name__ == "__main__":
    main()
