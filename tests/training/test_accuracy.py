"""The seeded end-to-end checks: what a user gets from five demonstrations."""

import pytest

from tasksuccess.evaluation import evaluate
from tasksuccess.training import fit


@pytest.fixture(scope="module")
def fcn(five_demos):
    # half the paper's width: 3x faster, and accurate here (0.945 on the held-out demos, the sequence heads on it too);
    # fp32 on every CPU: bf16 training, where the CPU has it, follows another path (0.777 for one sequence head)
    return fit("fcn", five_demos[0], image_size=64, width=32, epochs=14, folds=3, augment=True, seed=0, progress=False,
               precision="fp32")


@pytest.mark.slow
def test_five_demos_give_an_accurate_fcn_on_held_out_demos_of_the_same_condition(five_demos, fcn):
    assert evaluate(fcn, five_demos[1], progress=False).pooled["accuracy"] > 0.9


@pytest.mark.slow
@pytest.mark.parametrize("name", ["attention-rnn", "transformer"])
def test_sequence_models_on_a_trained_embedder_are_accurate_on_held_out_demos(name, five_demos, fcn):
    """Training the embedder inside fit is checked in test_embedder.py; here the sequence heads read the fcn's."""
    classifier = fit(name, five_demos[0], embedder=fcn, epochs=8, folds=2, augment=True, seed=0, progress=False,
                     precision="fp32")
    assert evaluate(classifier, five_demos[1], progress=False).pooled["accuracy"] > 0.9
