"""PyTorch eager inference, in the classifier's inference precision (bf16 autocast where it is chosen)."""

from __future__ import annotations

import torch

from tasksuccess.core.hardware import autocast, torch_threads
from tasksuccess.core.preprocessing import Preprocessing
from tasksuccess.inference.backends import Backend, BackendInput, FrameOutputs, register_backend
from tasksuccess.models.backbone import FeatureNetwork


@register_backend("torch")
class TorchBackend(Backend):
    """Reads the classifier's networks (and its precision) as they are at each call, so changes to them (AdaBN)
    count at once.

    Members that share a frozen backbone compute its features of a batch once.
    """

    serves_windows = True

    def __init__(self, members: BackendInput, threads: int | None = None) -> None:
        super().__init__(members)
        self.threads = threads  # set around each call only (core/hardware.py, torch_threads)

    @property
    def precision(self) -> str:
        return "fp32" if self.members.dtype() is None else "bf16"

    def _autocast(self):
        return autocast(torch.device(self.members.device), self.members.dtype())

    def frame_outputs(self, pixels: torch.Tensor) -> FrameOutputs:
        members = self.members
        shared, outputs, timing = {}, [], []
        with torch_threads(self.threads), torch.inference_mode(), self._autocast():
            images = Preprocessing.scale(pixels).to(members.device)
            for network in members.networks:
                network.eval()
                if members.reads == "window":
                    outputs.append(network.embed(images).float().cpu())
                    continue
                if isinstance(network, FeatureNetwork) and network.frozen:
                    key = id(network.backbone)
                    if key not in shared:
                        shared[key] = network.features(images)
                    output = network.classify(shared[key])
                else:
                    output = network(images)
                outputs.append(output["logits"].float().cpu())
                if members.timing:
                    timing.append(output["timing"].float().cpu())
        return FrameOutputs(outputs, timing if members.timing else None)

    def window_logits(self, member: int, windows: torch.Tensor, padding: torch.Tensor) -> torch.Tensor:
        network, device = self.members.networks[member], self.members.device
        with torch_threads(self.threads), torch.inference_mode(), self._autocast():
            network.eval()
            return network(windows.to(device), padding.to(device))["logits"].float().cpu()
