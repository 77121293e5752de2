"""Networks and the registry that maps model names to them.

Importing this package imports every model file, and each registers itself.
A new model is one new file here, imported below.
"""

# Each file registers its models; `tasksuccess models` lists them in this order.
# isort: off
from tasksuccess.models import fcn  # noqa: F401
from tasksuccess.models import attention_rnn, transformer  # noqa: F401
from tasksuccess.models import domain  # noqa: F401
from tasksuccess.models import nasnet, spatial_mlp  # noqa: F401
# isort: on
from tasksuccess.models.fcn import FCN, FCNConfig, TimingFCN, TimingFCNConfig, Trunk
from tasksuccess.models.network import SuccessNetwork, WindowNetwork
from tasksuccess.models.registry import ModelConfig, ModelSpec, build_network, model_names, model_spec, register_model

__all__ = ["FCN", "FCNConfig", "TimingFCN", "TimingFCNConfig", "Trunk", "ModelConfig", "ModelSpec", "SuccessNetwork", "WindowNetwork",
           "build_network", "model_names", "model_spec", "register_model"]
