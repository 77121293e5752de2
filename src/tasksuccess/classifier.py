"""`SuccessClassifier`: what training returns and what users keep and ship (+ its stream)."""

from __future__ import annotations

import copy
import json
import warnings
from collections import deque
from pathlib import Path

import numpy as np
import torch
from torch import nn

from tasksuccess.decision.calibration import Calibration, success_logits
from tasksuccess.decision.decoders import decoder, decoder_names
from tasksuccess.decision.temporal_filter import TemporalFilter
from tasksuccess.demos.demo import Demo
from tasksuccess.errors import ConfigError, DataWarning, ModelFileError
from tasksuccess.hardware import autocast, resolve_precision
from tasksuccess.json_files import read_json
from tasksuccess.model_file import check_description, check_weights, non_finite_weight, weights_metadata, with_aliases
from tasksuccess.models.backbone import FeatureNetwork, weights_record_text
from tasksuccess.models.registry import ModelConfig, model_spec
from tasksuccess.models.sequence import gather_windows, window_indices
from tasksuccess.outputs import output_folder
from tasksuccess.preprocessing import Preprocessing, as_frame_batch, as_one_frame

FORMAT_VERSION = 3  # 3: model_config (the model's own options) saved and rebuilt from
WEIGHTS_FILE = "model.safetensors"
CONFIG_FILE = "model.json"
PRECISIONS = ("auto", "fp32", "bf16")
BACKENDS = ("torch", "onnxruntime")
BF16_AGREEMENT = 0.995  # share of frames whose decision bf16 must keep for precision="auto" to use it


def package_version() -> str:
    from tasksuccess import __version__

    return __version__


