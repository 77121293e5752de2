"""Video files (PyAV): decoding to RGB frames with their timestamps, resampling by time, seeking, encoding.

H.264, MPEG-4 and AV1 (PyAV's wheels bundle libdav1d) decode without a system
FFmpeg; a codec the installed FFmpeg cannot decode gets an error that says so.
Formats that store videos (the plain video layout, MIME, LeRobot) read through here.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tasksuccess.demos.lazy import FrameCollector
from tasksuccess.errors import DataError

VIDEO_SUFFIXES = (".mp4", ".avi", ".mkv", ".mov", ".webm")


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


def read_video(path: str | Path, fps: float | None = None, start: float = 0.0, end: float | None = None,
               image_size: int | None = None) -> Video:
    """Decode the first video stream of `path` to RGB frames between `start` and `end` seconds.

    With `fps`, frames are resampled to that rate by time (the last frame shown at
    each tick). Seeking jumps to the keyframe before `start`, then decodes forward.
    With `image_size`, frames are resized to it as they decode.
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
        frames, times = FrameCollector(image_size), []
        try:
            for frame in container.decode(stream):
                moment = (float(frame.time) if frame.time is not None else len(times) / float(stream.average_rate or 30))
                moment -= origin
                if moment < start - 1e-6:
                    continue
                if end is not None and moment >= end - 1e-6:
                    break
                frames.add(frame.to_ndarray(format="rgb24"))
                times.append(moment)
        except (av.error.FFmpegError, OSError) as error:
            raise DataError(f"{path}: decoding failed after {len(frames)} frames ({_reason(error)}); the file may be "
                            "truncated or corrupt") from None
        native = float(stream.average_rate) if stream.average_rate else None
    if not frames:
        raise DataError(f"{path}: no frames decoded" + (f" between {start:g} s and {end:g} s" if start or end else ""))
    video = Video(frames.stack(), np.asarray(times, dtype=np.float64), native or _rate_of(times))
    return resample(video, fps) if fps is not None else video


def video_frame_count(path: str | Path, fps: float | None = None) -> int | None:
    """How many frames `read_video(path, fps)` will give, from the container's header (None when it does not say)."""
    av = _av()
    try:
        with av.open(str(path)) as container:
            if not container.streams.video:
                return None
            stream = container.streams.video[0]
            duration = float(stream.duration * stream.time_base) if stream.duration and stream.time_base else None
            if fps is not None and duration is not None:
                return int(np.floor(duration * fps)) + 1
            return int(stream.frames) or None
    except (av.error.FFmpegError, OSError):
        return None  # read_video says what is wrong with the file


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
