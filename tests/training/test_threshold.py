import numpy as np
import pytest

from tasksuccess.errors import ConfigError
from tasksuccess.training import TrainConfig, fit
from tasksuccess.training.threshold import choose_threshold, parse_threshold

from conftest import square_demo


class FixedProbabilities:
    """Stands in for a classifier: P(success) is the frame's mean pixel value over 255."""

    def predict_proba(self, frames):
        return np.asarray(frames, np.float32).mean(axis=(1, 2, 3)) / 255.0


def test_numbers_and_rules_are_accepted_and_anything_else_is_refused():
    assert parse_threshold("0.3") == 0.3 and parse_threshold(0.7) == 0.7
    assert parse_threshold("auto") == "auto" and parse_threshold("target-prior") == "target-prior"
    for bad in ("1.0", 0, "high", True):
        with pytest.raises(ConfigError, match="threshold"):
            TrainConfig(threshold=bad)


def test_target_prior_calls_success_on_the_training_share_of_target_frames():
    train = [square_demo(index, frames=40, success_from=30) for index in range(3)]  # a quarter success
    target = [square_demo(index, frames=40, success_from=10, seed=5) for index in range(3)]
    value, record = choose_threshold("auto", FixedProbabilities(), train, target)
    probabilities = np.concatenate([FixedProbabilities().predict_proba(demo.frames) for demo in target])
    assert record["rule"] == "target-prior" and record["training_success_fraction"] == 0.25
    assert (probabilities >= value).mean() == pytest.approx(0.25, abs=1 / len(probabilities))


def test_without_target_demos_auto_is_one_half_and_a_number_is_kept():
    train = [square_demo(index) for index in range(2)]
    assert choose_threshold("auto", FixedProbabilities(), train, None) == (0.5, {"rule": "fixed", "value": 0.5})
    assert choose_threshold(0.8, FixedProbabilities(), train, train)[0] == 0.8


def test_target_prior_without_target_demos_is_refused_before_training(square_demos):
    with pytest.raises(ConfigError, match="target-prior needs target demos"):
        fit("fcn", square_demos, threshold="target-prior", epochs=1000, image_size=64, progress=False)


def test_the_chosen_threshold_is_saved_with_the_model(square_demos, tmp_path):
    from tasksuccess.classifier import load

    classifier = fit("adda", square_demos, target=[square_demo(9, seed=3)], epochs=1, image_size=64, progress=False)
    assert classifier.training["threshold"]["rule"] == "target-prior"
    classifier.save(tmp_path / "model")
    assert load(tmp_path / "model").threshold == classifier.threshold
