"""An exponential moving average of a network's weights, for steadier adversarial training.

Adversarial objectives move the weights in a tug of war, so the weights of any
one epoch are a noisy sample; their running average (Polyak averaging) is
steadier. The average is kept in a shadow copy of the network, updated after
every optimiser step; validation, model selection and the shipped model use it.
"""

from __future__ import annotations

import copy

import torch
from torch import nn


class WeightAverage:
    def __init__(self, network: nn.Module, decay: float) -> None:
        self.network, self.decay = network, decay
        self.averaged = copy.deepcopy(network).requires_grad_(False)

    @torch.no_grad()
    def update(self) -> None:
        averaged = self.averaged.state_dict()
        for key, value in self.network.state_dict().items():
            if value.is_floating_point():
                averaged[key].lerp_(value, 1.0 - self.decay)
            else:
                averaged[key].copy_(value)

    def restart(self) -> None:
        """Start averaging afresh from the current weights (a new training stage)."""
        self.averaged.load_state_dict(self.network.state_dict())
