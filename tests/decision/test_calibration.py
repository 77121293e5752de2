import numpy as np
import pytest

from tasksuccess.decision.calibration import Calibration, fit_calibration, log_loss, sigmoid, success_logits
from tasksuccess.core.errors import ConfigError


def overconfident_case(seed: int, frames: int = 400):
    """Labels drawn from sigmoid(z); the 'network' reports 4 z + 1.5: overconfident and biased towards success."""
    rng = np.random.default_rng(seed)
    z = rng.normal(0.0, 1.5, frames)
    labels = rng.random(frames) < sigmoid(z)
    return 4.0 * z + 1.5, labels


@pytest.mark.parametrize("method", ["platt", "temperature"])
def test_calibration_lowers_the_log_loss_on_held_out_frames(method):
    logits, labels = overconfident_case(seed=0)
    fitted = fit_calibration(logits[:200], labels[:200], method)
    raw, calibrated = log_loss(labels[200:], sigmoid(logits[200:])), log_loss(labels[200:], fitted.probability(logits[200:]))
    assert calibrated < raw - 0.1
    assert fitted.scale == pytest.approx(0.25, abs=0.12)


def test_platt_recovers_the_bias_and_temperature_keeps_the_half_way_point():
    logits, labels = overconfident_case(seed=1, frames=4000)
    platt = fit_calibration(logits, labels, "platt")
    assert platt.bias == pytest.approx(-1.5 * platt.scale, abs=0.15)
    temperature = fit_calibration(logits, labels, "temperature")
    assert temperature.bias == 0.0 and temperature.probability([0.0])[0] == 0.5


def test_perfectly_separated_frames_give_a_finite_scale():
    logits = np.r_[np.linspace(-9, -3, 50), np.linspace(3, 9, 20)]
    labels = np.r_[np.zeros(50, bool), np.ones(20, bool)]
    fitted = fit_calibration(logits, labels, "platt")
    assert np.isfinite(fitted.scale) and 0 < fitted.scale < 10
    assert 0.9 < fitted.probability([9.0])[0] < 1.0


def test_none_is_the_identity_and_bad_input_is_refused():
    assert fit_calibration([1.0, -1.0], [True, False], "none") == Calibration()
    np.testing.assert_allclose(success_logits([[0.0, 2.0], [1.0, 0.0]]), [2.0, -1.0])
    with pytest.raises(ConfigError, match="both classes"):
        fit_calibration([1.0, 2.0], [True, True], "platt")
    with pytest.raises(ConfigError, match="unknown calibration"):
        fit_calibration([1.0, 2.0], [True, False], "isotonic")
    with pytest.raises(ConfigError, match="scale"):
        Calibration("platt", scale=-1.0)


def test_a_prior_shift_sets_the_mean_probability_of_the_new_scene_and_keeps_the_order():
    fitted = Calibration("platt", 0.7, -0.4)
    scene = np.random.default_rng(3).normal(2.0, 3.0, (3, 200))  # three members' logits, shifted upwards
    shifted = fitted.matched_to_prior(scene, 0.2)
    assert shifted.probability(scene).mean() == pytest.approx(0.2, abs=1e-6)
    assert (shifted.scale, shifted.bias) == (0.7, -0.4) and shifted.shift < 0
    order = np.argsort(fitted.probability(scene[0]))
    assert np.all(np.diff(shifted.probability(scene[0])[order]) >= 0)
