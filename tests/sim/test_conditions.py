"""Scene conditions: names give looks, looks vary only what a camera sees, physics is never touched."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from tasksuccess.core.errors import ConfigError
from tasksuccess.sim.conditions import PRESETS, Look, look_for, visible_spots
from tasksuccess.sim.tasks import TASKS, task_named

CAMERA = TASKS["drawer-open"].camera


def test_train_is_meta_worlds_own_look():
    assert look_for("train", "drawer-open", 5, CAMERA) == Look("train")


def test_unseen_changes_every_visual_factor_and_depends_on_task_and_seed():
    look = look_for("unseen", "drawer-open", 0, CAMERA)
    assert look.table_texture and look.floor_texture and look.wall_colour and look.background
    assert 30 <= look.lighting.yaw_degrees <= 330
    assert 1 <= len(look.distractors) <= 4
    shift = look.camera_shift
    assert 3 <= abs(shift.azimuth) <= 8 and 2 <= abs(shift.elevation) <= 5
    assert all(0.02 <= abs(value) <= 0.05 for value in shift.lookat[:2])
    assert look_for("unseen", "drawer-open", 0, CAMERA) == look
    assert look_for("unseen", "drawer-open", 1, CAMERA) != look
    assert look_for("unseen", "drawer-close", 0, CAMERA) != look


def test_random_seed_gives_the_same_look_whatever_the_generation_seed():
    first = look_for("random:12", "drawer-open", 0, CAMERA)
    assert first == look_for("random:12", "drawer-open", 99, CAMERA)
    assert first.condition == "random:12"
    assert first != look_for("random:13", "drawer-open", 0, CAMERA)


@pytest.mark.parametrize("name", ["random:x", "random:-1", "sunny", ""])
def test_unknown_conditions_are_refused_with_the_options(name):
    with pytest.raises(ConfigError, match="condition"):
        look_for(name, "drawer-open", 0, CAMERA)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_each_preset_changes_one_factor(name):
    look = look_for(name, "drawer-open", 0, CAMERA)
    train = Look("train")
    factors = {
        "textures": ("table_texture", "floor_texture"),
        "colours": ("wall_colour", "background"),
        "lighting": ("lighting",),
        "camera": ("camera_shift",),
        "distractors": ("distractors",),
    }
    changed = {factor for factor, fields in factors.items() if any(getattr(look, f) != getattr(train, f) for f in fields)}
    assert changed == {name}


def test_distractors_stand_where_every_task_camera_sees_them():
    for task in TASKS.values():
        for seed in range(5):
            look = look_for("unseen", task.name, seed, task.camera)
            camera = task.camera.moved(look.camera_shift)
            for distractor in look.distractors:
                x, y = camera.image_position(distractor.position)
                assert max(abs(x), abs(y)) < 1.0, f"{task.name}: a distractor is out of frame"
        assert visible_spots(task.camera), task.name


def test_task_names_accept_meta_worlds_spelling():
    assert task_named("drawer-open-v3") is TASKS["drawer-open"]
    with pytest.raises(ConfigError, match="drawer-open"):
        task_named("reach")


def test_dressing_a_scene_leaves_the_physics_model_untouched():
    pytest.importorskip("metaworld")
    from tasksuccess.sim.environment import make_environment, reset_to_placement
    from tasksuccess.sim.scene import LookScene

    environment = make_environment("drawer-open-v3")
    try:
        reset_to_placement(environment, 11)
        model = environment.model
        fields = ("geom_rgba", "mat_rgba", "light_dir", "light_diffuse", "body_pos", "body_mass", "geom_size",
                  "geom_contype", "geom_conaffinity", "tex_data", "opt.timestep")
        before = {name: np.copy(_field(model, name)) for name in fields}
        look = look_for("unseen", "drawer-open", 0, CAMERA)
        scene = LookScene(environment.model_name, model, look)
        assert all(np.array_equal(before[name], _field(model, name)) for name in fields)
        assert scene.model.nbody == model.nbody + len(look.distractors)
        environment.step(np.array([0.5, 0.2, -0.3, 1.0]))  # a step ends with the physics' own kinematics
        scene.follow(model, environment.data)
        assert scene.matches_physics(environment.data)
        distractor_geoms = scene.model.geom_contype[model.ngeom:]
        assert not distractor_geoms.any() and not scene.model.geom_conaffinity[model.ngeom:].any()
    finally:
        environment.close()


def test_looks_are_plain_values():
    look = look_for("unseen", "drawer-open", 0, CAMERA)
    assert replace(look) == look
    described = look.describe()
    assert described["table_texture"] == look.table_texture and len(described["distractors"]) == len(look.distractors)


def _field(model, dotted: str):
    value = model
    for part in dotted.split("."):
        value = getattr(value, part)
    return value


def test_every_texture_a_look_names_ships_with_meta_world():
    pytest.importorskip("metaworld")
    from tasksuccess.sim.conditions import DISTRACTOR_TEXTURES, UNSEEN_FLOOR_TEXTURES, UNSEEN_TABLE_TEXTURES
    from tasksuccess.sim.scene import texture_file

    for name in {*UNSEEN_TABLE_TEXTURES, *UNSEEN_FLOOR_TEXTURES, *DISTRACTOR_TEXTURES, "granite", "darkwood"}:
        assert texture_file(name).is_file()
