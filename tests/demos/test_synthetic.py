"""Synthetic demos stand in for real data in tests and quick trials, so their promises are checked here."""

import time

import numpy as np
import pytest

from tasksuccess.demos.conditions import PRESETS
from tasksuccess.demos.demo import Demo
from tasksuccess.demos.synthetic import (
    DISTRACTOR_REACH,
    PRESET_LOOKS,
    TRAIN_LOOK,
    UNSEEN_LOOK,
    object_inside_goal,
    place_distractors,
    plan_trajectory,
    synthesize,
)
from tasksuccess.core.errors import ConfigError

DEMO_COUNT = 6
SIZE = 64


@pytest.fixture(scope="module")
def train_demos():
    return synthesize(DEMO_COUNT, "train", seed=3, size=SIZE)


@pytest.fixture(scope="module")
def unseen_demos():
    return synthesize(DEMO_COUNT, "unseen", seed=3, size=SIZE)


def test_demos_have_the_documented_shapes_types_and_names(train_demos):
    """Training code relies on these fields without checking them again."""
    assert len(train_demos) == DEMO_COUNT
    for index, demo in enumerate(train_demos):
        assert isinstance(demo, Demo)
        assert demo.frames.dtype == np.uint8
        assert demo.frames.shape[1:] == (SIZE, SIZE, 3)
        assert 40 <= len(demo) <= 80
        assert demo.success.dtype == bool and demo.success.shape == (len(demo),)
        assert demo.name == f"demo_{index:03d}"
        assert (demo.source, demo.task, demo.condition, demo.fps) == ("synthetic", "push-block", "train", 10.0)
        assert demo.metadata == {"seed": 3, "demo_index": index, "first_success": demo.success_index}


def test_frame_counts_follow_the_requested_range():
    demos = synthesize(4, seed=1, size=32, min_frames=25, max_frames=30)
    assert all(25 <= len(demo) <= 30 for demo in demos)


def test_success_frames_are_a_kitchen_like_share_of_each_demo(train_demos):
    """The paper's Kitchen demos are mostly failure frames; the synthetic ones should be too."""
    for demo in train_demos:
        assert 0.10 <= demo.success.mean() <= 0.35, demo


def test_labels_stay_success_once_the_goal_is_reached(train_demos):
    for demo in train_demos:
        first = demo.success_index
        assert first is not None and first > 0
        assert demo.success[first:].all() and not demo.success[:first].any()


def test_first_success_is_the_first_frame_with_the_block_inside_the_goal(train_demos):
    """Labels must follow what happens in the scene, not a clock."""
    for index, demo in enumerate(train_demos):
        trajectory = plan_trajectory(3, index, SIZE, 40, 80)
        inside = object_inside_goal(
            trajectory.object_centres, trajectory.goal_centre, trajectory.goal_half_size, trajectory.object_half_size
        )
        assert np.array_equal(inside, demo.success)
        assert demo.metadata["first_success"] == int(np.argmax(inside))


def test_the_camera_shows_the_block_outside_the_goal_at_the_start_and_inside_at_the_end(train_demos):
    """The success cue must be visible in the frames, or no classifier could learn it."""
    for index, demo in enumerate(train_demos):
        trajectory = plan_trajectory(3, index, SIZE, 40, 80)
        low = np.floor(trajectory.goal_centre - trajectory.goal_half_size)
        high = np.ceil(trajectory.goal_centre + trajectory.goal_half_size)
        for frame_index, expect_inside in ((0, False), (len(demo) - 1, True)):
            frame = demo.frames[frame_index].astype(int)
            red_block = (frame[..., 0] > 150) & (frame[..., 1] < 90) & (frame[..., 2] < 90)
            rows, columns = np.nonzero(red_block)
            assert len(rows) > 10
            inside = (
                columns.min() >= low[0] and columns.max() < high[0] and rows.min() >= low[1] and rows.max() < high[1]
            )
            assert inside == expect_inside, (demo.name, frame_index)


def test_the_same_seed_gives_identical_demos(train_demos):
    again = synthesize(DEMO_COUNT, "train", seed=3, size=SIZE)
    for first, second in zip(train_demos, again):
        assert np.array_equal(first.frames, second.frames)
        assert np.array_equal(first.success, second.success)


def test_different_seeds_give_different_trajectories(train_demos):
    other = synthesize(DEMO_COUNT, "train", seed=4, size=SIZE)
    assert [len(demo) for demo in other] != [len(demo) for demo in train_demos]
    first, second = plan_trajectory(3, 0, SIZE, 40, 80), plan_trajectory(4, 0, SIZE, 40, 80)
    assert not np.allclose(first.goal_centre, second.goal_centre)


