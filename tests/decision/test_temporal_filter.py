import numpy as np
import pytest

from tasksuccess.decision.temporal_filter import FLOOR, TemporalFilter
from tasksuccess.core.errors import ConfigError


def test_switching_rates_come_from_the_labels():
    model = TemporalFilter.from_labels([np.array([0, 0, 0, 1, 1], bool), np.array([0, 1, 1, 1], bool)])
    assert model.to_success == pytest.approx(2 / 4)  # 4 steps from not-yet, 2 of them switch
    assert model.to_failure == FLOOR  # never seen: kept possible, barely
    assert model.initial_success == FLOOR
    assert model.prior == pytest.approx(5 / 9)


def test_one_odd_frame_does_not_flip_the_state_but_a_lasting_change_does():
    model = TemporalFilter.from_labels([np.r_[np.zeros(40, bool), np.ones(10, bool)]] * 5)
    blip = model.filter([0.05] * 10 + [0.7] + [0.05] * 10)
    assert blip.max() < 0.5  # on its own the frame reads 0.7
    lasting = model.filter([0.05] * 10 + [0.9] * 6)
    assert lasting[-1] > 0.9
    dropout = model.filter([0.05] * 10 + [0.95] * 10 + [0.2] + [0.95] * 3)
    assert dropout[20] > 0.5  # one low frame after success does not end it


def test_the_filter_is_causal():
    model = TemporalFilter.from_labels([np.r_[np.zeros(20, bool), np.ones(5, bool)]])
    probabilities = np.random.default_rng(0).random(30)
    whole = model.filter(probabilities)
    for end in (1, 7, 19):
        np.testing.assert_array_equal(model.filter(probabilities[:end]), whole[:end])


def test_invalid_parameters_are_refused():
    with pytest.raises(ConfigError, match="to_success"):
        TemporalFilter(to_success=0.0, to_failure=0.1, initial_success=0.1, prior=0.3)
    assert TemporalFilter.from_dict(TemporalFilter(0.1, 0.01, 0.01, 0.3).to_dict()) == TemporalFilter(0.1, 0.01, 0.01, 0.3)
