import numpy as np
import pytest
import torch
from helpers.demos import square_demo

import tasksuccess.training.loop as fit_module
from tasksuccess.core.errors import ConfigError, DataError, DataWarning
from tasksuccess.models import TimingFCNConfig
from tasksuccess.training import fit
from tasksuccess.training.adapt import adapt_to_target
from tasksuccess.training.frames import split_validation
from tasksuccess.training.objectives import SupervisedObjective
from tasksuccess.training.samplers import Batch

FAST = dict(epochs=2, image_size=64, width=8, progress=False)  # no test here depends on the width; 8 trains 10x faster than 64


def test_validation_frames_are_never_trained_on(monkeypatch, square_demos):
    trained = []
    original = fit_module.epoch_batches

    def recording(*args, **kwargs):
        batches = original(*args, **kwargs)
        trained.extend(torch.cat(batches).tolist())
        return batches

    monkeypatch.setattr(fit_module, "epoch_batches", recording)
    classifier = fit("fcn", square_demos, seed=5, validation="holdout", **FAST)
    _, validation, summary = split_validation(square_demos, 0.2, seed=5)
    assert trained and set(trained).isdisjoint(validation.tolist())
    assert classifier.training.validation["folds"][0]["held_out"] == summary["demos"]
    assert len(classifier.networks) == 1


@pytest.mark.slow
def test_same_seed_gives_same_probabilities(square_demos):
    frames = square_demos[0].frames
    first = fit("t-fcn", square_demos, seed=1, **FAST).predict_proba(frames)
    again = fit("t-fcn", square_demos, seed=1, **FAST).predict_proba(frames)
    other = fit("t-fcn", square_demos, seed=2, **FAST).predict_proba(frames)
    np.testing.assert_array_equal(first, again)
    assert not np.array_equal(first, other)


@pytest.mark.parametrize("validation", ["folds", "holdout"])
def test_best_epoch_weights_are_restored(square_demos, validation):
    classifier = fit("fcn", square_demos, epochs=4, image_size=64, width=8, progress=False, seed=0, validation=validation)
    history = classifier.training["history"]
    best = min(history, key=lambda record: record["score"])
    assert classifier.training.best_epoch == best["epoch"]
    assert best["score"] == pytest.approx(best["val_log_loss" if validation == "folds" else "val_loss"])
    again = fit("fcn", square_demos, epochs=best["epoch"], image_size=64, width=8, progress=False, seed=0,
                validation=validation)
    frames = square_demos[0].frames
    np.testing.assert_allclose(classifier.member_logits(frames), again.member_logits(frames), atol=1e-5)


def test_training_stops_early_when_validation_loss_stalls(monkeypatch, square_demos):
    monkeypatch.setattr(fit_module, "selection_score", lambda *args: {"score": 1.0})
    classifier = fit("fcn", square_demos, epochs=50, patience=3, image_size=64, width=8, progress=False)
    assert classifier.training["epochs_run"] == 4  # epoch 1 sets the best, 3 more without improvement


def test_timing_loss_is_mse_on_task_completion_proportion():
    objective = SupervisedObjective(torch.nn.Linear(1, 1), fit_module.TrainConfig(), TimingFCNConfig(), None, torch.no_grad)
    outputs = {"logits": torch.tensor([[0.0, 0.0], [0.0, 0.0]]), "timing": torch.tensor([0.5, 0.5])}
    batch = Batch(images=torch.zeros(2), labels=torch.tensor([0, 1]), timing=torch.tensor([0.0, 1.0]))
    loss, logs = objective.supervised_loss(outputs, batch)
    assert logs["timing_loss"] == pytest.approx(0.25)
    assert loss.item() == pytest.approx(np.log(2) + 0.25)


def test_training_records_what_it_did(square_demos):
    classifier = fit("t-fcn", square_demos, **FAST)
    training = classifier.training
    assert training.data.demos == 5 and training.data.frames == 120
    trained_frames = sum(fold["train_frames"] for fold in training.validation["folds"])
    assert training.image_passes == trained_frames * training["epochs_run"]
    assert trained_frames == (3 + 3 + 4) * 24  # three folds of five demos of 24 frames hold out 2, 2 and 1
    assert classifier.model_config.image_size == 64 and training.config["epochs"] == 2
    first, last = training["history"]  # t-fcn validates every other epoch, and the last
    assert {"class_loss", "timing_loss"} <= set(first) and "val_loss" not in first
    assert {"class_loss", "timing_loss", "val_loss", "val_log_loss", "val_roc_auc", "score"} <= set(last)
    assert training["members"] == 3 and len(training.out_of_fold.logits) == 120


@pytest.mark.parametrize("balance, augment", [("sample", True), ("none", "strong")])
def test_other_class_balancing_and_augmentation_train(square_demos, balance, augment):
    classifier = fit("fcn", square_demos, class_balance=balance, augment=augment, epochs=1, image_size=64, width=8,
                     progress=False)
    assert classifier.training["epochs_run"] == 1
    assert classifier.training.config["augment"] == ("on" if augment is True else augment)


def test_retrained_ensembles_and_weight_averages_train(square_demos):
    retrained = fit("fcn", square_demos, ensemble=2, folds=2, ema_decay=0.9, **FAST)
    assert len(retrained.networks) == 2 and retrained.training["members"] == 2
    frames = square_demos[0].frames
    logits = retrained.member_logits(frames)
    assert logits.shape == (2, len(frames)) and not np.allclose(logits[0], logits[1])


def test_unlabelled_training_demo_is_named(square_demos):
    square_demos[2] = square_demos[2].without_labels()
    with pytest.raises(DataError, match="demo_002: training demo has no success labels"):
        fit("fcn", square_demos, **FAST)


