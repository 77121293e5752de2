"""Does LeRobot itself load what our LeRobot writer and `relabel` write? Frames, labels and rewards compared.

LeRobot cannot live in the project's environment (lerobot 0.4.4, the newest for
Python 3.11, needs torch < 2.11), so it runs in a separate one:

    python3 -m venv /tmp/lerobot-env && /tmp/lerobot-env/bin/pip install lerobot==0.4.4 torch==2.10.0
    .venv/bin/python benchmarks/lerobot_compat.py --lerobot-python /tmp/lerobot-env/bin/python

It writes synthetic demos (two cameras) with `write_demos(..., format="lerobot")`,
loads them with `lerobot.datasets.lerobot_dataset.LeRobotDataset` in that
environment, and prints, per episode, the frame count, the largest frame
difference against our own reader and whether the labels agree. Then it trains a
small model on that dataset (two networks, ten epochs), relabels the dataset with it
(`relabel_lerobot`) and loads the copy with LeRobot too: its next.reward,
next.success and complementary_info.* columns against the ones we wrote.
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from tasksuccess.demos import Demo, read_demos, write_demos
from tasksuccess.demos.synthetic import synthesize
from tasksuccess.reward import relabel_lerobot
from tasksuccess.training import fit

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

RELABELLED = ("next.reward", "next.success", "complementary_info.success_probability",
              "complementary_info.success_uncertainty")
LOAD_RELABELLED = """
import sys, numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset
dataset = LeRobotDataset("local/tasksuccess-relabelled", root=sys.argv[1], video_backend="pyav")
items = [dataset[i] for i in range(len(dataset))]
keys = ["episode_index", "frame_index", *sys.argv[3].split(",")]
out = {key: np.array([float(item[key]) for item in items]) for key in keys}
out["front"] = np.stack([item["observation.images.front"].numpy() for item in items])
print("lerobot loads the relabelled copy:", len(dataset), "frames; its features:",
      ", ".join(key for key in dataset.meta.features if key.startswith(("next.", "complementary_info."))))
print("its stats of next.success:", {key: value.tolist() for key, value in dataset.meta.stats["next.success"].items()})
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
        loaded = run_lerobot(args.lerobot_python, LOAD, root, dump)
        for index, (demo, read) in enumerate(zip(demos, ours)):
            rows = loaded["episode_index"] == index
            theirs = loaded["observation.images.front"][rows]
            print(f"episode {index}: {len(demo)} frames written, {int(rows.sum())} loaded by LeRobot; "
                  f"mean |LeRobot - ours| {np.abs(theirs.astype(int) - read.frames).mean():.2f}, "
                  f"mean |LeRobot - written| {np.abs(theirs.astype(int) - demo.frames).mean():.2f} (of 255); "
                  f"labels agree: {bool((loaded['next.success'][rows] == demo.success).all())}, "
                  f"rewards agree: {bool(((loaded['next.reward'][rows] > 0) == demo.success).all())}")
        check_relabelled(demos, root, Path(folder), args.lerobot_python)


def run_lerobot(python: str, script: str, *arguments) -> dict:
    """Run `script` in LeRobot's environment; what it saved in its .npz (the second argument)."""
    result = subprocess.run([python, "-c", script, *map(str, arguments)], capture_output=True, text=True)
    print(result.stdout.strip())
    if result.returncode:
        print(result.stderr.strip().splitlines()[-1])
        raise SystemExit(1)
    return dict(np.load(arguments[1]))


def check_relabelled(demos: list[Demo], root: Path, folder: Path, lerobot_python: str) -> None:
    """Relabel the written dataset with a small model and compare what LeRobot loads of the copy with what we wrote."""
    import pyarrow.parquet as pq

    model, copy = folder / "model", folder / "relabelled"
    front = [Demo(demo.frames, demo.success, fps=demo.fps, camera="observation.images.front") for demo in demos]
    fit("fcn", front, image_size=64, width=8, epochs=10, folds=2, precision="fp32", seed=0,  # on the frames as written
        progress=False).save(model)
    relabel_lerobot(model, root, copy, reward="probability", progress=False, log=print)
    loaded = run_lerobot(lerobot_python, LOAD_RELABELLED, copy, folder / "relabelled.npz", ",".join(RELABELLED))
    ours = pq.read_table(copy / "data/chunk-000/file-000.parquet").to_pydict()
    pairs = zip(ours["episode_index"], ours["frame_index"])
    rows = {(episode, frame): row for row, (episode, frame) in enumerate(pairs)}
    order = [rows[(int(episode), int(frame))] for episode, frame in zip(loaded["episode_index"], loaded["frame_index"])]
    for key in RELABELLED:
        written = np.asarray(ours[key], dtype=np.float64)[order]
        print(f"{key}: {len(order)} frames loaded by LeRobot, largest |LeRobot - written| "
              f"{np.abs(loaded[key] - written).max():.2e}, range {written.min():.3f}..{written.max():.3f}")
    frames = read_demos(copy)  # the videos were copied untouched: LeRobot decodes the same frames as from the source
    ours_front = np.concatenate([demo.frames for demo in frames]).astype(int)
    theirs_front = (loaded["front"].transpose(0, 2, 3, 1) * 255).round().astype(int)
    print(f"observation.images.front of the copy: mean |LeRobot - ours| {np.abs(theirs_front - ours_front).mean():.2f}")


if __name__ == "__main__":
    main()
