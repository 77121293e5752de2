"""`SuccessClassifier`: what training returns and what users keep and ship (+ its stream).

It runs its members through an inference backend (inference/), given only what a
backend needs (`backend_input`); its folder is written and read by persistence/model_folder.py.
`load`, which also opens an ensemble's folder, is in scoring/loading.py.
"""

from __future__ import annotations

import copy
import warnings
from collections import deque
from functools import partial
from pathlib import Path

import numpy as np
import torch
from torch import nn

from tasksuccess.decision.calibration import Calibration, success_logits
from tasksuccess.decision.decoders import decoder_names, registered_decoder, threshold_of
from tasksuccess.decision.member_scores import MemberScores
from tasksuccess.decision.stream import DecodedStream
from tasksuccess.demos.demo import Demo
from tasksuccess.core.errors import ConfigError, DataWarning, ModelFileError
from tasksuccess.export.onnx import export_onnx, onnx_bytes
from tasksuccess.core.hardware import BF16_AGREEMENT, resolve_precision
from tasksuccess.inference import BackendInput, make_backend
from tasksuccess.persistence.model_folder import FORMAT_VERSION, load_classifier, package_version, save_classifier
from tasksuccess.models.backbone import weights_record_text
from tasksuccess.models.registry import ModelConfig, model_spec
from tasksuccess.models.sequence import gather_windows, window_indices
from tasksuccess.core.preprocessing import Preprocessing, as_frame_batch, as_one_frame
from tasksuccess.scoring.member_predictions import MemberPredictions, no_progress_error
from tasksuccess.core.training_record import TrainingRecord

PRECISIONS = ("auto", "fp32", "bf16")


