"""LeRobotDataset v2.1 and v3.0, read with pyarrow and PyAV (no lerobot dependency).

`meta/info.json` names the version, fps, features and the path templates. v3.0
keeps many episodes per parquet and per mp4: `meta/episodes/*/*.parquet` says
where each episode's rows and video frames are (a frame's time in its video is
the episode's `videos/<key>/from_timestamp` plus the row's `timestamp`). v2.1
keeps one parquet and one mp4 per episode, listed in `meta/episodes.jsonl`.
Image features of dtype "image" are PNG/JPEG bytes in the parquet.

Options: `camera` (a feature key, or several comma-separated: the first is the
demo's main camera, the others its views; `all`: every video and image feature
in info.json's order; default the first video or image feature), `episodes`
(comma-separated indices; default all) and `labels` (`auto`: `next.success`,
else `next.reward > 0`; `none`; or a column name).

A dataset is data someone else wrote, so nothing in it is trusted: every value
the reader uses is checked and a bad one is refused with one line naming the
file, the episode and the value, and every file its metadata names (through the
path templates) must lie inside the dataset's folder; symbolic links are followed,
as a Hugging Face hub snapshot's files link into the cache.
"""

from __future__ import annotations

import io
import json
import math
import os
import re
import string
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tasksuccess.demos.demo import Demo
from tasksuccess.demos.formats import episode_indices, register_format
from tasksuccess.demos.images import to_rgb
from tasksuccess.demos.lazy import DemoEntry, FrameCollector
from tasksuccess.demos.lerobot_writer import write_lerobot
from tasksuccess.demos.video_files import read_video
from tasksuccess.core.errors import ConfigError, DataError
from tasksuccess.core.json_files import read_json

INFO_FILE = Path("meta") / "info.json"
VERSIONS = ("v2.1", "v3.0")
CAMERA_DTYPES = ("video", "image")
ALL_CAMERAS = "all"
SUCCESS_COLUMN, REWARD_COLUMN = "next.success", "next.reward"  # the columns labels="auto" reads, in that order
FORMAT_SPEC = re.compile(r"0?\d{0,2}d?")  # what LeRobot's templates use ({episode_index:06d}); no huge widths


def holds_lerobot(path: Path) -> bool:
    return path.is_dir() and (path / INFO_FILE).is_file()


def _shown(value) -> str:
    """A value from the dataset as a message shows it: its repr, cut short, on one line."""
    try:
        text = repr(value)
    except ValueError:  # an int of more digits than Python will print
        return f"a {type(value).__name__} too long to show"
    return text if len(text) <= 60 else text[:57] + "..."


def _reason(error: Exception) -> str:
    """An exception's first line, short, for the end of a one-line message."""
    return (str(error).splitlines() or [""])[0][:200] or type(error).__name__


def _whole(value) -> int | None:
    """`value` as an int >= 0 (a whole float too, as pandas may store one); None when it is not one."""
    if isinstance(value, (bool, np.bool_)):
        return None
    if isinstance(value, (int, np.integer)) and value >= 0:
        return int(value)
    if isinstance(value, (float, np.floating)) and math.isfinite(value) and value >= 0 and float(value).is_integer():
        return int(value)
    return None


