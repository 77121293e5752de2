"""Inference backends: what runs a classifier's members (torch, compiled, onnxruntime), one file each."""

from tasksuccess.inference import compiled_backend, onnxruntime_backend, torch_backend  # noqa: F401 - they register
from tasksuccess.inference.backends import Backend, backend_names, make_backend, register_backend

__all__ = ["Backend", "backend_names", "make_backend", "register_backend"]
