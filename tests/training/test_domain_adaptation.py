import contextlib
import copy
import math

import numpy as np
import pytest
import torch
from helpers.demos import square_demo

from tasksuccess.core.errors import ConfigError
from tasksuccess.models import build_network, model_spec
from tasksuccess.training import TrainConfig, fit
from tasksuccess.training.objectives import AddaObjective, CanonicalAddaObjective, DannObjective
from tasksuccess.training.samplers import Batch, TargetBatch

FAST = dict(epochs=2, image_size=64, width=8, progress=False)  # no test here depends on the width; 8 trains 10x faster than 64
QUICK_ADAPTATION = {"adda-canonical": {"adaptation_epochs": 1}}  # an option of that model alone


def target_demos(flip: bool = False):
    demos = [square_demo(index, seed=7) for index in range(2)]
    if flip:
        for demo in demos:
            demo.success = ~demo.success
    return demos


@pytest.mark.slow
@pytest.mark.parametrize("model, model_options", [("dann", {}), ("adda", {}), ("adda-canonical", {}), ("t-fcn-adda", {}),
                                                   ("t-fcn", {"target_timing": True}),
                                                   ("t-fcn", {"target_consistency": 10.0}),
                                                   ("t-fcn", {"target_pseudo_labels": 1.0})])
def test_target_labels_cannot_change_the_trained_weights_or_threshold(square_demos, model, model_options):
    options = {**FAST, "folds": 2, "precision": "fp32", **QUICK_ADAPTATION.get(model, {}), **model_options}
    first = fit(model, square_demos, target=target_demos(), **options)
    flipped = fit(model, square_demos, target=target_demos(flip=True), **options)
    for network, flipped_network in zip(first.networks, flipped.networks, strict=True):
        weights, flipped_weights = network.state_dict(), flipped_network.state_dict()
        assert all(torch.equal(weights[key], flipped_weights[key]) for key in weights)
    assert first.thresholds == flipped.thresholds and first.calibration == flipped.calibration


def test_domain_adaptation_without_target_data_is_refused(square_demos):
    with pytest.raises(ConfigError, match="pass unlabelled target demos"):
        fit("t-fcn-adda", square_demos, **FAST)


def options(model: str, **values):
    return model_spec(model).make_config(image_size=64, **values)


def test_dann_follows_ganins_schedule_unless_lambda_is_fixed():
    network = build_network("dann", 64)
    scheduled = DannObjective(network, TrainConfig(), options("dann"), None, contextlib.nullcontext)
    assert scheduled.reversal_strength(0.0) == 0.0
    assert scheduled.reversal_strength(1.0) == pytest.approx(2 / (1 + math.exp(-10)) - 1)
    fixed = DannObjective(network, TrainConfig(), options("dann", domain_lambda=0.7, domain_schedule="constant"), None,
                          contextlib.nullcontext)
    assert fixed.reversal_strength(0.3) == 0.7


def source_and_target_batch(size: int = 64):
    generator = torch.Generator().manual_seed(0)
    batch = Batch(torch.rand(6, 3, size, size, generator=generator), torch.tensor([0, 1] * 3), torch.linspace(0, 1, 6))
    return batch, TargetBatch(torch.rand(6, 3, size, size, generator=generator), torch.linspace(0, 1, 6))


def test_adda_holds_the_domain_head_fixed_while_the_classifier_learns():
    network = build_network("t-fcn-adda", 64)
    objective = AddaObjective(network, TrainConfig(), options("adda"), None, contextlib.nullcontext)
    head_parameters = {id(parameter) for parameter in network.domain_head.parameters()}
    assert head_parameters.isdisjoint(id(p) for group in objective.optimizer.param_groups for p in group["params"])

    objective.domain_optimizer.step = lambda *args, **kwargs: None  # leave only step (1) able to move things
    head_before = copy.deepcopy(network.domain_head.state_dict())
    trunk_before = network.encoder[0][0].weight.detach().clone()
    logs = objective.train_step(*source_and_target_batch())
    head_after = network.domain_head.state_dict()
    for key in head_before:
        if key.endswith(("weight", "bias")):
            assert torch.equal(head_before[key], head_after[key]), key
        if key.endswith("num_batches_tracked"):  # BatchNorm statistics moved in step (2) only
            assert head_after[key].item() == head_before[key].item() + 1, key
    assert not torch.equal(trunk_before, network.encoder[0][0].weight)
    assert {"class_loss", "timing_loss", "fooling_loss", "domain_loss", "domain_accuracy"} <= set(logs)


def test_adda_trains_the_domain_head_in_its_second_update():
    network = build_network("adda", 64)
    objective = AddaObjective(network, TrainConfig(), options("adda"), None, contextlib.nullcontext)
    before = network.domain_head[1].weight.detach().clone()
    objective.train_step(*source_and_target_batch())
    assert not torch.equal(before, network.domain_head[1].weight)


def test_canonical_adda_adapts_only_the_target_encoder():
    network = build_network("adda-canonical", 64)
    objective = CanonicalAddaObjective(network, TrainConfig(), options("adda"), None, contextlib.nullcontext)
    objective.train_step(*source_and_target_batch())  # a source-stage step
    objective.begin_stage(objective.stages[1])
    head_before = copy.deepcopy(network.classifier.head.state_dict())
    source_before = copy.deepcopy(network.source_encoder.state_dict())
    objective.train_step(*source_and_target_batch())
    assert all(torch.equal(head_before[key], value) for key, value in network.classifier.head.state_dict().items())
    assert all(torch.equal(source_before[key], value) for key, value in network.source_encoder.state_dict().items())
    assert not torch.equal(source_before["0.0.weight"], network.encoder.state_dict()["0.0.weight"])


def test_a_labelled_target_validation_set_replaces_source_validation_only_when_passed(square_demos):
    plain = fit("adda", square_demos, target=target_demos(), **FAST).training
    assert plain["validation"]["mode"] == "out-of-fold over demos"
    chosen = fit("adda", square_demos, target=target_demos(), target_validation=target_demos(), **FAST).training
    assert chosen["validation"]["mode"] == "labelled target-validation demos"
    assert chosen["validation"]["folds"][0]["train_frames"] == sum(len(demo) for demo in square_demos)


def test_domain_accuracy_is_logged_per_epoch(square_demos):
    history = fit("t-fcn-adda", square_demos, target=target_demos(), **FAST).training["history"]
    assert all(0.0 <= record["domain_accuracy"] <= 1.0 for record in history)


def test_source_validation_frames_are_normalised_with_source_statistics(square_demos, monkeypatch):
    """Training normalises each domain apart, so validation must not use running averages of both."""
    import tasksuccess.training.loop as loop
    from tasksuccess.training.batch_norm import recalibrate_batch_norm

    checked = []
    original = loop.validate

    def checking_validate(run):
        frames, device = run.validation_sampler.frames, run.validation_sampler.device
        source_only = copy.deepcopy(run.evaluated)
        training_indices = np.setdiff1d(np.arange(len(frames)), run.split.validation_indices)
        recalibrate_batch_norm(source_only, frames.images, training_indices, device, run.objective.autocast)
        for used, expected in zip(run.evaluated.modules(), source_only.modules()):
            if isinstance(used, torch.nn.BatchNorm2d):
                checked.append(torch.allclose(used.running_mean, expected.running_mean, atol=1e-5))
        return original(run)

    monkeypatch.setattr(loop, "validate", checking_validate)
    fit("adda", square_demos, target=target_demos(), **FAST)
    assert checked and all(checked)
