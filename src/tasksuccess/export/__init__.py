"""Shipping a trained classifier: ONNX export, and ONNX Runtime as an inference backend."""

from tasksuccess.export.onnx import export_onnx, onnx_bytes

__all__ = ["export_onnx", "onnx_bytes"]
