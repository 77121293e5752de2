"""A trained classifier as one ONNX file (inference/onnxruntime_backend.py runs it).

The file takes `images`: float32 B x 3 x S x S (B x V x 3 x S x S for a model that
reads V cameras), frames resized to S x S (bilinear, antialiased) and scaled to
[0, 1], as `Preprocessing` does; the batch size is free. It gives `member_logits`
(M x B x 2, each ensemble member's class logits), `success_probability` (B, the
members' mean calibrated P(success)) and, for a model whose networks have a timing
path (T-FCN), `member_timing` (M x B, each member's timing output t/(T-1), from the
same pass: the progress is their mean clipped to [0, 1]). Its metadata holds the preprocessing, the
calibration, the thresholds and the temporal filter as JSON, so the file alone is
enough to decide. Sequence models (which read windows of frame embeddings) are
not exported.
"""

from __future__ import annotations

import io
import json
import warnings
from pathlib import Path

import torch
from torch import nn

from tasksuccess.core.errors import ConfigError

OPSET = 18


class _Exported(nn.Module):
    """Every member on the same images (its paper blocks pooled first, inference/rewrites.py), their class logits
    stacked and their calibrated mean, and their timing outputs stacked where they have a timing path."""

    def __init__(self, classifier) -> None:
        super().__init__()
        from tasksuccess.inference.rewrites import inference_copy

        self.members = nn.ModuleList(inference_copy(network) for network in classifier.networks)
        self.timing = classifier.model_config.predicts_timing
        calibration = classifier.calibration
        self.scale, self.offset = float(calibration.scale), float(calibration.bias + calibration.shift)

    def forward(self, images: torch.Tensor):
        outputs = [member(images) for member in self.members]
        logits = torch.stack([output["logits"].float() for output in outputs])
        success = logits[..., 1] - logits[..., 0]
        probability = torch.sigmoid(self.scale * success + self.offset).mean(dim=0)
        if self.timing:
            return logits, probability, torch.stack([output["timing"].float() for output in outputs])
        return logits, probability


def _input_shape(classifier) -> tuple[int, ...]:
    size = classifier.preprocessing.image_size
    cameras = classifier.model_config.camera_names()
    return (2, 3, size, size) if cameras is None else (2, len(cameras), 3, size, size)


def onnx_bytes(classifier) -> bytes:
    """The classifier's networks as an ONNX model (see the module's docstring for its inputs and outputs)."""
    if classifier.reads == "window":
        raise ConfigError(f"{classifier.model_name} reads windows of frames; only frame models export to ONNX")
    module = _Exported(classifier).eval()
    example = torch.rand(_input_shape(classifier))
    outputs = {"member_logits": {1: "batch"}, "success_probability": {0: "batch"}}
    if module.timing:
        outputs["member_timing"] = {1: "batch"}
    buffer = io.BytesIO()
    with torch.inference_mode(False), torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # the TorchScript exporter: exact, and needs no onnxscript
        torch.onnx.export(module, (example,), buffer, input_names=["images"], output_names=list(outputs),
                          dynamic_axes={"images": {0: "batch"}, **outputs}, opset_version=OPSET, dynamo=False)
    return _with_metadata(buffer.getvalue(), classifier)


def _with_metadata(model_bytes: bytes, classifier) -> bytes:
    import onnx

    model = onnx.load_from_string(model_bytes)
    description = classifier.describe()
    for key in ("model_name", "preprocessing", "model_config", "calibration", "thresholds", "decoder", "decoder_states",
                "package_version"):
        entry = model.metadata_props.add()
        entry.key, entry.value = f"tasksuccess.{key}", json.dumps(description[key])
    return model.SerializeToString()


def _written_here(path: Path) -> bool:
    """An ONNX file this package exported (its metadata names a tasksuccess model)."""
    try:
        import onnx

        return any(entry.key == "tasksuccess.model_name" for entry in onnx.load(str(path), load_external_data=False).metadata_props)
    except Exception:  # noqa: BLE001 - anything unreadable is not ours
        return False


def export_onnx(classifier, path: str | Path, overwrite: bool = False) -> Path:
    """Write `onnx_bytes(classifier)` to `path`, completely or not at all; never over a file of someone else's."""
    from tasksuccess.core.safe_outputs import output_file

    path = Path(path)
    if path.suffix != ".onnx":
        raise ConfigError(f"{path}: an ONNX file's name ends in .onnx")
    model = onnx_bytes(classifier)
    with output_file(path, overwrite, made_here=_written_here) as temporary:
        temporary.write_bytes(model)
    return path
