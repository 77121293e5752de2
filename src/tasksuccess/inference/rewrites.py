"""Exact rewrites of a trained network for inference: the paper's blocks pool first.

The paper's block is conv -> ReLU -> BatchNorm -> 2x2 max-pool, so the ReLU and
the BatchNorm run on four times the pixels they need. With the BatchNorm as
s * x + t per channel (s = gamma / sqrt(var + eps)) and d = s * conv(x) (the
scale folded into the conv's weights), the block's output is

    max-pool(s * relu(conv(x)) + t) = clamp(max-pool(d)) + t,

where clamp is max(., 0) on channels with s >= 0 and min(., 0) on channels with
s < 0: max-pool commutes with an increasing map, and s * relu(c) is max(d, 0) or
min(d, 0). So the rewritten block is conv -> max-pool -> clamp -> + t, equal to the
original up to floating-point rounding. Backends that snapshot the networks
(the ONNX export, hence ONNX Runtime and OpenVINO, and torch.compile) run the
rewritten copy; the eager PyTorch backend runs the networks as trained, so that
changing them (AdaBN) counts at once.
"""

from __future__ import annotations

import copy

import torch
from torch import nn


class PooledFirstBlock(nn.Module):
    """conv (BatchNorm's scale folded in) -> 2x2 max-pool -> per-channel clamp at 0 -> + BatchNorm's shift."""

    def __init__(self, conv: nn.Conv2d, sign: torch.Tensor, shift: torch.Tensor) -> None:
        super().__init__()
        self.conv, self.pool = conv, nn.MaxPool2d(2)
        self.all_positive = bool((sign > 0).all())
        self.register_buffer("sign", sign.view(1, -1, 1, 1))
        self.register_buffer("shift", shift.view(1, -1, 1, 1))

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        pooled = self.pool(self.conv(images))
        clamped = torch.relu(pooled) if self.all_positive else self.sign * torch.relu(self.sign * pooled)
        return clamped + self.shift


def is_paper_block(module: nn.Module) -> bool:
    """[Conv2d, ReLU, BatchNorm2d with running statistics, MaxPool2d(2)]: models/fcn.py's `conv_block`."""
    if not isinstance(module, nn.Sequential) or len(module) != 4:
        return False
    conv, relu, norm, pool = module
    return (type(conv) is nn.Conv2d and type(relu) is nn.ReLU and type(norm) is nn.BatchNorm2d
            and type(pool) is nn.MaxPool2d and pool.kernel_size in (2, (2, 2)) and pool.stride in (2, (2, 2))
            and pool.padding in (0, (0, 0)) and not pool.ceil_mode and norm.track_running_stats
            and norm.running_var is not None)


@torch.no_grad()
def pooled_first(block: nn.Sequential) -> PooledFirstBlock:
    conv, _, norm, _ = block
    scale = (norm.weight if norm.affine else torch.ones_like(norm.running_var)) / torch.sqrt(norm.running_var + norm.eps)
    shift = (norm.bias if norm.affine else torch.zeros_like(norm.running_mean)) - norm.running_mean * scale
    folded = copy.deepcopy(conv)
    folded.weight.mul_(scale.view(-1, 1, 1, 1))
    if folded.bias is not None:
        folded.bias.mul_(scale)
    sign = torch.where(scale < 0, -1.0, 1.0).to(scale.dtype)
    return PooledFirstBlock(folded, sign, shift.detach().clone())


def inference_copy(network: nn.Module) -> nn.Module:
    """A copy of `network` in eval mode with every paper block pooled first; the network itself is left as it is."""
    rewritten = copy.deepcopy(network).eval()
    _rewrite_children(rewritten)
    return rewritten


def _rewrite_children(module: nn.Module) -> None:
    for name, child in module.named_children():
        if is_paper_block(child):
            setattr(module, name, pooled_first(child))
        else:
            _rewrite_children(child)
