"""Every registered decoder decodes a live stream as it decodes the whole episode, and its fitted state, if it has
one, is written and read back; a decoder with fitted state registered here is fitted, saved and used by `fit`,
`load`, `predict_proba` and the stream."""

import json
from dataclasses import dataclass

import numpy as np
import pytest

from conftest import square_demo
from tasksuccess.classifier import load
from tasksuccess.core.errors import ConfigError, ModelFileError
from tasksuccess.core.registry import Registry
from tasksuccess.decision import decoder_names, register_decoder, registered_decoder
from tasksuccess.decision import decoders
from tasksuccess.decision.decoders import Decoder, fit_decoders
from tasksuccess.training import TrainConfig, fit
from tasksuccess.training.defaults import auto_decoder

LABELS = [np.arange(30) >= 20, np.arange(25) >= 10, np.zeros(12, bool)]


def assert_the_stream_decodes_as_the_episode(found: Decoder) -> None:
    """`found`, with its state fitted on LABELS and read back from JSON, gives episode's numbers frame by frame."""
    state = found.fit(LABELS)
    if found.state_name:
        state = found.state_from_dict(json.loads(json.dumps(found.state_to_dict(state))))
        assert state == found.fit(LABELS) and found.usable(state) and not found.usable(None)
    probabilities = np.random.default_rng(0).uniform(0, 1, 50)
    whole = found.episode(probabilities, state)
    stream_state, live = None, []
    for probability in probabilities:
        stream_state, decoded = found.step(stream_state, probability, state)
        live.append(decoded)
    np.testing.assert_allclose(live, whole, rtol=1e-12)
    assert whole.shape == probabilities.shape and ((0 <= whole) & (whole <= 1)).all() and found.description


@pytest.mark.parametrize("name", decoder_names())
def test_every_decoder_gives_the_same_numbers_frame_by_frame_as_over_the_episode(name):
    assert_the_stream_decodes_as_the_episode(registered_decoder(name))
    assert TrainConfig(decoder=name).decoder == name


def test_a_decoder_that_needs_the_filter_says_so_and_auto_names_registered_ones():
    with pytest.raises(ConfigError, match="decoder='filter' needs a temporal filter"):
        registered_decoder("filter").check_usable(None)
    registered_decoder("frame").check_usable(None)
    with pytest.raises(ConfigError, match="unknown decoder 'smooth'; known: frame, filter"):
        registered_decoder("smooth")
    assert {auto_decoder(True), auto_decoder(False)} <= set(decoder_names())


def test_a_decoder_registers_once():
    with pytest.raises(ValueError, match="registered twice"):
        register_decoder("frame")(type("Again", (Decoder,), {}))


def test_only_decoders_with_fitted_state_are_fitted():
    states = fit_decoders(LABELS)
    assert set(states) == {"filter"} and states["filter"] == registered_decoder("filter").fit(LABELS)


@dataclass(frozen=True)
class Share:
    success: float  # the training frames' success share


class ByShare(Decoder):
    """Each frame's P(success) weighed against the training frames' success share (a state fitted from labels)."""

    description = "each frame against the training success share"
    state_name = "a success share"

    def fit(self, label_sequences):
        return Share(float(np.concatenate(label_sequences).mean()))

    def state_to_dict(self, state):
        return {"success": state.success}

    def state_from_dict(self, data):
        return Share(**data)

    def episode(self, probabilities, state):
        success = np.asarray(probabilities, dtype=np.float64) * state.success
        return success / (success + (1 - np.asarray(probabilities)) * (1 - state.success))

    def step(self, stream_state, probability, state):
        return stream_state, float(self.episode(np.array([probability]), state)[0])


@pytest.fixture
def by_share(monkeypatch):
    """ByShare registered as "share" for one test: a copy of the registry holds it and is put back afterwards."""
    registry = Registry[Decoder]("decoder")
    for name, decoder in decoders.DECODERS.items():
        registry.register(name, decoder, priority=decoders.DECODERS.priority(name))
    monkeypatch.setattr(decoders, "DECODERS", registry)
    register_decoder("share")(ByShare)
    return registered_decoder("share")


def test_a_decoder_with_fitted_state_is_fitted_by_fit_saved_loaded_and_used_by_predict_and_the_stream(by_share,
                                                                                                        tmp_path):
    assert_the_stream_decodes_as_the_episode(by_share)
    train = [square_demo(index, frames=12) for index in range(3)]
    classifier = fit("fcn", train, image_size=64, width=4, epochs=1, folds=2, seed=0, progress=False)
    share = float(np.concatenate([demo.success for demo in train]).mean())
    assert classifier.decoder_states["share"] == Share(share) and "share" in classifier.training.thresholds
    classifier.save(tmp_path / "model")
    saved = json.loads((tmp_path / "model" / "model.json").read_text())
    assert saved["decoder_states"] == {"filter": classifier.decoder_states["filter"].to_dict(), "share": {"success": share}}
    loaded = load(tmp_path / "model", backend="torch")
    assert loaded.decoder_states == classifier.decoder_states
    frames = square_demo(7, frames=12).frames
    members = loaded.member_probabilities(frames).mean(axis=0)
    np.testing.assert_allclose(loaded.predict_proba(frames, decoder="share"), by_share.episode(members, Share(share)),
                               rtol=1e-6)
    loaded.decoder = "share"
    stream = loaded.stream()
    np.testing.assert_allclose([stream.update(frame) for frame in frames], loaded.predict_proba(frames), rtol=1e-5)


def test_a_model_saved_before_a_decoder_with_fitted_state_existed_cannot_use_it(by_share, tmp_path):
    classifier = fit("fcn", [square_demo(index, frames=12) for index in range(3)], image_size=64, width=4, epochs=1,
                     folds=2, seed=0, progress=False)
    classifier.save(tmp_path / "model")
    path = tmp_path / "model" / "model.json"
    description = json.loads(path.read_text())
    del description["decoder_states"]["share"]
    path.write_text(json.dumps(description))
    loaded = load(tmp_path / "model", backend="torch")
    with pytest.raises(ConfigError, match="decoder='share' needs a success share, which this classifier does not have"):
        loaded.predict_proba(square_demo(7, frames=12).frames, decoder="share")
    description["decoder"], description["threshold"] = "share", description["thresholds"]["share"]
    path.write_text(json.dumps(description))
    with pytest.raises(ModelFileError, match="decoder='share' needs a success share"):
        load(tmp_path / "model", backend="torch")
