"""Test labels only ever reach the scores: evaluating must not change the classifier."""

import numpy as np
import torch
from helpers.demos import square_demo

from tasksuccess.evaluation import evaluate
from tasksuccess.training import fit


def test_evaluating_on_test_demos_changes_neither_weights_nor_threshold(square_demos):
    """Flip the test labels: same model, same threshold, same calibration, same probabilities."""
    classifier = fit("t-fcn", square_demos, epochs=1, image_size=64, progress=False)
    weights = {key: value.clone() for key, value in classifier.network.state_dict().items()}
    threshold, calibration = dict(classifier.thresholds), classifier.calibration
    test = [square_demo(index, seed=11) for index in range(2)]
    flipped = [square_demo(index, seed=11) for index in range(2)]
    for demo in flipped:
        demo.success = ~demo.success
    first = evaluate(classifier, test, progress=False)
    second = evaluate(classifier, flipped, progress=False)
    assert classifier.thresholds == threshold and classifier.calibration == calibration
    assert all(torch.equal(weights[key], value) for key, value in classifier.network.state_dict().items())
    for before, after in zip(first.probabilities, second.probabilities):
        np.testing.assert_array_equal(before, after)