class SuccessClassifier(MemberPredictions):
    """Trained networks (one, or the members of an ensemble) with everything needed to decide.

    P(success) of a frame is the members' mean of their calibrated probabilities;
    their spread is the uncertainty. A model whose networks have a timing path (T-FCN)
    also gives each frame's progress (`predict_progress`), from the same pass.
    `decoder` names the decoder (decision/decoders.py) that turns them into what the
    classifier returns; `decoder="filter"` passes them through a causal two-state filter
    over the episode. `decoder_states` holds the state
    each decoder that has one fitted from the training labels (decoder name -> state:
    "filter" -> its `TemporalFilter`); `thresholds` holds the decision threshold of each
    decoder; `threshold` is the one in use.
    `training` is how it was trained (options, data, time, the thresholds' choice): a `TrainingRecord`, kept in
    model.json under "training" (a dict of that shape given here is read into one).
    `backend` runs the members (inference/: "torch" as trained, `load`'s "auto" or what `use_backend` names).
    `quantisation_frames` (uint8, as `preprocessing.resize_views` gives them) are a few of its training frames that
    INT8 quantises on (inference/openvino_int8_backend.py); `fit` keeps them, None if unknown.
    """

    def __init__(
        self,
        networks: nn.Module | list[nn.Module],
        model_name: str,
        preprocessing: Preprocessing | None = None,
        threshold: float = 0.5,
        *,
        thresholds: dict[str, float] | None = None,
        calibration: Calibration | None = None,
        decoder_states: dict[str, object] | None = None,
        decoder: str = "frame",
        training: TrainingRecord | dict | None = None,
        device: str = "cpu",
        model_config: ModelConfig | None = None,
        precision: str = "auto",
        quantisation_frames: torch.Tensor | None = None,
    ) -> None:
        self.networks = list(networks) if isinstance(networks, (list, tuple)) else [networks]
        if not self.networks:
            raise ConfigError("a classifier needs at least one network")
        self.decoder_states = dict(decoder_states or {})
        registered_decoder(decoder).check_usable(self.decoder_states.get(decoder))
        self.model_name = model_name
        self.preprocessing = preprocessing or Preprocessing()
        self.model_config = model_config or model_spec(model_name).make_config(image_size=self.preprocessing.image_size)
        if self.model_config.image_size != self.preprocessing.image_size:
            raise ConfigError(f"the model config's image_size {self.model_config.image_size} differs from the "
                              f"preprocessing's {self.preprocessing.image_size}")
        self.calibration = calibration or Calibration()
        self.decoder = decoder
        self.thresholds = dict(thresholds) if thresholds else {name: float(threshold) for name in decoder_names()}
        self.training = TrainingRecord.coerce(training)
        self.device = device
        self.precision = precision
        self.quantisation_frames = quantisation_frames
        for network in self.networks:
            network.to(self.device).to(memory_format=torch.channels_last).eval()
        self.backend = make_backend("torch", self.backend_input())

    def __deepcopy__(self, memo) -> SuccessClassifier:
        """A copy run by PyTorch eagerly: a backend that snapshots the networks would not see changes to the copy's
        own (AdaBN); `use_backend` on the copy to run it otherwise."""
        copied = object.__new__(type(self))
        memo[id(self)] = copied
        for key, value in self.__dict__.items():
            if key != "backend":
                copied.__dict__[key] = copy.deepcopy(value, memo)
        copied.backend = make_backend("torch", copied.backend_input())
        return copied

    @property
    def networks(self) -> list[nn.Module]:
        """The members' networks; the eager PyTorch backend runs them as they are at each call."""
        return self._networks

    @networks.setter
    def networks(self, networks: list[nn.Module]) -> None:
        self._networks = networks
        if "backend" in self.__dict__:  # a backend that snapshots the networks keeps its copies until use_backend
            self.backend.members.networks = networks

    def backend_input(self) -> BackendInput:
        """What a backend is given to run the members (inference/backends.py): never the classifier itself.
        Its callables are partials, not lambdas, so that a classifier stays picklable."""
        return BackendInput(networks=self.networks, reads=self.reads, timing=self.has_progress, device=self.device,
                            dtype=partial(getattr, self, "inference_dtype"), model_name=self.model_name,
                            onnx=partial(onnx_bytes, self), decisions=partial(frame_decisions, self),
                            quantisation_frames=self.quantisation_frames)

    @property
    def precision(self) -> str:
        """Inference precision: "fp32", "bf16", or "auto" (bf16 where the CPU computes it fast and training
        measured that bf16 keeps the decisions, see `bf16_check`)."""
        return self._precision

    @precision.setter
    def precision(self, value: str) -> None:
        if value not in PRECISIONS:
            raise ConfigError(f"precision must be one of {', '.join(PRECISIONS)}, got {value!r}")
        self._precision = value

    @property
    def inference_dtype(self) -> torch.dtype | None:
        """The autocast dtype inference runs in (None: fp32)."""
        if self.precision == "auto":
            agreement = self.training.bf16_decision_agreement
            if agreement is None or not agreement >= BF16_AGREEMENT:
                return None
        return resolve_precision(self.precision, torch.device(self.device))

    def use_backend(self, backend: str, **options) -> SuccessClassifier:
        """Run the members with the registered backend `backend` ("torch", "compiled", "onnxruntime", "openvino",
        or "auto"), prepared now from the networks as they are."""
        self.backend = make_backend(backend, self.backend_input(), **options)
        return self

    def export_onnx(self, path: str | Path, overwrite: bool = False) -> Path:
        """One ONNX file of the networks, with the preprocessing and decision settings in its metadata."""
        return export_onnx(self, path, overwrite)

    @property
    def network(self) -> nn.Module:
        """The first (or only) member."""
        return self.networks[0]

    @property
    def threshold(self) -> float:
        return self.thresholds[self.decoder]

    @threshold.setter
    def threshold(self, value: float) -> None:
        self.thresholds[self.decoder] = float(value)

    def threshold_for(self, decoder: str) -> float:
        return threshold_of(self.thresholds, decoder)

    @property
    def display_name(self) -> str:
        """The model name, and for a backbone model its backbone and where its weights came from."""
        backbone = self.training.backbone
        if backbone is None or not isinstance(backbone.weights, dict):
            return self.model_name
        return f"{self.model_name} ({backbone.name}, {weights_record_text(backbone.weights)})"

    @property
    def reads(self) -> str:
        """What the networks read: "frame" (each frame alone) or "window" (the frames up to it)."""
        return self.model_config.reads

    @property
    def has_progress(self) -> bool:
        """Whether the networks have a timing path, whose output is the progress a frame is given."""
        return self.model_config.predicts_timing

    def check_progress(self) -> None:
        """A `ConfigError` naming the model unless it has a timing path."""
        if not self.has_progress:
            raise no_progress_error(self.display_name)

    def member_logits(self, frames, batch_size: int = 64) -> np.ndarray:
        """Raw success logits (logit[1] - logit[0]) of every member, float64 members x T.

        `frames` may also be a `Demo` (a model that reads several cameras needs one, or
        a dict of camera name -> frames). For a model that reads windows, `frames` are
        one episode in time order, and frame t is read with the frames before it.
        """
        return self.member_outputs(frames, batch_size)[0]

    def member_scores(self, frames, batch_size: int = 64) -> MemberScores:
        """Every member's calibrated P(success) and, with a timing path, timing output, from one pass."""
        logits, timing = self.member_outputs(frames, batch_size)
        return MemberScores(self.calibration.probability(logits), timing)

    def member_outputs(self, frames, batch_size: int = 64) -> tuple[np.ndarray, np.ndarray | None]:
        """Every member's raw success logits (as `member_logits`) and timing outputs (float64 members x T; None
        without a timing path), from one pass of the networks."""
        if batch_size < 1:
            raise ConfigError(f"batch_size must be at least 1, got {batch_size}")
        if isinstance(frames, Demo):
            warn_if_another_camera(self, frames)
        cameras = self.model_config.camera_names()
        if cameras is None:
            frames = as_frame_batch(frames.frames if isinstance(frames, Demo) else frames)
            count, resized = len(frames), lambda start: self.preprocessing.resize(frames[start : start + batch_size])
        else:  # named cameras: a Demo or a dict of camera -> frames
            views = self.preprocessing.resize_views(frames, cameras)
            count, resized = len(views), lambda start: views[start : start + batch_size]
        if not count:
            empty = np.zeros((len(self.networks), 0))
            return empty, empty if self.has_progress else None
        batches = [self.backend.frame_outputs(resized(start)) for start in range(0, count, batch_size)]
        per_member = [torch.cat(member) for member in zip(*(batch.logits for batch in batches))]
        timing = (self.checked_outputs(np.stack([torch.cat(member).double().numpy()
                                                 for member in zip(*(batch.timing for batch in batches))]))
                  if self.has_progress else None)
        if self.reads == "window":
            per_member = [torch.cat([self.window_logits(index, embeddings, ends)
                                     for ends in torch.arange(len(embeddings)).split(batch_size)])
                          for index, embeddings in enumerate(per_member)]
        return self.checked_outputs(np.stack([success_logits(logits.numpy()) for logits in per_member])), timing

    def window_logits(self, member: int, embeddings: torch.Tensor, ends: torch.Tensor) -> torch.Tensor:
        """Member `member`'s class logits of the frames `ends` of an episode (T x E frame embeddings), each read in
        the window that ends at it."""
        indices, padding = window_indices(ends, torch.arange(len(embeddings)), self.model_config.window)
        return self.backend.window_logits(member, gather_windows(embeddings, indices, padding), padding)

    def checked_outputs(self, outputs: np.ndarray) -> np.ndarray:
        """`outputs` (logits, timing), once they are known to be finite (a broken model raises here, not in a
        decision later)."""
        if not np.isfinite(outputs).all():
            raise ModelFileError(f"{self.model_name}: the network gave NaN or infinite outputs; the model is broken")
        return outputs

    def stream(self) -> SuccessStream:
        """A live view, one frame at a time, giving the same numbers as predict_proba on the episode."""
        return SuccessStream(self)

    def describe(self) -> dict:
        return {
            "format_version": FORMAT_VERSION,
            "package_version": package_version(),
            "model_name": self.model_name,
            "members": len(self.networks),
            "model_config": self.model_config.to_dict(),
            "preprocessing": self.preprocessing.to_dict(),
            "decoder": self.decoder,
            "threshold": float(self.threshold),
            "thresholds": {name: float(value) for name, value in self.thresholds.items()},
            "calibration": self.calibration.to_dict(),
            "decoder_states": {name: registered_decoder(name).state_to_dict(state)
                               for name, state in self.decoder_states.items()},
            "precision": self.precision,
            "parameters": int(sum(parameter.numel() for parameter in self.network.parameters())),
            "training": self.training.to_dict(),
        }

    def save(self, directory: str | Path, overwrite: bool = False) -> Path:
        """Weights in one safetensors file plus model.json, which a person can read (persistence/model_folder.py)."""
        return save_classifier(self, directory, overwrite)

    @classmethod
    def load(cls, directory: str | Path, device: str = "cpu", backend: str = "auto",
             precision: str | None = None, threads: int | str | None = "auto") -> SuccessClassifier:
        return load_classifier(cls, directory, device, backend, precision, threads)


