"""The simulator as a gymnasium environment frees its renderer however a script ends."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

pytest.importorskip("metaworld")

SCRIPTS = {
    "never closed": "env = make_env('drawer-open', size=32)\nenv.reset(seed=0)\nenv.step(env.action_space.sample())\n",
    "closed": "env = make_env('drawer-open', size=32)\nenv.reset(seed=0)\nenv.close()\nenv.close()\n",
    "with": "with make_env('drawer-open', size=32) as env:\n    env.reset(seed=0)\n",
    "wrapped": ("from tasksuccess.reward import SuccessReward\n"
                "from tasksuccess.models.registry import model_spec\n"
                "from tasksuccess.classifier import SuccessClassifier\n"
                "from tasksuccess.core.preprocessing import Preprocessing\n"
                "spec = model_spec('fcn'); config = spec.make_config(image_size=64, width=4)\n"
                "env = SuccessReward(make_env('drawer-open', size=32), "
                "SuccessClassifier([spec.build(config)], 'fcn', Preprocessing(64), model_config=config))\n"
                "env.reset(seed=0)\nenv.step(env.action_space.sample())\n"),
}


@pytest.mark.parametrize("ending", SCRIPTS)
def test_a_script_that_used_make_env_exits_without_a_traceback(ending):
    code = f"from tasksuccess.sim import make_env\n{SCRIPTS[ending]}print('done')\n"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=180,
                            env={**os.environ, "MUJOCO_GL": "egl"})
    assert result.returncode == 0 and result.stdout.strip() == "done", result.stderr
    assert "Traceback" not in result.stderr and "Exception ignored" not in result.stderr, result.stderr
