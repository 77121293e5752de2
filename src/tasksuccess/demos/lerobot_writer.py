"""Demos as a LeRobotDataset v3.0: one data parquet, one concatenated mp4 per camera, episode metadata.

Laid out as LeRobot writes its own (meta/info.json, meta/tasks.parquet,
meta/episodes/chunk-000/file-000.parquet, meta/stats.json,
data/chunk-000/file-000.parquet, videos/<key>/chunk-000/file-000.mp4): each
episode's frames follow the previous one's in the video, so its
`from_timestamp` is where the one before it ended. Rows carry `next.reward`
(1.0 on success frames), `next.done` (the last frame) and `next.success`.
Cameras are named `observation.images.<camera>`.

Statistics are LeRobot's (compute_stats.py in LeRobot 0.4): per episode in the
`stats/<feature>/<stat>` columns of meta/episodes, over the dataset in
meta/stats.json; min, max, mean, std, count and the quantiles q01 ... q99 of
every column (a bool column's min and max stay bool) and of every camera (per
channel, in [0, 1], on the frames LeRobot samples), so that a LeRobot policy
trained on the dataset normalises its images. The folder also holds our manifest,
`.tasksuccess.json`, which is not part of the dataset: leave it out of an upload
(`huggingface_hub.upload_folder(..., ignore_patterns=[".tasksuccess.json"])`;
`LeRobotDataset.push_to_hub` uploads hidden files with the rest).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np

from tasksuccess.demos.demo import Demo
from tasksuccess.demos.video_files import write_video
from tasksuccess.core.errors import DataError
from tasksuccess.core.safe_outputs import MANIFEST, output_folder

CODEBASE_VERSION = "v3.0"
IMAGE_PREFIX = "observation.images."
QUANTILES = ["q01", "q10", "q50", "q90", "q99"]  # the quantiles LeRobot v3.0 keeps per feature
QUANTILE = re.compile(r"q(\d{2})")  # a quantile statistic's name
QUANTILE_BINS = 5000  # LeRobot's histogram for quantile estimates
UPLOAD_NOTE = (f"{MANIFEST} in it is tasksuccess's bookkeeping, not the dataset's: leave it out of an upload "
               f"(huggingface_hub.upload_folder(..., ignore_patterns=[{MANIFEST!r}]); LeRobotDataset.push_to_hub "
               "uploads it)")


def _scalar(dtype: str) -> dict:
    return {"dtype": dtype, "shape": [1], "names": None}


def _check(demos: list[Demo]) -> tuple[float, list[str], tuple[int, int]]:
    if not demos:
        raise DataError("no demos to write")
    fps = {float(demo.fps) for demo in demos}
    cameras = {tuple(demo.cameras) for demo in demos}
    sizes = {demo.frames.shape[1:3] for demo in demos}
    if len(fps) > 1 or len(cameras) > 1:
        raise DataError("a LeRobot dataset has one fps and one set of cameras; these demos differ "
                        f"(fps {sorted(fps)}, cameras {sorted(cameras)})")
    if len(sizes) > 1 or any(view.shape[1:3] != demo.frames.shape[1:3] for demo in demos for view in demo.views.values()):
        raise DataError("every camera of every demo must have one frame size to be written as a LeRobot dataset")
    height, width = next(iter(sizes))
    if height % 2 or width % 2:
        raise DataError(f"frames of {width}x{height}: the LeRobot writer encodes H.264, which needs an even width and height")
    if any(not demo.labelled for demo in demos):
        raise DataError("the LeRobot writer writes labelled demos (next.reward, next.success); these include unlabelled ones")
    return fps.pop(), list(cameras.pop()), (height, width)


def write_lerobot(demos: list[Demo], root: str | Path, overwrite: bool = False, codec: str = "libx264") -> Path:
    """Write labelled demos as a LeRobotDataset v3.0 that LeRobot's own `LeRobotDataset` loads."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    demos = list(demos)
    fps, cameras, (height, width) = _check(demos)
    keys = [IMAGE_PREFIX + camera for camera in cameras]
    tasks = sorted({demo.task or "task" for demo in demos})
    lengths = [len(demo) for demo in demos]
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(int)
    with output_folder(root, "demos", overwrite) as staging:
        for folder in ("meta/episodes/chunk-000", "data/chunk-000", *(f"videos/{key}/chunk-000" for key in keys)):
            (staging / folder).mkdir(parents=True)
        rows = {"timestamp": [], "frame_index": [], "episode_index": [], "index": [], "task_index": [],
                "next.reward": [], "next.done": [], "next.success": []}
        for episode, (demo, start) in enumerate(zip(demos, starts)):
            count = len(demo)
            rows["timestamp"] += [float(t / fps) for t in range(count)]
            rows["frame_index"] += list(range(count))
            rows["episode_index"] += [episode] * count
            rows["index"] += list(range(start, start + count))
            rows["task_index"] += [tasks.index(demo.task or "task")] * count
            rows["next.reward"] += demo.success.astype(np.float32).tolist()
            rows["next.done"] += [t == count - 1 for t in range(count)]
            rows["next.success"] += demo.success.tolist()
        schema = pa.schema([("timestamp", pa.float32()), ("frame_index", pa.int64()), ("episode_index", pa.int64()),
                            ("index", pa.int64()), ("task_index", pa.int64()), ("next.reward", pa.float32()),
                            ("next.done", pa.bool_()), ("next.success", pa.bool_())])
        table = pa.table(rows, schema=schema)
        pq.write_table(table, staging / "data/chunk-000/file-000.parquet")
        for key, camera in zip(keys, cameras):
            write_video(staging / f"videos/{key}/chunk-000/file-000.mp4",
                        np.concatenate([demo.camera_frames(camera) for demo in demos]), fps, codec=codec)
        episodes = {"episode_index": list(range(len(demos))), "tasks": [[demo.task or "task"] for demo in demos],
                    "length": lengths, "data/chunk_index": [0] * len(demos), "data/file_index": [0] * len(demos),
                    "dataset_from_index": starts.tolist(), "dataset_to_index": (starts + lengths).tolist(),
                    "meta/episodes/chunk_index": [0] * len(demos), "meta/episodes/file_index": [0] * len(demos)}
        for key in keys:
            episodes[f"videos/{key}/chunk_index"] = [0] * len(demos)
            episodes[f"videos/{key}/file_index"] = [0] * len(demos)
            episodes[f"videos/{key}/from_timestamp"] = (starts / fps).tolist()
            episodes[f"videos/{key}/to_timestamp"] = ((starts + lengths) / fps).tolist()
        statistics = [_episode_statistics(table.slice(start, len(demo)), demo, dict(zip(keys, cameras)))
                      for demo, start in zip(demos, starts)]
        for feature, stats in statistics[0].items():
            for stat in stats:
                episodes[f"stats/{feature}/{stat}"] = [entry[feature][stat] for entry in statistics]
        pq.write_table(pa.table(episodes), staging / "meta/episodes/chunk-000/file-000.parquet")
        pq.write_table(_tasks_table(tasks), staging / "meta/tasks.parquet")
        video = {"dtype": "video", "shape": [height, width, 3], "names": ["height", "width", "channels"],
                 "info": {"video.height": height, "video.width": width, "video.codec": "h264" if codec == "libx264" else codec,
                          "video.pix_fmt": "yuv420p", "video.is_depth_map": False, "video.fps": fps, "video.channels": 3,
                          "has_audio": False}}
        features = {**{key: video for key in keys}, "timestamp": _scalar("float32"), "frame_index": _scalar("int64"),
                    "episode_index": _scalar("int64"), "index": _scalar("int64"), "task_index": _scalar("int64"),
                    "next.reward": _scalar("float32"), "next.done": _scalar("bool"), "next.success": _scalar("bool")}
        info = {"codebase_version": CODEBASE_VERSION, "robot_type": None, "total_episodes": len(demos),
                "total_frames": int(sum(lengths)), "total_tasks": len(tasks), "chunks_size": 1000,
                "data_files_size_in_mb": 100, "video_files_size_in_mb": 200, "fps": int(fps) if fps == int(fps) else fps,
                "splits": {"train": f"0:{len(demos)}"},
                "data_path": "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
                "video_path": "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4", "features": features}
        (staging / "meta/info.json").write_text(json.dumps(info, indent=2), encoding="utf-8")
        stats = {feature: aggregate_statistics([entry[feature] for entry in statistics]) for feature in statistics[0]}
        (staging / "meta/stats.json").write_text(json.dumps(stats, indent=2), encoding="utf-8")
    return Path(root)


