import numpy as np
import pytest
import torch

import tasksuccess.training.loop as fit_module
from tasksuccess.errors import ConfigError, DataError
from tasksuccess.training import fit
from tasksuccess.training.frames import split_validation
from tasksuccess.training.objectives import Batch, SupervisedObjective

from conftest import square_demo

FAST = dict(epochs=2, image_size=64, progress=False)


def test_validation_frames_are_never_trained_on(monkeypatch, square_demos):
    trained = []
    original = fit_module.epoch_batches

    def recording(*args, **kwargs):
        batches = original(*args, **kwargs)
        trained.extend(torch.cat(batches).tolist())
        return batches

    monkeypatch.setattr(fit_module, "epoch_batches", recording)
    classifier = fit("fcn", square_demos, seed=5, **FAST)
    _, validation, summary = split_validation(square_demos, 0.2, seed=5)
    assert trained and set(trained).isdisjoint(validation.tolist())
    assert classifier.training["validation"]["demos"] == summary["demos"]


def test_same_seed_gives_same_probabilities(square_demos):
    frames = square_demos[0].frames
    first = fit("t-fcn", square_demos, seed=1, **FAST).predict_proba(frames)
    again = fit("t-fcn", square_demos, seed=1, **FAST).predict_proba(frames)
    other = fit("t-fcn", square_demos, seed=2, **FAST).predict_proba(frames)
    np.testing.assert_array_equal(first, again)
    assert not np.array_equal(first, other)


def test_best_epoch_weights_are_restored(square_demos):
    classifier = fit("fcn", square_demos, epochs=4, image_size=64, progress=False, seed=0)
    history = classifier.training["history"]
    best = min(history, key=lambda record: record["val_loss"])
    assert classifier.training["best_epoch"] == best["epoch"]
    assert classifier.training["best_val_loss"] == pytest.approx(best["val_loss"])


def test_training_stops_early_when_validation_loss_stalls(monkeypatch, square_demos):
    monkeypatch.setattr(fit_module, "validate", lambda *args: {"val_loss": 1.0, "val_accuracy": 0.5, "val_f1": 0.0})
    classifier = fit("fcn", square_demos, epochs=50, patience=3, image_size=64, progress=False)
    assert classifier.training["epochs_run"] == 4  # epoch 1 sets the best, 3 more without improvement


def test_timing_loss_is_mse_on_task_completion_proportion():
    objective = SupervisedObjective(torch.nn.Linear(1, 1), fit_module.TrainConfig(), None, torch.no_grad)
    outputs = {"logits": torch.tensor([[0.0, 0.0], [0.0, 0.0]]), "timing": torch.tensor([0.5, 0.5])}
    batch = Batch(images=torch.zeros(2), labels=torch.tensor([0, 1]), progress=torch.tensor([0.0, 1.0]))
    loss, logs = objective.supervised_loss(outputs, batch)
    assert logs["timing_loss"] == pytest.approx(0.25)
    assert loss.item() == pytest.approx(np.log(2) + 0.25)


def test_training_records_what_it_did(square_demos):
    training = fit("t-fcn", square_demos, **FAST).training
    assert training["data"]["demos"] == 5 and training["data"]["frames"] == 120
    assert training["image_passes"] == training["validation"]["train_frames"] * training["epochs_run"]
    assert training["config"]["image_size"] == 64
    assert {"class_loss", "timing_loss", "val_loss", "val_accuracy", "val_f1"} <= set(training["history"][0])


@pytest.mark.parametrize("balance", ["sample", "none"])
def test_other_class_balancing_and_augmentation_train(square_demos, balance):
    classifier = fit("fcn", square_demos, class_balance=balance, augment=True, epochs=1, image_size=64, progress=False)
    assert classifier.training["epochs_run"] == 1


def test_unlabelled_training_demo_is_named(square_demos):
    square_demos[2] = square_demos[2].without_labels()
    with pytest.raises(DataError, match="demo_002: training demo has no success labels"):
        fit("fcn", square_demos, **FAST)


def test_demos_without_success_frames_are_refused():
    demos = [square_demo(index, success_from=100) for index in range(3)]
    with pytest.raises(DataError, match="no success frames"):
        fit("fcn", demos, **FAST)


def test_unknown_option_and_model_are_refused(square_demos):
    with pytest.raises(ConfigError, match="unknown training option.*learning_rat"):
        fit("fcn", square_demos, learning_rat=0.1)
    with pytest.raises(ConfigError, match="unknown model"):
        fit("resnet", square_demos)
    with pytest.raises(ConfigError, match="invalid training option precision"):
        fit("fcn", square_demos, precision="fp8")


def test_target_demos_are_refused_by_a_model_that_does_not_adapt(square_demos):
    with pytest.raises(ConfigError, match="does not use target demos"):
        fit("fcn", square_demos, target=square_demos, **FAST)
