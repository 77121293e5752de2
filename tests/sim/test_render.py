"""The offscreen renderer: frames right side up, CPU settings applied, the GL context always freed."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from tasksuccess.sim.camera import CameraPose
from tasksuccess.sim.render import OffscreenRenderer

mujoco = pytest.importorskip("mujoco")

TWO_BALLS = """
<mujoco>
  <worldbody>
    <light directional="true" dir="0 1 -1"/>
    <geom type="sphere" size="0.1" pos="0 0 0.3" rgba="1 0 0 1"/>
    <geom type="sphere" size="0.1" pos="0 0 -0.3" rgba="0 1 0 1"/>
  </worldbody>
</mujoco>
"""


def render_two_balls(size: int = 64) -> np.ndarray:
    model = mujoco.MjModel.from_xml_string(TWO_BALLS)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    camera = CameraPose(lookat=(0.0, 0.0, 0.0), distance=2.0, azimuth=90.0, elevation=0.0)
    with OffscreenRenderer(model, size, size) as renderer:
        assert model.vis.quality.shadowsize == 0 and model.vis.quality.offsamples == 0
        return renderer.render(data, camera.to_mujoco())


def test_frames_are_right_side_up():
    frame = render_two_balls().astype(int)
    red_rows = np.nonzero((frame[..., 0] > 120) & (frame[..., 1] < 60))[0]
    green_rows = np.nonzero((frame[..., 1] > 120) & (frame[..., 0] < 60))[0]
    assert red_rows.size and green_rows.size
    assert red_rows.mean() < green_rows.mean(), "the upper ball must be drawn nearer the top"


def test_camera_projection_agrees_with_the_renderer():
    camera = CameraPose(lookat=(0.0, 0.0, 0.0), distance=2.0, azimuth=90.0, elevation=0.0)
    _, up = camera.image_position((0.0, 0.0, 0.3))
    frame = render_two_balls(size=100).astype(int)
    red_rows = np.nonzero((frame[..., 0] > 120) & (frame[..., 1] < 60))[0]
    assert abs((1 - up) / 2 * 100 - red_rows.mean()) < 3


def test_render_after_close_is_refused():
    model = mujoco.MjModel.from_xml_string(TWO_BALLS)
    data = mujoco.MjData(model)
    renderer = OffscreenRenderer(model, 32, 32)
    renderer.close()
    renderer.close()  # closing twice is harmless
    with pytest.raises(RuntimeError):
        renderer.render(data, CameraPose().to_mujoco())


def _run_python(code: str, **environment: str) -> subprocess.CompletedProcess:
    settings = {key: value for key, value in os.environ.items() if key not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    settings.update(environment)
    return subprocess.run([sys.executable, "-c", code], env=settings, capture_output=True, text=True, timeout=120)


def test_osmesa_stands_in_when_egl_cannot_render():
    code = "from tasksuccess.sim.render import settle_backend\nprint(settle_backend())\n"
    # glvnd finds no EGL vendor library, so EGL fails the way it does on a machine without libegl-mesa0
    result = _run_python(code, __EGL_VENDOR_LIBRARY_FILENAMES="/nonexistent.json")
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "osmesa"
    assert "MUJOCO_GL=egl cannot render here" in result.stderr


def test_no_working_renderer_says_what_to_install():
    code = (
        "import tasksuccess.sim.render as render\n"
        "render._probe_failure = lambda backend: 'no display for ' + backend\n"
        "try:\n"
        "    render.settle_backend()\n"
        "except render.SimulatorUnavailableError as error:\n"
        "    print(error)\n"
    )
    result = _run_python(code)
    assert result.returncode == 0, result.stderr
    for words in ("libegl1", "libegl-mesa0", "libgl1-mesa-dri", "libosmesa6", "MUJOCO_GL", "no display for osmesa"):
        assert words in result.stdout
