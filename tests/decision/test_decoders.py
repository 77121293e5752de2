"""Every registered decoder decodes a live stream as it decodes the whole episode."""

import numpy as np
import pytest

from tasksuccess.decision import TemporalFilter, decoder_names, register_decoder, registered_decoder
from tasksuccess.decision.decoders import Decoder
from tasksuccess.core.errors import ConfigError
from tasksuccess.training import TrainConfig
from tasksuccess.training.defaults import auto_decoder

FILTER = TemporalFilter(0.05, 0.01, 0.01, 0.3)


@pytest.mark.parametrize("name", decoder_names())
def test_every_decoder_gives_the_same_numbers_frame_by_frame_as_over_the_episode(name):
    probabilities = np.random.default_rng(0).uniform(0, 1, 50)
    found = registered_decoder(name)
    whole = found.episode(probabilities, FILTER)
    state, live = None, []
    for probability in probabilities:
        state, decoded = found.step(state, probability, FILTER)
        live.append(decoded)
    np.testing.assert_allclose(live, whole, rtol=1e-12)
    assert whole.shape == probabilities.shape and ((0 <= whole) & (whole <= 1)).all() and found.description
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
