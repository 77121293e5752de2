"""The one error the simulator adds: the machine cannot run it as installed."""

from tasksuccess.errors import TaskSuccessError


class SimulatorUnavailableError(TaskSuccessError, RuntimeError):
    """Meta-World, MuJoCo or an offscreen OpenGL library is missing; the message says what to install."""
