"""LeRobotDataset v2.1 and v3.0, read with pyarrow and PyAV (no lerobot dependency).

`meta/info.json` names the version, fps, features and the path templates. v3.0
keeps many episodes per parquet and per mp4: `meta/episodes/*/*.parquet` says
where each episode's rows and video frames are (a frame's time in its video is
the episode's `videos/<key>/from_timestamp` plus the row's `timestamp`). v2.1
keeps one parquet and one mp4 per episode, listed in `meta/episodes.jsonl`.
Image features of dtype "image" are PNG/JPEG bytes in the parquet.

Options: `camera` (a feature key, or several comma-separated: the first is the
demo's main camera, the others its views; default the first video or image
feature), `episodes` (comma-separated indices; default all) and `labels`
(`auto`: `next.success`, else `next.reward > 0`; `none`; or a column name).
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

from tasksuccess.demos.demo import Demo
from tasksuccess.demos.formats import episode_indices, register_format
from tasksuccess.demos.lazy import DemoEntry, FrameCollector
from tasksuccess.demos.lerobot_writer import write_lerobot
from tasksuccess.demos.video_files import read_video
from tasksuccess.errors import ConfigError, DataError

INFO_FILE = Path("meta") / "info.json"
VERSIONS = ("v2.1", "v3.0")


def holds_lerobot(path: Path) -> bool:
    return path.is_dir() and (path / INFO_FILE).is_file()


def _parquet():
    try:
        import pyarrow.parquet as parquet
    except ImportError:  # pragma: no cover - pyarrow is a dependency
        raise DataError("reading LeRobot datasets needs pyarrow: pip install pyarrow") from None
    return parquet


def _read_table(path: Path):
    if not path.is_file():
        raise DataError(f"{path}: missing (named by the dataset's metadata)")
    try:
        return _parquet().read_table(path).to_pydict()
    except Exception as error:  # noqa: BLE001 - pyarrow raises several kinds for a broken file
        raise DataError(f"{path}: not a readable parquet file ({str(error).splitlines()[0]})") from None


def _info(root: Path) -> dict:
    path = root / INFO_FILE
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise DataError(f"{path}: not readable JSON ({error})") from None
    version = info.get("codebase_version") if isinstance(info, dict) else None
    if version not in VERSIONS:
        raise DataError(f"{path}: codebase_version {version!r}; tasksuccess reads LeRobotDataset {', '.join(VERSIONS)}")
    for key in ("fps", "features", "data_path"):
        if key not in info:
            raise DataError(f"{path}: has no {key!r}")
    return info


def _episodes(root: Path, info: dict) -> list[dict]:
    """One dict per episode, with where its rows and videos are."""
    if info["codebase_version"] == "v2.1":
        path = root / "meta" / "episodes.jsonl"
        try:
            return [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
            raise DataError(f"{path}: not readable JSON lines ({error})") from None
    files = sorted((root / "meta" / "episodes").glob("*/*.parquet"))
    if not files:
        raise DataError(f"{root / 'meta' / 'episodes'}: holds no episode parquet files")
    episodes = []
    for path in files:
        table = _read_table(path)
        episodes += [{key: values[row] for key, values in table.items()} for row in range(len(table["episode_index"]))]
    return sorted(episodes, key=lambda episode: episode["episode_index"])


def _tasks(root: Path, info: dict) -> dict[int, str]:
    try:
        if info["codebase_version"] == "v2.1":
            lines = (root / "meta" / "tasks.jsonl").read_text(encoding="utf-8").splitlines()
            return {entry["task_index"]: entry["task"] for entry in map(json.loads, filter(str.strip, lines))}
        table = _read_table(root / "meta" / "tasks.parquet")
        names = table.get("task") or table.get("__index_level_0__") or []
        return dict(zip(table["task_index"], names))
    except (OSError, KeyError, ValueError, DataError):
        return {}


def _cameras(info: dict, camera: str | None) -> list[str]:
    images = [key for key, feature in info["features"].items() if feature.get("dtype") in ("video", "image")]
    if not images:
        raise DataError("the dataset has no video or image feature")
    chosen = [name.strip() for name in camera.split(",")] if camera else images[:1]
    for name in chosen:
        if name not in images:
            raise ConfigError(f"no camera {name!r} in the dataset; its cameras: {', '.join(images)}")
    return chosen


def _episode_rows(root: Path, info: dict, episode: dict, cache: dict) -> dict:
    index = episode["episode_index"]
    if info["codebase_version"] == "v2.1":
        chunk = index // info.get("chunks_size", 1000)
        path = root / info["data_path"].format(episode_chunk=chunk, episode_index=index)
    else:
        path = root / info["data_path"].format(chunk_index=episode["data/chunk_index"], file_index=episode["data/file_index"])
    if path not in cache:
        cache.clear()  # one data file in memory at a time: episodes are read in order
        cache[path] = _read_table(path)
    table = cache[path]
    rows = [row for row, value in enumerate(table["episode_index"]) if value == index]
    if not rows:
        raise DataError(f"{path}: holds no rows of episode {index}")
    rows.sort(key=lambda row: table["frame_index"][row])
    return {key: [values[row] for row in rows] for key, values in table.items()}


def _video_frames(root: Path, info: dict, episode: dict, key: str, timestamps: list[float],
                  image_size: int | None) -> np.ndarray:
    index, fps = episode["episode_index"], float(info["fps"])
    if info["codebase_version"] == "v2.1":
        chunk = index // info.get("chunks_size", 1000)
        path = root / info["video_path"].format(episode_chunk=chunk, video_key=key, episode_index=index)
        offset = 0.0
    else:
        path = root / info["video_path"].format(video_key=key, chunk_index=episode[f"videos/{key}/chunk_index"],
                                                file_index=episode[f"videos/{key}/file_index"])
        offset = float(episode[f"videos/{key}/from_timestamp"])
    wanted = offset + np.asarray(timestamps, dtype=np.float64)
    video = read_video(path, start=max(0.0, wanted[0] - 0.5 / fps), end=wanted[-1] + 0.5 / fps, image_size=image_size)
    nearest = np.abs(video.times[None, :] - wanted[:, None]).argmin(axis=1)
    worst = np.abs(video.times[nearest] - wanted).max()
    if worst > 0.5 / fps:
        raise DataError(f"{path}: episode {index} has no video frame within half a frame of {worst:.3f} s off; the "
                        "video is shorter than its metadata says")
    return video.frames[nearest]


def _image_frames(values: list, key: str, index: int, image_size: int | None) -> np.ndarray:
    from PIL import Image

    frames = FrameCollector(image_size)
    for number, value in enumerate(values):
        data = value.get("bytes") if isinstance(value, dict) else value
        try:
            frames.add(np.asarray(Image.open(io.BytesIO(data)).convert("RGB")))
        except Exception:  # noqa: BLE001 - any undecodable image
            raise DataError(f"episode {index}: {key} of frame {number} is not a decodable image") from None
    return frames.stack()


def _labels(rows: dict, labels: str, index: int) -> np.ndarray | None:
    if labels == "none":
        return None
    if labels == "auto":
        if "next.success" in rows:
            return np.asarray(rows["next.success"], dtype=bool).reshape(-1)
        if "next.reward" in rows:
            return np.asarray(rows["next.reward"], dtype=np.float64).reshape(-1) > 0
        return None
    if labels not in rows:
        raise ConfigError(f"no column {labels!r} to read labels from; columns: {', '.join(rows)}")
    return np.asarray(rows[labels], dtype=np.float64).reshape(-1) > 0


@register_format("lerobot", detect=holds_lerobot, write=write_lerobot,
                 description="LeRobotDataset v2.1 / v3.0: meta/info.json, parquet data, mp4 videos or image features")
def find_lerobot(path: Path, camera: str | None = None, episodes: str | None = None,
                 labels: str = "auto") -> list[DemoEntry]:
    """Every episode (or those chosen) as a demo, at the dataset's own fps (meta/info.json)."""
    info = _info(path)
    cameras = _cameras(info, camera)
    listed = _episodes(path, info)
    chosen = episode_indices(episodes)
    if chosen is not None:
        missing = sorted(chosen - {episode["episode_index"] for episode in listed})
        if missing:
            raise ConfigError(f"no episode {missing[0]} in {path}")
        listed = [episode for episode in listed if episode["episode_index"] in chosen]
    tasks, cache = _tasks(path, info), {}

    def load(episode: dict, image_size: int | None) -> Demo:
        index = episode["episode_index"]
        rows = _episode_rows(path, info, episode, cache)
        views = {}
        for key in cameras:
            views[key] = (_video_frames(path, info, episode, key, rows["timestamp"], image_size)
                          if info["features"][key]["dtype"] == "video" else _image_frames(rows[key], key, index, image_size))
        task_index = rows.get("task_index", [None])[0]
        main = cameras[0]
        return Demo(views.pop(main), _labels(rows, labels, index), fps=float(info["fps"]),
                    task=str(tasks.get(task_index, "")), name=f"episode_{index:06d}", source=f"{path} episode {index}",
                    camera=main, views=views, metadata={"format": f"lerobot {info['codebase_version']}",
                                                        "episode_index": int(index)})

    return [DemoEntry(f"episode_{episode['episode_index']:06d}", f"{path} episode {episode['episode_index']}",
                      lambda size, episode=episode: load(episode, size),
                      frames=int(episode["length"]) if episode.get("length") is not None else None)
            for episode in listed]
