"""The built-in simulator: Meta-World demonstrations with ground-truth success, rendered on the CPU.

MUJOCO_GL defaults to EGL here, before anything imports mujoco; a user's own
setting wins.
"""

from tasksuccess.sim.render import set_default_backend

set_default_backend()

from tasksuccess.sim.generate import generate, list_conditions, list_tasks  # noqa: E402
from tasksuccess.sim.gym_env import make_env  # noqa: E402

__all__ = ["generate", "list_conditions", "list_tasks", "make_env"]
