"""OpenVINO on the classifier's own ONNX export: bf16 where the CPU computes it natively, fp32 elsewhere.

The compiled model is cached on disk (OpenVINO's model cache, keyed by the graph, its
weights and the settings), so a second load of the same model skips compilation.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np
import torch

from tasksuccess.core.errors import ConfigError, ModelFileError
from tasksuccess.inference.backends import Backend, BackendInput, FrameOutputs, register_backend


def cache_folder() -> Path:
    """Where compiled models are kept: $TASKSUCCESS_CACHE/openvino, else the user's cache folder."""
    if os.environ.get("TASKSUCCESS_CACHE"):
        return Path(os.environ["TASKSUCCESS_CACHE"]) / "openvino"
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "tasksuccess" / "openvino"


TELEMETRY_OPT_OUT = "OPENVINO_TELEMETRY_OPTOUT"


def opt_out_of_telemetry() -> None:
    """Keep OpenVINO and NNCF from sending usage events (a Google Analytics lookup and post, ~/intel written) when
    imported, which they do unless OPENVINO_TELEMETRY_OPTOUT=1; a user who set it (to 0: opted in) keeps their
    choice. Called before every import of openvino or nncf."""
    os.environ.setdefault(TELEMETRY_OPT_OUT, "1")


def import_openvino():
    """The openvino module, imported with its telemetry off unless the user opted in."""
    opt_out_of_telemetry()
    try:
        import openvino
    except ImportError:
        raise ConfigError("the OpenVINO backend needs openvino: pip install openvino") from None
    return openvino


def native_bf16(core) -> bool:
    """Whether this CPU computes bf16 in hardware (AMX or AVX-512-BF16), as OpenVINO reports it."""
    return "BF16" in core.get_property("CPU", "OPTIMIZATION_CAPABILITIES")


def reading_pixels(openvino, model):
    """`model` taking the frames' uint8 pixels and scaling them to [0, 1] itself, as `Preprocessing.scale` does: in
    the graph, the conversion runs on OpenVINO's own threads instead of PyTorch's beside them (a stream's per-frame
    cost was as much PyTorch's copies as the network)."""
    from openvino.preprocess import PrePostProcessor

    steps = PrePostProcessor(model)
    steps.input("images").tensor().set_element_type(openvino.Type.u8)
    steps.input("images").preprocess().convert_element_type(openvino.Type.f32).scale(255.0)
    return steps.build()


@register_backend("openvino")
class OpenVinoBackend(Backend):
    """Every member in one compiled graph (a snapshot of the networks when prepared), for batch 1 latency."""

    def __init__(self, members: BackendInput, threads: int | None = None) -> None:
        super().__init__(members)
        openvino = import_openvino()
        core = openvino.Core()
        self._precision = "bf16" if members.dtype() is not None and native_bf16(core) else "fp32"
        config = {"INFERENCE_PRECISION_HINT": "bf16" if self._precision == "bf16" else "f32",
                  "PERFORMANCE_HINT": "LATENCY"}
        try:
            cache_folder().mkdir(parents=True, exist_ok=True)
            config["CACHE_DIR"] = str(cache_folder())
        except OSError:
            pass  # an unwritable cache only costs a compilation per load
        if threads:
            config["INFERENCE_NUM_THREADS"] = int(threads)
        try:
            model = reading_pixels(openvino, self.prepared_model(core, members.onnx()))
            self.compiled = core.compile_model(model, "CPU", config)
        except RuntimeError as error:
            raise ModelFileError(f"OpenVINO cannot run the exported model ({error})") from None
        self.request = self.compiled.create_infer_request()

    def prepared_model(self, core, model_bytes: bytes):
        """The OpenVINO model compiled from the classifier's ONNX export (a subclass may transform it)."""
        return core.read_model(io.BytesIO(model_bytes))

    @property
    def precision(self) -> str:
        return self._precision

    def frame_outputs(self, pixels: torch.Tensor) -> FrameOutputs:
        result = self.request.infer({"images": np.ascontiguousarray(pixels.numpy(), dtype=np.uint8)})

        def per_member(output: str) -> list[torch.Tensor]:
            return list(torch.from_numpy(np.array(result[output], dtype=np.float32)))

        return FrameOutputs(per_member("member_logits"), per_member("member_timing") if self.members.timing else None)
