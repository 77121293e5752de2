"""Objectives are registered like models, and a model that names an unknown one fails when it registers."""

import pytest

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
