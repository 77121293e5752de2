"""Sequence models in `fit`: the embedder trained first and frozen, or reused from a saved classifier."""

import numpy as np
import pytest
import torch

import tasksuccess.training.loop as loop_module
from tasksuccess.classifier import load
from tasksuccess.core.errors import ConfigError
from tasksuccess.training import fit

FAST = dict(epochs=2, image_size=64, width=8, progress=False, folds=2)


def same_weights(first: torch.nn.Module, second: torch.nn.Module) -> bool:
    theirs = second.state_dict()
    return all(torch.equal(value, theirs[key]) for key, value in first.state_dict().items())


@pytest.mark.parametrize("name", ["attention-rnn", "transformer"])
def test_the_embedder_trains_first_then_stays_frozen(monkeypatch, square_demos, name):
    at_sequence_start = []
    original = loop_module.frame_embeddings

    def recording(network, frames, device):
        at_sequence_start.append({key: value.clone() for key, value in network.frame_network.state_dict().items()})
        return original(network, frames, device)

    monkeypatch.setattr(loop_module, "frame_embeddings", recording)
    classifier = fit(name, square_demos, **FAST)
    assert set(classifier.training["best_epochs"]) == {"embedder", "sequence"}
    assert len(at_sequence_start) == len(classifier.networks) == 2
    for state, network in zip(at_sequence_start, classifier.networks):
        assert all(torch.equal(value, network.frame_network.state_dict()[key]) for key, value in state.items())
    assert classifier.training["embedder"]["source"].startswith("trained in this fit")


@pytest.mark.parametrize("embedder", ["fcn", "t-fcn"])  # t-fcn: on its pretrained trunk, which the sequence keeps
def test_a_saved_fcn_is_reused_as_the_embedder_unchanged(tmp_path, square_demos, embedder):
    fcn = fit(embedder, square_demos, epochs=2, image_size=64, width=8, progress=False, folds=2)
    fcn.save(tmp_path / "fcn")
    classifier = fit("transformer", square_demos, embedder=tmp_path / "fcn", epochs=2, progress=False, folds=2)
    assert classifier.model_config.image_size == 64 and classifier.model_config.width == 8
    assert classifier.model_config.trunk == fcn.model_config.trunk
    assert set(classifier.training["best_epochs"]) == {"sequence"}
    assert classifier.training["embedder"]["source"] == str(tmp_path / "fcn")
    assert all(same_weights(network.frame_network, fcn.network) for network in classifier.networks)

    classifier.save(tmp_path / "transformer")
    loaded = load(tmp_path / "transformer")  # the embedder travels with the model
    assert all(same_weights(network.frame_network, fcn.network) for network in loaded.networks)
    frames = square_demos[0].frames
    np.testing.assert_array_equal(loaded.predict_proba(frames), classifier.predict_proba(frames))


def test_an_embedder_that_does_not_fit_is_refused(tmp_path, square_demos):
    fcn = fit("fcn", square_demos, epochs=1, image_size=64, width=8, progress=False, folds=2)
    with pytest.raises(ConfigError, match="image_size=96 differs from the embedder's 64"):
        fit("transformer", square_demos, embedder=fcn, image_size=96, **{k: v for k, v in FAST.items() if k != "image_size"
                                                                       and k != "width"})
    with pytest.raises(ConfigError, match="reads single frames and takes no embedder"):
        fit("t-fcn", square_demos, embedder=fcn, epochs=1, progress=False)
    with pytest.raises(ConfigError, match="embedder must be a trained fcn or t-fcn classifier"):
        fit("transformer", square_demos, embedder=fit("transformer", square_demos, **FAST), epochs=1, progress=False)
