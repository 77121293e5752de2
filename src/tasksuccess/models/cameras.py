"""The `cameras` option of models that read several camera views, and how "all" is resolved."""

from __future__ import annotations

from tasksuccess.core.errors import ConfigError

ALL_CAMERAS = "all"


def camera_list(cameras: str) -> list[str] | None:
    """'a,b' -> ['a', 'b']; '' (the main camera, as a single-view model) and 'all' (not yet resolved) -> None."""
    if cameras in ("", ALL_CAMERAS):
        return None
    return [name.strip() for name in cameras.split(",") if name.strip()]


def resolve_all_cameras(cameras: str, demos) -> str:
    """'all' becomes the cameras every training demo has, in the first demo's order; anything else stays."""
    if cameras != ALL_CAMERAS:
        return cameras
    shared = set.intersection(*(set(demo.cameras) for demo in demos))
    resolved = ",".join(camera for camera in demos[0].cameras if camera in shared)
    if not resolved:
        raise ConfigError("the training demos share no camera name; name the cameras to read (cameras=...)")
    return resolved
