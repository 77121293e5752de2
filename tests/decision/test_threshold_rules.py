"""Every registered threshold rule, and the out-of-fold and target-frame rules one by one."""

import numpy as np
import pytest

from tasksuccess.decision import HeldOut, choose_threshold, parse_threshold, register_threshold_rule, threshold_rule_names
from tasksuccess.decision.threshold_rules import best_threshold, rules_needing_target, target_prior_threshold
from tasksuccess.core.errors import ConfigError
from tasksuccess.training import TrainConfig
from tasksuccess.training.defaults import auto_threshold


def held_out(labels, probabilities, success_fraction=0.3) -> HeldOut:
    return HeldOut(np.asarray(labels, dtype=bool), np.asarray(probabilities, dtype=np.float64), success_fraction)


SEPARATED = held_out([0, 0, 0, 1, 1], [0.1, 0.2, 0.3, 0.7, 0.9])


@pytest.mark.parametrize("rule", threshold_rule_names())
def test_every_rule_gives_a_threshold_in_range_and_says_how_it_chose_it(rule):
    target = np.r_[np.full(60, 0.05), np.full(40, 0.95)]
    value, record = choose_threshold(rule, SEPARATED, target)
    assert 0.0 < value < 1.0 and record["rule"] == rule and record["value"] == value
    assert parse_threshold(rule) == rule and TrainConfig(threshold_rule=rule).threshold_rule == rule
    if rule in rules_needing_target():
        assert record["target_frames"] == 100
        with pytest.raises(ConfigError, match=f"threshold_rule={rule} needs target demos"):
            choose_threshold(rule, SEPARATED, None)
    else:
        assert record["validation_frames"] == 5 and choose_threshold(rule, SEPARATED, None) == (value, record)


def test_auto_names_registered_rules_or_numbers():
    for has_target in (False, True):
        rule = auto_threshold(has_target)
        assert rule in threshold_rule_names() or 0.0 < float(rule) < 1.0
        assert has_target or rule not in rules_needing_target()


def test_a_rule_registers_once_and_is_then_a_training_option():
    with pytest.raises(ValueError, match="registered twice"):
        register_threshold_rule("f1", needs_target=False)(lambda held_out, target: (0.5, {}))


def test_numbers_and_rules_are_accepted_and_anything_else_is_refused():
    assert parse_threshold("0.3") == 0.3 and parse_threshold(0.7) == 0.7 and parse_threshold("auto") == "auto"
    assert choose_threshold(0.8, None) == (0.8, {"rule": "fixed", "value": 0.8})
    for bad in ("1.0", 0, "high", True):
        with pytest.raises(ConfigError, match="threshold"):
            TrainConfig(threshold_rule=bad)


def test_separated_classes_get_the_threshold_half_way_between_them_in_logit_space():
    for rule in ("f1", "balanced"):
        value = best_threshold(SEPARATED.labels, SEPARATED.probabilities, rule)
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
    value, record = choose_threshold("f1", held_out(labels, probabilities))
    assert record["validation_f1"] == pytest.approx(2 / 3) and record["validation_accuracy"] == pytest.approx(21 / 22)


def test_target_prior_calls_the_training_success_share_of_target_frames():
    target = np.linspace(0.0, 1.0, 101)
    value = target_prior_threshold(target, 0.25)
    assert (target >= value).mean() == pytest.approx(0.25, abs=0.011)
    value, record = choose_threshold("target-prior", held_out([0, 1], [0.2, 0.8], 0.25), target)
    assert record["rule"] == "target-prior" and record["training_success_fraction"] == 0.25


def two_groups(successes: int, seed: int = 0) -> np.ndarray:
    """Target-frame probabilities: a low group of 300 frames and a high group of `successes`, logits -4 and +3."""
    generator = np.random.default_rng(seed)
    logits = np.concatenate([generator.normal(-4, 1, 300), generator.normal(3, 1.2, successes)])
    return 1 / (1 + np.exp(-logits))


VALIDATION = held_out([0, 0, 1, 1], [0.1, 0.2, 0.8, 0.9])


def test_target_mixture_finds_the_valley_whatever_the_success_share():
    for successes in (40, 150, 600):  # 12%, 33% and 67% of the target frames succeed
        target = two_groups(successes)
        value, record = choose_threshold("target-mixture", VALIDATION, target)
        assert record["rule"] == "target-mixture" and "fallback" not in record
        logit = np.log(value / (1 - value))
        assert -2.0 < logit < 1.5  # between the groups, not at a quantile that the share would set
        truth = np.arange(len(target)) >= 300
        assert ((target >= value) == truth).mean() > 0.99


def test_target_mixture_falls_back_to_f1_where_the_frames_form_one_group():
    one_group = 1 / (1 + np.exp(-np.random.default_rng(1).normal(0, 1, 400)))
    value, record = choose_threshold("target-mixture", VALIDATION, one_group)
    assert "fallback" in record and value == best_threshold(VALIDATION.labels, VALIDATION.probabilities, "f1")


def logit(probability: float) -> float:
    return float(np.log(probability / (1 - probability)))


# Out-of-fold frames at logits about -1 and +1 around an F1 threshold of 0.5, a training success share of 25%.
OUT_OF_FOLD = held_out([0, 0, 0, 1], [0.2, 0.25, 0.3, 0.75], 0.25)


@pytest.mark.parametrize("kind", ["one blob", "uniform noise"])
def test_bounded_blend_stays_near_the_out_of_fold_threshold_where_the_target_frames_do_not_separate(kind):
    generator = np.random.default_rng(3)
    # one blob high above the out-of-fold threshold: blend would follow its 75% quantile far up
    target = 1 / (1 + np.exp(-generator.normal(3.0, 1.0, 300))) if kind == "one blob" else generator.uniform(0, 1, 300)
    f1 = best_threshold(OUT_OF_FOLD.labels, OUT_OF_FOLD.probabilities, "f1")
    blended, _ = choose_threshold("blend", OUT_OF_FOLD, target)
    value, record = choose_threshold("bounded-blend", OUT_OF_FOLD, target)
    assert abs(logit(value) - logit(f1)) < 0.25 < abs(logit(blended) - logit(f1))
    assert record["f1_threshold"] == f1 and abs(record["move_logits"]) < 0.25 and record["why"]


def test_bounded_blend_moves_with_well_separated_target_frames_and_no_further_than_its_cap():
    target = two_groups(100)  # logits -4 and +3; 25% of the frames succeed, as in training
    high = held_out([0, 0, 0, 1], [0.9, 0.92, 0.95, 0.99], 0.25)  # the training look's threshold near logit +3.8
    f1 = best_threshold(high.labels, high.probabilities, "f1")
    blended, _ = choose_threshold("blend", high, target)
    value, record = choose_threshold("bounded-blend", high, target)
    assert abs(logit(value) - logit(f1)) > 0.5 and np.sign(logit(value) - logit(f1)) == np.sign(logit(blended) - logit(f1))
    assert abs(record["move_logits"]) <= record["max_move_logits"] and record["evidence"] > 0.5
    assert record["target_success_fraction_at_threshold"] == pytest.approx(0.25, abs=0.05)