def _finite(value) -> float | None:
    """`value` as a finite float; None for bools, strings, None, NaN and infinities."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        return None
    try:
        return float(value) if math.isfinite(value) else None
    except OverflowError:  # an int too large for a float
        return None


def _inside(root: Path, path: Path, named_by: str, template: str | None = None) -> Path:
    """`path` when the metadata names a file inside the dataset; else one line saying which.

    Inside is judged by the path as named (`..` resolved, links not): a link to a
    file elsewhere is followed, as in a Hugging Face hub snapshot, whose files link
    into the cache's blobs/.
    """
    try:
        outside = not Path(os.path.normpath(path.absolute())).is_relative_to(Path(os.path.normpath(root.absolute())))
        exists = not outside and path.is_file()
    except (OSError, ValueError, RuntimeError) as error:  # too long, a NUL byte, a symlink loop
        raise DataError(f"{path}: not a usable file name ({_reason(error)}; named by {named_by})") from None
    if outside:
        given = f" {_shown(template)}" if template is not None else ""
        raise DataError(f"{path}: outside the dataset {root} (named by {named_by}{given}); tasksuccess reads only "
                        "files a dataset's metadata names inside its folder: fix the metadata")
    if not exists:
        raise DataError(f"{path}: missing (named by {named_by})")
    return path


def _parquet():
    try:
        import pyarrow.parquet as parquet
    except ImportError:  # pragma: no cover - pyarrow is a dependency
        raise DataError("reading LeRobot datasets needs pyarrow: pip install pyarrow") from None
    return parquet


def _read_table(path: Path) -> dict[str, list]:
    try:
        return _parquet().read_table(path).to_pydict()
    except Exception as error:  # noqa: BLE001 - pyarrow raises several kinds for a broken file
        raise DataError(f"{path}: not a readable parquet file ({_reason(error)})") from None


def _info(root: Path) -> dict:
    """meta/info.json, with every value the reader uses checked."""
    path = _inside(root, root / INFO_FILE, "the LeRobot layout")
    info = read_json(path, want_object=True)
    if "codebase_version" not in info:
        raise DataError(f"{path}: has no 'codebase_version'; tasksuccess reads LeRobotDataset {', '.join(VERSIONS)}")
    if info["codebase_version"] not in VERSIONS:
        raise DataError(f"{path}: codebase_version {_shown(info['codebase_version'])}; tasksuccess reads "
                        f"LeRobotDataset {', '.join(VERSIONS)}")
    for key in ("fps", "features", "data_path"):
        if key not in info:
            raise DataError(f"{path}: has no {key!r}")
    fps = _finite(info["fps"])
    if fps is None or fps <= 0:
        raise DataError(f"{path}: fps must be a positive finite number, got {_shown(info['fps'])}")
    features = info["features"]
    if not isinstance(features, dict):
        raise DataError(f"{path}: features is {_shown(features)}, not an object of feature name -> description")
    for name, feature in features.items():
        if not isinstance(feature, dict):
            raise DataError(f"{path}: feature {name!r} is {_shown(feature)}, not an object with dtype and shape")
        for key in ("dtype", "shape"):
            if key not in feature:
                raise DataError(f"{path}: feature {name!r} has no {key!r}")
        shape = feature["shape"]
        if not isinstance(feature["dtype"], str):
            raise DataError(f"{path}: feature {name!r} has dtype {_shown(feature['dtype'])}, not a name")
        if not isinstance(shape, list) or any(_whole(size) is None for size in shape):
            raise DataError(f"{path}: feature {name!r} has shape {_shown(shape)}, not a list of sizes")
        if feature["dtype"] in CAMERA_DTYPES and not name.isprintable():
            raise DataError(f"{path}: camera feature {name!r} has a name with control characters")
    if not isinstance(info["data_path"], str):
        raise DataError(f"{path}: data_path {_shown(info['data_path'])} is not a path template")
    has_videos = any(feature["dtype"] == "video" for feature in features.values())
    if has_videos and not isinstance(info.get("video_path"), str):
        raise DataError(f"{path}: video_path {_shown(info.get('video_path'))} is not a path template, and the "
                        "dataset has video features")
    if "chunks_size" in info and not _whole(info["chunks_size"]):
        raise DataError(f"{path}: chunks_size {_shown(info['chunks_size'])} is not a whole number above 0")
    if "total_episodes" in info and _whole(info["total_episodes"]) is None:
        raise DataError(f"{path}: total_episodes {_shown(info['total_episodes'])} is not a whole number")
    return info


def _cameras(info: dict, camera, where: Path) -> list[str]:
    """The camera keys to read, the main one first: those named, every one (`all`), or the first."""
    images = [key for key, feature in info["features"].items() if feature["dtype"] in CAMERA_DTYPES]
    if not images:
        raise DataError(f"{where}: the dataset has no video or image feature")
    if camera is None or camera == "":
        return images[:1]
    if isinstance(camera, str):
        chosen = [name.strip() for name in camera.split(",") if name.strip()]
    elif isinstance(camera, (list, tuple)) and all(isinstance(name, str) for name in camera):
        chosen = list(camera)
    else:
        raise ConfigError(f"camera must be a feature key, several comma-separated, or {ALL_CAMERAS!r}; "
                          f"got {_shown(camera)}")
    if chosen == [ALL_CAMERAS]:
        return images
    for name in chosen:
        if name not in images:
            raise ConfigError(f"no camera {name!r} in the dataset {where}; its cameras: {', '.join(images)} "
                              f"(or {ALL_CAMERAS})")
    if len(set(chosen)) != len(chosen):
        raise ConfigError(f"camera {_shown(camera)} names a camera twice")
    return chosen


def _filled(root: Path, info: dict, key: str, index: int, **fields) -> Path:
    """The file that info.json's template `key` names for one episode, checked to lie inside the dataset."""
    where = root / INFO_FILE
    template = info[key]
    try:
        parts = list(string.Formatter().parse(template))
    except ValueError as error:
        raise DataError(f"{where}: {key} {_shown(template)} is not a path template ({_reason(error)})") from None
    for _, name, spec, conversion in parts:
        if name is not None and (name not in fields or conversion or not FORMAT_SPEC.fullmatch(spec or "")):
            raise DataError(f"{where}: {key} {_shown(template)} has the field {{{name}}}; LeRobot's "
                            f"{info['codebase_version']} templates use {', '.join('{' + f + '}' for f in fields)}")
    try:
        path = root / template.format(**fields)
    except (ValueError, TypeError) as error:
        raise DataError(f"{where}: {key} {_shown(template)} cannot be filled for episode {index} ({_reason(error)})") from None
    return _inside(root, path, f"{where} {key}, episode {index}", template)


