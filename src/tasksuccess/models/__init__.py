"""Networks and the registry that maps model names to them."""

from tasksuccess.models.fcn import FCN, TimingFCN, Trunk
from tasksuccess.models.registry import ModelSpec, build_network, model_names, model_spec, register

__all__ = ["FCN", "TimingFCN", "Trunk", "ModelSpec", "build_network", "model_names", "model_spec", "register"]
