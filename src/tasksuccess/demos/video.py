"""The plain video layout: a folder of videos, one per demo, with optional labels.

The layout is a folder of `<demo>.mp4` (or .avi, .mkv, .mov, .webm) files with,
optionally, `labels.csv` (one row per demo: `demo` and either `first_success_s` or
`first_success_frame`; an empty cell: the demo never succeeds; optionally
`success_ends_s` or `success_ends_frame`, the first moment after the success; see
demos/labels_file.py) or a per-frame `<demo>.csv` (columns `frame,success`, one
row per frame of the video) beside each video. A demo without labels is
unlabelled (target data, frames to predict, or a folder labelled part-way with
`tasksuccess label`).
A single video file is one demo.

Frame times are the decoded frames' timestamps, so variable frame rates and
`fps=` resampling both follow the clock, not the frame count. Labels given by
frame number name the video's own (source) frames; after resampling, each frame
kept takes the label of the source frame it shows. A time is matched to the frame
whose display interval holds it, with half a frame period either side, because
containers round timestamps. A label that is out of the video's range, or
ambiguous, is an error rather than a guess.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tasksuccess.demos.demo import Demo
from tasksuccess.demos.formats import non_negative_number, register_format
from tasksuccess.demos.labels_file import (END_SECONDS, FRAME, LABELS_FILE, SECONDS, FirstSuccess, checked_end,
                                           csv_header, csv_rows, end_number, read_labels_table, row_cells)
from tasksuccess.demos.lazy import DemoEntry
from tasksuccess.demos.video_files import Video, checked_fps, is_video_file, read_video, video_frame_count
from tasksuccess.core.errors import DataError

TRUE_WORDS, FALSE_WORDS = ("1", "true", "yes"), ("0", "false", "no")


def _videos_in(folder: Path) -> list[Path]:
    from tasksuccess.demos.kitchen import natural_key

    return sorted((path for path in folder.iterdir() if is_video_file(path)), key=lambda path: natural_key(path.name))


def holds_videos(path: Path) -> bool:
    return is_video_file(path) or (path.is_dir() and bool(_videos_in(path)))


def _success_labels(label: FirstSuccess, video: Video, where: Path, demo: str) -> np.ndarray:
    """Every frame from the first success until its end (or the last frame), in the source video's frames or seconds."""
    if not label.value:
        return np.zeros(len(video.frames), dtype=bool)
    unit = "a frame number" if label.column == FRAME else "a number of seconds"
    number, problem = non_negative_number(label.value)
    if problem == "not a number":
        raise DataError(f"{where}: demo {demo!r}: {label.column} must be {unit} or empty, got {label.value!r}")
    if number is None:
        raise DataError(f"{where}: demo {demo!r}: {label.column} must be 0 or more, got {label.value!r}")
    count = len(video.source_times)
    if label.column == FRAME:
        if not number.is_integer():
            raise DataError(f"{where}: demo {demo!r}: {FRAME} must be a whole frame number, got {label.value!r}")
        first = int(number)
        if first >= count:
            raise DataError(f"{where}: demo {demo!r}: {FRAME} {label.value} is past the video's last frame "
                            f"(it has {count} frames, 0 to {count - 1})")
    else:
        first = video.frame_at_time(number)
        if first is None:
            raise DataError(f"{where}: demo {demo!r}: {SECONDS} {label.value} is after the video's last frame "
                            f"(at {video.source_times[-1]:.3f} s)")
    labels = video.success_from(first, f"{where}: demo {demo!r}: {label.column} {label.value}")
    if not label.end_value:
        return labels
    end = checked_end(label, first, _end_frame(label, video, where, demo), count, where, demo)
    labels &= video.source_index < end
    if not labels.any():
        times = video.source_times
        ends_at = times[end] if end < count else times[-1] + video.frame_period
        raise DataError(f"{where}: demo {demo!r}: success from frame {first} until frame {end} ({times[first]:.3f} "
                        f"to {ends_at:.3f} s) holds no frame kept at {video.fps:g} fps; read it at a higher fps")
    return labels


