"""Does LeRobot itself load what our LeRobot writer writes? Frames and labels compared.

LeRobot cannot live in the project's environment (lerobot 0.4.4, the newest for
Python 3.11, needs torch < 2.11), so it runs in a separate one:

    python3 -m venv /tmp/lerobot-env && /tmp/lerobot-env/bin/pip install lerobot==0.4.4 torch==2.10.0
    .venv/bin/python benchmarks/lerobot_compat.py --lerobot-python /tmp/lerobot-env/bin/python

It writes synthetic demos (two cameras) with `write_demos(..., format="lerobot")`,
loads them with `lerobot.datasets.lerobot_dataset.LeRobotDataset` in that
environment, and prints, per episode, the frame count, the largest frame
difference against our own reader and whether the labels agree.
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from tasksuccess.demos import Demo, read_demos, write_demos
from tasksuccess.demos.synthetic import synthesize

LOAD = """
import sys, numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset
dataset = LeRobotDataset("local/tasksuccess", root=sys.argv[1], video_backend="pyav")
out = {}
for key in dataset.meta.camera_keys:
    out[key] = np.stack([(dataset[i][key].numpy().transpose(1, 2, 0) * 255).round().astype(np.uint8)
                         for i in range(len(dataset))])
out["episode_index"] = np.array([int(dataset[i]["episode_index"]) for i in range(len(dataset))])
out["next.success"] = np.array([bool(dataset[i]["next.success"]) for i in range(len(dataset))])
out["next.reward"] = np.array([float(dataset[i]["next.reward"]) for i in range(len(dataset))])
print("lerobot", dataset.meta.info["codebase_version"], "fps", dataset.fps, "episodes", dataset.num_episodes,
      "frames", len(dataset), "tasks", list(dataset.meta.tasks.index))
np.savez(sys.argv[2], **out)
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lerobot-python", required=True, help="python of an environment with lerobot installed")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        root, dump = Path(folder) / "dataset", Path(folder) / "loaded.npz"
        demos = [Demo(demo.frames, demo.success, fps=demo.fps, task="push the block", name=demo.name, camera="front",
                      views={"side": demo.frames[:, ::-1].copy()}) for demo in synthesize(3, size=64, seed=0)]
        write_demos(demos, root, format="lerobot")
        ours = read_demos(root, camera="observation.images.front,observation.images.side")
        result = subprocess.run([args.lerobot_python, "-c", LOAD, str(root), str(dump)], capture_output=True, text=True)
        print(result.stdout.strip())
        if result.returncode:
            print(result.stderr.strip().splitlines()[-1])
            raise SystemExit(1)
        loaded = np.load(dump)
        for index, (demo, read) in enumerate(zip(demos, ours)):
            rows = loaded["episode_index"] == index
            theirs = loaded["observation.images.front"][rows]
            print(f"episode {index}: {len(demo)} frames written, {int(rows.sum())} loaded by LeRobot; "
                  f"mean |LeRobot - ours| {np.abs(theirs.astype(int) - read.frames).mean():.2f}, "
                  f"mean |LeRobot - written| {np.abs(theirs.astype(int) - demo.frames).mean():.2f} (of 255); "
                  f"labels agree: {bool((loaded['next.success'][rows] == demo.success).all())}, "
                  f"rewards agree: {bool(((loaded['next.reward'][rows] > 0) == demo.success).all())}")


if __name__ == "__main__":
    main()
