"""Video files (PyAV): decoding to upright RGB frames with their timestamps, resampling by time, seeking, encoding.

H.264, MPEG-4, VP8/VP9 and AV1 (PyAV's wheels bundle libdav1d) decode without a
system FFmpeg; a codec the installed FFmpeg cannot decode gets an error that says so.
Formats that store videos (the plain video layout, MIME, LeRobot) read through here.

Two things a player does that a plain decode does not are done here too. A
phone's portrait clip is stored sideways with a display matrix that says how to
turn it; frames come back turned as a player shows them (quarter turns and
mirrors; other angles are refused). And a resampled video remembers which decoded
frame each of its frames is, so labels given per source frame or per second can
be carried over to the frames kept (`source_index`, `frame_at_time`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np

from tasksuccess.demos.lazy import FrameCollector
from tasksuccess.core.errors import ConfigError, DataError

VIDEO_SUFFIXES = (".mp4", ".avi", ".mkv", ".mov", ".webm")
WRITE_CLOCK = Fraction(1, 90000)  # s: the tick of written timestamps (MPEG's clock), far finer than any frame rate
CLOCK_TOLERANCE_S = 1e-6  # the least slack given to a timestamp; a coarse stream clock gives more (its tick)
STEADY_SHARE = 0.01  # frame intervals that differ by more than this share of the typical one: a variable rate


def _av():
    try:
        import av
    except ImportError:  # pragma: no cover - av is a dependency
        raise DataError("reading videos needs PyAV: pip install av") from None
    return av


def is_video_file(path: Path) -> bool:
    return path.is_file() and path.suffix.lower() in VIDEO_SUFFIXES


def checked_fps(fps) -> float | None:
    """`fps` as a float (None stays None: the video's own rate); nan, inf, zero, negatives and text are refused."""
    if fps is None:
        return None
    if isinstance(fps, bool) or not isinstance(fps, (int, float, np.integer, np.floating)) or not 0 < fps < np.inf:
        raise ConfigError(f"fps must be a positive finite number, got {fps!r}")
    return float(fps)


@dataclass
class Video:
    frames: np.ndarray  # uint8 T x H x W x 3, upright (the display matrix applied)
    times: np.ndarray  # float64 T, seconds from the stream's start (after resampling: the ticks)
    fps: float
    source_times: np.ndarray | None = None  # every decoded frame's time, before any resampling (default: times)
    source_index: np.ndarray | None = None  # int T: which decoded frame each frame is (default: 0 .. T-1)
    clock_tick: float = CLOCK_TOLERANCE_S  # how far a timestamp may be rounded (WebM: 1 ms); see _clock_tick

    def __post_init__(self) -> None:
        if self.source_times is None:
            self.source_times = self.times
        if self.source_index is None:
            self.source_index = np.arange(len(self.times))

    @property
    def source_intervals(self) -> np.ndarray:
        return np.diff(self.source_times)

    @property
    def frame_period(self) -> float:
        """The typical time between decoded frames (the median, so a few late frames do not move it)."""
        intervals = self.source_intervals
        return float(np.median(intervals)) if intervals.size else 1.0 / self.fps

    @property
    def variable_frame_rate(self) -> bool:
        """Whether decoded frames are spaced unevenly by more than the stream clock's rounding."""
        intervals = self.source_intervals
        if intervals.size < 2:
            return False
        spread = float(intervals.max() - intervals.min())
        return spread > max(2 * self.clock_tick, STEADY_SHARE * self.frame_period)

    def timing_metadata(self) -> dict:
        """What a person needs to see about the source clock: whether frames are evenly spaced, and how far apart."""
        intervals = self.source_intervals
        return {"variable_frame_rate": self.variable_frame_rate,
                "frame_interval_s": [round(float(intervals.min()), 6), round(float(intervals.max()), 6)]
                if intervals.size else None}

    def success_from(self, first: int, where: str) -> np.ndarray:
        """Each kept frame's label when success starts at decoded frame `first`: the frames showing it or later.

        Resampling may keep no frame from `first` on (a success in the last moments
        of the clip, read at a low fps); that is refused rather than read as a demo
        that never succeeds.
        """
        labels = self.source_index >= first
        if not labels.any():
            raise DataError(f"{where}: success starts at frame {first} ({self.source_times[first]:.3f} s), after the "
                            f"last frame kept at {self.fps:g} fps ({self.times[-1]:.3f} s); read it at a higher fps")
        return labels

    def frame_at_time(self, seconds: float) -> int | None:
        """The decoded frame whose display interval holds `seconds`; None when it is after the last frame.

        Each frame is given half a frame period either side of its timestamp (the first
        frame whose timestamp is at or after `seconds` less half a period), because
        containers round timestamps (WebM to the millisecond): 1.3333 s at 15 fps is
        frame 20 even where the file says frame 20 is at 1.333 s.
        """
        index = int(np.searchsorted(self.source_times, seconds - self.frame_period / 2))
        return index if index < len(self.source_times) else None


def read_video(path: str | Path, fps: float | None = None, start: float = 0.0, end: float | None = None,
               image_size: int | None = None) -> Video:
    """Decode the first video stream of `path` to upright RGB frames between `start` and `end` seconds.

    With `fps`, frames are resampled to that rate by time (the last frame shown at
    each tick). Seeking jumps to the keyframe before `start`, then decodes forward.
    With `image_size`, frames are resized to it as they decode (after turning them upright).
    """
    av = _av()
    path = Path(path)
    fps = checked_fps(fps)
    if not path.is_file():
        raise DataError(f"{path}: no such video file")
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
        if not _has_codec(av, context.name, "r"):
            raise DataError(f"{path}: the installed FFmpeg has no decoder for {codec} video; install one with it "
                            "(e.g. libdav1d for AV1) or re-encode the video as H.264")
        time_base = float(stream.time_base) if stream.time_base else None
        origin = float(stream.start_time * stream.time_base) if stream.start_time is not None and time_base else 0.0
        if not math.isfinite(start) or start < 0:
            raise DataError(f"{path}: cannot start reading at {start!r} s; a start is a time in the video")
        duration = container.duration / 1e6 if container.duration else None  # AV_TIME_BASE: microseconds
        if duration is not None and start > duration + 1.0:
            raise DataError(f"{path}: cannot start reading at {start:g} s; the video lasts {duration:g} s")
        if start > 0 and time_base:
            try:
                container.seek(int((origin + start) / time_base), stream=stream, backward=True, any_frame=False)
            except (OverflowError, av.error.FFmpegError) as error:
                raise DataError(f"{path}: cannot seek to {start:g} s ({_reason(error)})") from None
        frames, times, turn = FrameCollector(image_size), [], None
        try:
            for frame in container.decode(stream):
                moment = (float(frame.time) if frame.time is not None else len(times) / float(stream.average_rate or 30))
                moment -= origin
                if moment < start - 1e-6:
                    continue
                if end is not None and moment >= end - 1e-6:
                    break
                if times and moment <= times[-1]:
                    raise DataError(f"{path}: frame {len(times)} is at {moment:.6g} s, not after the frame before it "
                                    f"({times[-1]:.6g} s); the file's timestamps are broken, re-encode it")
                turn = _turn_upright(av, frame, stream, path) if turn is None else turn
                frames.add(turn(frame.to_ndarray(format="rgb24")))
                times.append(moment)
        except (av.error.FFmpegError, OSError) as error:
            raise DataError(f"{path}: decoding failed after {len(frames)} frames ({_reason(error)}); the file may be "
                            "truncated or corrupt") from None
        native = float(stream.average_rate) if stream.average_rate else None
    if not frames:
        raise DataError(f"{path}: no frames decoded" + (f" between {start:g} s and {end:g} s" if start or end else ""))
    video = Video(frames.stack(), np.asarray(times, dtype=np.float64), native or _rate_of(times),
                  clock_tick=_clock_tick(time_base, times))
    return resample(video, fps) if fps is not None else video


def _clock_tick(time_base: float | None, times: list[float]) -> float:
    """How far a timestamp may sit from its frame's true time: one tick of a clock finer than the frames
    (WebM's millisecond), else next to nothing (a clock that counts frames, as AVI's does, is exact)."""
    period = float(np.median(np.diff(times))) if len(times) > 1 else None
    if time_base and period and time_base < period / 2:
        return max(time_base, CLOCK_TOLERANCE_S)
    return CLOCK_TOLERANCE_S


def _turn_upright(av, frame, stream, path: Path):
    """A function that turns a decoded image as the stream's display matrix says a player shows it.

    FFmpeg's display matrix rotates the picture counter-clockwise by an angle and may
    mirror it; a mirrored matrix is the picture flipped upside down, then rotated by
    the matrix's angle. Only quarter turns are done (np.rot90); other angles are refused.
    """
    matrix = _display_matrix(av, frame)
    if matrix is None:
        rotate = stream.metadata.get("rotate")  # older FFmpeg: a clockwise angle in the stream's tags
        try:
            angle, mirrored = -float(rotate), False
        except (TypeError, ValueError):
            return lambda image: image
    else:
        a, b, c, d = matrix
        if np.hypot(a, c) == 0 or np.hypot(b, d) == 0:
            raise DataError(f"{path}: the video's display matrix is degenerate {matrix}; re-encode it upright")
        angle = -np.degrees(np.arctan2(b / np.hypot(b, d), a / np.hypot(a, c)))
        mirrored = a * d - b * c < 0
    turns = round(angle / 90)
    if abs(angle - 90 * turns) > 0.5:
        raise DataError(f"{path}: the video's display matrix turns it by {angle:g} degrees; only quarter turns are "
                        "supported, re-encode it upright")
    turns %= 4
    if turns == 0 and not mirrored:
        return lambda image: image
    return lambda image: np.rot90(image[::-1] if mirrored else image, turns)


def _display_matrix(av, frame) -> tuple[float, float, float, float] | None:
    """The rotation-and-mirror part (a, b, c, d) of the frame's DISPLAYMATRIX side data, or None."""
    kind = getattr(getattr(getattr(av, "sidedata", None), "sidedata", None), "Type", None)
    kind = getattr(kind, "DISPLAYMATRIX", None)
    side_data = getattr(frame, "side_data", None)
    data = side_data.get(kind) if kind is not None and side_data is not None else None
    if data is None:
        return None
    values = np.frombuffer(bytes(data)[:36], dtype=np.int32)
    if values.size < 9:
        return None
    a, b, c, d = (float(values[i]) / 65536 for i in (0, 1, 3, 4))  # 16.16 fixed point
    return a, b, c, d


def video_frame_count(path: str | Path, fps: float | None = None) -> int | None:
    """How many frames `read_video(path, fps)` will give, from the container's header (None when it does not say)."""
    av = _av()
    fps = checked_fps(fps)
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


def _has_codec(av, codec: str, mode: str) -> bool:
    """Whether the installed FFmpeg can decode ("r") or encode ("w") `codec`."""
    try:
        av.codec.Codec(codec, mode)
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
    """The frame on screen at each tick of `fps` from the first frame's time: frames are dropped or repeated.

    A frame counts as on screen from its timestamp less one tick of the stream's
    clock, so timestamps rounded down by the container still hit their tick.
    """
    fps = checked_fps(fps)
    first, last = video.times[0], video.times[-1]
    ticks = first + np.arange(int(np.floor((last - first) * fps + 1e-6)) + 1) / fps
    chosen = np.clip(np.searchsorted(video.times, ticks + video.clock_tick, side="right") - 1, 0, len(video.times) - 1)
    return Video(video.frames[chosen], ticks - first, fps, source_times=video.source_times,
                 source_index=video.source_index[chosen], clock_tick=video.clock_tick)


def write_video(path: str | Path, frames: np.ndarray, fps: float, codec: str = "libx264", crf: int = 18,
                container_format: str | None = None, metadata: dict[str, str] | None = None,
                times: np.ndarray | None = None) -> Path:
    """Encode uint8 T x H x W x 3 frames (even width and height: they are stored as yuv420p) as a video file.

    `container_format` (e.g. "mp4") is for a path whose name does not say it (a temporary name);
    `metadata` tags the container, so a file can later be told apart as one the project wrote.
    `times` (seconds, increasing) are the frames' timestamps, so a variable-rate source plays as it was
    recorded (to WRITE_CLOCK's tick, from the first frame's time); without them frame i is at i / fps.
    """
    av = _av()
    path = Path(path)
    frames = np.asarray(frames)
    if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8 or not frames.shape[0]:
        raise DataError(f"{path}: frames to write must be uint8 T x H x W x 3 with T >= 1, got {frames.dtype} "
                        f"{frames.shape}")
    height, width = int(frames.shape[1]), int(frames.shape[2])
    if height % 2 or width % 2 or not height or not width:
        raise DataError(f"{path}: frames are {width}x{height}; video frames need an even width and height "
                        "(crop or pad them by a pixel)")
    fps = checked_fps(fps)
    ticks = None if times is None else _ticks(path, times, len(frames))
    if not _has_codec(av, codec, "w"):
        raise ConfigError(f"{path}: the installed FFmpeg has no encoder {codec!r}")
    with av.open(str(path), mode="w", format=container_format) as container:
        container.metadata.update(metadata or {})
        stream = container.add_stream(codec, rate=Fraction(fps).limit_denominator(1000))
        stream.width, stream.height = width, height
        stream.pix_fmt = "yuv420p"
        if ticks is not None:
            stream.time_base = stream.codec_context.time_base = WRITE_CLOCK
        if codec in ("libx264", "libsvtav1"):
            stream.options = {"crf": str(crf)}
        for index, image in enumerate(frames):
            frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(image), format="rgb24")
            if ticks is not None:
                frame.pts, frame.time_base = int(ticks[index]), WRITE_CLOCK
            for packet in stream.encode(frame):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)
    return path


def _ticks(path: Path, times, count: int) -> np.ndarray:
    """Each frame's timestamp in WRITE_CLOCK ticks from the first frame's, refused unless they increase."""
    times = np.asarray(times, dtype=np.float64)
    ticks = np.round((times - times[0]) / float(WRITE_CLOCK)) if times.shape == (count,) else None
    if ticks is None or not np.isfinite(ticks).all() or (np.diff(ticks) <= 0).any():
        raise DataError(f"{path}: frame times must be {count} finite seconds, each at least one tick "
                        f"({WRITE_CLOCK} s) after the one before")
    return ticks
