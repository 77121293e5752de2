"""Networks and the registry that maps model names to them.

Importing this package imports every model file, and each registers itself.
A new model is one new file here, imported below.
"""

from tasksuccess.models import domain, fcn  # noqa: E402,F401  (each file registers its models)
from tasksuccess.models.fcn import FCN, FCNConfig, TimingFCN, TimingFCNConfig, Trunk
from tasksuccess.models.network import SuccessNetwork
from tasksuccess.models.registry import ModelConfig, ModelSpec, build_network, model_names, model_spec, register_model

__all__ = ["FCN", "FCNConfig", "TimingFCN", "TimingFCNConfig", "Trunk", "ModelConfig", "ModelSpec", "SuccessNetwork",
           "build_network", "model_names", "model_spec", "register_model"]
