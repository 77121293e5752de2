"""Which Meta-World v3 tasks can the simulator make demos of: the scripted expert on placements x speeds.

A task qualifies when, for every placement and every expert speed from its slowest
allowed up, the expert reaches `info["success"]` within the episode and the flag
then stays up for as long as a demo lasts after its first success (at most
SUCCESS_SHARE's 30% of the frames, so 0.43 times the steps to success, plus a
frame; roll-outs stop after `--hold` steps of success). Results are appended to a JSON-lines file, one line per
(task, speed, placement), so an interrupted run resumes where it stopped.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/sim_tasks.py --out runs/sim-tasks.jsonl
    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/sim_tasks.py --tasks hammer sweep --speeds 0.4 1.0
    .venv/bin/python benchmarks/sim_tasks.py --out runs/sim-tasks.jsonl --table   # print the summary
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from tasksuccess.evaluation.text_tables import format_table
from tasksuccess.sim.environment import MAX_STEPS, expert_action, make_environment, make_expert, reset_to_placement
from tasksuccess.sim.generate import SUCCESS_SHARE
from tasksuccess.sim.tasks import TASKS

# REFERENCE.md section 6: the tasks whose expert succeeded on 5 placements, plus the table's own.
CANDIDATES = [
    "assembly", "bin-picking", "button-press", "button-press-topdown", "button-press-topdown-wall",
    "button-press-wall", "coffee-pull", "coffee-push", "dial-turn", "door-close", "door-lock", "drawer-open",
    "drawer-close", "faucet-close", "hammer", "hand-insert", "handle-pull", "pick-place", "pick-place-wall",
    "plate-slide", "reach", "reach-wall", "soccer", "sweep", "window-open", "window-close",
]
SPEEDS = [0.4, 0.5, 0.7, 1.0]


def roll_out(environment, expert, placement_seed: int, speed: float, hold: int) -> dict:
    observation = reset_to_placement(environment, placement_seed)
    first, dropped = None, None
    for step in range(1, MAX_STEPS + 1):
        action = expert_action(expert, observation)
        action[:3] = np.clip(action[:3], -1.0, 1.0) * speed
        observation, _, _, _, info = environment.step(action)
        success = bool(info["success"])
        if success and first is None:
            first = step
        elif first is not None and not success and dropped is None:
            dropped = step
        if first is not None and (step - first >= hold or dropped is not None):
            break
    return {"first_success_step": first, "dropped_at_step": dropped}


def held_for_a_demo(row: dict, stride: int = 8) -> bool:
    """Success reached, and not lost before the longest demo of the generator would end."""
    first, dropped = row["first_success_step"], row["dropped_at_step"]
    if first is None:
        return False
    most = SUCCESS_SHARE[1]
    return dropped is None or dropped - first > first * most / (1 - most) + stride


def run(tasks: list[str], speeds: list[float], placements: int, hold: int, out: Path) -> None:
    done = set()
    if out.exists():
        for line in out.read_text().splitlines():
            row = json.loads(line)
            done.add((row["task"], row["speed"], row["placement"]))
    out.parent.mkdir(parents=True, exist_ok=True)
    for task in tasks:
        todo = [(s, p) for s in speeds for p in range(placements) if (task, s, p) not in done]
        if not todo:
            continue
        environment = make_environment(f"{task}-v3")
        expert = make_expert(f"{task}-v3")
        started = time.perf_counter()
        for speed, placement in todo:
            placement_seed = int(np.random.default_rng([placement, 7]).integers(0, 2**31 - 1))
            result = roll_out(environment, expert, placement_seed, speed, hold)
            row = {"task": task, "speed": speed, "placement": placement, "placement_seed": placement_seed,
                   "hold": hold, **result}
            with out.open("a") as file:
                file.write(json.dumps(row) + "\n")
        environment.close()
        print(f"{task}: {len(todo)} roll-outs in {time.perf_counter() - started:.0f} s", flush=True)


def table(out: Path) -> str:
    rows_by_task: dict[str, list[dict]] = {}
    for line in out.read_text().splitlines():
        row = json.loads(line)
        rows_by_task.setdefault(row["task"], []).append(row)
    rows = []
    for task, results in rows_by_task.items():
        entry = {"task": task, "in table": "yes" if task in TASKS else ""}
        for speed in sorted({r["speed"] for r in results}):
            at_speed = [r for r in results if r["speed"] == speed]
            held = sum(held_for_a_demo(r) for r in at_speed)
            entry[f"x{speed:g}"] = f"{held}/{len(at_speed)}"
        firsts = [r["first_success_step"] for r in results if r["first_success_step"] is not None]
        entry["first success (steps)"] = f"{min(firsts)}-{max(firsts)}" if firsts else "-"
        rows.append(entry)
    return format_table(rows, list(rows[0]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=CANDIDATES)
    parser.add_argument("--speeds", nargs="+", type=float, default=SPEEDS)
    parser.add_argument("--placements", type=int, default=6)
    parser.add_argument("--hold", type=int, default=200, help="steps the success flag must stay up")
    parser.add_argument("--out", type=Path, default=Path("runs/sim-tasks.jsonl"))
    parser.add_argument("--table", action="store_true", help="only print the summary of --out")
    args = parser.parse_args()
    if not args.table:
        run(args.tasks, args.speeds, args.placements, args.hold, args.out)
    print(table(args.out))


if __name__ == "__main__":
    main()
