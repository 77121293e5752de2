"""OpenVINO in INT8: the classifier's ONNX export quantised after training by NNCF on its quantisation frames.

On a CPU with VNNI, INT8 ran the paper's trunk 2.6x and the default Lite0 trunk 1.2-1.4x
faster than fp32; where the CPU has bf16, `openvino` in bf16 is faster still on Lite0
(benchmarks/README.md, "Inference on an AVX-512 machine"). Only the encoder is quantised;
the small heads stay in fp32 (see `quantised`). NNCF measures the activations' ranges
on the quantisation frames that `fit` keeps with the model (`quantisation_frames`: a few
of its training and unlabelled target frames, never a test frame; NNCF's own word for
them is a calibration dataset, which is not `decision/`'s calibration). Quantising
changes the probabilities a little, so the backend measures how many of those frames
keep their decision at the model's frame threshold (`decision_agreement`) and warns
below the bar bf16 must meet. The quantised graph is cached beside OpenVINO's compiled models, keyed by
the export, the frames, the recipe and NNCF's version, so a second load does not
quantise again.
"""

from __future__ import annotations

import hashlib
import logging
import os
import re
import shutil
import tempfile
import warnings
from pathlib import Path

import numpy as np
import torch

from tasksuccess.core.errors import ConfigError
from tasksuccess.core.hardware import BF16_AGREEMENT
from tasksuccess.inference.backends import BackendInput, register_backend
from tasksuccess.inference.openvino_backend import OpenVinoBackend, cache_folder, import_openvino, opt_out_of_telemetry
from tasksuccess.core.preprocessing import Preprocessing


QUANTISATION_RECIPE = "encoder-int8-heads-fp32 v1"  # part of the cache key: a new recipe never reads an old graph


def _nncf():
    opt_out_of_telemetry()
    try:
        import nncf
    except ImportError:
        raise ConfigError("the openvino-int8 backend needs nncf: pip install 'tasksuccess[int8]'") from None
    nncf.set_log_level(logging.ERROR)  # it lists every node it leaves in fp32
    return nncf


def encoder_name(network: torch.nn.Module) -> str:
    """The path of the network's encoder (`trunk`, `classifier/trunk`), as the ONNX export names its nodes."""
    return next(name for name, module in network.named_modules() if module is network.encoder).replace(".", "/")


def quantised(model, inputs: np.ndarray, encoder: str):
    """`model` (an OpenVINO model of the ONNX export) with its members' encoders in INT8, their activation ranges
    measured on `inputs`, the quantisation frames (float N x ... in [0, 1]); the heads stay in fp32: on the demo
    model, quantising the small head too moved P(success) by up to 0.56 and changed 11% of the decisions, the
    encoder alone by 0.04 and none."""
    nncf = _nncf()
    heads = nncf.IgnoredScope(patterns=[rf"^(?!/members\.\d+/{re.escape(encoder)}/).*"], validate=False)
    samples = [inputs[index : index + 1] for index in range(len(inputs))]
    return nncf.quantize(model, nncf.Dataset(samples), subset_size=len(samples), ignored_scope=heads)


def save_to_cache(model, cached: Path) -> None:
    """`model` saved as `cached` (.xml) and its weights (.bin), written in a folder of its own and renamed into
    place: the names are predictable, so a link planted at one is replaced, not followed, and a graph cut short by
    a killed process is never read."""
    staging = Path(tempfile.mkdtemp(dir=cached.parent, prefix=f".{cached.stem}.partial-"))
    try:
        import_openvino().save_model(model, str(staging / cached.name))
        os.replace(staging / cached.with_suffix(".bin").name, cached.with_suffix(".bin"))
        os.replace(staging / cached.name, cached)  # last: its presence says the graph is complete
    finally:
        shutil.rmtree(staging, ignore_errors=True)


@register_backend("openvino-int8")
class OpenVinoInt8Backend(OpenVinoBackend):
    """Every member in one INT8 graph; `decision_agreement` is the share of the quantisation frames whose decision
    INT8 keeps against PyTorch fp32."""

    def __init__(self, members: BackendInput, threads: int | None = None) -> None:
        if members.quantisation_frames is None:
            raise ConfigError(f"{members.model_name}: INT8 quantises on the quantisation frames (training frames) "
                              "that fit keeps with the model, and this one has none (saved before they were kept); "
                              "fit it again, or set classifier.quantisation_frames to some of its training frames "
                              "(uint8, as preprocessing.resize_views gives them)")
        self.quantisation_inputs = Preprocessing.scale(torch.as_tensor(members.quantisation_frames))
        super().__init__(members, threads)
        self.decision_agreement = self._decision_agreement()
        if self.decision_agreement < BF16_AGREEMENT:
            warnings.warn(f"{members.model_name} in INT8 keeps the decision of only {self.decision_agreement:.1%} "
                          f"of its quantisation frames (bf16 must keep {BF16_AGREEMENT:.1%}); prefer "
                          "backend='openvino'", RuntimeWarning, stacklevel=2)

    @property
    def precision(self) -> str:
        return "int8"

    def prepared_model(self, core, model_bytes: bytes):
        nncf = _nncf()
        inputs, encoder = np.ascontiguousarray(self.quantisation_inputs.numpy()), encoder_name(self.members.networks[0])
        recipe = f"{QUANTISATION_RECIPE} {encoder} nncf {nncf.__version__}".encode()
        digest = hashlib.sha256(model_bytes + inputs.tobytes() + recipe).hexdigest()
        cached = cache_folder() / f"int8-{digest[:32]}.xml"
        if cached.exists():
            return core.read_model(str(cached))
        model = quantised(super().prepared_model(core, model_bytes), inputs, encoder)
        try:
            save_to_cache(model, cached)
        except (OSError, RuntimeError):
            pass  # an unwritable cache only costs a quantisation per load
        return model

    def _decision_agreement(self) -> float:
        """Share of the quantisation frames decided alike in INT8 and by the networks in fp32, at the frame threshold."""
        members = self.members
        with torch.inference_mode():
            reference = [network.eval()(self.quantisation_inputs.to(members.device))["logits"].float().cpu()
                         for network in members.networks]
        quantised_logits = self.frame_outputs(torch.as_tensor(members.quantisation_frames)).logits
        decisions = [members.decisions(outputs) for outputs in (reference, quantised_logits)]
        return float((decisions[0] == decisions[1]).mean())
