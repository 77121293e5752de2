"""Which frame of an environment's observation a success classifier scores: one rule for every wrapper."""

from __future__ import annotations

from typing import Callable

import numpy as np

from tasksuccess.core.errors import DataError


class ObservationFrame:
    """The frame to score in an observation: the observation itself (an H x W x 3 or
    RGBA image), `observation[observation_key]` (default "image" when the observation
    is a dict holding one), or the environment's render. When that is a dict of camera ->
    image, `camera` picks one (default: the one the classifier was trained on, when
    the dict has it); a classifier that reads several cameras gets the whole dict.
    """

    def __init__(self, classifier, observation_key: str | None = None, camera: str | None = None) -> None:
        self.observation_key = observation_key
        self.camera = camera
        self.multi_camera = classifier.model_config.camera_names() is not None
        self.trained_cameras = classifier.training.data.cameras or []

    def __call__(self, observation, render: Callable[[], object]):
        """The frame of `observation`; `render()` gives the environment's own frame when the observation has none."""
        if self.observation_key is not None:
            if not isinstance(observation, dict) or self.observation_key not in observation:
                keys = ", ".join(map(str, observation)) if isinstance(observation, dict) else type(observation).__name__
                raise DataError(f"the observation has no key {self.observation_key!r} (it has: {keys})")
            frame = observation[self.observation_key]
        elif isinstance(observation, dict):
            frame = observation["image"] if "image" in observation else render()
        elif isinstance(observation, np.ndarray) and observation.ndim == 3 and observation.shape[-1] in (3, 4):
            frame = observation
        else:
            frame = render()
        if isinstance(frame, dict) and not self.multi_camera:
            frame = self._one_camera(frame)
        elif self.camera is not None and not self.multi_camera:
            raise DataError(f"camera={self.camera!r} was given, but the observation holds one image, not a dict of "
                            "cameras; leave camera out")
        if frame is None:
            held = (f"is a {observation.dtype} array of shape {observation.shape}, not an H x W x 3 RGB image,"
                    if isinstance(observation, np.ndarray) else "holds no image")
            raise DataError(f"no frame to score: the observation {held} and env.render() returned None "
                            "(make the environment with render_mode='rgb_array', or pass H x W x 3 frames)")
        return frame

    def _one_camera(self, frames: dict):
        if self.camera is None:
            known = [camera for camera in self.trained_cameras if camera in frames]
            if len(known) != 1:
                raise DataError(f"the observation holds several cameras ({', '.join(map(str, frames))}); "
                                "pick the one the classifier was trained on with camera=...")
            self.camera = known[0]  # the camera the classifier learned from
        if self.camera not in frames:
            raise DataError(f"no camera {self.camera!r} in the observation (it has: {', '.join(map(str, frames))})")
        return frames[self.camera]
