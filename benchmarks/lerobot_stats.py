"""Are the statistics our LeRobot writer stores the ones LeRobot itself computes? Every feature and statistic compared.

LeRobot runs in its own environment (see lerobot_compat.py for why and how):

    python3 -m venv /tmp/lerobot-env && /tmp/lerobot-env/bin/pip install lerobot==0.4.4 torch==2.10.0
    .venv/bin/python benchmarks/lerobot_stats.py --lerobot-python /tmp/lerobot-env/bin/python

It writes synthetic demos with two cameras of 320 px (so that LeRobot's
downsampling of large frames is exercised) with `write_demos(..., format="lerobot")`,
gives LeRobot's own `compute_episode_stats` the same frames (as image files, as
LeRobot's recorder gives them) and the same columns, aggregates them with
`aggregate_stats`, and prints, per feature and statistic, the largest difference
from what we wrote per episode (meta/episodes) and over the dataset (meta/stats.json),
and whether the types of min and max agree (a bool column's stay bool).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
from PIL import Image

from tasksuccess.demos import Demo, write_demos
from tasksuccess.demos.synthetic import synthesize
from tasksuccess.evaluation.text_tables import format_table

COMPUTE = """
import json, sys
from pathlib import Path
import numpy as np
from lerobot.datasets.compute_stats import aggregate_stats, compute_episode_stats

root, episodes = Path(sys.argv[1]), json.loads(Path(sys.argv[2]).read_text())
features = json.loads((root / "meta/info.json").read_text())["features"]
per_episode = []
for episode in episodes:
    data = {key: (value if features[key]["dtype"] in ("image", "video") else np.asarray(value["values"],
                  dtype=value["dtype"])) for key, value in episode.items()}
    per_episode.append(compute_episode_stats(data, {key: features[key] for key in data}))
as_lists = lambda stats: {key: {name: np.asarray(value).tolist() for name, value in entry.items()}
                          for key, entry in stats.items()}
Path(sys.argv[3]).write_text(json.dumps({"episodes": [as_lists(stats) for stats in per_episode],
                                         "dataset": as_lists(aggregate_stats(per_episode))}))
"""


def episode_inputs(root: Path, demos: list[Demo], images: Path) -> list[dict]:
    """What LeRobot's recorder would hand compute_episode_stats: image files per camera, the columns as arrays."""
    table = pq.read_table(root / "data/chunk-000/file-000.parquet")
    inputs, start = [], 0
    for index, demo in enumerate(demos):
        rows = table.slice(start, len(demo))
        start += len(demo)
        episode = {}
        for camera in (demo.camera, *demo.views):
            paths = []
            for number, frame in enumerate(demo.camera_frames(camera)):
                path = images / f"{index}-{camera}-{number:04d}.png"
                Image.fromarray(frame).save(path)
                paths.append(str(path))
            episode[f"observation.images.{camera}"] = paths
        for name in rows.column_names:
            column = rows.column(name).to_numpy()
            episode[name] = {"values": column.tolist(), "dtype": str(column.dtype)}
        inputs.append(episode)
    return inputs


def compared(ours: dict, theirs: dict) -> tuple[float, bool]:
    """Largest |ours - LeRobot's| over a statistic's values, and whether min/max agree in type (bool or number)."""
    a, b = np.asarray(ours), np.asarray(theirs)
    return float(np.abs(a.astype(np.float64) - b.astype(np.float64)).max()), (a.dtype == bool) == (b.dtype == bool)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lerobot-python", required=True, help="python of an environment with lerobot installed")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        root, images, request, answer = folder / "dataset", folder / "images", folder / "in.json", folder / "out.json"
        images.mkdir()
        large = [np.kron(demo.frames, np.ones((1, 5, 5, 1), dtype=np.uint8)) for demo in synthesize(3, size=64, seed=0)]
        demos = [Demo(frames, demo.success, fps=demo.fps, task="push the block", name=demo.name, camera="front",
                      views={"side": frames[:, ::-1].copy()}) for frames, demo in zip(large, synthesize(3, size=64, seed=0))]
        write_demos(demos, root, format="lerobot")
        request.write_text(json.dumps(episode_inputs(root, demos, images)))
        subprocess.run([args.lerobot_python, "-c", COMPUTE, str(root), str(request), str(answer)], check=True)
        theirs = json.loads(answer.read_text())
        episodes = pq.read_table(root / "meta/episodes/chunk-000/file-000.parquet").to_pydict()
        dataset = json.loads((root / "meta/stats.json").read_text())
        rows = []
        for feature, stats in theirs["dataset"].items():
            for stat, value in stats.items():
                per_episode = [compared(episodes[f"stats/{feature}/{stat}"][index], entry[feature][stat])
                               for index, entry in enumerate(theirs["episodes"])]
                overall = compared(dataset[feature][stat], value)
                rows.append([feature, stat, f"{max(gap for gap, _ in per_episode):.2e}", f"{overall[0]:.2e}",
                             "yes" if all(same for _, same in per_episode) and overall[1] else "NO"])
        print(format_table(rows, ["feature", "statistic", "largest |ours - LeRobot's|, per episode",
                                  "over the dataset", "types agree"]))


if __name__ == "__main__":
    main()
