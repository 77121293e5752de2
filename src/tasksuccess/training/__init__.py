"""Training: `fit()` runs one loop for every model; objectives plug into it."""

from tasksuccess.training.adapt import adapt_to_target
from tasksuccess.training.config import TrainConfig
from tasksuccess.training.loop import fit

__all__ = ["TrainConfig", "adapt_to_target", "fit"]
