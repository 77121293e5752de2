import numpy as np
import pytest
from conftest import square_demo

from tasksuccess.errors import ConfigError
from tasksuccess.training import TrainConfig, fit
from tasksuccess.training.threshold import best_threshold, choose_threshold, parse_threshold, target_prior_threshold


def test_numbers_and_rules_are_accepted_and_anything_else_is_refused():
    assert parse_threshold("0.3") == 0.3 and parse_threshold(0.7) == 0.7
    for rule in ("auto", "f1", "balanced", "target-prior", "blend", "target-mixture"):
        assert parse_threshold(rule) == rule
    for bad in ("1.0", 0, "high", True):
        with pytest.raises(ConfigError, match="threshold"):
            TrainConfig(threshold=bad)


def test_separated_classes_get_the_threshold_half_way_between_them_in_logit_space():
    labels = np.array([0, 0, 0, 1, 1], bool)
    probabilities = np.array([0.1, 0.2, 0.3, 0.7, 0.9])
    for rule in ("f1", "balanced"):
        value = best_threshold(labels, probabilities, rule)
        assert 0.3 < value <= 0.7
        assert value == pytest.approx(0.5)  # logit(0.3) and logit(0.7) are symmetric around 0


def test_f1_and_balanced_rules_trade_errors_differently():
    # Two success frames (0.9 and 0.35) among twenty others, three of which score 0.4-0.5.
    labels = np.r_[np.ones(2, bool), np.zeros(20, bool)]
    probabilities = np.r_[0.9, 0.35, 0.5, 0.45, 0.4, np.full(17, 0.1)]
    # F1: one hit, no false alarm (2/3) beats two hits and three false alarms (4/7).
    assert 0.5 < best_threshold(labels, probabilities, "f1") <= 0.9
    # Youden's J: recall 1 at a false-positive rate of 3/20 (J 0.85) beats recall 1/2 (J 0.5).
    assert 0.1 < best_threshold(labels, probabilities, "balanced") <= 0.35


def test_target_prior_calls_the_training_success_share_of_target_frames():
    target = np.linspace(0.0, 1.0, 101)
    value = target_prior_threshold(target, 0.25)
    assert (target >= value).mean() == pytest.approx(0.25, abs=0.011)
    value, record = choose_threshold("target-prior", None, None, target, 0.25)
    assert record["rule"] == "target-prior" and record["training_success_fraction"] == 0.25
    with pytest.raises(ConfigError, match="target-prior needs target demos"):
        choose_threshold("target-prior", None, None, None, 0.25)
    assert choose_threshold(0.8, None, None) == (0.8, {"rule": "fixed", "value": 0.8})


def test_target_prior_without_target_demos_is_refused_before_training(square_demos):
    with pytest.raises(ConfigError, match="target-prior needs target demos"):
        fit("fcn", square_demos, threshold="target-prior", epochs=1000, image_size=64, progress=False)


def test_the_chosen_thresholds_are_saved_with_the_model(square_demos, tmp_path):
    from tasksuccess.classifier import load

    classifier = fit("adda", square_demos, target=[square_demo(9, seed=3)], epochs=1, image_size=64, progress=False)
    assert classifier.training["threshold"]["rule"] == "blend" and classifier.decode == "filter"  # auto, as measured
    plain = fit("fcn", square_demos, epochs=1, image_size=64, progress=False, decode="filter")
    assert plain.training["threshold"]["rule"] == "f1" and set(plain.training["thresholds"]) == {"frame", "filter"}
    for model in (classifier, plain):
        model.save(tmp_path / model.model_name)
        loaded = load(tmp_path / model.model_name)
        assert loaded.thresholds == model.thresholds and loaded.threshold == model.threshold


def two_groups(successes: int, seed: int = 0) -> np.ndarray:
    """Target-frame probabilities: a low group of 300 frames and a high group of `successes`, logits -4 and +3."""
    generator = np.random.default_rng(seed)
    logits = np.concatenate([generator.normal(-4, 1, 300), generator.normal(3, 1.2, successes)])
    return 1 / (1 + np.exp(-logits))


def test_target_mixture_finds_the_valley_whatever_the_success_share():
    labels, validation = np.array([0, 0, 1, 1], bool), np.array([0.1, 0.2, 0.8, 0.9])
    for successes in (40, 150, 600):  # 12%, 33% and 67% of the target frames succeed
        target = two_groups(successes)
        value, record = choose_threshold("target-mixture", labels, validation, target, success_fraction=0.3)
        assert record["rule"] == "target-mixture" and "fallback" not in record
        logit = np.log(value / (1 - value))
        assert -2.0 < logit < 1.5  # between the groups, not at a quantile that the share would set
        truth = np.arange(len(target)) >= 300
        assert ((target >= value) == truth).mean() > 0.99


def test_target_mixture_falls_back_to_f1_where_the_frames_form_one_group():
    labels, validation = np.array([0, 0, 1, 1], bool), np.array([0.1, 0.2, 0.8, 0.9])
    one_group = 1 / (1 + np.exp(-np.random.default_rng(1).normal(0, 1, 400)))
    value, record = choose_threshold("target-mixture", labels, validation, one_group)
    assert "fallback" in record and value == best_threshold(labels, validation, "f1")
    with pytest.raises(ConfigError, match="threshold=target-mixture needs target demos"):
        choose_threshold("target-mixture", labels, validation)


def test_auto_with_target_demos_filters_and_matches_the_training_share_and_without_reads_each_frame(square_demos):
    target = [square_demo(index, seed=3).without_labels() for index in range(2)]
    options = dict(epochs=1, image_size=64, folds=2, width=8, progress=False)
    adapted = fit("t-fcn", square_demos, target=target, **options)
    assert adapted.decode == "filter" and adapted.calibration.shift != 0.0 and adapted.threshold == 0.5
    target_probabilities = np.concatenate([adapted.member_probabilities(demo).mean(axis=0) for demo in target])
    assert target_probabilities.mean() == pytest.approx(adapted.training["data"]["success_fraction"], abs=0.02)
    plain = fit("t-fcn", square_demos, **options)
    assert plain.decode == "frame" and plain.calibration.shift == 0.0
    kept = fit("t-fcn", square_demos, target=target, decode="frame", target_calibration="off", **options)
    assert kept.decode == "frame" and kept.calibration.shift == 0.0
