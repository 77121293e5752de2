"""The plain video layout: a folder of videos, one per demo, with optional labels.

The layout is a folder of `<demo>.mp4` (or .avi, .mkv, .mov, .webm)
files with, optionally, `labels.csv` (columns `demo` and `first_success_s` or
`first_success_frame`; an empty cell: the demo never succeeds) or a per-frame
`<demo>.csv` (columns `frame,success`) beside each video. Without labels the
demos are unlabelled (target data, or frames to predict). A single video file
is one demo. Frame times are the decoded frames' timestamps, so variable frame
rates and `fps=` resampling both follow the clock, not the frame count.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from tasksuccess.demos.demo import Demo
from tasksuccess.demos.formats import register_format
from tasksuccess.demos.lazy import DemoEntry
from tasksuccess.demos.video_files import Video, is_video_file, read_video, video_frame_count
from tasksuccess.errors import DataError

LABELS_FILE = "labels.csv"


def _videos_in(folder: Path) -> list[Path]:
    from tasksuccess.demos.folder import natural_key

    return sorted((path for path in folder.iterdir() if is_video_file(path)), key=lambda path: natural_key(path.name))


def holds_videos(path: Path) -> bool:
    return is_video_file(path) or (path.is_dir() and bool(_videos_in(path)))


def _labels_table(folder: Path) -> dict[str, str] | None:
    """demo -> the first success ('' never) from labels.csv, and which column it came from."""
    path = folder / LABELS_FILE
    if not path.is_file():
        return None
    try:
        with open(path, newline="", encoding="utf-8") as file:
            rows = list(csv.DictReader(file))
            columns = rows[0].keys() if rows else []
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        raise DataError(f"{path}: cannot be read ({error})") from None
    column = next((name for name in ("first_success_s", "first_success_frame") if name in columns), None)
    if "demo" not in columns or column is None:
        raise DataError(f"{path}: needs a 'demo' column and 'first_success_s' or 'first_success_frame'")
    return {"column": column, **{row["demo"]: (row[column] or "").strip() for row in rows}}


def _first_success_labels(value: str, column: str, video: Video, where: Path) -> np.ndarray:
    labels = np.zeros(len(video.frames), dtype=bool)
    if value == "":
        return labels
    try:
        number = float(value)
    except ValueError:
        raise DataError(f"{where}: {column} must be a number or empty, got {value!r}") from None
    if not np.isfinite(number) or number < 0:
        raise DataError(f"{where}: {column} must be 0 or more, got {value!r}")
    index = int(np.searchsorted(video.times, number - 1e-6)) if column == "first_success_s" else int(number)
    labels[index:] = True
    return labels


def _per_frame_labels(path: Path, count: int) -> np.ndarray:
    try:
        with open(path, newline="", encoding="utf-8") as file:
            rows = list(csv.DictReader(file))
        if not rows or {"frame", "success"} - set(rows[0]):
            raise DataError(f"{path}: needs the columns frame,success")
        table = {int(row["frame"]): row["success"].strip().lower() in ("1", "true", "yes") for row in rows}
    except (OSError, UnicodeDecodeError, csv.Error, ValueError) as error:
        raise DataError(f"{path}: cannot be read as frame,success rows ({error})") from None
    missing = [frame for frame in range(count) if frame not in table]
    if missing:
        raise DataError(f"{path}: no label for frame {missing[0]} (the video has {count} frames)")
    return np.array([table[frame] for frame in range(count)], dtype=bool)


def _read_one(path: Path, fps: float | None, labels: dict | None, image_size: int | None) -> Demo:
    video = read_video(path, fps=fps, image_size=image_size)
    success = None
    per_frame = path.with_suffix(".csv")
    if labels is not None and path.stem in labels:
        success = _first_success_labels(labels[path.stem], labels["column"], video, path.parent / LABELS_FILE)
    elif per_frame.is_file():
        success = _per_frame_labels(per_frame, len(video.frames))
    elif labels is not None:
        raise DataError(f"{path.parent / LABELS_FILE}: has no row for demo {path.stem!r}")
    return Demo(video.frames, success, fps=video.fps, name=path.stem, source=str(path),
                metadata={"video": path.name, "frame_times_s": video.times.round(6).tolist()})


@register_format("video", detect=holds_videos,
                 description="a video file, or a folder of <demo>.mp4 with labels.csv or <demo>.csv (or no labels)")
def find_video_demos(path: Path, fps: float | None = None) -> list[DemoEntry]:
    """Every video at `path` (a folder of videos, or one video file) as a demo, resampled to `fps` when given."""
    folder = path.parent if path.is_file() else path
    labels = _labels_table(folder)
    videos = [path] if path.is_file() else _videos_in(path)
    if labels is not None and not path.is_file():
        names = {video.stem for video in videos}
        unknown = sorted(set(labels) - {"column"} - names)
        if unknown:
            raise DataError(f"{folder / LABELS_FILE}: names demo {unknown[0]!r}, which has no video in {folder}")
    return [DemoEntry(video.stem, str(video), lambda size, video=video: _read_one(video, fps, labels, size),
                      frames=video_frame_count(video, fps)) for video in videos]