def test_demos_without_success_frames_are_refused():
    demos = [square_demo(index, success_from=100) for index in range(3)]
    with pytest.raises(DataError, match="no success frames"):
        fit("fcn", demos, **FAST)


def test_unknown_option_and_model_are_refused(square_demos):
    with pytest.raises(ConfigError, match="unknown option.*learning_rat for fcn"):
        fit("fcn", square_demos, learning_rat=0.1)
    with pytest.raises(ConfigError, match="unknown model"):
        fit("resnet", square_demos)
    with pytest.raises(ConfigError, match="invalid training option precision"):
        fit("fcn", square_demos, precision="fp8")


def test_a_plain_model_takes_batch_norm_statistics_and_threshold_from_target_demos(square_demos):
    target = [square_demo(index, seed=8) for index in range(2)]
    plain = fit("fcn", square_demos, **FAST)
    adapted = fit("fcn", square_demos, target=target, threshold_rule="target-prior", **FAST)
    assert adapted.training.batch_norm_statistics == "target frames (AdaBN)"
    assert adapted.training.threshold.rule == "target-prior"
    running = [key for key in plain.network.state_dict() if key.endswith("running_mean")]
    assert not all(torch.equal(plain.network.state_dict()[key], adapted.network.state_dict()[key]) for key in running)
    kept = fit("fcn", square_demos, target=target, target_batch_norm="off", **FAST)
    assert all(torch.equal(plain.network.state_dict()[key], kept.network.state_dict()[key]) for key in running)


def test_a_diverging_run_is_an_error_not_a_saved_model(square_demos):
    with pytest.raises(ConfigError, match="diverged"):
        fit("fcn", square_demos, learning_rate=1e12, epochs=2, folds=2, image_size=64, width=8, progress=False)


def test_a_target_of_a_few_frames_trains_and_adapts_with_a_warning(square_demos):
    one_frame = square_demo(7, frames=1, success_from=1).without_labels()
    with pytest.warns(DataWarning, match="only 1 target frame given"):
        classifier = fit("fcn", square_demos, target=[one_frame], epochs=1, folds=2, image_size=64, width=8, progress=False)
    with pytest.warns(DataWarning, match="only 1 target frame given"):
        adapt_to_target(classifier, [one_frame])


def test_training_too_few_frames_to_validate_is_refused():
    with pytest.raises(DataError, match="2 training frames in 1 demos leave none to validate on"):
        fit("fcn", [square_demo(0, frames=2, success_from=1)], **FAST)


def test_adapting_to_a_new_scene_calibrates_int8_on_its_frames_too(square_demos):
    from tasksuccess.core.preprocessing import Preprocessing
    from tasksuccess.training.frames import QUANTISATION_FRAMES

    classifier = fit("fcn", square_demos[:3], image_size=64, width=4, epochs=1, folds=2, seed=0, progress=False)
    before = classifier.quantisation_frames.clone()
    new_scene = [square_demo(index, seed=7) for index in range(2)]
    adapted = adapt_to_target(classifier, new_scene)
    half = QUANTISATION_FRAMES // 2
    assert torch.equal(adapted.quantisation_frames[:half], before[:half]), "the training half stays"
    scene_frames = {bytes(image.numpy().tobytes())
                    for image in Preprocessing(64).resize(np.concatenate([demo.frames for demo in new_scene]))}
    assert {bytes(image.numpy().tobytes()) for image in adapted.quantisation_frames[half:]} <= scene_frames
    assert len(adapted.quantisation_frames) == QUANTISATION_FRAMES
    assert torch.equal(classifier.quantisation_frames, before), "the original is left as it was"


@pytest.mark.parametrize("threads, expected", [(1, 1), ("auto", 1)])
def test_fit_computes_on_its_threads_and_leaves_the_process_setting_alone(monkeypatch, square_demos, threads, expected):
    from tasksuccess.core import hardware

    monkeypatch.setattr(hardware, "free_cores", lambda: 1)
    seen, original = [], fit_module.train_one_epoch

    def counted(*args, **kwargs):
        seen.append(torch.get_num_threads())
        return original(*args, **kwargs)

    monkeypatch.setattr(fit_module, "train_one_epoch", counted)
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        classifier = fit("fcn", square_demos, epochs=1, image_size=64, width=4, progress=False, threads=threads)
        assert set(seen) == {expected} and torch.get_num_threads() == 2
        assert classifier.training["threads"] == expected and classifier.training.config["threads"] == threads
    finally:
        torch.set_num_threads(before)


@pytest.mark.parametrize("threads", [0, -1, 2.5, True, "two"])
def test_fit_refuses_threads_that_are_not_a_whole_number_of_cores(square_demos, threads):
    with pytest.raises(ConfigError, match="threads must be a whole number of cores"):
        fit("fcn", square_demos, epochs=1, progress=False, threads=threads)


def test_validating_every_other_epoch_chooses_among_the_validated_ones(monkeypatch, square_demos):
    validated, original = [], fit_module.validate

    def counted(run):
        validated.append(run)
        return original(run)

    monkeypatch.setattr(fit_module, "validate", counted)
    classifier = fit("fcn", square_demos, epochs=5, patience=10, validate_every=2, image_size=64, width=4,
                     progress=False)
    folds = len(classifier.training["validation"]["folds"])
    assert len(validated) == 3 * folds  # epochs 2, 4 and the last, 5
    assert classifier.training["best_epoch"] in (2, 4, 5)
    assert [("score" in record) for record in classifier.training["history"]] == [False, True, False, True, True]
