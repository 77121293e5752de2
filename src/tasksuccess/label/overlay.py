"""Overlay videos: an episode with what the classifier said drawn on each of its frames.

A reward model is checked by watching it. Under each frame an overlay draws a
strip chart that scrolls with time: P(success) up to the frame shown (the last
WINDOW_SECONDS of it), the threshold as a line, a badge with the decision
(P(success) >= threshold) and, where the demo is labelled, a band under the chart
where the label says success with a line where success starts. Small frames are
upscaled so the text can be read. It is drawn with Pillow, not matplotlib (a few
hundred frames take a second or two), in the fixed colours below, and
`OverlayLayout` says where each mark lies, so a test or a script can find the
marks in a decoded frame.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from tasksuccess.demos.demo import Demo
from tasksuccess.demos.video_files import write_video
from tasksuccess.core.errors import ConfigError, DataError
from tasksuccess.core.safe_outputs import check_file, output_file, output_folder
from tasksuccess.core.progress import progress_bar

if TYPE_CHECKING:
    from tasksuccess.evaluation.evaluate import EvaluationReport

SUCCESS_COLOUR = (0, 200, 80)  # the badge once P(success) >= threshold
NOT_YET_COLOUR = (110, 110, 120)  # the badge before
CURVE_COLOUR = (255, 255, 255)
THRESHOLD_COLOUR = (255, 190, 0)
TRUTH_COLOUR = (40, 120, 255)  # under the frames labelled success, and the line where success starts
BACKGROUND_COLOUR = (16, 16, 20)
TEXT_COLOUR = (235, 235, 235)

MIN_FRAME_HEIGHT = 320  # px: smaller frames are upscaled to it, so the chart's text can be read beside them
MIN_WIDTH = 320  # px: the chart is never narrower (at MIN_FRAME_HEIGHT); a narrower frame is centred above it
MAX_FRAME_WIDTH, MAX_FRAME_HEIGHT = 3840, 2160  # px: a larger or long thin frame is scaled into this 4K box,
# so the canvas stays one H.264 encodes (a frame of 8 x 3000 px would otherwise ask for 120,000 px)
WINDOW_SECONDS = 10.0  # how much of the past the chart shows
PREVIEW_FRAME_HEIGHT = 200  # px: the frame in an animated preview of the experiment report
PREVIEW_FRAMES = 40  # at most, so an experiment report holding many previews stays small
VIDEO_TAG = {"comment": "tasksuccess overlay video"}  # in the container: a file --overwrite may replace

Box = tuple[int, int, int, int]  # x0, y0, x1, y1, the last column and row excluded


@dataclass(frozen=True)
class OverlayLayout:
    """Where each mark lies in an overlay frame, so tests and scripts can find them."""

    width: int
    height: int
    frame: Box  # the source frame, resized
    badge: Box  # the decision, filled with SUCCESS_COLOUR or NOT_YET_COLOUR
    plot: Box  # P(success) from 0 (bottom row) to 1 (top row) over the window's frames
    truth: Box  # TRUTH_COLOUR under each frame labelled success
    window: int  # frames the chart shows at once
    font_size: int

    def x_of(self, index: int, current: int) -> int:
        """The column of frame `index` on the chart drawn at frame `current` (the window ends at `current`)."""
        start = max(0, current - self.window + 1)
        x0, _, x1, _ = self.plot
        return x0 + round((index - start) * (x1 - 1 - x0) / (self.window - 1))

    def y_of(self, probability: float) -> int:
        _, y0, _, y1 = self.plot
        return y1 - 1 - round(float(probability) * (y1 - 1 - y0))


def overlay_layout(height: int, width: int, frames: int, fps: float, frame_height: int | None = None) -> OverlayLayout:
    """The layout for `frames` source frames of `height` x `width` at `fps`; the frame is drawn `frame_height`
    tall (default: as stored, upscaled to MIN_FRAME_HEIGHT), within MAX_FRAME_WIDTH x MAX_FRAME_HEIGHT. Every side
    is even, as H.264 needs."""
    frame_height = min(frame_height or max(height, MIN_FRAME_HEIGHT), MAX_FRAME_HEIGHT, MAX_FRAME_WIDTH * height / width)
    frame_height = _even(frame_height)
    frame_width = min(_even(width * frame_height / height), MAX_FRAME_WIDTH)
    unit = max(1.0, frame_height / MIN_FRAME_HEIGHT)  # large frames get a chart and text of the same proportions
    canvas_width = max(frame_width, _even(MIN_WIDTH * unit))
    pad, font_size = round(6 * unit), round(13 * unit)
    top = frame_height
    height = top + _even(96 * unit)
    font = _font(font_size)
    badge_width = round(max(font.getlength(word) for word in ("success", "not yet"))) + 2 * pad
    badge = (canvas_width - pad - badge_width, top + pad, canvas_width - pad, top + pad + font_size + pad)
    left = 2 * pad + round(font.getlength("label"))
    truth = (left, height - pad - round(6 * unit), canvas_width - pad, height - pad)
    plot = (left, badge[3] + pad, canvas_width - pad, truth[1] - pad)
    frame_left = (canvas_width - frame_width) // 2
    return OverlayLayout(width=canvas_width, height=height, frame=(frame_left, 0, frame_left + frame_width, top),
                         badge=badge, plot=plot, truth=truth, window=max(2, min(frames, round(WINDOW_SECONDS * fps))),
                         font_size=font_size)


def _even(pixels: float) -> int:
    return max(2, 2 * round(pixels / 2))


def _font(size: int) -> ImageFont.FreeTypeFont:
    return ImageFont.load_default(size=size)  # Pillow's own font: the same pixels on every machine


class Overlay:
    """One episode's overlay: its layout, and each frame drawn when asked for.

    `Overlay(demo.frames, probabilities, threshold, demo.success, demo.fps).frame(i)`
    is one still (H x W x 3 uint8); `frames()` all of them. The same inputs give
    the same pixels.
    """

    def __init__(self, frames: np.ndarray, probabilities, threshold: float, labels=None, fps: float = 10.0,
                 frame_height: int | None = None) -> None:
        frames = np.asarray(frames)
        if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8 or not len(frames):
            raise DataError(f"an overlay needs uint8 T x H x W x 3 frames, got {frames.dtype} {frames.shape}")
        probabilities = np.asarray(probabilities, dtype=np.float64).reshape(-1)
        if probabilities.shape != (len(frames),) or not np.isfinite(probabilities).all():
            raise DataError(f"an overlay needs one finite P(success) per frame: {probabilities.size} for "
                            f"{len(frames)} frames")
        if labels is not None and np.shape(labels) != (len(frames),):
            raise DataError(f"an overlay needs one label per frame: {np.size(labels)} for {len(frames)} frames")
        if not 0.0 <= float(threshold) <= 1.0:
            raise ConfigError(f"an overlay's threshold is a probability from 0 to 1, got {threshold!r}")
        self.source = frames
        self.probabilities = np.clip(probabilities, 0.0, 1.0)
        self.threshold = float(threshold)
        self.labels = None if labels is None else np.asarray(labels, dtype=bool)
        self.layout = overlay_layout(frames.shape[1], frames.shape[2], len(frames), fps, frame_height)
        self.font = _font(self.layout.font_size)
        self.background = self._background()

    def __len__(self) -> int:
        return len(self.source)

    def frames(self) -> np.ndarray:
        """Every frame drawn: uint8 T x H x W x 3."""
        return np.stack([self.frame(index) for index in range(len(self))])

    def frame(self, index: int) -> np.ndarray:
        """Frame `index` with the chart of the frames up to it."""
        layout = self.layout
        canvas = self.background.copy()
        x0, y0, x1, y1 = layout.frame
        resized = Image.fromarray(self.source[index]).resize((x1 - x0, y1 - y0), Image.Resampling.BILINEAR)
        canvas.paste(resized, (x0, y0))
        draw = ImageDraw.Draw(canvas)
        start = max(0, index - layout.window + 1)
        if self.labels is not None:
            self._draw_truth(draw, start, index)
        points = [(layout.x_of(i, index), layout.y_of(self.probabilities[i])) for i in range(start, index + 1)]
        line = max(1, layout.font_size // 6)
        if len(points) > 1:
            draw.line(points, fill=CURVE_COLOUR, width=line, joint="curve")
        x, y = points[-1]
        colour = self._draw_decision(draw, index)
        draw.ellipse((x - 2 * line, y - 2 * line, x + 2 * line, y + 2 * line), fill=colour, outline=CURVE_COLOUR)
        return np.asarray(canvas)

    def _draw_decision(self, draw: ImageDraw.ImageDraw, index: int) -> tuple[int, int, int]:
        """The badge (success once P(success) >= threshold, as predict decides) and the numbers; its colour."""
        layout = self.layout
        success = self.probabilities[index] >= self.threshold
        colour = SUCCESS_COLOUR if success else NOT_YET_COLOUR
        x0, y0, x1, y1 = layout.badge
        draw.rectangle((x0, y0, x1 - 1, y1 - 1), fill=colour)
        draw.text(((x0 + x1) / 2, (y0 + y1) / 2), "success" if success else "not yet", fill=TEXT_COLOUR,
                  font=self.font, anchor="mm")
        draw.text((layout.font_size // 2, (y0 + y1) / 2),
                  f"P(success) {self.probabilities[index]:.3f}  threshold {self.threshold:.3f}", fill=TEXT_COLOUR,
                  font=self.font, anchor="lm")
        return colour

    def _background(self) -> Image.Image:
        """What every frame shares: the strip, the threshold line and the labels of the rows."""
        layout = self.layout
        canvas = Image.new("RGB", (layout.width, layout.height), BACKGROUND_COLOUR)
        draw = ImageDraw.Draw(canvas)
        x0, y0, x1, y1 = layout.plot
        draw.rectangle((x0, y0, x1 - 1, y1 - 1), outline=(60, 60, 68))
        draw.line((x0, layout.y_of(self.threshold), x1 - 1, layout.y_of(self.threshold)), fill=THRESHOLD_COLOUR,
                  width=max(1, layout.font_size // 8))
        small = _font(max(8, layout.font_size - 3))
        draw.text((x0 - layout.font_size // 3, y0), "1", fill=TEXT_COLOUR, font=small, anchor="rt")
        draw.text((x0 - layout.font_size // 3, y1), "0", fill=TEXT_COLOUR, font=small, anchor="rb")
        if self.labels is not None:
            draw.text((x0 - layout.font_size // 3, (layout.truth[1] + layout.truth[3]) / 2), "label",
                      fill=TRUTH_COLOUR, font=small, anchor="rm")
        return canvas

    def _draw_truth(self, draw: ImageDraw.ImageDraw, start: int, current: int) -> None:
        """The band under each frame labelled success so far, and a line up the chart where success starts."""
        layout = self.layout
        half = max(1, round((layout.plot[2] - layout.plot[0]) / (layout.window - 1) / 2))
        _, top, _, bottom = layout.truth
        for index in np.flatnonzero(self.labels[start:current + 1]) + start:
            x = layout.x_of(int(index), current)
            draw.rectangle((max(layout.truth[0], x - half), top, min(layout.truth[2] - 1, x + half), bottom - 1),
                           fill=TRUTH_COLOUR)
        first = int(np.argmax(self.labels)) if self.labels.any() else None
        if first is not None and start <= first <= current:
            x = layout.x_of(first, current)
            draw.line((x, layout.plot[1], x, layout.plot[3] - 1), fill=TRUTH_COLOUR,
                      width=max(3, layout.font_size // 4))


def overlay_frames(frames: np.ndarray, probabilities, threshold: float, labels=None, fps: float = 10.0,
                   frame_height: int | None = None) -> np.ndarray:
    """The frames with P(success), the threshold, the decision and the labels (where given) drawn on each:
    uint8 T x H x W x 3, H and W even (see `Overlay`)."""
    return Overlay(frames, probabilities, threshold, labels, fps, frame_height).frames()


def is_overlay_video(path: Path) -> bool:
    """Only a video written here (its container tagged VIDEO_TAG) may be replaced with --overwrite."""
    import av

    try:
        with av.open(str(path)) as container:
            return container.metadata.get("comment") == VIDEO_TAG["comment"]
    except (av.error.FFmpegError, OSError):
        return False


def check_overlay_path(path: str | Path, overwrite: bool = False, option: str = "--overlay") -> Path:
    """Raise before any work when `path` cannot take an overlay video (see `check_file`)."""
    path = Path(path)
    if path.suffix.lower() != ".mp4":
        raise ConfigError(f"{path}: {option} writes an MP4 video (H.264); give a file name ending in .mp4")
    return check_file(path, overwrite, option, made_here=is_overlay_video)


def write_overlay_video(path: str | Path, demo: Demo, probabilities, threshold: float, overwrite: bool = False,
                        option: str = "--overlay") -> Path:
    """Write `demo` with its overlay as an H.264 MP4 at the demo's frame times (`demo.times` for a variable-rate
    source, else its fps), completely or not at all.

    The video shows `demo.frames` at the size they have: read the demo at its
    stored size (`read_demo` without image_size), not at the model's input size,
    to see what the camera saw. `probabilities` and `threshold` are the ones the
    decision was made with (the decoder's). `overwrite` replaces an overlay video
    written here before, nothing else.
    """
    path = check_overlay_path(path, overwrite, option)
    frames = _drawn(path, demo.frames, probabilities, threshold, demo.success, demo.fps)
    with output_file(path, overwrite, option, made_here=is_overlay_video) as temporary:
        write_video(temporary, frames, demo.fps, container_format="mp4", metadata=VIDEO_TAG, times=demo.times)
    return path


def write_overlay_videos(folder: str | Path, demos: Sequence[Demo], report: EvaluationReport, overwrite: bool = False,
                         option: str = "--overlay", progress: bool = True) -> Path:
    """A folder of `<demo name>.mp4`, one overlay video per demo an evaluation scored, with the P(success) and
    threshold it scored them with (nothing is predicted again), completely or not at all.

    `demos` are the evaluated demos in the same order, best read at their stored
    size (a lazily read data set decodes them one at a time).
    """
    with output_folder(folder, "overlays", overwrite, option) as staging:
        for demo, name, probabilities, labels in progress_bar(
                zip(demos, video_names(report.demo_names), report.probabilities, report.labels, strict=True),
                desc="Writing overlay videos", unit="demo", total=len(report.demo_names), enabled=progress):
            frames = _drawn(Path(folder) / name, demo.frames, probabilities, report.threshold, labels, demo.fps)
            write_video(staging / name, frames, demo.fps, metadata=VIDEO_TAG, times=demo.times)
    return Path(folder)


def _drawn(path: Path, frames: np.ndarray, probabilities, threshold: float, labels, fps: float) -> np.ndarray:
    """`overlay_frames`, its errors naming the video they were for."""
    try:
        return overlay_frames(frames, probabilities, threshold, labels, fps)
    except DataError as error:
        raise DataError(f"{path}: {error}") from None


def video_names(demo_names: Sequence[str]) -> list[str]:
    """A file name per demo: its name with characters a file name cannot hold replaced, `.mp4`, never twice."""
    names: list[str] = []
    for index, demo_name in enumerate(demo_names):
        name = re.sub(r"[^\w.() -]+", "_", demo_name).strip(". ") or f"demo {index + 1}"
        names.append(f"{name} ({index + 1}).mp4" if f"{name}.mp4" in names else f"{name}.mp4")
    return names


def write_preview(path: str | Path, demo: Demo, probabilities, threshold: float) -> Path:
    """The overlay as a small animated WebP for the experiment report's page: the frame PREVIEW_FRAME_HEIGHT px
    tall, at most PREVIEW_FRAMES frames spread over the episode, playing at the demo's speed, looping."""
    overlay = Overlay(demo.frames, probabilities, threshold, demo.success, demo.fps, frame_height=PREVIEW_FRAME_HEIGHT)
    step = math.ceil(len(overlay) / PREVIEW_FRAMES)
    shown = sorted({*range(0, len(overlay), step), len(overlay) - 1})
    images = [Image.fromarray(overlay.frame(index)) for index in shown]
    images[0].save(path, format="WEBP", save_all=True, append_images=images[1:],
                   duration=round(1000 * step / demo.fps), loop=0, quality=60, method=4)
    return Path(path)
