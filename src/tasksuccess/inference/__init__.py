"""Inference backends: what runs a classifier's members (torch, compiled, onnxruntime, openvino, openvino-int8)."""

from tasksuccess.inference import (compiled_backend, onnxruntime_backend, openvino_backend,  # noqa: F401 - they register
                                  openvino_int8_backend, torch_backend)
from tasksuccess.inference.backends import (AUTO, Backend, BackendInput, FrameOutputs, auto_backend, backend_names,
                                           make_backend, register_backend)

__all__ = ["AUTO", "Backend", "BackendInput", "FrameOutputs", "auto_backend", "backend_names", "make_backend",
           "register_backend"]
