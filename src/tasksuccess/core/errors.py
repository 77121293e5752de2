"""Errors a user can act on. The CLI prints them as one line; anything else is a bug."""


class TaskSuccessError(Exception):
    """Base class of every error caused by the user's input rather than by a bug."""


class DataError(TaskSuccessError, ValueError):
    """A demonstration, image or data folder is missing, empty or malformed."""


class ModelFileError(TaskSuccessError):
    """A saved model folder is missing, incomplete or from an incompatible version."""


class ConfigError(TaskSuccessError, ValueError):
    """An option or model name that does not exist or does not fit the data."""


class SimulatorUnavailableError(TaskSuccessError, RuntimeError):
    """Meta-World, MuJoCo or an offscreen OpenGL library is missing; the message says what to install."""


class TaskSuccessWarning(UserWarning):
    """Something worked, but not as plainly as a user would expect; the CLI prints it as one line."""


class DataWarning(TaskSuccessWarning):
    """Data that was read, or training data that was used, in a way the user should know about."""
