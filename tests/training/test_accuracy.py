"""The seeded end-to-end checks: what a user gets from five demonstrations."""

import pytest

from tasksuccess.demos.synthetic import synthesize
from tasksuccess.evaluation import evaluate
from tasksuccess.training import fit


@pytest.mark.slow
@pytest.mark.parametrize("name", ["t-fcn", "attention-rnn", "transformer"])
def test_five_demos_give_an_accurate_classifier_on_held_out_demos_of_the_same_condition(name):
    """The sequence models train their FCN embedder in the same call, on each fold's demos."""
    train = synthesize(5, condition="train", seed=0, size=64)
    held_out = synthesize(5, condition="train", seed=100, size=64)
    classifier = fit(name, train, image_size=64, epochs=20, folds=3, augment=True, seed=0, progress=False)
    report = evaluate(classifier, held_out, progress=False)
    assert report.pooled["accuracy"] > 0.9


@pytest.mark.slow
def test_t_fcn_adda_beats_fcn_in_an_unseen_scene():
    """The paper's claim on a strong shift (new table, light, distractors) without augmentation.

    Target and test demos are different episodes; the target demos' labels are dropped by fit.
    Both use the selection of the issue that made the claim (early stopping on one held-out
    demo, raw outputs; 0.5 for fcn, target-prior for t-fcn-adda), so the comparison is of
    the networks, not of the decision rules.
    """
    train = synthesize(5, condition="train", seed=0, size=64)
    target = synthesize(5, condition="unseen", seed=50, size=64)
    test = synthesize(5, condition="unseen", seed=100, size=64)
    options = dict(image_size=64, epochs=30, augment=False, seed=0, progress=False, validation="holdout", calibration="none")
    plain = evaluate(fit("fcn", train, threshold=0.5, **options), test, progress=False).pooled
    adapted = evaluate(fit("t-fcn-adda", train, target=target, threshold="target-prior", decode="frame", **options), test,
                       progress=False).pooled
    assert adapted["accuracy"] > plain["accuracy"] + 0.1
    assert adapted["f1"] > plain["f1"] + 0.2
