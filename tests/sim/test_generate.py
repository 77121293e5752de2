"""The simulator's demos: labels are the simulator's, looks never touch physics, seeds reproduce.

Small sizes (64x64) and a fast task keep the whole file to a few seconds.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from tasksuccess.demos import read_demo, write_demos
from tasksuccess.core.errors import ConfigError
from tasksuccess.sim import generate, list_conditions, list_tasks  # sets MUJOCO_GL before mujoco loads

pytest.importorskip("metaworld")

TASK = "plate-slide"  # succeeds within about 100 steps, so demos are short
SIZE = 64


@pytest.fixture(scope="module")
def train_demos():
    return generate(TASK, 2, condition="train", seed=3, size=SIZE, failures=1, progress=False)


@pytest.fixture(scope="module")
def unseen_demos():
    return generate(TASK, 2, condition="unseen", seed=3, size=SIZE, failures=1, progress=False)


def replay_labels(demo) -> tuple[list[bool], int | None]:
    """Re-run the physics from the demo's own metadata and read info['success'] at each frame's step."""
    from metaworld.policies import ENV_POLICY_MAP

    from tasksuccess.sim.environment import make_environment, reset_to_placement

    environment = make_environment(demo.metadata["env_name"])
    expert = ENV_POLICY_MAP[demo.metadata["env_name"]]()
    observation = reset_to_placement(environment, demo.metadata["placement_seed"])
    stride, speed = demo.metadata["stride"], demo.metadata["action_scale"]
    stopped_at = demo.metadata.get("expert_stopped_at_step")
    labels, first_success_step, grip = [], None, -1.0
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the experts warn about their own gains every step
            for step in range(1, len(demo) * stride + 1):
                if stopped_at is not None and step > stopped_at:
                    action = np.array([0.0, 0.0, 0.0, grip])
                else:
                    action = np.asarray(expert.get_action(observation), dtype=np.float64)
                    action[:3] = np.clip(action[:3], -1, 1) * speed
                    grip = action[3]
                observation, _, _, _, info = environment.step(action)
                if info["success"] and first_success_step is None:
                    first_success_step = step
                if step % stride == 0:
                    labels.append(bool(info["success"]))
    finally:
        environment.close()
    return labels, first_success_step


def test_labels_are_the_simulators_success_flag_at_each_frame(train_demos):
    demo = train_demos[0]
    labels, first_success_step = replay_labels(demo)
    assert demo.success.tolist() == labels
    assert demo.metadata["expert_first_success_step"] == first_success_step
    assert demo.success[-1] and not demo.success[0]


def test_failure_demo_keeps_the_simulators_labels(train_demos):
    failure = train_demos[-1]
    assert failure.name == "failure_000" and failure.metadata["failure"] is True
    assert failure.metadata["expert_stopped_at_step"] < failure.metadata["expert_first_success_step"]
    labels, _ = replay_labels(failure)
    assert failure.success.tolist() == labels


def test_demo_ends_after_success_with_15_to_30_percent_success_frames(train_demos):
    for demo in train_demos[:2]:
        assert demo.name.startswith("demo_") and demo.metadata["failure"] is False
        share = demo.success.mean()
        assert 0.12 <= share <= 0.34, f"{demo.name}: {share:.2f} of frames are successes"
        assert demo.success[demo.success_index:].all()


def test_success_frames_sets_how_long_a_demo_runs_after_success():
    demo = generate(TASK, 1, seed=3, size=SIZE, success_frames=4, progress=False)[0]
    assert len(demo) - demo.success_index == 4


def test_first_success_is_where_demo_json_says(train_demos, tmp_path):
    write_demos(train_demos, tmp_path)
    for demo in train_demos[:2]:
        metadata = json.loads((tmp_path / demo.name / "demo.json").read_text())
        assert metadata["task"] == TASK and metadata["condition"] == "train"
        assert metadata["seed"] == 3 and metadata["fps"] == 10.0
        assert metadata["first_success"] == demo.success_index == metadata["success_index"]
        success_files = sorted((tmp_path / demo.name / "Success").iterdir())
        assert int(success_files[0].stem.removeprefix("Im")) == metadata["first_success"]
    for demo in train_demos:
        read_back = read_demo(tmp_path / demo.name)
        assert read_back.success_index == demo.success_index
        assert np.array_equal(read_back.frames, demo.frames)


def test_unseen_frames_differ_clearly_from_train_frames(train_demos, unseen_demos):
    for train, unseen in zip(train_demos, unseen_demos):
        difference = np.abs(train.frames.astype(np.int16) - unseen.frames.astype(np.int16)).mean()
        assert difference > 30, f"{train.name}: mean absolute difference {difference:.1f}/255"


def test_conditions_never_change_physics_or_labels(train_demos, unseen_demos):
    preset = generate(TASK, 1, condition="lighting", seed=3, size=SIZE, progress=False)[0]
    for train, unseen in zip(train_demos, unseen_demos):
        assert unseen.metadata["expert_first_success_step"] == train.metadata["expert_first_success_step"]
        assert np.array_equal(unseen.success, train.success)
        assert unseen.condition == "unseen"
    assert preset.metadata["expert_first_success_step"] == train_demos[0].metadata["expert_first_success_step"]


def test_same_seed_gives_identical_frames(train_demos):
    again = generate(TASK, 1, condition="train", seed=3, size=SIZE, progress=False)[0]
    assert np.array_equal(again.frames, train_demos[0].frames)
    assert np.array_equal(again.success, train_demos[0].success)
    other_seed = generate(TASK, 1, condition="train", seed=4, size=SIZE, progress=False)[0]
    assert other_seed.metadata["placement_seed"] != train_demos[0].metadata["placement_seed"]


def test_fps_sets_the_frame_stride():
    demo = generate(TASK, 1, seed=3, size=SIZE, fps=20, progress=False)[0]
    assert demo.fps == 20 and demo.metadata["stride"] == 4


def test_progress_prints_the_frame_rate(capsys):
    generate(TASK, 1, seed=3, size=SIZE, progress=True)
    assert "frames/s" in capsys.readouterr().err


def test_unknown_task_or_condition_lists_the_options():
    with pytest.raises(ConfigError, match="drawer-open"):
        generate("make-coffee", 1)
    with pytest.raises(ConfigError, match="unseen"):
        generate(TASK, 1, condition="sunny")
    with pytest.raises(ConfigError):
        generate(TASK, 0)


def test_lists_of_tasks_and_conditions():
    assert len(list_tasks()) >= 10 and TASK in list_tasks()
    conditions = list_conditions()
    assert {"train", "unseen", "random:SEED"} <= set(conditions)
    assert all(isinstance(text, str) and text for text in conditions.values())