def _tasks_table(tasks: list[str]):
    """The tasks as LeRobot keeps them: a pandas frame indexed by the task text, with a task_index column."""
    import pyarrow as pa

    pandas_metadata = {"index_columns": ["__index_level_0__"], "column_indexes": [],
                       "columns": [{"name": "task_index", "field_name": "task_index", "pandas_type": "int64",
                                    "numpy_type": "int64", "metadata": None},
                                   {"name": None, "field_name": "__index_level_0__", "pandas_type": "unicode",
                                    "numpy_type": "object", "metadata": None}],
                       "creator": {"library": "tasksuccess"}, "pandas_version": "2.2.0"}
    table = pa.table({"task_index": pa.array(range(len(tasks)), pa.int64()), "__index_level_0__": pa.array(tasks)})
    return table.replace_schema_metadata({b"pandas": json.dumps(pandas_metadata).encode()})


def _episode_statistics(rows, demo: Demo, cameras: dict[str, str]) -> dict[str, dict[str, list]]:
    """One episode's statistics, of every column and camera (key -> camera), as LeRobot keeps them per episode."""
    found = {name: feature_statistics(rows.column(name).to_numpy(), QUANTILES) for name in rows.column_names}
    return {**{key: image_statistics(demo.camera_frames(camera), QUANTILES) for key, camera in cameras.items()},
            **found}