class SuccessClassifier:
    """Trained networks (one, or the members of an ensemble) with everything needed to decide.

    P(success) of a frame is the members' mean of their calibrated probabilities;
    their spread is the uncertainty. `decode` names the decoder (decision/decoders.py)
    that turns them into what the classifier returns; `decode="filter"` passes them
    through a causal two-state filter over the episode. `thresholds` holds the
    decision threshold of each decoder; `threshold` is the one in use.
    `training` is a JSON-safe summary of how it was trained (options, data, time).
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
        temporal_filter: TemporalFilter | None = None,
        decode: str = "frame",
        training: dict | None = None,
        device: str = "cpu",
        model_config: ModelConfig | None = None,
        precision: str = "auto",
    ) -> None:
        self.networks = list(networks) if isinstance(networks, (list, tuple)) else [networks]
        if not self.networks:
            raise ConfigError("a classifier needs at least one network")
        decoder(decode).check_usable(temporal_filter)
        self.model_name = model_name
        self.preprocessing = preprocessing or Preprocessing()
        self.model_config = model_config or model_spec(model_name).make_config(image_size=self.preprocessing.image_size)
        if self.model_config.image_size != self.preprocessing.image_size:
            raise ConfigError(f"the model config's image_size {self.model_config.image_size} differs from the "
                              f"preprocessing's {self.preprocessing.image_size}")
        self.calibration = calibration or Calibration()
        self.temporal_filter = temporal_filter
        self.decode = decode
        self.thresholds = dict(thresholds) if thresholds else {name: float(threshold) for name in decoder_names()}
        self.training = training or {}
        self.device = device
        self.precision = precision
        self.runtime = None  # an ONNX Runtime session in place of the networks (use_backend)
        self.compiled: dict[int, nn.Module] = {}  # id(network) -> its torch.compile'd forward (compile())
        for network in self.networks:
            network.to(self.device).to(memory_format=torch.channels_last).eval()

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
            check = self.training.get("bf16_check") or {}
            if not check.get("decision_agreement", 0.0) >= BF16_AGREEMENT:
                return None
        return resolve_precision(self.precision, torch.device(self.device))

    def use_backend(self, backend: str) -> SuccessClassifier:
        """Run inference with PyTorch ("torch") or with ONNX Runtime on the exported networks ("onnxruntime")."""
        if backend not in BACKENDS:
            raise ConfigError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
        from tasksuccess.export.onnx import OnnxRuntimeMembers, onnx_bytes

        self.runtime = OnnxRuntimeMembers(onnx_bytes(self)) if backend == "onnxruntime" else None
        return self

    def compile(self) -> SuccessClassifier:
        """Inference through torch.compile'd copies of the networks, in the precision in use now (bf16 copies hold
        bf16 weights, so no cast per call). Frame models. The first call at each batch shape compiles (tens of
        seconds); later changes to the networks or the precision are not seen until compile() is called again."""
        if self.reads == "window":
            raise ConfigError(f"compile() serves frame models; {self.model_name} reads windows")
        dtype = self.inference_dtype or torch.float32
        self.compiled = {id(network): torch.compile(copy.deepcopy(network).eval().to(dtype), dynamic=False)
                         for network in self.networks}
        self.compiled_dtype = dtype
        return self

    @property
    def backend(self) -> str:
        return "torch" if self.runtime is None else "onnxruntime"

    def export_onnx(self, path: str | Path, overwrite: bool = False) -> Path:
        """One ONNX file of the networks, with the preprocessing and decision settings in its metadata."""
        from tasksuccess.export.onnx import export_onnx

        return export_onnx(self, path, overwrite)

    @property
    def network(self) -> nn.Module:
        """The first (or only) member."""
        return self.networks[0]

    @property
    def threshold(self) -> float:
        return self.thresholds[self.decode]

    @threshold.setter
    def threshold(self, value: float) -> None:
        self.thresholds[self.decode] = float(value)

    def threshold_for(self, decode: str) -> float:
        return self.thresholds[decode]

    @property
    def display_name(self) -> str:
        """The model name, and for a backbone model its backbone and where its weights came from."""
        backbone = self.training.get("backbone")
        if not isinstance(backbone, dict) or not isinstance(backbone.get("weights"), dict):
            return self.model_name
        return f"{self.model_name} ({backbone.get('name')}, {weights_record_text(backbone['weights'])})"

    @property
    def reads(self) -> str:
        """What the networks read: "frame" (each frame alone) or "window" (the frames up to it)."""
        return self.model_config.reads

    def member_logits(self, frames, batch_size: int = 64) -> np.ndarray:
        """Raw success logits (logit[1] - logit[0]) of every member, float64 members x T.

        `frames` may also be a `Demo` (a model that reads several cameras needs one, or
        a dict of camera name -> frames). For a model that reads windows, `frames` are
        one episode in time order, and frame t is read with the frames before it.
        """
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
            return np.zeros((len(self.networks), 0))
        outputs = [[] for _ in self.networks]
        with torch.inference_mode(), autocast(torch.device(self.device), self.inference_dtype):
            for start in range(0, count, batch_size):
                batch = Preprocessing.scale(resized(start)).to(self.device)
                if self.runtime is not None:
                    for member, logits in zip(outputs, self.runtime(batch)):
                        member.append(logits)
                    continue
                shared = {}
                for member, network in zip(outputs, self.networks):
                    network.eval()
                    member.append(self._read_frames(network, batch, shared))
            per_member = [torch.cat(member) for member in outputs]
            if self.reads == "window":
                per_member = [torch.cat([self._window_logits(network, embeddings, ends)
                                         for ends in torch.arange(len(embeddings)).split(batch_size)])
                              for network, embeddings in zip(self.networks, per_member)]
        return self._checked(np.stack([success_logits(logits.numpy()) for logits in per_member]))

    def _read_frames(self, network: nn.Module, images: torch.Tensor, shared: dict | None = None) -> torch.Tensor:
        """Per frame: the class logits of a frame model, the embedding of a window model.

        Members that share a frozen backbone read its features of a batch from `shared`, computed once.
        """
        if self.reads == "window":
            return network.embed(images).float().cpu()
        if isinstance(network, FeatureNetwork) and network.frozen and shared is not None:
            key = id(network.backbone)
            if key not in shared:
                shared[key] = network.features(images)
            return network.classify(shared[key])["logits"].float().cpu()
        if id(network) in self.compiled:
            return self.compiled[id(network)](images.to(self.compiled_dtype))["logits"].float().cpu()
        return network(images)["logits"].float().cpu()

    def _window_logits(self, network: nn.Module, embeddings: torch.Tensor, ends: torch.Tensor) -> torch.Tensor:
        """The class logits of the frames `ends` of an episode (T x E embeddings), each read in the window ending at it."""
        indices, padding = window_indices(ends, torch.arange(len(embeddings)), self.model_config.window)
        windows = gather_windows(embeddings, indices, padding).to(self.device)
        return network(windows, padding.to(self.device))["logits"].float().cpu()

    def _checked(self, logits: np.ndarray) -> np.ndarray:
        if not np.isfinite(logits).all():
            raise ModelFileError(f"{self.model_name}: the network gave NaN or infinite outputs; the model is broken")
        return logits

    def member_probabilities(self, frames, batch_size: int = 64) -> np.ndarray:
        """Calibrated P(success) of every member, float64 members x T."""
        return self.calibration.probability(self.member_logits(frames, batch_size))

    def predict_proba(self, frames, batch_size: int = 64, decode: str | None = None) -> np.ndarray:
        """P(success) per frame, as float32 (T,); frames are one episode in time order when filtering."""
        return self._decoded(self.member_probabilities(frames, batch_size).mean(axis=0), decode).astype(np.float32)

    def predict_uncertainty(self, frames, batch_size: int = 64) -> np.ndarray:
        """The members' spread (standard deviation) of P(success) per frame; zeros for one network."""
        return self.member_probabilities(frames, batch_size).std(axis=0).astype(np.float32)

    def predict(self, frames, batch_size: int = 64, decode: str | None = None) -> np.ndarray:
        """Success decision per frame: P(success) >= the threshold of the decode used."""
        decode = decode or self.decode
        return self.predict_proba(frames, batch_size, decode) >= self.thresholds[decode]

    def _decoded(self, probabilities: np.ndarray, decode: str | None) -> np.ndarray:
        found = decoder(decode or self.decode)
        found.check_usable(self.temporal_filter)
        return found.episode(probabilities, self.temporal_filter)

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
            "decode": self.decode,
            "threshold": float(self.threshold),
            "thresholds": {name: float(value) for name, value in self.thresholds.items()},
            "calibration": self.calibration.to_dict(),
            "temporal_filter": self.temporal_filter.to_dict() if self.temporal_filter else None,
            "precision": self.precision,
            "parameters": int(sum(parameter.numel() for parameter in self.network.parameters())),
            "training": self.training,
        }

    def save(self, directory: str | Path, overwrite: bool = False) -> Path:
        """Weights of every member in one safetensors file, plus model.json, which a person can read.

        Written completely or not at all; `overwrite` replaces a model saved there before,
        never a folder that holds something else.
        """
        from safetensors.torch import save_file

        directory = Path(directory)
        state, aliases, seen = {}, {}, {}
        for index, network in enumerate(self.networks):
            for key, value in network.state_dict().items():
                name, tensor = f"members.{index}.{key}", value.detach()
                identity = (tensor.data_ptr(), tuple(tensor.shape), tensor.dtype, str(tensor.device))
                if tensor.numel() and identity in seen:  # a backbone the members share is stored once
                    aliases[name] = seen[identity]
                    continue
                seen[identity] = name
                state[name] = tensor.cpu().contiguous()
        broken = non_finite_weight(state)
        if broken:
            raise ModelFileError(f"{directory}: not saved: weight {broken} holds NaN or infinite values")
        description = json.dumps(self.describe(), indent=2, default=_json_default) + "\n"
        with output_folder(directory, "model", overwrite) as staging:
            save_file(state, str(staging / WEIGHTS_FILE),
                      metadata=weights_metadata(self.model_name, len(self.networks), self.preprocessing.to_dict(), aliases))
            (staging / CONFIG_FILE).write_text(description, encoding="utf-8")
        return directory

    @classmethod
    def load(cls, directory: str | Path, device: str = "cpu", backend: str = "torch",
             precision: str | None = None) -> SuccessClassifier:
        from safetensors import SafetensorError, safe_open
        from safetensors.torch import load_file

        directory = Path(directory)
        config_path, weights_path = directory / CONFIG_FILE, directory / WEIGHTS_FILE
        if not directory.is_dir():
            raise ModelFileError(f"{directory}: no such model folder")
        for path in (config_path, weights_path):
            if not path.exists():
                raise ModelFileError(f"{directory}: holds no saved model (expected {CONFIG_FILE} and {WEIGHTS_FILE})")
            if not path.is_file():
                raise ModelFileError(f"{path}: is not a file")
        description = read_json(config_path, ModelFileError)
        check_description(description, config_path, FORMAT_VERSION, decoder_names())
        model_name = description["model_name"]
        try:
            spec = model_spec(model_name)
        except ConfigError as error:
            raise ModelFileError(f"{config_path}: model_name: {error}") from None
        parts = {}
        for field, build in (("model_config", lambda data: spec.make_config(**data)),
                             ("preprocessing", lambda data: Preprocessing(**data)),
                             ("calibration", Calibration.from_dict),
                             ("temporal_filter", lambda data: TemporalFilter.from_dict(data) if data else None)):
            try:
                parts[field] = build(description.get(field))
            except (TypeError, ValueError, ConfigError) as error:
                raise ModelFileError(f"{config_path}: {field}: {error}") from None
        try:
            state = load_file(str(weights_path))
            with safe_open(str(weights_path), framework="pt") as file:
                metadata = file.metadata()
        except (SafetensorError, OSError, ValueError) as error:
            raise ModelFileError(f"{weights_path}: not a readable safetensors file ({error})") from None
        state = with_aliases(state, metadata, weights_path)
        check_weights(state, metadata, weights_path, model_name, description["members"], description["preprocessing"])
        aliases = set(json.loads((metadata or {}).get("aliases", "{}")))
        networks = []
        for index in range(description["members"]):
            prefix = f"members.{index}."
            network = spec.build(parts["model_config"])
            try:
                network.load_state_dict({key[len(prefix):]: value for key, value in state.items()
                                         if key.startswith(prefix)}, strict=True)
            except RuntimeError as error:
                first_line = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
                raise ModelFileError(f"{weights_path}: member {index} does not fit a {model_name} network "
                                     f"({first_line})") from None
            backbone_keys = [key for key in state if key.startswith(f"{prefix}backbone.")]
            if isinstance(network, FeatureNetwork) and network.frozen and backbone_keys and aliases.issuperset(backbone_keys):
                network.use_backbone(networks[0].backbone)  # saved as shared: shared again
            networks.append(network)
        try:
            classifier = cls(networks, model_name, parts["preprocessing"], thresholds=description["thresholds"],
                             calibration=parts["calibration"], temporal_filter=parts["temporal_filter"],
                             decode=description["decode"], training=description.get("training", {}), device=device,
                             model_config=parts["model_config"], precision=description.get("precision", "auto"))
        except ConfigError as error:
            raise ModelFileError(f"{config_path}: {error}") from None
        if precision is not None:
            classifier.precision = precision
        return classifier.use_backend(backend)


