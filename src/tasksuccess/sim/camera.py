"""Where the camera looks from: a free look-at pose, so each task can frame its own success.

Meta-World's model cameras are fixed in the XML (and 'corner' renders upside
down); a look-at pose is easy to state per task and to move by a few degrees
and centimetres for an unseen condition.
"""

from __future__ import annotations

from dataclasses import dataclass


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
