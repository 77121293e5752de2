"""Condition names: one parser, so the simulator and the synthetic demos accept and refuse the same names."""

import numpy as np
import pytest

from tasksuccess.core.errors import ConfigError
from tasksuccess.demos.conditions import CONDITIONS, PRESETS, ParsedCondition, parse_condition
from tasksuccess.demos.synthetic import synthetic_look_for
from tasksuccess.sim.conditions import list_conditions, look_for
from tasksuccess.sim.tasks import TASKS

ACCEPTED = ["train", "unseen", *PRESETS, "random:7", "random:0", "7", 7, np.int64(3), " Unseen ", "LIGHTING", "random:+2"]
REFUSED = ["sunny", "", "random:", "random:abc", "random:-1", "-3", "random:1.5", "train unseen", True, None, 1.5]


def test_every_documented_form_is_read():
    assert CONDITIONS == ("train", "unseen", "textures", "colours", "lighting", "camera", "distractors", "random:SEED")
    assert parse_condition("train") == ParsedCondition("train", None)
    assert parse_condition(" Camera ") == ParsedCondition("camera", None)
    assert parse_condition("random:7") == parse_condition("7") == parse_condition(7) == ParsedCondition("random", 7)
    assert parse_condition("7").name == "random:7" and parse_condition("unseen").name == "unseen"


def test_the_simulator_lists_every_condition():
    assert tuple(list_conditions()) == CONDITIONS


@pytest.mark.parametrize("condition", ACCEPTED)
def test_both_demo_makers_accept_a_condition_name(condition):
    synthetic_look_for(condition)
    look_for(condition, "drawer-open", 0, TASKS["drawer-open"].camera)


@pytest.mark.parametrize("condition", REFUSED)
def test_both_demo_makers_refuse_a_bad_name_with_the_same_message(condition):
    with pytest.raises(ConfigError) as synthetic:
        synthetic_look_for(condition)
    with pytest.raises(ConfigError) as simulator:
        look_for(condition, "drawer-open", 0, TASKS["drawer-open"].camera)
    assert str(synthetic.value) == str(simulator.value)


def test_a_bad_name_is_told_the_names_to_use():
    with pytest.raises(ConfigError, match="unknown condition 'sunny'; use train, unseen, a preset "
                                          r"\(textures, colours, lighting, camera, distractors\) or random:SEED"):
        parse_condition("sunny")
