"""`RewardFunction`'s progress rewards: the timing path's progress, frame by frame, as the batch API gives it."""

import gymnasium
import numpy as np
import pytest
import torch
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from helpers.classifiers import untrained_classifier
from helpers.demos import square_demo

from tasksuccess.core.errors import ConfigError
from tasksuccess.decision.member_scores import progress_or_success
from tasksuccess.reward import RewardFunction, SuccessReward, SuccessRewardVector
from tasksuccess.reward.function import reward_shape

SIZE = 64
PROGRESS_SHAPES = ("progress", "progress+success")


@pytest.fixture(scope="module")
def timed():
    """Two untrained t-fcn networks (paper trunk), the threshold put where some frames of the episode are called
    success and some not."""
    torch.manual_seed(0)
    classifier = untrained_classifier("t-fcn", SIZE, members=2, precision="fp32", width=4, trunk="paper")
    classifier.threshold = float(np.median(classifier.predict_proba(episode())))
    return classifier


def episode():
    return square_demo(0, frames=12, size=SIZE).frames


def test_the_progress_shapes_read_the_progress_and_need_a_timing_path():
    assert all(reward_shape(name).needs_progress for name in PROGRESS_SHAPES)
    assert not any(reward_shape(name).needs_progress for name in ("binary", "probability", "log-probability"))


@pytest.mark.parametrize("reward", PROGRESS_SHAPES)
def test_a_live_episodes_progress_rewards_are_the_batchs(timed, reward):
    function = RewardFunction(timed, reward=reward, success_reward=3.0)
    live = [function(frame) for frame in episode()]
    progress, probability = timed.predict_progress(episode()), timed.predict_proba(episode())
    called = probability >= timed.threshold
    assert 0 < called.sum() < len(called)
    expected = (3.0 * progress_or_success(progress, probability, timed.threshold) if reward == "progress"
                else progress + 3.0 * called)  # success takes the progress to 1 / adds the bonus
    np.testing.assert_allclose(live, expected, atol=1e-6)
    assert function.info()["progress"] == pytest.approx(progress[-1], abs=1e-6)
    function.reset()
    assert function.progress is None and function.info()["progress"] is None


class Replay(gymnasium.Env):
    """The same episode's frames as observations, over and over."""

    observation_space = gymnasium.spaces.Box(0, 255, (SIZE, SIZE, 3), dtype=np.uint8)
    action_space = gymnasium.spaces.Discrete(1)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return episode()[0], {}

    def step(self, action):
        self.t += 1
        return episode()[self.t], 0.0, False, self.t == len(episode()) - 1, {}


def test_the_wrappers_give_the_progress_reward_and_put_the_progress_in_info(timed):
    wrapped = SuccessReward(Replay(), timed, reward="progress", terminate_on_success=False)
    _, info = wrapped.reset()
    rewards, progress = [], [info["progress"]]
    for _ in range(len(episode()) - 1):
        _, reward, _, _, info = wrapped.step(0)
        rewards.append(reward)
        progress.append(info["progress"])
    np.testing.assert_allclose(progress, timed.predict_progress(episode()), atol=1e-6)
    vector = SuccessRewardVector(SyncVectorEnv([Replay, Replay], autoreset_mode=AutoresetMode.SAME_STEP), timed,
                                 reward="progress", terminate_on_success=False)
    vector.reset()
    together = [vector.step(np.zeros(2, dtype=int))[1] for _ in range(len(episode()) - 1)]
    np.testing.assert_allclose(np.array(together), np.stack([rewards, rewards], axis=1), atol=1e-6)


@pytest.mark.parametrize("reward", PROGRESS_SHAPES)
def test_a_model_without_a_timing_path_is_refused_a_progress_reward_naming_it(reward):
    classifier = untrained_classifier("fcn", SIZE, width=4)
    message = "fcn has no timing path, so it gives no progress"
    with pytest.raises(ConfigError, match=message):
        RewardFunction(classifier, reward=reward)
    with pytest.raises(ConfigError, match=message):
        SuccessReward(Replay(), classifier, reward=reward)
    with pytest.raises(ConfigError, match=message):
        SuccessRewardVector(SyncVectorEnv([Replay], autoreset_mode=AutoresetMode.SAME_STEP), classifier, reward=reward)
    assert "progress" not in RewardFunction(classifier, reward="probability").info()
