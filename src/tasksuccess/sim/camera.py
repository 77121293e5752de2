"""Where the camera looks from: a free look-at pose, so each task can frame its own success.

Meta-World's model cameras are fixed in the XML (and 'corner' renders upside
down); a look-at pose is easy to state per task and to move by a few degrees
and centimetres for an unseen condition.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

FIELD_OF_VIEW_DEGREES = 45.0  # MuJoCo's default vertical field of view; frames are square


@dataclass(frozen=True)
class CameraPose:
    """Look-at point (metres, world frame), distance (metres) and angles (degrees).

    Azimuth 90 looks along +y from behind the robot; elevation is negative
    when looking down.
    """

    lookat: tuple[float, float, float] = (0.0, 0.7, 0.05)
    distance: float = 1.25
    azimuth: float = 135.0
    elevation: float = -30.0

    def moved(self, shift: CameraShift) -> CameraPose:
        return CameraPose(
            lookat=tuple(a + b for a, b in zip(self.lookat, shift.lookat)),
            distance=self.distance + shift.distance,
            azimuth=self.azimuth + shift.azimuth,
            elevation=self.elevation + shift.elevation,
        )

    def image_position(self, point: tuple[float, float, float]) -> tuple[float, float] | None:
        """Where a world point lands in the frame: (-1, -1) bottom left to (1, 1) top right; None if behind."""
        azimuth, elevation = math.radians(self.azimuth), math.radians(self.elevation)
        forward = (math.cos(elevation) * math.cos(azimuth), math.cos(elevation) * math.sin(azimuth), math.sin(elevation))
        right = (math.sin(azimuth), -math.cos(azimuth), 0.0)
        up = (
            right[1] * forward[2] - right[2] * forward[1],
            right[2] * forward[0] - right[0] * forward[2],
            right[0] * forward[1] - right[1] * forward[0],
        )
        eye = tuple(centre - self.distance * direction for centre, direction in zip(self.lookat, forward))
        offset = tuple(p - e for p, e in zip(point, eye))
        depth = sum(o * f for o, f in zip(offset, forward))
        if depth <= 0:
            return None
        scale = depth * math.tan(math.radians(FIELD_OF_VIEW_DEGREES) / 2)
        return (sum(o * r for o, r in zip(offset, right)) / scale, sum(o * u for o, u in zip(offset, up)) / scale)

    def to_mujoco(self):
        import mujoco

        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        camera.lookat[:] = self.lookat
        camera.distance = self.distance
        camera.azimuth = self.azimuth
        camera.elevation = self.elevation
        return camera


@dataclass(frozen=True)
class CameraShift:
    """How far a condition moves the task's camera."""

    lookat: tuple[float, float, float] = (0.0, 0.0, 0.0)
    distance: float = 0.0
    azimuth: float = 0.0
    elevation: float = 0.0


# The cameras a simulator demo can record: the task's own ("main") and views around it.
VIEWS: dict[str, CameraShift] = {
    "main": CameraShift(),
    "left": CameraShift(azimuth=-50.0),
    "right": CameraShift(azimuth=50.0),
    "top": CameraShift(distance=0.15, elevation=-35.0),
}


def view_names(cameras) -> list[str]:
    """Validated camera names, the main camera first: 'main,top' or ['main', 'top']."""
    from tasksuccess.core.errors import ConfigError

    names = [name.strip() for name in (cameras.split(",") if isinstance(cameras, str) else cameras) if name.strip()]
    unknown = [name for name in names if name not in VIEWS]
    if unknown or not names:
        raise ConfigError(f"unknown simulator camera {', '.join(unknown) or '(none)'}; cameras: {', '.join(VIEWS)}")
    if len(set(names)) != len(names):
        raise ConfigError(f"a camera is named twice in {', '.join(names)}")
    return ["main", *[name for name in names if name != "main"]]