@dataclass(frozen=True)
class _Episode:
    """One episode as its metadata describes it, checked: where its rows are and each chosen video camera's file."""

    index: int
    length: int | None
    data: Path
    videos: dict[str, tuple[Path, float]]  # video camera key -> (its file, the episode's start time in it)


def _listed(root: Path, info: dict) -> list[tuple[str, dict]]:
    """Each episode's raw metadata, with the file (and row) it came from for messages."""
    if info["codebase_version"] == "v2.1":
        path = _inside(root, root / "meta" / "episodes.jsonl", "the LeRobot v2.1 layout")
        try:
            lines = [line for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]
            entries = [json.loads(line) for line in lines]
        except (OSError, ValueError, RecursionError) as error:  # ValueError: bad UTF-8, bad JSON, a huge int
            raise DataError(f"{path}: not readable JSON lines ({_reason(error)})") from None
        for number, entry in enumerate(entries, 1):
            if not isinstance(entry, dict):
                raise DataError(f"{path}: line {number} is {_shown(entry)}, not an object")
        return [(f"{path} line {number}", entry) for number, entry in enumerate(entries, 1)]
    folder = root / "meta" / "episodes"
    files = sorted(folder.glob("*/*.parquet"))
    if not files:
        raise DataError(f"{folder}: holds no episode parquet files")
    listed = []
    for path in files:
        table = _read_table(_inside(root, path, "the LeRobot v3.0 layout"))
        if "episode_index" not in table:
            raise DataError(f"{path}: has no episode_index column")
        listed += [(f"{path} row {row}", {key: values[row] for key, values in table.items()})
                   for row in range(len(table["episode_index"]))]
    return listed


