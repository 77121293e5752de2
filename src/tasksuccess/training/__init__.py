"""Training: `fit()` runs one loop for every model; objectives plug into it."""

from tasksuccess.training.config import TrainConfig
from tasksuccess.training.loop import fit

__all__ = ["TrainConfig", "fit"]
