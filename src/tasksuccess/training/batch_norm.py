"""BatchNorm statistics of the target domain for domain-adaptation models (AdaBN).

In training, the adaptation objectives pass target frames through the network
apart from source frames, so BatchNorm normalises them with target statistics;
the running averages, though, mix both domains. Once training is done, one pass
over the unlabelled target frames sets the statistics that inference uses to the
target's (Li et al. 2016), so target frames are normalised at test time as they
were in training. Without it the networks' eval-mode output on target frames
often collapses to one class.
"""

from __future__ import annotations

import copy
from typing import Callable, ContextManager

import numpy as np
import torch
from torch import nn

from tasksuccess.models.network import image_network
from tasksuccess.core.preprocessing import Preprocessing

CHUNK = 64


def adaptable_batch_norm(network: nn.Module) -> list[nn.Module]:
    """The BatchNorm layers that train in the network's training mode (a frozen backbone's keep their statistics)."""
    was_training = network.training
    network.train()
    layers = [module for module in network.modules()
              if isinstance(module, nn.modules.batchnorm._BatchNorm) and module.training]
    network.train(was_training)
    return layers


def recalibrate_batch_norm(
    network: nn.Module, images: torch.Tensor, indices: np.ndarray, device: torch.device, autocast: Callable[[], ContextManager]
) -> None:
    """Set the running statistics of every BatchNorm layer the forward pass reaches to those of images[indices].

    Images are uint8 N x [V x] 3 x S x S. Layers off that path (the domain head, a frozen source encoder) and
    those of a frozen pretrained backbone keep theirs.
    A sequence model's statistics are its frame network's (its sequence head has no BatchNorm).

    Each chunk of 64 frames counts equally (a cumulative average of chunk statistics).
    """
    network = image_network(network)
    was_training = network.training
    layers = adaptable_batch_norm(network)
    if not layers or len(indices) < 2:
        network.train(was_training)
        return
    momenta = [layer.momentum for layer in layers]
    kept = [copy.deepcopy(layer.state_dict()) for layer in layers]
    for layer in layers:
        layer.reset_running_stats()
        layer.momentum = None  # a cumulative average over the pass
    network.train()
    try:
        with torch.no_grad():
            chunks = list(torch.as_tensor(indices, dtype=torch.int64).split(CHUNK))
            if len(chunks) > 1 and len(chunks[-1]) == 1:
                chunks[-2:] = [torch.cat(chunks[-2:])]
            for chunk in chunks:
                with autocast():
                    network(Preprocessing.scale(images[chunk]).to(device))
    finally:
        for layer, momentum, state in zip(layers, momenta, kept):
            layer.momentum = momentum
            if int(layer.num_batches_tracked) == 0:  # off the forward path: nothing was measured
                layer.load_state_dict(state)
        network.train(was_training)
