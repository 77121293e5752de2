"""What a saved model's files must hold, checked field by field when a model is loaded.

`model.json` is a file a person may read and edit, so every field's type and
range is checked on load, and an error names the field. The weights file
records the preprocessing the networks were trained with: a fully convolutional
network runs at any image size, so a `model.json` whose image size was edited
would otherwise predict other numbers without a word.
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import torch

from tasksuccess.core.errors import ModelFileError, TaskSuccessWarning

MAX_MEMBERS = 100


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _whole(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def check_description(description, path: Path, format_version: int, decoders: tuple[str, ...]) -> None:
    """Raise ModelFileError naming the first field of model.json that is missing or out of range.

    Only the decoder in use must have a threshold: a model saved before a decoder was registered still loads."""

    def fail(field: str, expected: str) -> None:
        value = description.get(field, "<missing>") if isinstance(description, dict) else description
        raise ModelFileError(f"{path}: {field} must be {expected}, got {value!r}")

    if not isinstance(description, dict):
        raise ModelFileError(f"{path}: expected a JSON object, got {type(description).__name__}")
    version = description.get("format_version")
    if not _whole(version):
        fail("format_version", "a whole number")
    if version != format_version:
        saved_by = description.get("package_version", "unknown")
        raise ModelFileError(f"{path}: saved with model format {version} by tasksuccess {saved_by}; this version "
                             f"reads format {format_version}. Retrain, or use the version that saved it.")
    if not isinstance(description.get("model_name"), str):
        fail("model_name", "a model name")
    if not _whole(description.get("members")) or not 1 <= description["members"] <= MAX_MEMBERS:
        fail("members", f"a whole number from 1 to {MAX_MEMBERS}")
    for field in ("model_config", "preprocessing", "calibration", "thresholds"):
        if not isinstance(description.get(field), dict):
            fail(field, "a JSON object")
    if description.get("decoder") not in decoders:
        fail("decoder", f"one of {', '.join(decoders)}")
    thresholds = description["thresholds"]
    for decoder in dict.fromkeys([description["decoder"], *thresholds]):  # the one in use first
        value = thresholds.get(decoder, "<missing>")
        if decoder not in decoders:
            raise ModelFileError(f"{path}: thresholds.{decoder}: no such decoder; this version has {', '.join(decoders)}")
        if not _number(value) or not 0.0 <= value <= 1.0:
            raise ModelFileError(f"{path}: thresholds.{decoder} must be a number from 0 to 1, got {value!r}")
    if "threshold" in description:
        decoder, value = description["decoder"], description["threshold"]
        if not _number(value) or not 0.0 <= value <= 1.0:
            fail("threshold", "a number from 0 to 1")
        if value != thresholds[decoder]:
            fail("threshold", f"thresholds.{decoder} ({thresholds[decoder]}), the threshold in use; edit both")
    states = description.get("decoder_states", {})
    if not isinstance(states, dict):
        fail("decoder_states", "a JSON object")
    for decoder, state in states.items():
        if not isinstance(state, dict):
            raise ModelFileError(f"{path}: decoder_states.{decoder} must be a JSON object, got {state!r}")
    if not isinstance(description.get("training", {}), dict):
        fail("training", "a JSON object")


def weights_metadata(model_name: str, members: int, preprocessing: dict, aliases: dict[str, str] | None = None) -> dict[str, str]:
    """`aliases` maps a weight stored once to the others that are the same tensor (a backbone the members share)."""
    metadata = {"model_name": model_name, "members": str(members), "preprocessing": json.dumps(preprocessing, sort_keys=True)}
    if aliases:
        metadata["aliases"] = json.dumps(aliases, sort_keys=True)
    return metadata


def with_aliases(state: dict[str, torch.Tensor], metadata: dict[str, str] | None, path: Path) -> dict[str, torch.Tensor]:
    """The state with every aliased weight present under each of its names."""
    try:
        aliases = json.loads((metadata or {}).get("aliases", "{}"))
        if not isinstance(aliases, dict) or not all(isinstance(value, str) for value in aliases.values()):
            raise ValueError("not a mapping of names")
        return {**state, **{name: state[original] for name, original in aliases.items()}}
    except (ValueError, KeyError) as error:
        raise ModelFileError(f"{path}: its list of shared weights is broken ({error})") from None


def check_weights(state: dict[str, torch.Tensor], metadata: dict[str, str] | None, path: Path, model_name: str,
                  members: int, preprocessing: dict) -> None:
    """The weights must be finite and saved for the model, members and preprocessing that model.json describes."""
    metadata = metadata or {}
    if metadata.get("model_name", model_name) != model_name:
        raise ModelFileError(f"{path}: holds {metadata['model_name']} weights but model.json says {model_name}")
    if metadata.get("members", str(members)) != str(members):
        raise ModelFileError(f"{path}: holds the weights of {metadata['members']} networks but model.json's "
                             f"members says {members}")
    saved = metadata.get("preprocessing")
    if saved is None:
        warnings.warn(f"{path}: saved before weights recorded their preprocessing; cannot check that model.json's "
                      f"preprocessing {preprocessing} is the one they were trained with", TaskSuccessWarning, stacklevel=3)
    elif json.loads(saved) != preprocessing:
        raise ModelFileError(f"{path}: the weights were trained with preprocessing {json.loads(saved)} but model.json "
                             f"says {preprocessing}; restore model.json's preprocessing or retrain")
    broken = non_finite_weight(state)
    if broken:
        raise ModelFileError(f"{path}: weight {broken} holds NaN or infinite values; the model is broken, retrain it")


def non_finite_weight(state: dict[str, torch.Tensor]) -> str | None:
    """The name of the first floating-point tensor that holds NaN or infinity, or None."""
    return next((key for key, tensor in state.items()
                 if tensor.is_floating_point() and not bool(torch.isfinite(tensor).all())), None)
