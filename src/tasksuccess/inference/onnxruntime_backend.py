"""ONNX Runtime on the classifier's own ONNX export (export/onnx.py), in fp32 on the CPU."""

from __future__ import annotations

import numpy as np
import torch

from tasksuccess.core.errors import ConfigError, ModelFileError
from tasksuccess.inference.backends import Backend, BackendInput, FrameOutputs, register_backend


def onnx_session(model: bytes, threads: int | None = None):
    """An ONNX Runtime CPU session of an ONNX model; `threads` caps its intra-op threads."""
    try:
        import onnxruntime
    except ImportError:
        raise ConfigError("the ONNX Runtime backend needs onnxruntime: pip install 'tasksuccess[onnx]'") from None
    options = onnxruntime.SessionOptions()
    if threads is not None:
        options.intra_op_num_threads = threads
    try:
        return onnxruntime.InferenceSession(model, options, providers=["CPUExecutionProvider"])
    except Exception as error:  # noqa: BLE001 - ONNX Runtime raises its own kinds
        raise ModelFileError(f"ONNX Runtime cannot run the exported model ({error})") from None


@register_backend("onnxruntime")
class OnnxRuntimeBackend(Backend):
    """Every member in one session of the exported graph (a snapshot of the networks when prepared); its timing
    output (`member_timing`) from the same run as the logits."""

    def __init__(self, members: BackendInput, threads: int | None = None) -> None:
        super().__init__(members)
        self.session = onnx_session(members.onnx(), threads)
        self.outputs = ["member_logits", "member_timing"] if members.timing else ["member_logits"]

    @property
    def precision(self) -> str:
        return "fp32"

    def frame_outputs(self, pixels: torch.Tensor) -> FrameOutputs:
        # numpy's division, the same numbers as Preprocessing.scale, without PyTorch's threads for one frame
        feed = {"images": np.ascontiguousarray(pixels.numpy()).astype(np.float32) / np.float32(255.0)}
        logits, *timing = self.session.run(self.outputs, feed)
        return FrameOutputs(list(torch.from_numpy(logits)), list(torch.from_numpy(timing[0])) if timing else None)