def warn_if_another_camera(classifier, demo: Demo) -> None:
    """A single-camera model scoring a demo read from another camera than it learned from gets a warning."""
    trained = (classifier.training.get("data") or {}).get("cameras")
    if trained and demo.camera not in trained and classifier.model_config.camera_names() is None:
        warnings.warn(f"{demo.source or demo.name}: read from camera {demo.camera!r}, but {classifier.display_name} "
                      f"learned from {', '.join(map(repr, trained))}; pass --camera (camera=...) to read that one",
                      DataWarning, stacklevel=3)


class SuccessStream:
    """P(success) of a live episode, frame by frame; `reset()` at the start of each episode.

    It keeps what the model needs of the episode so far (the embeddings of the last
    `window` frames for a sequence model, the filter's belief with the filter
    decode), so its numbers equal `predict_proba` over the whole episode.
    """

    def __init__(self, classifier: SuccessClassifier) -> None:
        self.classifier = classifier
        self.reset()

    def reset(self) -> None:
        self.clear()
        classifier = self.classifier
        self.history = ([deque(maxlen=classifier.model_config.window) for _ in classifier.networks]
                        if classifier.reads == "window" else [])

    def clear(self) -> None:
        """Forget the episode's decision state: the decoder's (the filter's belief) and the last frame's numbers."""
        self.decoder_state = None
        self.probability: float | None = None
        self.uncertainty: float | None = None
        self.frames_seen = 0

    def member_probabilities(self, frame) -> np.ndarray:
        """Every member's calibrated P(success) of this frame, before any decode (the episode's next frame)."""
        classifier = self.classifier
        if classifier.reads == "window":
            return classifier.calibration.probability(self._window_logits(as_one_frame(frame)))
        if classifier.model_config.camera_names() is None:
            return classifier.member_probabilities(as_one_frame(frame))[:, 0]
        if isinstance(frame, dict):  # one frame per camera
            return classifier.member_probabilities({name: as_one_frame(view) for name, view in frame.items()})[:, 0]
        return classifier.member_probabilities(as_one_frame(frame))[:, 0]

    def update(self, frame) -> float:
        classifier = self.classifier
        members = self.member_probabilities(frame)
        self.decoder_state, probability = decoder(classifier.decode).step(self.decoder_state, float(members.mean()),
                                                                          classifier.temporal_filter)
        self.probability, self.uncertainty = probability, float(members.std())
        self.frames_seen += 1
        return probability

    def _window_logits(self, frame: np.ndarray) -> np.ndarray:
        """Every member's success logit of the window that ends at this frame."""
        classifier = self.classifier
        image = Preprocessing.scale(classifier.preprocessing.resize(frame)).to(classifier.device)
        logits = []
        with torch.inference_mode(), autocast(torch.device(classifier.device), classifier.inference_dtype):
            for history, network in zip(self.history, classifier.networks):
                network.eval()
                history.append(classifier._read_frames(network, image)[0])
                last = torch.tensor([len(history) - 1])
                logits.append(classifier._window_logits(network, torch.stack(list(history)), last))
        return classifier._checked(success_logits(torch.cat(logits).numpy()))

    @property
    def success(self) -> bool | None:
        """Whether the last frame was called success (None before the first frame)."""
        return None if self.probability is None else self.probability >= self.classifier.threshold


def _json_default(value):
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating,)):
        return float(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def load(directory: str | Path, device: str = "cpu", backend: str = "torch", precision: str | None = None):
    """Load a classifier saved by `SuccessClassifier.save` (or a `ModelEnsemble`); `backend="onnxruntime"` runs it
    in ONNX Runtime, `precision` overrides the saved inference precision ("auto", "fp32", "bf16")."""
    from tasksuccess.ensemble import ENSEMBLE_FILE, ModelEnsemble

    if (Path(directory) / ENSEMBLE_FILE).is_file():
        return ModelEnsemble.load(directory, device=device, backend=backend, precision=precision)
    return SuccessClassifier.load(directory, device=device, backend=backend, precision=precision)
