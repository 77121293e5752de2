import pytest
import torch

from tasksuccess.core.errors import ConfigError
from tasksuccess.models import FCN, TimingFCN, Trunk, build_network, model_names


def parameter_count(module):
    return sum(parameter.numel() for parameter in module.parameters())


def test_trunk_maps_160_pixels_to_10x10x256():
    assert Trunk()(torch.zeros(2, 3, 160, 160)).shape == (2, 256, 10, 10)


def test_fcn_outputs_two_logits_and_trunk_features():
    outputs = FCN()(torch.zeros(3, 3, 160, 160))
    assert outputs["logits"].shape == (3, 2)
    assert outputs["features"].shape == (3, 256, 10, 10)


def test_fcn_has_six_conv_blocks_and_one_conv_layer():
    convolutions = [module for module in FCN().modules() if isinstance(module, torch.nn.Conv2d)]
    assert [conv.out_channels for conv in convolutions] == [64, 128, 256, 256, 128, 64, 2]
    assert parameter_count(FCN()) == 1_332_674


def test_t_fcn_has_class_and_timing_outputs_and_about_1_85m_parameters():
    outputs = TimingFCN()(torch.zeros(3, 3, 160, 160))
    assert outputs["logits"].shape == (3, 2)
    assert outputs["timing"].shape == (3,)
    assert parameter_count(TimingFCN()) == 1_852_819


def test_t_fcn_paths_exchange_features():
    network = TimingFCN().eval()
    images = torch.rand(2, 3, 64, 64)
    before = network(images)["logits"].detach().clone()
    with torch.no_grad():
        network.timing_stage1[0].weight.mul_(3.0)  # a change in the timing path alone
    assert not torch.allclose(before, network(images)["logits"])


@pytest.mark.parametrize("size", [64, 96, 128])
def test_networks_accept_smaller_square_inputs(size):
    for name in ("fcn", "t-fcn"):
        assert build_network(name)(torch.zeros(2, 3, size, size))["logits"].shape == (2, 2)


def test_registry_lists_models_and_refuses_unknown_names():
    assert {"fcn", "t-fcn"} <= set(model_names())
    with pytest.raises(ConfigError, match="unknown model 'resnet'.*fcn"):
        build_network("resnet")
