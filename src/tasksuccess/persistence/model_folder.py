"""A classifier's folder: its weights (model.safetensors) and model.json, written and read back.

`model_checks.py` says what each file must hold; this module writes them (completely
or not at all) and rebuilds a `SuccessClassifier` from them, with no download (given the
class by `SuccessClassifier.load`: this module sits below it and does not import it).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from tasksuccess.decision.calibration import Calibration
from tasksuccess.decision.decoders import decoder_names, registered_decoder
from tasksuccess.core.errors import ConfigError, ModelFileError
from tasksuccess.core.json_files import read_json
from tasksuccess.persistence.model_checks import check_description, check_weights, non_finite_weight, weights_metadata, with_aliases
from tasksuccess.models.backbone import FeatureNetwork
from tasksuccess.models.registry import model_spec
from tasksuccess.core.safe_outputs import new_file_mode, output_folder
from tasksuccess.core.preprocessing import Preprocessing
from tasksuccess.core.version import __version__

# 6: decoder_states, each fitted decoder's state by name (5 kept the filter's alone, as temporal_filter);
# 5: decoder, training.config.decoder (4 said decode); 4: training.config.threshold_rule (3 said threshold);
# 3: model_config saved, and the network rebuilt from it
FORMAT_VERSION = 6
OLDEST_READ = 3  # formats from this one on load; `upgraded` puts an older one in today's words
WEIGHTS_FILE = "model.safetensors"
CONFIG_FILE = "model.json"
# optional (older folders lack it): the quantisation frames, which INT8 quantises on
QUANTISATION_FILE = "quantisation_frames.npy"


def package_version() -> str:
    return __version__


def save_classifier(classifier, directory: str | Path, overwrite: bool = False) -> Path:
    """Weights of every member in one safetensors file (a backbone the members share stored once) and
    `classifier.describe()` as model.json; `overwrite` replaces a model saved there before, never a folder that
    holds something else."""
    from safetensors.torch import save_file

    directory = Path(directory)
    state, aliases, seen = {}, {}, {}
    for index, network in enumerate(classifier.networks):
        for key, value in network.state_dict().items():
            name, tensor = f"members.{index}.{key}", value.detach()
            identity = (tensor.data_ptr(), tuple(tensor.shape), tensor.dtype, str(tensor.device))
            if tensor.numel() and identity in seen:
                aliases[name] = seen[identity]
                continue
            seen[identity] = name
            state[name] = tensor.cpu().contiguous()
    broken = non_finite_weight(state)
    if broken:
        raise ModelFileError(f"{directory}: not saved: weight {broken} holds NaN or infinite values")
    description = json.dumps(classifier.describe(), indent=2, default=_json_default) + "\n"
    with output_folder(directory, "model", overwrite) as staging:
        metadata = weights_metadata(classifier.model_name, len(classifier.networks),
                                    classifier.preprocessing.to_dict(), aliases)
        save_file(state, str(staging / WEIGHTS_FILE), metadata=metadata)
        os.chmod(staging / WEIGHTS_FILE, new_file_mode())  # safetensors writes it through a mkstemp file (0600)
        (staging / CONFIG_FILE).write_text(description, encoding="utf-8")
        if classifier.quantisation_frames is not None:
            np.save(staging / QUANTISATION_FILE, np.asarray(classifier.quantisation_frames, dtype=np.uint8))
    return directory


def read_quantisation_frames(directory: Path, preprocessing: Preprocessing, cameras: list[str] | None):
    """The quantisation frames (the training frames INT8 quantises on), if the folder keeps them, checked against the
    model's input."""
    import torch

    path = directory / QUANTISATION_FILE
    if not path.exists():
        return None
    try:
        frames = np.load(_regular_file(path), allow_pickle=False)
    except (OSError, ValueError) as error:
        raise ModelFileError(f"{path}: not a readable .npy file ({error})") from None
    size = preprocessing.image_size
    shape = (3, size, size) if cameras is None else (len(cameras), 3, size, size)
    if frames.dtype != np.uint8 or frames.ndim != len(shape) + 1 or frames.shape[1:] != shape or not len(frames):
        raise ModelFileError(f"{path}: holds {frames.dtype} frames of shape {frames.shape}; this model reads uint8 "
                             f"N x {' x '.join(map(str, shape))}")
    return torch.from_numpy(frames)


def _regular_file(path: Path) -> Path:
    """`path`, refused before it is opened unless it is a regular file: a FIFO would block every load forever."""
    if not path.is_file():
        raise ModelFileError(f"{path}: is not a regular file")
    return path


