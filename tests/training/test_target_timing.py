import contextlib

import pytest
import torch
from helpers.demos import square_demo

from tasksuccess.core.errors import ConfigError
from tasksuccess.models import build_network, model_spec
from tasksuccess.training import TrainConfig, fit
from tasksuccess.training.objectives import SupervisedObjective, domain_ramp
from tasksuccess.training.samplers import Batch, TargetBatch

FAST = dict(epochs=1, image_size=64, folds=2, precision="fp32", progress=False)


def objective(target_timing: bool) -> SupervisedObjective:
    torch.manual_seed(0)
    network = build_network("t-fcn", 64)
    options = model_spec("t-fcn").make_config(image_size=64, target_timing=target_timing)
    return SupervisedObjective(network, TrainConfig(), options, None, contextlib.nullcontext)


def batches(target_progress: torch.Tensor):
    generator = torch.Generator().manual_seed(0)
    source = Batch(torch.rand(4, 3, 64, 64, generator=generator), torch.tensor([0, 1, 0, 1]), torch.linspace(0, 1, 4))
    return source, TargetBatch(torch.rand(4, 3, 64, 64, generator=generator), target_progress)


def test_target_frames_reach_the_timing_loss_through_their_timing_alone():
    plain = objective(target_timing=False)
    assert not plain.reads_target
    assert "target_timing_loss" not in plain.train_step(*batches(torch.linspace(0, 1, 4)))

    first, second = objective(target_timing=True), objective(target_timing=True)
    assert first.reads_target
    logs = first.train_step(*batches(torch.linspace(0, 1, 4)))
    other = second.train_step(*batches(torch.linspace(1, 0, 4)))  # the same frames at other times in their episode
    assert logs["class_loss"] == other["class_loss"] and logs["target_timing_loss"] != other["target_timing_loss"]
    weights, other_weights = first.network.state_dict(), second.network.state_dict()
    assert not all(torch.equal(weights[key], other_weights[key]) for key in weights)


def test_target_timing_changes_training_and_is_recorded(square_demos):
    target = [square_demo(index, seed=7).without_labels() for index in range(2)]
    plain = fit("t-fcn", square_demos, target=target, **FAST)
    timed = fit("t-fcn", square_demos, target=target, target_timing=True, **FAST)
    assert "target_timing_loss" in timed.training["history"][0] and "target_timing_loss" not in plain.training["history"][0]
    assert timed.model_config.target_timing and not plain.model_config.target_timing
    weights, timed_weights = plain.network.state_dict(), timed.network.state_dict()
    assert not all(torch.equal(weights[key], timed_weights[key]) for key in weights)


def test_target_timing_without_target_demos_is_refused(square_demos):
    for option in ({"target_timing": True}, {"target_consistency": 1.0}, {"target_pseudo_labels": 1.0}):
        with pytest.raises(ConfigError, match="target_pseudo_labels trains on target frames: pass unlabelled target demos"):
            fit("t-fcn", square_demos, **option, **FAST)


def test_target_consistency_asks_two_augmentations_of_a_target_frame_to_agree():
    torch.manual_seed(0)
    options = model_spec("t-fcn").make_config(image_size=64, target_consistency=10.0)
    consistent = SupervisedObjective(build_network("t-fcn", 64), TrainConfig(), options, None, contextlib.nullcontext)
    assert consistent.reads_target
    source, target = batches(torch.linspace(0, 1, 4))
    same = TargetBatch(target.images, target.timing, target.images.clone())
    consistent.network.eval()  # no BatchNorm batch statistics: the two passes see the same network
    assert consistent.target_loss(consistent.network(same.images), same, logs := {}) == 0 and logs
    shifted = TargetBatch(target.images, target.timing, target.images.flip(-1))
    assert consistent.target_loss(consistent.network(shifted.images), shifted, {}) > 0


def test_target_consistency_trains_on_a_second_augmentation_and_is_recorded(square_demos):
    target = [square_demo(index, seed=7).without_labels() for index in range(2)]
    trained = fit("t-fcn", square_demos, target=target, target_consistency=10.0, augment="on", **FAST)
    assert trained.training["history"][0]["target_consistency_loss"] > 0


def test_pseudo_labels_are_the_networks_confident_classes_on_the_ramp():
    torch.manual_seed(0)
    options = model_spec("t-fcn").make_config(image_size=64, target_pseudo_labels=2.0)
    pseudo = SupervisedObjective(build_network("t-fcn", 64), TrainConfig(), options, None, contextlib.nullcontext)
    assert pseudo.reads_target
    _, target = batches(torch.linspace(0, 1, 4))
    logits = torch.tensor([[4.0, -4.0], [0.2, 0.0], [-3.0, 3.0], [0.0, 0.1]])  # confident: the first and the third
    loss = pseudo.target_loss({"logits": logits}, target, logs := {}, training_fraction=1.0)
    expected = torch.nn.functional.cross_entropy(logits[[0, 2]], torch.tensor([0, 1]))
    assert loss == pytest.approx(2.0 * domain_ramp(1.0) * expected.item())
    assert logs["target_confident"] == 0.5 and logs["target_pseudo_label_loss"] == pytest.approx(expected.item())
    assert pseudo.target_loss({"logits": logits}, target, {}, training_fraction=0.0) == 0  # labels from an untrained network weigh 0
    unsure = pseudo.target_loss({"logits": torch.zeros(4, 2, requires_grad=True)}, target, logs := {}, training_fraction=1.0)
    assert unsure == 0 and logs["target_confident"] == 0


def test_pseudo_labels_train_and_are_recorded(square_demos):
    target = [square_demo(index, seed=7).without_labels() for index in range(2)]
    trained = fit("t-fcn", square_demos, target=target, target_pseudo_labels=1.0, **FAST)
    assert "target_confident" in trained.training["history"][0] and trained.model_config.target_pseudo_labels == 1.0
