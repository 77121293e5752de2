"""The seeded end-to-end checks of the timing models: the T-FCN alone, and T-FCN-ADDA in an unseen scene.

Apart from test_accuracy.py so that the two long halves can run side by side.
"""

import pytest

from tasksuccess.demos.synthetic import synthesize
from tasksuccess.evaluation import evaluate
from tasksuccess.training import fit


@pytest.mark.slow
def test_five_demos_give_an_accurate_t_fcn_on_held_out_demos_of_the_same_condition(five_demos):
    classifier = fit("t-fcn", five_demos[0], image_size=64, epochs=12, folds=2, augment=True, seed=0, progress=False)
    assert evaluate(classifier, five_demos[1], progress=False).pooled["accuracy"] > 0.9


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
    # half the paper's width: 3x faster, and on these demos no worse (accuracy 0.880 against fcn's 0.777, F1 0.767 against
    # 0.0; the paper's width gave 0.877 and 0.672)
    options = dict(image_size=64, width=32, epochs=10, augment=False, seed=0, progress=False, validation="holdout",
                   calibration="none", precision="fp32")  # fp32 on every CPU, as the margins were measured
    plain = evaluate(fit("fcn", train, threshold_rule=0.5, **options), test, progress=False).pooled
    adapted = evaluate(fit("t-fcn-adda", train, target=target, threshold_rule="target-prior", decoder="frame", **options), test,
                       progress=False).pooled
    assert adapted["accuracy"] > plain["accuracy"] + 0.1
    assert adapted["f1"] > plain["f1"] + 0.2
