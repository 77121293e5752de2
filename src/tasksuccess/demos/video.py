"""Videos (PyAV): decoding, resampling to a frame rate, seeking by timestamp, and the plain video layout.

The plain video layout is a folder of `<demo>.mp4` (or .avi, .mkv, .mov, .webm)
files with, optionally, `labels.csv` (columns `demo` and `first_success_s` or
`first_success_frame`; an empty cell: the demo never succeeds) or a per-frame
`<demo>.csv` (columns `frame,success`) beside each video. Without labels the
demos are unlabelled (target data, or frames to predict). A single video file
is one demo. Frame times are the decoded frames' timestamps, so variable frame
rates and `fps=` resampling both follow the clock, not the frame count.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tasksuccess.demos.demo import Demo
from tasksuccess.demos.formats import register_format
from tasksuccess.errors import DataError

VIDEO_SUFFIXES = (".mp4", ".avi", ".mkv", ".mov", ".webm")
LABELS_FILE = "labels.csv"


def _av():
    try:
        import av
    except ImportError:  # pragma: no cover - av is a dependency
        raise DataError("reading videos needs PyAV: pip install av") from None
    return av


def is_video_file(path: Path) -> bool:
    return path.is_file() and path.suffix.lower() in VIDEO_SUFFIXES


@dataclass
class Video:
    frames: np.ndarray  # uint8 T x H x W x 3
    times: np.ndarray  # float64 T, seconds from the stream's start
    fps: float


def read_video(path: str | Path, fps: float | None = None, start: float = 0.0, end: float | None = None) -> Video:
    """Decode the first video stream of `path` to RGB frames between `start` and `end` seconds.

    With `fps`, frames are resampled to that rate by time (the last frame shown at
    each tick). Seeking jumps to the keyframe before `start`, then decodes forward.
    """
    av = _av()
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: no such video file")
    if fps is not None and not (isinstance(fps, (int, float)) and not isinstance(fps, bool) and 0 < fps < np.inf):
        raise DataError(f"fps must be a positive number, got {fps!r}")
    try:
        container = av.open(str(path))
    except (av.error.FFmpegError, OSError) as error:
        raise DataError(f"{path}: not a readable video ({_reason(error)})") from None
    with container:
        if not container.streams.video:
            raise DataError(f"{path}: holds no video stream")
        stream = container.streams.video[0]
        context = stream.codec_context
        codec = getattr(getattr(context, "codec", None), "canonical_name", None) or context.name
        if not _can_decode(av, context.name):
            raise DataError(f"{path}: the installed FFmpeg has no decoder for {codec} video; install one with it "
                            "(e.g. libdav1d for AV1) or re-encode the video as H.264")
        time_base = float(stream.time_base) if stream.time_base else None
        origin = float(stream.start_time * stream.time_base) if stream.start_time is not None and time_base else 0.0
        if start > 0 and time_base:
            container.seek(int((origin + start) / time_base), stream=stream, backward=True, any_frame=False)
        frames, times = [], []
        try:
            for frame in container.decode(stream):
                moment = (float(frame.time) if frame.time is not None else len(times) / float(stream.average_rate or 30))
                moment -= origin
                if moment < start - 1e-6:
                    continue
                if end is not None and moment >= end - 1e-6:
                    break
                frames.append(frame.to_ndarray(format="rgb24"))
                times.append(moment)
        except (av.error.FFmpegError, OSError) as error:
            raise DataError(f"{path}: decoding failed after {len(frames)} frames ({_reason(error)}); the file may be "
                            "truncated or corrupt") from None
        native = float(stream.average_rate) if stream.average_rate else None
    if not frames:
        raise DataError(f"{path}: no frames decoded" + (f" between {start:g} s and {end:g} s" if start or end else ""))
    video = Video(np.stack(frames), np.asarray(times, dtype=np.float64), native or _rate_of(times))
    return resample(video, fps) if fps is not None else video


def _can_decode(av, codec: str) -> bool:
    try:
        av.codec.Codec(codec, "r")
        return True
    except Exception:  # noqa: BLE001 - PyAV raises several kinds for an unknown codec
        return False


def _reason(error: Exception) -> str:
    return str(getattr(error, "strerror", None) or error).splitlines()[0] or type(error).__name__


def _rate_of(times: list[float]) -> float:
    if len(times) < 2 or times[-1] <= times[0]:
        return 30.0
    return (len(times) - 1) / (times[-1] - times[0])


def resample(video: Video, fps: float) -> Video:
    """The frame on screen at each tick of `fps` from the first frame's time: frames are dropped or repeated."""
    first, last = video.times[0], video.times[-1]
    ticks = first + np.arange(int(np.floor((last - first) * fps + 1e-6)) + 1) / fps
    chosen = np.clip(np.searchsorted(video.times, ticks + 1e-6, side="right") - 1, 0, len(video.times) - 1)
    return Video(video.frames[chosen], ticks - first, float(fps))


def write_video(path: str | Path, frames: np.ndarray, fps: float, codec: str = "libx264", crf: int = 18) -> Path:
    """Encode uint8 T x H x W x 3 frames (even width and height for H.264) as a video file."""
    av = _av()
    path = Path(path)
    frames = np.asarray(frames)
    from fractions import Fraction

    with av.open(str(path), mode="w") as container:
        stream = container.add_stream(codec, rate=Fraction(fps).limit_denominator(1000))
        stream.width, stream.height = int(frames.shape[2]), int(frames.shape[1])
        stream.pix_fmt = "yuv420p"
        if codec in ("libx264", "libsvtav1"):
            stream.options = {"crf": str(crf)}
        for image in frames:
            for packet in stream.encode(av.VideoFrame.from_ndarray(np.ascontiguousarray(image), format="rgb24")):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)
    return path


# ---- the plain video layout ------------------------------------------------------------------------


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


def _read_one(path: Path, fps: float | None, labels: dict | None) -> Demo:
    video = read_video(path, fps=fps)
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
def read_video_demos(path: Path, fps: float | None = None) -> list[Demo]:
    """Every video at `path` (a folder of videos, or one video file) as a demo, resampled to `fps` when given."""
    folder = path.parent if path.is_file() else path
    labels = _labels_table(folder)
    videos = [path] if path.is_file() else _videos_in(path)
    if labels is not None and not path.is_file():
        names = {video.stem for video in videos}
        unknown = sorted(set(labels) - {"column"} - names)
        if unknown:
            raise DataError(f"{folder / LABELS_FILE}: names demo {unknown[0]!r}, which has no video in {folder}")
    return [_read_one(video, fps, labels) for video in videos]