def test_frames_are_not_identical_copies_while_nothing_moves():
    """Sensor noise keeps a still scene from giving byte-identical frames."""
    demo = synthesize(1, size=32)[0]
    assert not np.array_equal(demo.frames[-1], demo.frames[-2])


def test_unseen_keeps_motion_and_labels_but_changes_the_look(train_demos, unseen_demos):
    """Domain adaptation needs the same task in a scene that is really different."""
    for train, unseen in zip(train_demos, unseen_demos):
        assert len(train) == len(unseen)
        assert np.array_equal(train.success, unseen.success)
        assert train.metadata == unseen.metadata
        assert unseen.condition == "unseen"
        difference = np.abs(train.frames.astype(np.int16) - unseen.frames.astype(np.int16)).mean()
        assert difference > 30, f"{train.name}: mean absolute difference {difference:.1f} of 255"


def test_random_looks_differ_from_each_other_and_from_train(train_demos):
    seven, eight = synthesize(1, "random:7", seed=3, size=SIZE)[0], synthesize(1, "random:8", seed=3, size=SIZE)[0]
    assert np.array_equal(seven.success, eight.success)
    assert np.abs(seven.frames.astype(np.int16) - eight.frames.astype(np.int16)).mean() > 10
    assert np.abs(seven.frames.astype(np.int16) - train_demos[0].frames.astype(np.int16)).mean() > 30
    assert seven.condition == "random:7"


def test_a_bare_seed_is_the_same_random_look_as_its_prefixed_form():
    bare, prefixed = synthesize(1, "7", size=32)[0], synthesize(1, "random:7", size=32)[0]
    assert np.array_equal(bare.frames, prefixed.frames)
    assert bare.condition == "7"


PRESET_FACTORS = {  # the look's fields each preset may change
    "textures": {"texture_colour", "texture", "texture_scale", "texture_angle"},
    "colours": {"table_colour", "texture_colour"},
    "lighting": {"brightness", "colour_cast", "gradient_strength", "gradient_angle"},
    "camera": {"camera_shift", "camera_distance"},
    "distractors": {"distractors"},
}


def test_there_is_a_synthetic_look_for_every_preset_and_each_changes_one_factor():
    assert tuple(PRESET_LOOKS) == PRESETS == tuple(PRESET_FACTORS)
    for name, look in PRESET_LOOKS.items():
        changed = {field for field, value in vars(look).items() if value != getattr(TRAIN_LOOK, field)}
        assert changed and changed <= PRESET_FACTORS[name], name


@pytest.mark.parametrize("condition", PRESETS)
def test_a_preset_keeps_motion_and_labels_but_changes_the_look(train_demos, condition):
    preset = synthesize(2, condition, seed=3, size=SIZE)
    for train, changed in zip(train_demos, preset):
        assert np.array_equal(train.success, changed.success) and train.metadata == changed.metadata
        difference = np.abs(train.frames.astype(np.int16) - changed.frames.astype(np.int16)).mean()
        assert difference > 1, f"{condition}: mean absolute difference {difference:.1f} of 255"


def test_distractors_never_enter_the_goal():
    """A distractor in the goal would make the label disagree with what the camera shows."""
    for index in range(20):
        trajectory = plan_trajectory(0, index, SIZE, 40, 80)
        placed = place_distractors(UNSEEN_LOOK.distractors, trajectory, np.random.default_rng(index))
        assert len(placed) == len(UNSEEN_LOOK.distractors)
        for style, centres in placed:
            outside = np.maximum(np.abs(centres - trajectory.goal_centre) - trajectory.goal_half_size, 0)
            assert (np.hypot(outside[:, 0], outside[:, 1]) > DISTRACTOR_REACH * style.radius * SIZE).all()


@pytest.mark.parametrize("condition", ["sunny", "random:", "random:abc", "-3", "random:-1", ""])
def test_an_unknown_condition_is_refused_with_the_forms_to_use(condition):
    with pytest.raises(ConfigError, match="train.*unseen.*random"):
        synthesize(1, condition)


@pytest.mark.parametrize("num_demos", [0, -1])
def test_fewer_than_one_demo_is_refused(num_demos):
    with pytest.raises(ConfigError, match="num_demos"):
        synthesize(num_demos)


def test_ten_demos_render_in_well_under_two_seconds():
    """Tests and quick trials make demos on the fly; slow synthesis would dominate them."""
    started = time.perf_counter()
    synthesize(10, "unseen", min_frames=60, max_frames=60)
    assert time.perf_counter() - started < 2.0
