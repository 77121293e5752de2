"""The classifier as a reward in a real gymnasium loop: a Meta-World task, its scripted expert and random actions."""

import math

import gymnasium
import numpy as np
import pytest

pytest.importorskip("metaworld")

from helpers.classifiers import untrained_classifier  # noqa: E402

from tasksuccess.core.errors import ConfigError, DataError  # noqa: E402
from tasksuccess.reward import RewardFunction, SuccessReward, reward_names  # noqa: E402
from tasksuccess.reward.function import reward_description  # noqa: E402
from tasksuccess.sim import generate, make_env  # noqa: E402
from tasksuccess.training import fit  # noqa: E402

TASK, SIZE = "drawer-open", 64


@pytest.fixture(scope="module")
def classifier():
    demos = generate(TASK, 6, size=SIZE, seed=0, failures=2, progress=False)
    return fit("fcn", demos, image_size=SIZE, width=8, epochs=12, seed=0, progress=False)


@pytest.fixture
def env():
    environment = make_env(TASK, size=SIZE)
    yield environment
    environment.close()


def test_the_environment_observes_our_camera_and_the_state(env):
    observation, info = env.reset(seed=3)
    assert observation["image"].shape == (SIZE, SIZE, 3) and observation["image"].dtype == np.uint8
    assert env.observation_space.contains(observation) and "placement_seed" in info
    again, _ = env.reset(seed=3)
    np.testing.assert_array_equal(again["image"], observation["image"])  # the seed places the objects
    np.testing.assert_array_equal(env.render(), again["image"])


def test_the_expert_is_rewarded_and_stopped_once_it_succeeds(env, classifier):
    wrapped = SuccessReward(env, classifier)
    observation, info = wrapped.reset(seed=11)
    assert info["success"] is False and 0.0 <= info["success_probability"] <= 1.0
    rewards, true_success = [], []
    for _ in range(env.max_episode_steps):
        observation, reward, terminated, truncated, info = wrapped.step(env.expert_action(observation))
        rewards.append(reward)
        true_success.append(info["env_success"])
        if terminated or truncated:
            break
    assert terminated and info["success"] and rewards[-1] == 1.0 and set(rewards[:-1]) <= {0.0}
    assert info["env_success"], "the classifier ended the episode before the simulator saw success"
    assert "env_reward" in info and info["success_probability"] >= wrapped.reward_function.threshold


def test_random_actions_earn_nothing_and_run_on(env, classifier):
    wrapped = SuccessReward(env, classifier, reward="probability")
    wrapped.reset(seed=5)
    rng = np.random.default_rng(0)
    for _ in range(20):
        _, reward, terminated, truncated, info = wrapped.step(rng.uniform(-1, 1, 4))
        assert not terminated and not info["env_success"] and not info["success"]
        assert reward == pytest.approx(info["success_probability"]) and reward < wrapped.reward_function.threshold


def test_reset_clears_the_episode_history(env, classifier):
    classifier.decoder = "filter"  # the filter's belief carries history from frame to frame
    function = RewardFunction(classifier, reward="log-probability")
    observation, _ = env.reset(seed=2)
    first = function(observation["image"])
    for _ in range(5):
        observation, *_ = env.step(env.expert_action(observation))
        function(observation["image"])
    function.reset()
    assert function.probability is None and function.stream.frames_seen == 0
    observation, _ = env.reset(seed=2)
    assert function(observation["image"]) == pytest.approx(first)
    assert first == pytest.approx(math.log(function.probability))
    classifier.decoder = "frame"


def test_frames_come_from_the_key_or_camera_asked_for(classifier):
    frame = np.zeros((SIZE, SIZE, 3), dtype=np.uint8)

    class Cameras(gymnasium.Env):  # the smallest environment whose observation is a dict of cameras
        def reset(self, **kwargs):
            return {"pixels": {"top": frame, "wrist": frame}}, {}

        def step(self, action):
            return {"pixels": {"top": frame, "wrist": frame}}, 0.0, False, False, {}

        def render(self):
            return None

    wrapped = SuccessReward(Cameras(), classifier, observation_key="pixels", camera="top")
    _, info = wrapped.reset()
    assert info["success_probability"] == pytest.approx(classifier.predict_proba(frame[None])[0], abs=1e-5)
    with pytest.raises(DataError, match="several cameras"):
        SuccessReward(Cameras(), classifier, observation_key="pixels").reset()
    with pytest.raises(DataError, match="no key 'image'"):
        SuccessReward(Cameras(), classifier, observation_key="image").reset()
    with pytest.raises(DataError, match="no camera 'no-such-camera' in the observation"):
        SuccessReward(Cameras(), classifier, observation_key="pixels", camera="no-such-camera").reset()
    with pytest.raises(ConfigError, match="unknown reward"):
        RewardFunction(classifier, reward="dense")


def test_a_camera_the_observation_lacks_is_refused(env, classifier):
    with pytest.raises(DataError, match="camera='no-such-camera' was given, but the observation holds one image"):
        SuccessReward(env, classifier, camera="no-such-camera").reset(seed=0)


def test_the_reward_and_the_stream_take_one_frame_not_a_batch(classifier):
    batch = np.zeros((5, SIZE, SIZE, 3), dtype=np.uint8)
    with pytest.raises(DataError, match="takes one frame .* got a batch of 5"):
        RewardFunction(classifier)(batch)
    with pytest.raises(DataError, match="takes one frame .* got a batch of 5"):
        classifier.stream().update(batch)
    assert 0 <= classifier.stream().update(batch[:1]) <= 1  # a batch of one is one frame


