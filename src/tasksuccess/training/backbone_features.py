"""Features of a frozen backbone, computed once per frame, kept in memory and, when asked, on disk.

A frozen NASNet costs most of a second per frame on a CPU and its features never
change, so training computes them once and trains the head on them for every
epoch and fold. With `feature_cache=DIR` they are also kept on disk, one file per
frame under a folder named after the backbone and a digest of its weights, keyed
by the digest of the resized frame: a later run on the same frames (another
seed, model head or data split) reads them instead of recomputing them.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import torch

from tasksuccess.core.errors import ConfigError
from tasksuccess.core.safe_outputs import replaced_file
from tasksuccess.core.preprocessing import Preprocessing
from tasksuccess.core.progress import progress_bar

CHUNK = 32


def weights_digest(module: torch.nn.Module) -> str:
    """SHA-256 over the names, shapes and values of a module's state: the same digest means the same features."""
    digest = hashlib.sha256()
    for name, tensor in sorted(module.state_dict().items()):
        digest.update(f"{name}{tuple(tensor.shape)}{tensor.dtype}".encode())
        digest.update(tensor.detach().cpu().contiguous().reshape(-1).view(torch.uint8).numpy().tobytes())
    return digest.hexdigest()


class FeatureCache:
    """One folder per backbone and weights; one `.npy` file per frame, written atomically."""

    def __init__(self, folder: str | Path, backbone) -> None:
        self.root = Path(folder).expanduser()
        self.folder = self.root / f"{backbone.name}-{weights_digest(backbone)[:16]}"
        self.hits = self.computed = 0
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise ConfigError(f"{self.root}: cannot be used as a feature cache ({error.strerror or error})") from None

    def path(self, image: torch.Tensor) -> Path:
        key = hashlib.sha256(image.numpy().tobytes() + str(tuple(image.shape)).encode()).hexdigest()
        return self.folder / f"{key}.npy"

    def read(self, image: torch.Tensor) -> np.ndarray | None:
        try:
            return np.load(self.path(image), allow_pickle=False)
        except (OSError, ValueError):  # absent, or a file cut short: compute it again
            return None

    def write(self, image: torch.Tensor, features: np.ndarray) -> None:
        with replaced_file(self.path(image)) as file:
            np.save(file, features, allow_pickle=False)


def backbone_features(network, images: torch.Tensor, device: torch.device, cache: FeatureCache | None = None,
                      progress: bool = True) -> torch.Tensor:
    """`network.features` of every uint8 image (N x [V x] 3 x S x S), in fp32 and eval mode as at inference."""
    network.eval()
    found: dict[int, np.ndarray] = {}
    if cache is not None:
        for index in range(len(images)):
            cached = cache.read(images[index])
            if cached is not None:
                found[index] = cached
        cache.hits += len(found)
    missing = torch.as_tensor([index for index in range(len(images)) if index not in found], dtype=torch.int64)
    computed: dict[int, np.ndarray] = {}
    chunks = list(missing.split(CHUNK))
    with torch.inference_mode():
        for chunk in progress_bar(chunks, desc=f"{network.backbone.name} features", unit="chunk",
                                  enabled=progress and len(missing) > CHUNK):
            features = network.features(Preprocessing.scale(images[chunk]).to(device)).float().cpu().numpy()
            for index, value in zip(chunk.tolist(), features):
                computed[index] = value
                if cache is not None:
                    cache.write(images[index], value)
    if cache is not None:
        cache.computed += len(computed)
    everything = {**found, **computed}
    return torch.from_numpy(np.stack([everything[index] for index in range(len(images))]))