def read_description(directory: Path) -> dict:
    """model.json of a model folder, checked field by field."""
    config_path, weights_path = directory / CONFIG_FILE, directory / WEIGHTS_FILE
    if not directory.is_dir():
        raise ModelFileError(f"{directory}: no such model folder")
    for path in (config_path, weights_path):
        if not path.exists():
            raise ModelFileError(f"{directory}: holds no saved model (expected {CONFIG_FILE} and {WEIGHTS_FILE})")
        _regular_file(path)
    description = upgraded(read_json(config_path, ModelFileError))
    check_description(description, config_path, FORMAT_VERSION, decoder_names())
    return description


def upgraded(description):
    """model.json of an older format in today's words (options missing from an older file are read by each model
    config's `absent_in_older_files`)."""
    version = description.get("format_version") if isinstance(description, dict) else None
    if type(version) is not int or not OLDEST_READ <= version < FORMAT_VERSION:
        return description  # today's, or one check_description refuses by name
    description = {**description, "format_version": FORMAT_VERSION}
    config = (description.get("training") or {}).get("config")
    if version == 3 and isinstance(config, dict) and "threshold" in config:
        config["threshold_rule"] = config.pop("threshold")
    if "decode" in description:  # formats 3 and 4
        description["decoder"] = description.pop("decode")
    if isinstance(config, dict) and "decode" in config:
        config["decoder"] = config.pop("decode")
    if "temporal_filter" in description:  # formats 3 to 5: the filter decoder's state, or null
        temporal_filter = description.pop("temporal_filter")
        description["decoder_states"] = {} if temporal_filter is None else {"filter": temporal_filter}
    return description


def _parts(description: dict, config_path: Path) -> dict:
    """The model config, preprocessing, calibration and fitted decoder states that model.json describes."""
    try:
        spec = model_spec(description["model_name"])
    except ConfigError as error:
        raise ModelFileError(f"{config_path}: model_name: {error}") from None
    parts = {"spec": spec}
    for field, build in (("model_config", lambda data: spec.make_config(**{**spec.config.absent_in_older_files, **data})),
                         ("preprocessing", lambda data: Preprocessing(**data)),
                         ("calibration", Calibration.from_dict)):
        try:
            parts[field] = build(description.get(field))
        except (TypeError, ValueError, ConfigError) as error:
            raise ModelFileError(f"{config_path}: {field}: {error}") from None
    parts["decoder_states"] = {}
    for name, data in description.get("decoder_states", {}).items():
        try:
            parts["decoder_states"][name] = registered_decoder(name).state_from_dict(data)
        except (TypeError, ValueError, ConfigError) as error:
            raise ModelFileError(f"{config_path}: decoder_states.{name}: {error}") from None
    return parts


def _networks(description: dict, spec, model_config, weights_path: Path) -> list:
    """Every member rebuilt from the model config and given its saved weights."""
    from safetensors import SafetensorError, safe_open
    from safetensors.torch import load_file

    model_name = description["model_name"]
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
        network = spec.build(model_config)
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
    return networks


def load_classifier(classifier_class, directory: str | Path, device: str = "cpu", backend: str = "auto",
                    precision: str | None = None, threads: int | str | None = "auto"):
    """The `SuccessClassifier` (`classifier_class`) saved in `directory`, run by `backend` on `threads` cores ("auto":
    the free ones, None: the backend's default); `precision` overrides the saved one."""
    directory = Path(directory)
    config_path = directory / CONFIG_FILE
    description = read_description(directory)
    parts = _parts(description, config_path)
    networks = _networks(description, parts["spec"], parts["model_config"], directory / WEIGHTS_FILE)
    try:
        classifier = classifier_class(networks, description["model_name"], parts["preprocessing"],
                                      thresholds=description["thresholds"], calibration=parts["calibration"],
                                      decoder_states=parts["decoder_states"], decoder=description["decoder"],
                                      training=description.get("training", {}), device=device,
                                      model_config=parts["model_config"],
                                      precision=description.get("precision", "auto"),
                                      quantisation_frames=read_quantisation_frames(
                                          directory, parts["preprocessing"], parts["model_config"].camera_names()))
    except ConfigError as error:
        raise ModelFileError(f"{config_path}: {error}") from None
    if precision is not None:
        classifier.precision = precision
    return classifier.use_backend(backend, threads=threads)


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
