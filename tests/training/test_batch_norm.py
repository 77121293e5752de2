import contextlib

import numpy as np
import torch
from helpers.demos import square_demo
from torch import nn

from tasksuccess.core.preprocessing import Preprocessing
from tasksuccess.training import fit
from tasksuccess.training.batch_norm import recalibrate_batch_norm


def test_recalibration_sets_statistics_of_the_given_frames():
    network = nn.Sequential(nn.Conv2d(3, 4, 3), nn.ReLU(), nn.BatchNorm2d(4)).eval()
    images = torch.randint(0, 256, (130, 3, 8, 8), dtype=torch.uint8)
    chosen = np.arange(10, 130)
    recalibrate_batch_norm(network, images, chosen, torch.device("cpu"), contextlib.nullcontext)
    with torch.no_grad():
        activations = network[1](network[0](Preprocessing.scale(images[chosen])))
    layer = network[2]
    torch.testing.assert_close(layer.running_mean, activations.mean(dim=(0, 2, 3)), rtol=1e-2, atol=1e-4)
    torch.testing.assert_close(layer.running_var, activations.var(dim=(0, 2, 3), unbiased=True), rtol=2e-2, atol=1e-4)
    assert layer.momentum == 0.1 and not network.training


def test_layers_off_the_forward_path_keep_their_statistics():
    """The domain head and canonical ADDA's frozen source encoder are not run by the classifier's forward."""
    from tasksuccess.models import build_network

    network = build_network("adda-canonical", 64)
    off_path = [network.domain_head[2], network.source_encoder[0][2]]
    for layer in off_path:
        layer.running_mean.fill_(3.0)
    images = torch.randint(0, 256, (8, 3, 64, 64), dtype=torch.uint8)
    recalibrate_batch_norm(network, images, np.arange(8), torch.device("cpu"), contextlib.nullcontext)
    assert all(torch.all(layer.running_mean == 3.0) for layer in off_path)
    assert not torch.all(network.encoder[0][2].running_mean == 0.0)


def test_domain_adaptation_models_end_with_target_statistics(square_demos):
    target = [square_demo(index, seed=9) for index in range(2)]
    classifier = fit("adda", square_demos, target=target, epochs=1, image_size=64, progress=False)
    assert classifier.training.batch_norm_statistics == "target frames (AdaBN)"
    before = {key: value.clone() for key, value in classifier.network.state_dict().items() if "running" in key}
    target_images = torch.cat([Preprocessing(64).resize(demo.frames) for demo in target])
    recalibrate_batch_norm(classifier.network, target_images, np.arange(len(target_images)), torch.device("cpu"), contextlib.nullcontext)
    after = classifier.network.state_dict()
    for key, value in before.items():
        torch.testing.assert_close(value, after[key], rtol=2e-2, atol=2e-3)  # bf16 in training, fp32 here
