"""`Demo`: one demonstration, the unit every reader produces and training consumes."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from tasksuccess.core.errors import DataError

MAIN_CAMERA = "main"  # the name of a demo's own frames among its camera views


MAX_FPS = 1000  # beyond any camera a robot records with; larger values are a unit or typing mistake


@dataclass(eq=False)
class Demo:
    """Frames in time order with a per-frame success label.

    `frames` is uint8 T x H x W x 3 (RGB), seen by the camera named `camera`.
    `views` holds the frames of other cameras recorded at the same times (name ->
    uint8 T x H' x W' x 3), for models that read several views. `success` is bool
    T, or None when the labels are unknown (unlabelled target data, or frames a
    user wants scored). `times` holds each frame's time in seconds where the
    source gives one (a video's timestamps, so variable frame rates show); else
    frame i is at i / fps.
    """

    frames: np.ndarray
    success: np.ndarray | None
    fps: float = 10.0
    task: str = ""
    condition: str = ""
    name: str = ""
    source: str = ""
    metadata: dict = field(default_factory=dict)
    camera: str = MAIN_CAMERA
    views: dict[str, np.ndarray] = field(default_factory=dict)
    times: np.ndarray | None = None

    def __post_init__(self) -> None:
        where = self.source or self.name or "demo"
        frames = np.asarray(self.frames)
        if frames.ndim != 4 or frames.shape[-1] != 3:
            raise DataError(f"{where}: frames must be T x H x W x 3 RGB, got shape {frames.shape}")
        if frames.shape[0] == 0:
            raise DataError(f"{where}: a demo needs at least one frame")
        if frames.dtype != np.uint8:
            raise DataError(f"{where}: frames must be uint8, got {frames.dtype}")
        self.frames = frames
        if self.success is not None:
            success = np.asarray(self.success)
            if success.shape != (frames.shape[0],):
                raise DataError(
                    f"{where}: {success.shape[0] if success.ndim else 0} labels for {frames.shape[0]} frames"
                )
            self.success = success.astype(bool)
        views = {}
        for name, view in dict(self.views).items():
            view = np.asarray(view)
            if name == self.camera:
                raise DataError(f"{where}: view {name!r} has the name of the main camera")
            if view.ndim != 4 or view.shape[-1] != 3 or view.dtype != np.uint8:
                raise DataError(f"{where}: view {name!r} must be uint8 T x H x W x 3 RGB, got {view.dtype} {view.shape}")
            if view.shape[0] != frames.shape[0]:
                raise DataError(f"{where}: view {name!r} has {view.shape[0]} frames, the main camera {frames.shape[0]}")
            views[name] = view
        self.views = views
        if isinstance(self.fps, bool) or not isinstance(self.fps, (int, float, np.number)) or not 0 < self.fps <= MAX_FPS:
            raise DataError(f"{where}: fps must be a positive finite number up to {MAX_FPS}, got {self.fps!r}")
        if self.times is not None:
            times = np.asarray(self.times, dtype=np.float64)
            if times.shape != (frames.shape[0],) or not np.isfinite(times).all() or (np.diff(times) <= 0).any():
                raise DataError(f"{where}: frame times must be {frames.shape[0]} finite, increasing seconds")
            self.times = times

    def __len__(self) -> int:
        return int(self.frames.shape[0])

    def __repr__(self) -> str:
        labels = "unlabelled" if self.success is None else f"{int(self.success.sum())} success"
        return (
            f"Demo(name={self.name!r}, task={self.task!r}, condition={self.condition!r}, "
            f"frames={len(self)}x{self.frames.shape[1]}x{self.frames.shape[2]}, {labels}, fps={self.fps:g})"
        )

    @property
    def cameras(self) -> list[str]:
        """Every camera's name, the main one first."""
        return [self.camera, *self.views]

    def camera_frames(self, camera: str) -> np.ndarray:
        if camera == self.camera:
            return self.frames
        if camera not in self.views:
            raise DataError(f"{self.source or self.name or 'demo'}: no camera {camera!r} (it has: {', '.join(self.cameras)})")
        return self.views[camera]

    @property
    def frame_times(self) -> np.ndarray:
        """Each frame's time in seconds: the source's timestamps where it has them, else i / fps."""
        return self.times if self.times is not None else np.arange(len(self)) / float(self.fps)

    @property
    def labelled(self) -> bool:
        return self.success is not None

    @property
    def success_index(self) -> int | None:
        """First frame labelled success; None when the demo never succeeds or is unlabelled."""
        if self.success is None or not self.success.any():
            return None
        return int(np.argmax(self.success))

    @property
    def timing(self) -> np.ndarray:
        """Where each frame lies in the demo, t / (T - 1): 0 at the first frame, 1 at the last (what T-FCN's
        timing output learns; it needs no success label)."""
        n = len(self)
        if n == 1:
            return np.zeros(1, dtype=np.float32)
        return np.arange(n, dtype=np.float32) / np.float32(n - 1)

    def without_labels(self) -> Demo:
        """A copy whose labels are gone, so they cannot reach training by accident."""
        return replace(self, success=None, metadata=dict(self.metadata), views=dict(self.views))