def _episodes(root: Path, info: dict, cameras: list[str], chosen: set[int] | None) -> list[_Episode]:
    """The chosen episodes (None: all), in index order, with their files found and checked.

    Every episode's metadata is checked, but only the chosen ones' files must be
    there: LeRobot downloads just the files of the episodes asked for.
    """
    listed = {}
    for where, entry in _listed(root, info):
        index = _whole(entry.get("episode_index"))
        if index is None:
            raise DataError(f"{where}: episode_index {_shown(entry.get('episode_index'))} is not a whole number")
        if index in listed:
            raise DataError(f"{where}: episode {index} is listed twice (also at {listed[index][0]})")
        length = entry.get("length")
        if length is not None and not _whole(length):
            raise DataError(f"{where}: episode {index} has length {_shown(length)}, not a whole number above 0")
        listed[index] = where, entry
    total = info.get("total_episodes")
    if total is not None and int(total) != len(listed):
        raise DataError(f"{root / INFO_FILE}: total_episodes is {total} but the episode metadata lists "
                        f"{len(listed)}; the dataset is incomplete")
    if chosen is not None:
        missing = sorted(chosen - set(listed))
        if missing:
            raise ConfigError(f"no episode {missing[0]} in {root}")
    videos = [key for key in cameras if info["features"][key]["dtype"] == "video"]
    return [_located(root, info, videos, index, *listed[index]) for index in sorted(listed)
            if chosen is None or index in chosen]


def _located(root: Path, info: dict, videos: list[str], index: int, where: str, entry: dict) -> _Episode:
    """One episode's data file and video files, from info.json's templates and (v3.0) its metadata row."""

    def number(column: str, convert=_whole):
        if column not in entry:
            raise DataError(f"{where}: episode {index} has no {column} (a v3.0 episode's files are found by it)")
        value = convert(entry[column])
        if value is None or value < 0:
            kind = "a whole number" if convert is _whole else "a number >= 0"
            raise DataError(f"{where}: episode {index} has {column} {_shown(entry[column])}, not {kind}")
        return value

    if info["codebase_version"] == "v2.1":
        chunk = index // _whole(info.get("chunks_size", 1000))
        data = _filled(root, info, "data_path", index, episode_chunk=chunk, episode_index=index)
        files = {key: (_filled(root, info, "video_path", index, episode_chunk=chunk, video_key=key,
                               episode_index=index), 0.0) for key in videos}
    else:
        data = _filled(root, info, "data_path", index, chunk_index=number("data/chunk_index"),
                       file_index=number("data/file_index"))
        files = {key: (_filled(root, info, "video_path", index, video_key=key,
                               chunk_index=number(f"videos/{key}/chunk_index"),
                               file_index=number(f"videos/{key}/file_index")),
                       number(f"videos/{key}/from_timestamp", _finite)) for key in videos}
    length = entry.get("length")
    return _Episode(index, None if length is None else _whole(length), data, files)


def episode_files(root: Path) -> tuple[dict, list[tuple[int, Path, dict[str, Path]]]]:
    """info.json, and each episode's data file and video files (of every video feature), found and checked as the
    reader finds them: for a copy of the dataset that rewrites some files and copies the rest."""
    info = _info(root)
    cameras = [key for key, feature in info["features"].items() if feature["dtype"] in CAMERA_DTYPES]
    return info, [(episode.index, episode.data, {key: path for key, (path, _) in episode.videos.items()})
                  for episode in _episodes(root, info, cameras, None)]


def _tasks(root: Path, info: dict) -> dict[int, str]:
    """Task index -> task text; a missing or broken tasks file only leaves the demos' task names empty."""
    name = "tasks.jsonl" if info["codebase_version"] == "v2.1" else "tasks.parquet"
    path = root / "meta" / name
    if not path.exists():
        return {}
    _inside(root, path, "the LeRobot layout")
    try:
        if info["codebase_version"] == "v2.1":
            lines = path.read_text(encoding="utf-8").splitlines()
            return {entry["task_index"]: str(entry["task"]) for entry in map(json.loads, filter(str.strip, lines))}
        table = _read_table(path)
        names = table.get("task") or table.get("__index_level_0__") or []
        return {index: str(name) for index, name in zip(table["task_index"], names)}
    except (OSError, KeyError, ValueError, TypeError, RecursionError, DataError):
        return {}


