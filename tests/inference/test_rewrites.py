"""The pooled-first rewrite of the paper's blocks gives the training graph's outputs, on random and trained weights."""

import numpy as np
import pytest
import torch
from helpers.demos import square_demo
from torch import nn

from tasksuccess.inference.rewrites import PooledFirstBlock, inference_copy
from tasksuccess.models import model_spec
from tasksuccess.training import fit

PAPER_BLOCK_MODELS = [("fcn", {}), ("t-fcn", {"trunk": "paper"}), ("dann", {}), ("adda", {}), ("t-fcn-adda", {}),
                      ("fcn", {"cameras": "main,wrist"})]


def randomised_statistics(network: nn.Module, seed: int = 0) -> nn.Module:
    """BatchNorm layers with running statistics and scales of both signs, as no fresh network has them."""
    generator = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for module in network.modules():
            if isinstance(module, nn.BatchNorm2d):
                size = module.num_features
                module.running_mean.copy_(torch.randn(size, generator=generator) * 0.3)
                module.running_var.copy_(torch.rand(size, generator=generator) + 0.2)
                module.weight.copy_(torch.randn(size, generator=generator))
                module.bias.copy_(torch.randn(size, generator=generator) * 0.3)
    return network.eval()


@pytest.mark.parametrize("name, options", PAPER_BLOCK_MODELS)
def test_pooling_first_equals_the_training_graph_on_random_weights(name, options):
    spec = model_spec(name)
    torch.manual_seed(0)
    network = randomised_statistics(spec.build(spec.make_config(image_size=64, width=8, **options)))
    views = (2,) if options.get("cameras") else ()
    images = torch.rand(3, *views, 3, 64, 64)
    rewritten = inference_copy(network)
    blocks = [module for module in rewritten.modules() if isinstance(module, PooledFirstBlock)]
    assert len(blocks) >= 6 and any(not block.all_positive for block in blocks)
    assert not any(isinstance(module, nn.BatchNorm2d) for block in blocks for module in block.modules())
    with torch.no_grad():
        expected, got = network(images), rewritten(images)
    for key in ("logits", "timing"):
        if key in expected:
            scale = expected[key].abs().max().item() + 1.0
            torch.testing.assert_close(got[key], expected[key], rtol=0, atol=1e-5 * scale)
    assert any(isinstance(module, nn.BatchNorm2d) for module in network.modules()), "the original is left as it was"


def test_pooling_first_equals_the_training_graph_on_trained_weights():
    demos = [square_demo(index) for index in range(4)]
    classifier = fit("fcn", demos, image_size=64, width=8, epochs=2, folds=2, seed=0, progress=False, precision="fp32")
    frames = demos[0].frames
    expected = classifier.member_probabilities(frames)
    classifier.networks = [inference_copy(network) for network in classifier.networks]
    np.testing.assert_allclose(classifier.member_probabilities(frames), expected, atol=1e-5)


def test_a_pretrained_trunk_is_left_as_it_is():
    spec = model_spec("t-fcn")
    network = spec.build(spec.make_config(image_size=64))
    assert not any(isinstance(module, PooledFirstBlock) for module in inference_copy(network).trunk.modules())
