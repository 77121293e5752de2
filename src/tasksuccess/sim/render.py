"""Offscreen rendering on the CPU: Mesa's llvmpipe through EGL, or OSMesa when EGL is unusable.

MuJoCo picks its OpenGL backend from MUJOCO_GL once, when `mujoco` is first
imported, and PyOpenGL cannot switch platforms afterwards. So the backend is
settled before the first import: EGL by default, tried in a throw-away child
process (a broken driver can crash the process that tries it), then OSMesa.
Both give byte-identical frames on llvmpipe.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np

from tasksuccess.sim.errors import SimulatorUnavailableError

BACKENDS = ("egl", "osmesa")
SYSTEM_PACKAGES = "libegl1 libegl-mesa0 libgl1-mesa-dri libosmesa6"
_USER_BACKEND = os.environ.get("MUJOCO_GL")
_settled = False

_PROBE = "import mujoco; c = mujoco.GLContext(8, 8); c.make_current(); c.free()"


def set_default_backend() -> None:
    """EGL unless the user chose; must run before anything imports mujoco."""
    os.environ.setdefault("MUJOCO_GL", BACKENDS[0])


def _backend_works(backend: str) -> bool:
    environment = {**os.environ, "MUJOCO_GL": backend}
    environment.pop("PYOPENGL_PLATFORM", None)
    try:
        probe = subprocess.run(
            [sys.executable, "-c", _PROBE], env=environment, capture_output=True, timeout=60
        )
    except (OSError, subprocess.TimeoutExpired):
        return False
    return probe.returncode == 0


def _unavailable(tried: str) -> SimulatorUnavailableError:
    return SimulatorUnavailableError(
        f"no offscreen OpenGL renderer works (tried {tried}); install the system packages "
        f"{SYSTEM_PACKAGES} (Debian/Ubuntu: sudo apt-get install {SYSTEM_PACKAGES}) "
        "and set MUJOCO_GL=egl (or MUJOCO_GL=osmesa)"
    )


def settle_backend() -> str:
    """Choose a working MUJOCO_GL before mujoco is imported; returns the backend in use."""
    global _settled
    if _settled or "mujoco" in sys.modules:
        _settled = True
        return os.environ.get("MUJOCO_GL", "")
    if _USER_BACKEND:
        chosen = _USER_BACKEND.lower()
    else:
        chosen = next((backend for backend in BACKENDS if _backend_works(backend)), None)
        if chosen is None:
            raise _unavailable(" and ".join(BACKENDS))
        os.environ["MUJOCO_GL"] = chosen
    _settled = True
    return chosen


def _gl_context(width: int, height: int):
    import mujoco

    try:
        context = mujoco.GLContext(width, height)
        context.make_current()
    except Exception as error:  # any driver failure means the same thing to the user
        raise _unavailable(f"MUJOCO_GL={os.environ.get('MUJOCO_GL', '')}: {error}") from error
    return context


class OffscreenRenderer:
    """Renders one MuJoCo model to RGB arrays with CPU-friendly settings.

    No shadow map, no multisampling and no reflections: on llvmpipe they cost
    seven times the frame rate and a success classifier does not need them.
    Use as a context manager so the GL context is always freed (an EGL context
    left open prints an error when Python exits).
    """

    def __init__(self, model, width: int, height: int) -> None:
        import mujoco

        self._mujoco = mujoco
        model.vis.quality.shadowsize = 0
        model.vis.quality.offsamples = 0
        model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), width)
        model.vis.global_.offheight = max(int(model.vis.global_.offheight), height)
        self.model = model
        self.width = width
        self.height = height
        self._gl = _gl_context(width, height)
        self._context = None
        try:
            self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_50)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        except Exception:
            self.close()
            raise
        self._scene = mujoco.MjvScene(model, maxgeom=max(1000, 2 * model.ngeom))
        self._scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        self._scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        self._option = mujoco.MjvOption()
        self._option.sitegroup[:] = 0  # goal markers and gripper sites are not part of a real scene
        self._viewport = mujoco.MjrRect(0, 0, width, height)
        self._pixels = np.empty((height, width, 3), dtype=np.uint8)

    def render(self, data, camera) -> np.ndarray:
        """One frame, right side up (OpenGL reads rows bottom first)."""
        mujoco = self._mujoco
        if self._context is None:
            raise RuntimeError("render called after close")
        self._gl.make_current()
        mujoco.mjv_updateScene(
            self.model, data, self._option, None, camera, mujoco.mjtCatBit.mjCAT_ALL, self._scene
        )
        mujoco.mjr_render(self._viewport, self._scene, self._context)
        mujoco.mjr_readPixels(self._pixels, None, self._viewport, self._context)
        return np.ascontiguousarray(self._pixels[::-1])

    def close(self) -> None:
        if self._context is not None:
            self._gl.make_current()
            self._context.free()
            self._context = None
        if self._gl is not None:
            self._gl.free()
            self._gl = None

    def __enter__(self) -> OffscreenRenderer:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass
