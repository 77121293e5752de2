"""The thresholds training chooses (decision/threshold_rules.py holds the rules) and keeps with the model."""

import numpy as np
import pytest
from helpers.demos import square_demo

from tasksuccess.core.errors import ConfigError
from tasksuccess.training import fit


def test_target_prior_without_target_demos_is_refused_before_training(square_demos):
    with pytest.raises(ConfigError, match="target-prior needs target demos"):
        fit("fcn", square_demos, threshold_rule="target-prior", epochs=1000, image_size=64, progress=False)


def test_the_chosen_thresholds_are_saved_with_the_model(square_demos, tmp_path):
    from tasksuccess.classifier import load

    classifier = fit("adda", square_demos, target=[square_demo(9, seed=3)], epochs=1, image_size=64, width=8,
                     progress=False)
    assert classifier.training.threshold.rule == "blend" and classifier.decoder == "filter"  # auto, as measured
    plain = fit("fcn", square_demos, epochs=1, image_size=64, width=8, progress=False, decoder="filter")
    assert plain.training.threshold.rule == "f1" and set(plain.training.thresholds) == {"frame", "filter"}
    for model in (classifier, plain):
        model.save(tmp_path / model.model_name)
        loaded = load(tmp_path / model.model_name)
        assert loaded.thresholds == model.thresholds and loaded.threshold == model.threshold


@pytest.mark.slow
def test_auto_with_target_demos_filters_and_matches_the_training_share_and_without_reads_each_frame(square_demos):
    target = [square_demo(index, seed=3).without_labels() for index in range(2)]
    options = dict(epochs=1, image_size=64, folds=2, width=8, progress=False)
    adapted = fit("t-fcn", square_demos, target=target, **options)
    assert adapted.decoder == "filter" and adapted.calibration.shift != 0.0
    assert adapted.training.threshold.rule == "blend"
    target_probabilities = np.concatenate([adapted.member_probabilities(demo).mean(axis=0) for demo in target])
    assert target_probabilities.mean() == pytest.approx(adapted.training.data.success_fraction, abs=0.02)
    plain = fit("t-fcn", square_demos, **options)
    assert plain.decoder == "frame" and plain.calibration.shift == 0.0
    kept = fit("t-fcn", square_demos, target=target, decoder="frame", target_calibration="off", **options)
    assert kept.decoder == "frame" and kept.calibration.shift == 0.0
