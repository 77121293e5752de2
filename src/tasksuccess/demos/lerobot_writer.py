"""Demos as a LeRobotDataset v3.0: one data parquet, one concatenated mp4 per camera, episode metadata.

Laid out as LeRobot writes its own (meta/info.json, meta/tasks.parquet,
meta/episodes/chunk-000/file-000.parquet, meta/stats.json,
data/chunk-000/file-000.parquet, videos/<key>/chunk-000/file-000.mp4): each
episode's frames follow the previous one's in the video, so its
`from_timestamp` is where the one before it ended. Rows carry `next.reward`
(1.0 on success frames), `next.done` (the last frame) and `next.success`.
Cameras are named `observation.images.<camera>`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from tasksuccess.demos.demo import Demo
from tasksuccess.demos.video_files import write_video
from tasksuccess.errors import DataError
from tasksuccess.outputs import output_folder

CODEBASE_VERSION = "v3.0"
IMAGE_PREFIX = "observation.images."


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
        pq.write_table(pa.table(rows, schema=schema), staging / "data/chunk-000/file-000.parquet")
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
        (staging / "meta/stats.json").write_text(json.dumps(_stats(rows), indent=2), encoding="utf-8")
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


def _stats(rows: dict) -> dict:
    """Per-feature min, max, mean, std and count of the scalar columns, as LeRobot's stats.json holds them."""
    stats = {}
    for key, values in rows.items():
        array = np.asarray(values, dtype=np.float64).reshape(-1, 1)
        stats[key] = {"min": array.min(0).tolist(), "max": array.max(0).tolist(), "mean": array.mean(0).tolist(),
                      "std": array.std(0).tolist(), "count": [len(array)]}
    return stats
