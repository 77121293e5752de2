"""torch.compile'd copies of the networks: fewer Python calls and casts per frame than eager PyTorch."""

from __future__ import annotations

import torch

from tasksuccess.core.hardware import torch_threads
from tasksuccess.core.preprocessing import Preprocessing
from tasksuccess.inference.backends import Backend, BackendInput, FrameOutputs, register_backend
from tasksuccess.inference.rewrites import inference_copy


@register_backend("compiled")
class CompiledBackend(Backend):
    """Copies of the networks (paper blocks pooled first, inference/rewrites.py) in the precision in use when it is
    prepared (bf16 copies hold bf16 weights, so no cast per call), compiled at the first call of each batch shape
    (tens of seconds). Frame models."""

    def __init__(self, members: BackendInput, threads: int | None = None) -> None:
        super().__init__(members)
        self.threads = threads  # set around each call only (core/hardware.py, torch_threads)
        self.dtype = members.dtype() or torch.float32
        self.networks = [torch.compile(inference_copy(network).to(self.dtype), dynamic=False)
                         for network in members.networks]

    @property
    def precision(self) -> str:
        return "bf16" if self.dtype == torch.bfloat16 else "fp32"

    def frame_outputs(self, pixels: torch.Tensor) -> FrameOutputs:
        with torch_threads(self.threads), torch.inference_mode():
            images = Preprocessing.scale(pixels).to(self.members.device, self.dtype)
            outputs = [network(images) for network in self.networks]
        timing = [output["timing"].float().cpu() for output in outputs] if self.members.timing else None
        return FrameOutputs([output["logits"].float().cpu() for output in outputs], timing)