def _end_frame(label: FirstSuccess, video: Video, where: Path, demo: str) -> int:
    """The row's end as a source frame: a frame number, or the frame whose display interval holds its time.

    The end may be the frame count itself (right after the last frame): a time in the
    display interval a frame after the last one would have.
    """
    number = end_number(label, where, demo)
    if label.end_column != END_SECONDS:
        return int(number)
    count, last, period = len(video.source_times), video.source_times[-1], video.frame_period
    end = video.frame_at_time(number)
    if end is not None:
        return end
    if number - period / 2 <= last + period:
        return count
    raise DataError(f"{where}: line {label.line}, demo {demo!r}: {END_SECONDS} {label.end_value} is past the video's "
                    f"end (its last frame, at {last:.3f} s, is shown until {last + period:.3f} s)")


def _per_frame_labels(path: Path, video: Video) -> np.ndarray:
    """The label of each source frame from `<demo>.csv`, taken for the frames kept; every frame once, no others."""
    rows = csv_rows(path)
    header = csv_header(path, rows, "frame,success")
    if {"frame", "success"} - set(header):
        raise DataError(f"{path}: needs the columns frame,success (its header: {','.join(header)})")
    count = len(video.source_times)
    if len(rows) - 1 != count:
        raise DataError(f"{path}: {len(rows) - 1} label rows for the video's {count} frames; give one row per frame")
    labels, lines = np.zeros(count, dtype=bool), {}
    for number, row in rows[1:]:
        cells = row_cells(path, header, number, row)
        frame, success = cells["frame"], cells["success"].lower()
        if not (frame.isascii() and frame.isdigit()):
            raise DataError(f"{path}: line {number}: frame must be a whole number from 0, got {frame!r}")
        if int(frame) >= count:
            raise DataError(f"{path}: line {number}: frame {frame} is not in the video (it has {count} frames)")
        if int(frame) in lines:
            raise DataError(f"{path}: labels frame {frame} twice (lines {lines[int(frame)]} and {number})")
        if success not in TRUE_WORDS + FALSE_WORDS:
            raise DataError(f"{path}: line {number}: success must be one of {', '.join(TRUE_WORDS + FALSE_WORDS)}, "
                            f"got {cells['success']!r}")
        lines[int(frame)] = number
        labels[int(frame)] = success in TRUE_WORDS
    return labels[video.source_index]


def _has_labels(path: Path, labels: dict | None) -> bool:
    """Whether the video `path` is labelled, as `_read_one` finds its labels: a row of labels.csv (`labels`), else a
    `<demo>.csv` beside it."""
    return (labels is not None and path.stem in labels) or path.with_suffix(".csv").is_file()


def _read_one(path: Path, fps: float | None, labels: dict | None, image_size: int | None) -> Demo:
    video = read_video(path, fps=fps, image_size=image_size)
    success = None
    per_frame = path.with_suffix(".csv")
    if labels is not None and path.stem in labels:
        success = _success_labels(labels[path.stem], video, path.parent / LABELS_FILE, path.stem)
    elif per_frame.is_file():
        success = _per_frame_labels(per_frame, video)
    return Demo(video.frames, success, fps=video.fps, name=path.stem, source=str(path), times=video.times,
                metadata={"video": path.name, **video.timing_metadata()})


# Priority 40: after the layouts that also hold videos (LeRobot, MIME), before the Kitchen folder (any folder).
@register_format("video", detect=holds_videos, priority=40,
                 description="a video file, or a folder of <demo>.mp4 with labels.csv or <demo>.csv (or no labels)",
                 option_help={"fps": "resample to this frame rate (default: the video's own)"})
def find_video_demos(path: Path, fps: float | None = None) -> list[DemoEntry]:
    """Every video at `path` (a folder of videos, or one video file) as a demo, resampled to `fps` when given."""
    fps = checked_fps(fps)
    folder = path.parent if path.is_file() else path
    labels = read_labels_table(folder)
    videos = [path] if path.is_file() else _videos_in(path)
    if labels is not None and not path.is_file():
        names = {video.stem for video in videos}
        unknown = [demo for demo in labels if demo not in names]
        if unknown:
            raise DataError(f"{folder / LABELS_FILE}: names demo {unknown[0]!r}, which has no video in {folder}")
    return [DemoEntry(video.stem, str(video), lambda size, video=video: _read_one(video, fps, labels, size),
                      frames=video_frame_count(video, fps), labelled=_has_labels(video, labels)) for video in videos]