def _episode_rows(episode: _Episode, info: dict, cameras: list[str], cache: dict) -> dict[str, list]:
    """The episode's rows in frame order, with the columns the reader uses checked."""
    path, index = episode.data, episode.index
    if path not in cache:
        cache.clear()  # one data file in memory at a time: episodes are read in order
        table = _read_table(path)
        groups = {}  # episode index -> its rows, found in one pass over a file of many episodes
        for row, value in enumerate(table.get("episode_index", [])):
            groups.setdefault(_whole(value), []).append(row)
        cache[path] = table, groups
    table, groups = cache[path]
    needed = ["episode_index", "frame_index"]
    needed += ["timestamp"] if episode.videos else []
    needed += [key for key in cameras if info["features"][key]["dtype"] == "image"]
    for column in needed:
        if column not in table:
            raise DataError(f"{path}: has no {column} column (episode {index} needs it)")
    rows = groups.get(index, [])
    if not rows:
        raise DataError(f"{path}: holds no rows of episode {index}")
    if episode.length is not None and len(rows) != episode.length:
        raise DataError(f"{path}: holds {len(rows)} row{'s' if len(rows) != 1 else ''} of episode {index}, its metadata "
                        f"says length {episode.length}")
    frame_index = [_whole(table["frame_index"][row]) for row in rows]
    for row, value in zip(rows, frame_index):
        if value is None:
            raise DataError(f"{path}: episode {index} has frame_index {_shown(table['frame_index'][row])}, "
                            "not a whole number")
    if len(set(frame_index)) != len(frame_index):
        raise DataError(f"{path}: episode {index} has two rows with one frame_index")
    rows = [row for _, row in sorted(zip(frame_index, rows))]
    chosen = {key: [values[row] for row in rows] for key, values in table.items()}
    if episode.videos:
        times = [_finite(value) for value in chosen["timestamp"]]
        for number, (time, value) in enumerate(zip(times, chosen["timestamp"])):
            if time is None:
                raise DataError(f"{path}: episode {index} frame {number} has timestamp {_shown(value)}, not a number")
        if any(later <= earlier for earlier, later in zip(times, times[1:])):
            raise DataError(f"{path}: episode {index}'s timestamps do not increase with frame_index")
        chosen["timestamp"] = times
    return chosen


def _video_frames(episode: _Episode, key: str, timestamps: list[float], fps: float,
                  image_size: int | None) -> np.ndarray:
    path, offset = episode.videos[key]
    wanted = offset + np.asarray(timestamps, dtype=np.float64)
    video = read_video(path, start=max(0.0, wanted[0] - 0.5 / fps), end=wanted[-1] + 0.5 / fps, image_size=image_size)
    nearest = np.abs(video.times[None, :] - wanted[:, None]).argmin(axis=1)
    worst = np.abs(video.times[nearest] - wanted).max()
    if worst > 0.5 / fps:
        raise DataError(f"{path}: episode {episode.index} has no video frame within half a frame of {worst:.3f} s off; "
                        "the video is shorter than its metadata says")
    return video.frames[nearest]


def _image_frames(values: list, key: str, path: Path, index: int, image_size: int | None) -> np.ndarray:
    from PIL import Image

    frames, size = FrameCollector(image_size), None
    for number, value in enumerate(values):
        data = value.get("bytes") if isinstance(value, dict) else value
        try:
            with Image.open(io.BytesIO(data)) as image:
                image.load()
                frame = to_rgb(image)
        except Exception:  # noqa: BLE001 - any undecodable image, or a value that is not bytes
            raise DataError(f"{path}: episode {index}: {key} of frame {number} is not a decodable image") from None
        size = size or frame.shape
        if frame.shape != size:
            raise DataError(f"{path}: episode {index}: {key} of frame {number} is {frame.shape[1]}x{frame.shape[0]}, "
                            f"frame 0 {size[1]}x{size[0]}; one camera has one frame size")
        frames.add(frame)
    return frames.stack()


