"""`SuccessClassifier`: what training returns and what users keep and ship."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch import nn

from tasksuccess.errors import ModelFileError
from tasksuccess.models.registry import build_network, model_spec
from tasksuccess.preprocessing import Preprocessing, as_frame_batch

FORMAT_VERSION = 1
WEIGHTS_FILE = "model.safetensors"
CONFIG_FILE = "model.json"


def package_version() -> str:
    from tasksuccess import __version__

    return __version__


@dataclass(eq=False)
class SuccessClassifier:
    """A trained network with its preprocessing, decision threshold and provenance.

    `training` is a JSON-safe summary of how it was trained (options, data, time).
    """

    network: nn.Module
    model_name: str
    preprocessing: Preprocessing = field(default_factory=Preprocessing)
    threshold: float = 0.5
    training: dict = field(default_factory=dict)
    device: str = "cpu"

    def __post_init__(self) -> None:
        self.network.to(self.device).to(memory_format=torch.channels_last).eval()

    def predict_proba(self, frames, batch_size: int = 64) -> np.ndarray:
        """P(success) per frame, as float32 (T,)."""
        frames = as_frame_batch(frames)
        self.network.eval()
        probabilities = []
        with torch.inference_mode():
            for start in range(0, len(frames), batch_size):
                batch = Preprocessing.scale(self.preprocessing.resize(frames[start : start + batch_size]))
                logits = self.network(batch.to(self.device))["logits"].float()
                probabilities.append(torch.softmax(logits, dim=1)[:, 1].cpu())
        if not probabilities:
            return np.zeros(0, dtype=np.float32)
        return torch.cat(probabilities).numpy().astype(np.float32)

    def predict(self, frames, batch_size: int = 64) -> np.ndarray:
        """Success decision per frame: P(success) >= threshold."""
        return self.predict_proba(frames, batch_size) >= self.threshold

    def describe(self) -> dict:
        return {
            "format_version": FORMAT_VERSION,
            "package_version": package_version(),
            "model_name": self.model_name,
            "preprocessing": self.preprocessing.to_dict(),
            "threshold": float(self.threshold),
            "parameters": int(sum(parameter.numel() for parameter in self.network.parameters())),
            "training": self.training,
        }

    def save(self, directory: str | Path) -> Path:
        """Weights as safetensors plus model.json, which a person can read."""
        from safetensors.torch import save_file

        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        state = {key: value.detach().cpu().contiguous() for key, value in self.network.state_dict().items()}
        save_file(state, str(directory / WEIGHTS_FILE), metadata={"model_name": self.model_name})
        (directory / CONFIG_FILE).write_text(json.dumps(self.describe(), indent=2, default=_json_default) + "\n")
        return directory

    @classmethod
    def load(cls, directory: str | Path, device: str = "cpu") -> SuccessClassifier:
        from safetensors import SafetensorError
        from safetensors.torch import load_file

        directory = Path(directory)
        config_path, weights_path = directory / CONFIG_FILE, directory / WEIGHTS_FILE
        if not directory.is_dir():
            raise ModelFileError(f"{directory}: no such model folder")
        if not config_path.exists() or not weights_path.exists():
            raise ModelFileError(f"{directory}: holds no saved model (expected {CONFIG_FILE} and {WEIGHTS_FILE})")
        try:
            description = json.loads(config_path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as error:
            raise ModelFileError(f"{config_path}: not valid JSON ({error})") from None
        saved_format = description.get("format_version") if isinstance(description, dict) else None
        if saved_format != FORMAT_VERSION:
            raise ModelFileError(
                f"{config_path}: saved with model format {saved_format} by tasksuccess "
                f"{description.get('package_version', 'unknown') if isinstance(description, dict) else 'unknown'}; "
                f"this version ({package_version()}) reads format {FORMAT_VERSION}. Retrain, or use the version that saved it."
            )
        try:
            model_name = description["model_name"]
            spec = model_spec(model_name)
            preprocessing = Preprocessing(**description["preprocessing"])
        except (KeyError, TypeError) as error:
            raise ModelFileError(f"{config_path}: incomplete model description ({error})") from None
        network = build_network(spec.name, preprocessing.image_size)
        try:
            state = load_file(str(weights_path))
            network.load_state_dict(state, strict=True)
        except (SafetensorError, RuntimeError, OSError) as error:
            first_line = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
            raise ModelFileError(f"{weights_path}: weights do not fit a {model_name} network ({first_line})") from None
        return cls(
            network=network,
            model_name=model_name,
            preprocessing=preprocessing,
            threshold=float(description.get("threshold", 0.5)),
            training=description.get("training", {}),
            device=device,
        )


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


def load(directory: str | Path, device: str = "cpu") -> SuccessClassifier:
    """Load a classifier saved by `SuccessClassifier.save`."""
    return SuccessClassifier.load(directory, device=device)
