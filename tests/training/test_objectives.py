"""Objectives are registered like models, and a model that names an unknown one fails when it registers; their optimiser."""

import pytest
import torch

from tasksuccess.core.errors import ConfigError
from tasksuccess.models import model_names, model_spec
from tasksuccess.models.registry import ModelConfig, register_model
from tasksuccess.training.objectives import objective_names, register_objective


def test_every_registered_model_names_a_registered_objective():
    assert {model_spec(name).objective for name in model_names()} <= set(objective_names())


def test_a_model_that_names_an_unknown_objective_fails_when_it_registers():
    with pytest.raises(ConfigError, match="'typo-model' names objective 'supervized', which is not registered"):
        register_model("typo-model", config=ModelConfig, objective="supervized")(lambda config: None)
    assert "typo-model" not in model_names()


def test_an_objective_registered_twice_is_refused():
    with pytest.raises(ConfigError, match="registered twice"):
        register_objective("supervised")(type("Again", (), {}))


def test_the_optimizer_is_pytorchs_fused_adam_with_the_for_loop_steps_update():
    from tasksuccess.training.config import TrainConfig
    from tasksuccess.training.objectives import make_optimizer

    torch.manual_seed(0)
    weights = [torch.randn(5, 3, requires_grad=True), torch.randn(3, requires_grad=True)]
    copies = [weight.detach().clone().requires_grad_(True) for weight in weights]
    fused = make_optimizer([{"params": iter(weights), "lr": 0.01}], TrainConfig(learning_rate=0.01))
    assert fused.defaults["fused"] and len(fused.param_groups[0]["params"]) == 2
    loop = torch.optim.Adam(copies, lr=0.01, foreach=False)
    for _ in range(3):
        for optimizer, tensors in ((fused, weights), (loop, copies)):
            optimizer.zero_grad()
            (tensors[0].sum(0) * tensors[1]).pow(2).sum().backward()
            optimizer.step()
    for weight, copy in zip(weights, copies):
        assert torch.allclose(weight, copy, atol=1e-6)