def feature_statistics(values: np.ndarray, quantiles: list[str]) -> dict[str, list]:
    """LeRobot's statistics of a feature over its rows (one value or one vector per row), as lists for JSON and
    parquet: min and max in the values' own type (a bool feature's stay bool, as LeRobot writes them), mean, std,
    count, and the `quantiles` named ("q01" ... "q99") estimated from a histogram of QUANTILE_BINS bins as LeRobot
    estimates them (its mean, with fewer than two rows)."""
    rows = np.asarray(values)
    rows = rows.reshape(len(rows), -1)
    numbers = rows.astype(np.float64)
    mean = numbers.mean(axis=0)
    if len(rows) < 2:
        std, estimated = numbers.std(axis=0), {name: mean for name in quantiles}
    else:
        std = np.sqrt(np.maximum(0.0, (numbers ** 2).mean(axis=0) - mean ** 2))
        estimated = {name: np.array([_histogram_quantile(column, int(name[1:]) / 100) for column in numbers.T])
                     for name in quantiles}
    found = {"min": rows.min(axis=0), "max": rows.max(axis=0), "mean": mean, "std": std, **estimated}
    return {**{name: value.tolist() for name, value in found.items()}, "count": [len(rows)]}


def _histogram_quantile(column: np.ndarray, fraction: float) -> float:
    """A quantile as LeRobot's RunningQuantileStats finds it: the bin where the cumulated count reaches it, with a
    linear interpolation inside that bin."""
    edges = np.linspace(column.min() - 1e-10, column.max() + 1e-10, QUANTILE_BINS + 1)
    cumulated = np.cumsum(np.histogram(column, bins=edges)[0])
    target = fraction * len(column)
    index = int(np.searchsorted(cumulated, target))
    if index == 0:
        return float(edges[0])
    if index >= len(cumulated):
        return float(edges[-1])
    before = cumulated[index - 1]
    inside = cumulated[index] - before
    if inside == 0:
        return float(edges[index])
    return float(edges[index] + (target - before) / inside * (edges[index + 1] - edges[index]))


def image_statistics(frames: np.ndarray, quantiles: list[str]) -> dict[str, list]:
    """LeRobot's statistics of a camera in one episode: per channel (shape 3 x 1 x 1), in [0, 1], over the frames it
    samples (sampled_frames) at the size it reduces them to (downsampled); `count` is the frames sampled."""
    sampled = np.stack([_downsampled(frames[index]) for index in sampled_frames(len(frames))])
    found = feature_statistics(sampled.reshape(-1, sampled.shape[-1]), quantiles)
    scaled = {name: (np.asarray(value, dtype=np.float64) / 255.0).reshape(-1, 1, 1).tolist()
              for name, value in found.items() if name != "count"}
    return {**scaled, "count": [len(sampled)]}


def sampled_frames(count: int) -> list[int]:
    """The frames LeRobot computes an episode's image statistics on: every one up to 100, then count^0.75 of them
    (at most 10,000), evenly spaced."""
    wanted = max(min(count, 100), min(int(count ** 0.75), 10_000))
    return np.round(np.linspace(0, count - 1, wanted)).astype(int).tolist()


def _downsampled(frame: np.ndarray) -> np.ndarray:
    """A frame of 300 pixels or more on a side, subsampled to about 150 on its longer side, as LeRobot does."""
    height, width = frame.shape[:2]
    if max(height, width) < 300:
        return frame
    step = int(width / 150) if width > height else int(height / 150)
    return frame[::step, ::step]


def aggregate_statistics(episodes: list[dict[str, list]]) -> dict[str, list]:
    """A feature's statistics over the dataset from its episodes', as LeRobot aggregates them (meta/stats.json):
    the least min, the greatest max, the count-weighted mean, the pooled std and count-weighted quantiles."""
    counts = np.array([entry["count"][0] for entry in episodes], dtype=np.float64)
    total = counts.sum()

    def stacked(name: str) -> np.ndarray:
        return np.stack([np.asarray(entry[name]) for entry in episodes])

    weights = counts.reshape(-1, *[1] * (stacked("mean").ndim - 1))
    mean = (stacked("mean") * weights).sum(axis=0) / total
    variance = ((stacked("std") ** 2 + (stacked("mean") - mean) ** 2) * weights).sum(axis=0) / total
    found = {"min": stacked("min").min(axis=0), "max": stacked("max").max(axis=0), "mean": mean,
             "std": np.sqrt(variance)}
    quantiles = [name for name in episodes[0] if QUANTILE.fullmatch(name)]
    found.update({name: (stacked(name) * weights).sum(axis=0) / total for name in quantiles})
    return {**{name: value.tolist() for name, value in found.items()}, "count": [int(total)]}
