"""Selection reads training labels only: target-scene labels never move weights, calibration or thresholds."""

import numpy as np
import pytest
import torch
from helpers.demos import square_demo

from tasksuccess.training import fit
from tasksuccess.training.adapt import adapt_to_target


def scene(flip: bool):
    demos = [square_demo(index, seed=21) for index in range(2)]
    for demo in demos:
        demo.success = ~demo.success if flip else demo.success
    return demos


def same_classifier(first, second) -> None:
    assert first.thresholds == second.thresholds and first.calibration == second.calibration
    for network, other in zip(first.networks, second.networks, strict=True):
        assert all(torch.equal(value, other.state_dict()[key]) for key, value in network.state_dict().items())


@pytest.mark.parametrize("threshold", ["auto", "target-prior", "balanced"])
def test_flipping_the_labels_of_the_new_scene_changes_nothing(square_demos, threshold):
    options = dict(epochs=2, image_size=64, progress=False, folds=2, threshold_rule=threshold)
    same_classifier(fit("fcn", square_demos, target=scene(False), **options),
                    fit("fcn", square_demos, target=scene(True), **options))


def test_adapting_a_saved_model_reads_no_labels_of_the_new_scene(square_demos):
    classifier = fit("fcn", square_demos, epochs=2, image_size=64, progress=False, folds=2)
    frames = square_demos[0].frames
    before = classifier.predict_proba(frames)
    same_classifier(adapt_to_target(classifier, scene(False), threshold_rule="target-prior"),
                    adapt_to_target(classifier, scene(True), threshold_rule="target-prior"))
    np.testing.assert_array_equal(classifier.predict_proba(frames), before)  # the original is left as it was


def test_with_labelled_rollouts_added_flipping_the_labels_of_the_new_scene_changes_nothing(square_demos):
    rollouts = [square_demo(10, seed=22, success_from=24), square_demo(11, seed=22, success_from=12)]  # one never succeeds
    options = dict(epochs=2, image_size=64, progress=False, folds=2, threshold_rule="target-prior", extra=rollouts)
    same_classifier(fit("t-fcn", square_demos, target=scene(False), **options),
                    fit("t-fcn", square_demos, target=scene(True), **options))


def test_the_decoder_chosen_by_evidence_reads_no_labels_of_the_new_scene(square_demos):
    options = dict(epochs=2, image_size=64, progress=False, folds=2, decoder="evidence")
    first, second = (fit("t-fcn", square_demos, target=scene(flip), **options) for flip in (False, True))
    same_classifier(first, second)
    assert first.decoder == second.decoder and first.training.decoder_choice == second.training.decoder_choice
    assert first.training.decoder_choice["decoder"] == first.decoder
