"""The inference backend registry: what runs a classifier's members on preprocessed frames.

A classifier is what it decides with (members, calibration, thresholds, decoder);
a backend is how its members are run. A backend is given a `BackendInput` (the
networks, what they read, the device, the dtype, INT8's quantisation frames and the
few things a backend asks of the decision), never the classifier itself. To add one:
a file in this folder with a `Backend` subclass decorated by `@register_backend("name")`,
imported in `inference/__init__.py`. `load(..., backend=name)`, `use_backend(name)`, the
CLI's `--backend` and tests/inference/test_backends.py (every backend against PyTorch fp32)
pick it up from the registry.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy
import torch
from torch import nn

from tasksuccess.core.errors import ConfigError, ModelFileError
from tasksuccess.core.hardware import resolve_threads
from tasksuccess.core.registry import Registry

AUTO = "auto"
BACKENDS: Registry[type[Backend]] = Registry("backend", reserved=(AUTO,))


@dataclass
class BackendInput:
    """What a backend runs, and the little it asks of the classifier that owns the networks.

    `networks` is the classifier's own list: the eager PyTorch backend runs them as they are at each call (AdaBN
    counts at once), a backend that snapshots them (an export, a compilation) copies them when it is prepared.
    `dtype` says the autocast dtype inference runs in now (None: fp32), so a precision changed after the backend
    was prepared counts where the backend computes eagerly. `timing` says the networks have a timing path
    (their forward returns `timing`), which every backend returns beside the logits. `onnx` gives the networks'
    ONNX export (export/onnx.py), made only when a backend reads it. `decisions` turns every member's class logits
    (a list of N x 2 tensors) of a batch of frames into the classifier's frame decisions (N bools), which INT8
    compares before and after quantising. `quantisation_frames` are the frames INT8 measures activation ranges on
    (uint8, as `preprocessing.resize_views` gives them), None if unknown.
    """

    networks: list[nn.Module]
    reads: str  # "frame" or "window"
    timing: bool  # the networks' forward returns `timing` too (T-FCN's timing path)
    device: str
    dtype: Callable[[], torch.dtype | None]
    model_name: str  # for messages
    onnx: Callable[[], bytes]
    decisions: Callable[[list[torch.Tensor]], numpy.ndarray]
    quantisation_frames: torch.Tensor | None = None


def register_backend(name: str):
    """Decorator for a `Backend` subclass, registered as `name` (which it then carries as `name`)."""

    def register(cls: type[Backend]) -> type[Backend]:
        BACKENDS.register(name, cls)
        cls.name = name
        return cls

    return register


def backend_names() -> tuple[str, ...]:
    return tuple(BACKENDS.names())


def auto_backend(members: BackendInput, **options) -> Backend:
    """What `backend="auto"` runs: OpenVINO where it is installed and serves the model (frame models that export to
    ONNX, on the CPU): one default network streamed at 2.0-2.3x eager PyTorch's speed in fp32 and 3.4x in bf16 where
    the CPU has it (benchmarks/README.md, "Inference backends", "Inference on an AVX-512 machine"); PyTorch
    otherwise. INT8 (`openvino-int8`) is never chosen for the user: it needs NNCF and moves probabilities more."""
    if members.reads == "frame" and str(members.device) == "cpu" and importlib.util.find_spec("openvino"):
        try:
            return make_backend("openvino", members, **options)
        except ModelFileError:  # a network the ONNX export does not take (a backbone's dynamic pooling)
            pass
    return make_backend("torch", members, **options)


def make_backend(name: str, members: BackendInput, **options) -> Backend:
    """The backend `name` ("auto": `auto_backend`), prepared once for `members` (an export or a compilation
    happens here)."""
    if "threads" in options:
        options = {**options, "threads": resolve_threads(options["threads"])}
    if name == AUTO:
        return auto_backend(members, **options)
    backend = BACKENDS.get(name)(members, **options)
    backend.options = dict(options)  # what it was prepared with, for a copy run the same way (adapt)
    return backend


class FrameOutputs(NamedTuple):
    """What a backend gives of a batch of frames, per member, float32 on the CPU, from one pass of the networks."""

    logits: list[torch.Tensor]  # B x 2 class logits of a frame model; B x E frame embeddings of a window model
    timing: list[torch.Tensor] | None  # B, the timing path's t/(T-1); None where the networks have none


class Backend:
    """Runs the members of one classifier (`members`, a `BackendInput`): prepared once, then called per batch of
    preprocessed frames.

    Every backend takes `threads` (None: the library's default), how many cores it computes on: 1 beside other
    busy processes (a simulator, a learner) keeps it from collapsing (benchmarks/README.md, "Inference backends").
    Frames come as their uint8 pixels, B x 3 x S x S (B x V x 3 x S x S for V cameras), as
    `Preprocessing.resize_views` gives them, and each backend scales them to [0, 1] where it runs fastest (PyTorch's
    through `Preprocessing.scale`, OpenVINO's inside its graph). A backend that snapshots the networks
    (an export, a compilation) does not see later changes to them; `use_backend` again.
    """

    name: ClassVar[str]
    serves_windows: ClassVar[bool] = False  # runs models that read windows of frame embeddings

    def __init__(self, members: BackendInput) -> None:
        if members.reads == "window" and not self.serves_windows:
            raise ConfigError(f"the {self.name} backend runs frame models; {members.model_name} reads windows")
        self.members = members
        self.options: dict = {}

    @property
    def precision(self) -> str:
        """What the members compute in: "fp32" or "bf16"."""
        raise NotImplementedError

    def frame_outputs(self, pixels: torch.Tensor) -> FrameOutputs:
        """Per member of uint8 `pixels`: the class logits (B x 2) of a frame model, the frame embeddings (B x E) of a
        window model, and the timing output (B) of networks with a timing path (`members.timing`)."""
        raise NotImplementedError

    def window_logits(self, member: int, windows: torch.Tensor, padding: torch.Tensor) -> torch.Tensor:
        """Member `member`'s class logits (B x 2) of B windows of embeddings (B x W x E, `padding` B x W)."""
        raise ConfigError(f"the {self.name} backend runs frame models only")
