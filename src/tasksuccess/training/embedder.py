"""A trained frame classifier reused as a sequence model's embedder (`fit(..., embedder=RUN)`).

The sequence model then skips its own first stage: each of its networks starts
from the first member of that classifier, frozen. That classifier may have been
trained on the same demos, so the sequence model's out-of-fold scores are then
optimistic; `model.json` records where the embedder came from and what it saw.
"""

from __future__ import annotations

from pathlib import Path

from tasksuccess.core.errors import ConfigError
from tasksuccess.models.sequence import EMBEDDERS
from tasksuccess.scoring.classifier import SuccessClassifier
from tasksuccess.scoring.loading import load

FIXED_OPTIONS = ("embedder_model", "width", "image_size", "trunk")  # what the embedder's weights decide


def reuse_embedder(embedder: str | Path | SuccessClassifier, explicit: dict) -> tuple[dict, dict, dict]:
    """The embedder's weights, the model options they fix, and the record for model.json.

    `explicit` holds the model options the caller gave; one that contradicts the
    embedder's is refused rather than silently overridden.
    """
    source = "a classifier passed to fit"
    if not isinstance(embedder, SuccessClassifier):
        source = str(embedder)
        embedder = load(embedder)
    if embedder.model_name not in EMBEDDERS:
        raise ConfigError(f"the embedder must be a trained {' or '.join(EMBEDDERS)} classifier; {source} is "
                          f"{embedder.model_name}")
    fixed = {"embedder_model": embedder.model_name, "width": embedder.model_config.width,
             "image_size": embedder.model_config.image_size, "trunk": embedder.model_config.trunk}
    for key in FIXED_OPTIONS:
        if key in explicit and explicit[key] != fixed[key]:
            raise ConfigError(f"{key}={explicit[key]!r} differs from the embedder's {fixed[key]!r} ({source}); "
                              f"leave it out, and the embedder's is used")
    record = {"source": source, "model_name": embedder.model_name, "members_used": "member 0 of "
              f"{len(embedder.networks)}", "trained_on": embedder.training.data.names}
    state = {key: value.detach().clone() for key, value in embedder.network.state_dict().items()}
    return state, fixed, record