def _label_column(values: list, column: str, positive: bool, path: Path, index: int) -> np.ndarray:
    """Per-frame labels from a column of bools or numbers (a one-element list each, too); `positive`: value > 0."""
    labels = []
    for number, value in enumerate(values):
        item = value[0] if isinstance(value, (list, tuple)) and len(value) == 1 else value
        if isinstance(item, (bool, np.bool_)):
            labels.append(bool(item))
        elif _finite(item) is not None:
            labels.append(item > 0 if positive else item != 0)
        else:
            raise DataError(f"{path}: episode {index} frame {number} has {column} {_shown(value)}, "
                            "not a number or bool")
    return np.asarray(labels, dtype=bool)


def _labels(rows: dict, labels: str, path: Path, index: int) -> np.ndarray | None:
    if labels == "none":
        return None
    if labels == "auto":
        if SUCCESS_COLUMN in rows:
            return _label_column(rows[SUCCESS_COLUMN], SUCCESS_COLUMN, False, path, index)
        if REWARD_COLUMN in rows:
            return _label_column(rows[REWARD_COLUMN], REWARD_COLUMN, True, path, index)
        return None
    if labels not in rows:
        raise ConfigError(f"no column {labels!r} in {path} to read labels from; columns: {', '.join(rows)}")
    return _label_column(rows[labels], labels, True, path, index)


def _labelled(data: Path, labels: str, columns: dict) -> bool | None:
    """Whether `_labels` finds labels in the episodes of the data file `data`, from its columns alone (its parquet
    schema, cached in `columns`; no row is read); None when the schema cannot be read, for decoding to name why."""
    if labels != "auto":
        return labels != "none"  # a column named: its labels, or an error that names it
    if data not in columns:
        try:
            columns[data] = set(_parquet().read_schema(data).names)
        except Exception:  # noqa: BLE001 - pyarrow raises several kinds for a broken file
            columns[data] = None
    return None if columns[data] is None else bool({SUCCESS_COLUMN, REWARD_COLUMN} & columns[data])


# Detected first (priority 10): meta/info.json is its own, and a dataset folder also holds mp4 videos.
@register_format("lerobot", detect=holds_lerobot, write=write_lerobot, reads_every_camera=True, priority=10,
                 description="LeRobotDataset v2.1 / v3.0: meta/info.json, parquet data, mp4 videos or image features",
                 option_help={"camera": "camera feature key(s), comma-separated, or all (default: the first; all for a "
                                        "model that reads every camera)",
                              "episodes": "comma-separated episode indices (default: all)",
                              "labels": "auto (next.success, else next.reward > 0), none, or a column"})
def find_lerobot(path: Path, camera: str | None = None, episodes: str | None = None,
                 labels: str = "auto") -> list[DemoEntry]:
    """Every episode (or those chosen) as a demo, at the dataset's own fps (meta/info.json)."""
    info = _info(path)
    cameras = _cameras(info, camera, path)
    fps = float(info["fps"])
    listed = _episodes(path, info, cameras, episode_indices(episodes))
    tasks, cache, columns = _tasks(path, info), {}, {}

    def load(episode: _Episode, image_size: int | None) -> Demo:
        rows = _episode_rows(episode, info, cameras, cache)
        views = {key: _video_frames(episode, key, rows["timestamp"], fps, image_size) if key in episode.videos
                 else _image_frames(rows[key], key, episode.data, episode.index, image_size) for key in cameras}
        task_index = _whole(rows.get("task_index", [None])[0])
        task = tasks.get(task_index, "") if task_index is not None else ""
        main = cameras[0]
        return Demo(views.pop(main), _labels(rows, labels, episode.data, episode.index), fps=fps,
                    task=task, name=f"episode_{episode.index:06d}",
                    source=f"{path} episode {episode.index}", camera=main, views=views,
                    metadata={"format": f"lerobot {info['codebase_version']}", "episode_index": episode.index,
                              "cameras": list(cameras)})

    return [DemoEntry(f"episode_{episode.index:06d}", f"{path} episode {episode.index}",
                      lambda size, episode=episode: load(episode, size), frames=episode.length,
                      labelled=_labelled(episode.data, labels, columns))
            for episode in listed]