def test_the_environment_can_observe_from_several_cameras():
    environment = make_env(TASK, size=SIZE, cameras="main,top")
    try:
        observation, _ = environment.reset(seed=3)
        assert list(observation["cameras"]) == ["main", "top"] and environment.observation_space.contains(observation)
        np.testing.assert_array_equal(observation["cameras"]["main"], observation["image"])
        assert np.abs(observation["cameras"]["top"].astype(int) - observation["image"]).mean() > 10
    finally:
        environment.close()
    with pytest.raises(ConfigError, match="unknown simulator camera"):
        make_env(TASK, size=SIZE, cameras="main,wrist")


def test_the_default_camera_is_the_one_the_classifier_learned_from(classifier):
    assert classifier.training.data.cameras == ["main"]
    main, top = np.zeros((SIZE, SIZE, 3), dtype=np.uint8), np.full((SIZE, SIZE, 3), 255, dtype=np.uint8)

    class Cameras(gymnasium.Env):
        def reset(self, **kwargs):
            return {"pixels": {"top": top, "main": main}}, {}

    _, info = SuccessReward(Cameras(), classifier, observation_key="pixels").reset()
    assert info["success_probability"] == pytest.approx(classifier.predict_proba(main[None])[0], abs=1e-5)


@pytest.fixture(scope="module")
def untrained():
    """An untrained fcn: enough to see what the wrappers refuse and what they score, with no training."""
    return untrained_classifier("fcn", SIZE, width=4)


class Still(gymnasium.Env):
    """Observes one fixed array every step and renders nothing, as an environment made without render_mode."""

    def __init__(self, observation) -> None:
        self.observation = observation

    def reset(self, **kwargs):
        return self.observation, {}

    def step(self, action):
        return self.observation, 0.0, False, False, {}

    def render(self):
        return None


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, "much"])
def test_a_success_reward_that_is_not_a_finite_number_is_refused_when_the_wrapper_is_made(untrained, value):
    frame = np.zeros((SIZE, SIZE, 3), np.uint8)
    message = f"success_reward must be a finite number, got {value!r}"
    with pytest.raises(ConfigError, match=message):
        RewardFunction(untrained, success_reward=value)
    with pytest.raises(ConfigError, match=message):
        SuccessReward(Still(frame), untrained, success_reward=value)
    with pytest.raises(ConfigError, match=f"threshold must be (a finite number|within \\[0, 1\\]), got {value!r}"):
        SuccessReward(Still(frame), untrained, threshold=value)


@pytest.mark.parametrize("shape, named", [
    ((64, 64), r"no frame to score: the observation is a uint8 array of shape \(64, 64\), not an H x W x 3"),
    ((3, 64, 64), r"no frame to score: the observation is a uint8 array of shape \(3, 64, 64\), not an H x W x 3"),
    ((0, 0, 3), r"at least 1 x 1 pixels, got shape \(0, 0, 3\)"),
])
def test_an_observation_that_is_not_an_rgb_frame_is_refused_naming_its_shape(untrained, shape, named):
    with pytest.raises(DataError, match=named):
        SuccessReward(Still(np.zeros(shape, np.uint8)), untrained).reset()
    with pytest.raises(DataError, match=r"got shape \(64, 64\) \(grayscale"):
        SuccessReward(Still({"image": np.zeros((64, 64), np.uint8)}), untrained).reset()


def test_an_rgba_observation_is_scored_as_its_rgb(untrained):
    rgb = np.random.default_rng(0).integers(0, 256, (SIZE, SIZE, 3), dtype=np.uint8)
    rgba = np.concatenate([rgb, np.full((SIZE, SIZE, 1), 255, np.uint8)], axis=-1)
    _, info = SuccessReward(Still(rgba), untrained, reward="probability").reset()
    assert info["success_probability"] == pytest.approx(untrained.predict_proba(rgb)[0], abs=1e-6)


def test_every_registered_reward_shape_gives_a_finite_reward_and_the_built_in_ones_their_numbers():
    probabilities, progress = (0.0, 0.39, 0.4, 1.0), 0.25
    timed = untrained_classifier("t-fcn", SIZE, width=4, trunk="paper")  # a timing path: every shape is allowed
    for name in reward_names():
        function = RewardFunction(timed, reward=name, success_reward=2.0, threshold=0.4)
        assert all(math.isfinite(function.reward_of(p, progress)) for p in probabilities) and reward_description(name)
    numbers = {name: [RewardFunction(timed, reward=name, success_reward=2.0, threshold=0.4).reward_of(p, progress)
                      for p in probabilities]
               for name in ("binary", "probability", "log-probability", "progress", "progress+success")}
    assert numbers["binary"] == [0.0, 0.0, 2.0, 2.0] and numbers["probability"] == [0.0, 0.78, 0.8, 2.0]
    assert numbers["log-probability"] == [2.0 * math.log(1e-6), 2.0 * math.log(0.39), 2.0 * math.log(0.4), 0.0]
    assert numbers["progress"] == [0.5, 0.5, 2.0, 2.0] and numbers["progress+success"] == [0.25, 0.25, 2.25, 2.25]
    assert reward_names()[:5] == ["binary", "probability", "log-probability", "progress", "progress+success"]
