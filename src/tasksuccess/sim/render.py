"""Offscreen rendering on the CPU: Mesa's llvmpipe through EGL, or OSMesa when EGL is unusable.

MuJoCo picks its OpenGL backend from MUJOCO_GL once, when `mujoco` is first
imported, and PyOpenGL cannot switch platforms afterwards. So the backend is
settled before the first import: the one asked for (EGL by default), tried in
a throw-away child process (a broken driver can crash the process that tries
it), then the other. Both give byte-identical frames on llvmpipe.
"""

from __future__ import annotations

import atexit
import os
import subprocess
import sys
import weakref

import numpy as np

from tasksuccess.core.errors import SimulatorUnavailableError

BACKENDS = ("egl", "osmesa")
SYSTEM_PACKAGES = "libegl1 libegl-mesa0 libgl1-mesa-dri libosmesa6"
_settled = False
_open_renderers: weakref.WeakSet = weakref.WeakSet()  # closed at exit, before MuJoCo's EGL module is torn down
_closes_at_exit = False

_PROBE = """
import sys
try:
    import mujoco
    context = mujoco.GLContext(8, 8)
    context.make_current()
    context.free()
except Exception as error:
    print(f"probe failed: {type(error).__name__}: {error}", file=sys.stderr)
    sys.exit(1)
"""

# Libraries that carry their own copy of LLVM. Mesa's llvmpipe loads the system
# LLVM; any of these imported afterwards crashes the process (PyTorch imports
# Triton on its first optimiser step), while imported first they coexist.
LLVM_CARRIERS = ("triton",)


def load_llvm_carriers_first() -> None:
    """Import the LLVM-carrying libraries now, before Mesa's LLVM is loaded (see LLVM_CARRIERS)."""
    import importlib

    for name in LLVM_CARRIERS:
        if name in sys.modules:
            continue
        try:
            importlib.import_module(name)
        except Exception:  # not installed, or broken: then it cannot clash either
            pass


def set_default_backend() -> None:
    """EGL unless the user chose; must run before anything imports mujoco."""
    os.environ.setdefault("MUJOCO_GL", BACKENDS[0])


def _probe_failure(backend: str) -> str | None:
    """Why `backend` cannot render in a fresh process, or None when it can."""
    environment = {**os.environ, "MUJOCO_GL": backend}
    environment.pop("PYOPENGL_PLATFORM", None)
    try:
        probe = subprocess.run([sys.executable, "-c", _PROBE], env=environment, capture_output=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired) as error:
        return str(error)
    if probe.returncode == 0:
        return None
    lines = probe.stderr.decode(errors="replace").splitlines()
    reasons = [line.removeprefix("probe failed: ") for line in lines if line.startswith("probe failed: ")]
    return reasons[0] if reasons else f"the probe crashed (exit status {probe.returncode})"


def _unavailable(tried: str) -> SimulatorUnavailableError:
    return SimulatorUnavailableError(
        f"no offscreen OpenGL renderer works (tried {tried}); install the system packages "
        f"{SYSTEM_PACKAGES} (Debian/Ubuntu: sudo apt-get install {SYSTEM_PACKAGES}) "
        "and set MUJOCO_GL=egl (or MUJOCO_GL=osmesa) before anything imports mujoco"
    )


def settle_backend() -> str:
    """Make MUJOCO_GL name a backend that works, before mujoco is imported; returns it.

    The backend asked for (EGL by default) is tried first, then the other one,
    with a warning. A backend other than EGL and OSMesa (say GLFW with a
    display) is the user's business and is left alone.
    """
    global _settled
    load_llvm_carriers_first()
    requested = os.environ.get("MUJOCO_GL", "").lower()
    if _settled or "mujoco" in sys.modules or requested not in BACKENDS:
        _settled = True
        return requested
    failures = []
    for backend in sorted(BACKENDS, key=lambda name: name != requested):
        failure = _probe_failure(backend)
        if failure is None:
            if backend != requested:
                print(f"MUJOCO_GL={requested} cannot render here ({failures[-1]}); using {backend}", file=sys.stderr)
                os.environ["PYOPENGL_PLATFORM"] = backend
            os.environ["MUJOCO_GL"] = backend
            _settled = True
            return backend
        failures.append(f"{backend}: {failure}")
    raise _unavailable("; ".join(failures))


def _gl_context(width: int, height: int):
    """An offscreen GL context: the backend MUJOCO_GL names first, then EGL, then OSMesa.

    Trying a backend in-process works while PyOpenGL has not yet bound itself
    to another platform, as when mujoco was imported before MUJOCO_GL was set
    and picked GLFW, which needs a display.
    """
    import importlib

    load_llvm_carriers_first()
    import mujoco

    chosen = os.environ.get("MUJOCO_GL", "").lower()
    failures = []
    if chosen and chosen not in BACKENDS and getattr(mujoco, "GLContext", None) is not None:
        try:
            context = mujoco.GLContext(width, height)
            context.make_current()
            return context
        except Exception as error:
            failures.append(f"{chosen}: {error}")
    for backend in sorted(BACKENDS, key=lambda name: name != chosen):
        try:
            module = importlib.import_module(f"mujoco.{backend}")
            context = module.GLContext(width, height)
            context.make_current()
            return context
        except Exception as error:  # any driver failure means the same thing to the user
            failures.append(f"{backend}: {error}")
    raise _unavailable("; ".join(failures))


def _close_at_exit(renderer) -> None:
    """Close `renderer` when Python exits, if nobody did.

    A GL context freed only by its `__del__` during interpreter shutdown finds
    MuJoCo's EGL module already emptied and prints a traceback (`'NoneType' object
    has no attribute 'eglGetCurrentContext'`). Registered after MuJoCo's own exit
    hook (eglTerminate, set up with the first context), this runs before it.
    """
    global _closes_at_exit
    _open_renderers.add(renderer)
    if not _closes_at_exit:
        atexit.register(close_open_renderers)
        _closes_at_exit = True


def close_open_renderers() -> None:
    for renderer in list(_open_renderers):
        renderer.close()


class OffscreenRenderer:
    """Renders one MuJoCo model to RGB arrays with CPU-friendly settings.

    No shadow map, no multisampling and no reflections: on llvmpipe they cost
    seven times the frame rate and a success classifier does not need them.
    Use as a context manager, or call `close()`, to free the GL context when you
    are done; one still open when Python exits is closed then (`_close_at_exit`).
    """

    def __init__(self, model, width: int, height: int) -> None:
        import mujoco

        self._mujoco = mujoco
        self._gl = self._context = None  # so close() works however far __init__ got
        model.vis.quality.shadowsize = 0
        model.vis.quality.offsamples = 0
        model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), width)
        model.vis.global_.offheight = max(int(model.vis.global_.offheight), height)
        self.model = model
        self.width = width
        self.height = height
        self._gl = _gl_context(width, height)
        _close_at_exit(self)
        self.backend = type(self._gl).__module__.rsplit(".", 1)[-1]  # "egl", "osmesa" ...
        try:
            self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_50)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        except Exception as error:
            self.close()
            raise _unavailable(f"MUJOCO_GL={os.environ.get('MUJOCO_GL', '')}: {error}") from error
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
        except Exception:  # at interpreter exit the GL library may already be gone
            pass