def frame_decisions(classifier: SuccessClassifier, member_outputs: list[torch.Tensor]) -> np.ndarray:
    """The classifier's frame-decoder decisions of a batch of frames, given every member's class logits of it."""
    logits = np.stack([success_logits(member.numpy()) for member in member_outputs])
    return classifier.calibration.probability(logits).mean(axis=0) >= classifier.threshold_for("frame")


def warn_if_another_camera(classifier, demo: Demo) -> None:
    """A single-camera model scoring a demo read from another camera than it learned from gets a warning."""
    trained = classifier.training.data.cameras
    if trained and demo.camera not in trained and classifier.model_config.camera_names() is None:
        warnings.warn(f"{demo.source or demo.name}: read from camera {demo.camera!r}, but {classifier.display_name} "
                      f"learned from {', '.join(map(repr, trained))}; pass --camera (camera=...) to read that one",
                      DataWarning, stacklevel=3)


class SuccessStream(DecodedStream):
    """P(success) of a live episode, frame by frame; `reset()` at the start of each episode.

    It keeps what the model needs of the episode so far (the embeddings of the last
    `window` frames for a sequence model, the decoder's stream state: the filter's
    belief with the filter decoder), so its numbers equal `predict_proba` over the whole episode.
    """

    def __init__(self, classifier: SuccessClassifier) -> None:
        self.classifier = classifier
        super().__init__(classifier)

    def reset(self) -> None:
        self.clear()
        classifier = self.classifier
        self.history = ([deque(maxlen=classifier.model_config.window) for _ in classifier.networks]
                        if classifier.reads == "window" else [])

    def member_scores(self, frame) -> MemberScores:
        """Every member's calibrated P(success) (and timing) of this frame, before a decoder reads it (the episode's
        next frame)."""
        classifier = self.classifier
        if classifier.reads == "window":
            return MemberScores(classifier.calibration.probability(self._window_logits(as_one_frame(frame))), None)
        if classifier.model_config.camera_names() is not None and isinstance(frame, dict):  # one frame per camera
            return classifier.member_scores({name: as_one_frame(view) for name, view in frame.items()}).frame(0)
        return classifier.member_scores(as_one_frame(frame)).frame(0)

    def batch_member_scores(self, streams: list[SuccessStream], frames: list) -> MemberScores:
        """Members x N: each stream's next frame (`frames[i]` for `streams[i]`, streams of this classifier) with one
        network call for all, the same numbers as each stream's `member_scores` gives (a window model's streams each
        take their frame into their own history)."""
        classifier = self.classifier
        if classifier.reads == "window":
            embeddings = self._embeddings(np.concatenate([as_one_frame(frame) for frame in frames]))
            return MemberScores(np.stack([classifier.calibration.probability(
                stream._window_logits_of([row[index : index + 1] for row in embeddings]))
                for index, stream in enumerate(streams)], axis=1), None)
        if classifier.model_config.camera_names() is not None and isinstance(frames[0], dict):
            return classifier.member_scores({name: np.concatenate([as_one_frame(frame[name]) for frame in frames])
                                             for name in frames[0]})
        return classifier.member_scores(np.concatenate([as_one_frame(frame) for frame in frames]))

    def _embeddings(self, frames: np.ndarray) -> list[torch.Tensor]:
        classifier = self.classifier
        return classifier.backend.frame_outputs(classifier.preprocessing.resize(frames)).logits

    def _window_logits(self, frame: np.ndarray) -> np.ndarray:
        """Every member's success logit of the window that ends at this frame."""
        return self._window_logits_of(self._embeddings(frame))

    def _window_logits_of(self, embeddings: list[torch.Tensor]) -> np.ndarray:
        """Every member's success logit of the window that ends at the frame of these (1 x E per member) embeddings."""
        classifier = self.classifier
        logits = []
        for index, (history, embedding) in enumerate(zip(self.history, embeddings)):
            history.append(embedding[0])
            logits.append(classifier.window_logits(index, torch.stack(list(history)), torch.tensor([len(history) - 1])))
        return classifier.checked_outputs(success_logits(torch.cat(logits).numpy()))
