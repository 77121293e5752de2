"""SuccessRewardVector: the rewards of N single wrappers from one batched call, each stream reset on its autoreset."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AsyncVectorEnv, AutoresetMode, SyncVectorEnv

from helpers.classifiers import untrained_classifier
from helpers.demos import square_demo
from tasksuccess.core.errors import ConfigError
from tasksuccess.reward import SuccessReward, SuccessRewardVector
from tasksuccess.training import fit

SIZE = 64


class Recording(gymnasium.Env):
    """Replays square demos as episodes (a different length for each seed); success shows from 3/4 of the way."""

    def __init__(self, seed: int) -> None:
        self.seed, self.episode = seed, 0
        self.observation_space = gymnasium.spaces.Dict({
            "image": gymnasium.spaces.Box(0, 255, (SIZE, SIZE, 3), dtype=np.uint8),
            "state": gymnasium.spaces.Box(-1.0, 1.0, (1,), dtype=np.float64)})
        self.action_space = gymnasium.spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)

    def _observation(self):
        return {"image": self.demo.frames[self.t], "state": np.array([self.t / len(self.demo)])}

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.demo = square_demo(self.episode, frames=9 + 3 * self.seed + self.episode % 3, size=SIZE, seed=self.seed)
        self.episode, self.t = self.episode + 1, 0
        return self._observation(), {"episode": self.episode}

    def step(self, action):
        self.t += 1
        truncated = self.t == len(self.demo) - 1
        return self._observation(), 0.5, False, truncated, {"success": bool(self.demo.success[self.t])}


@pytest.fixture(scope="module")
def classifiers():
    demos = [square_demo(index, frames=16, size=SIZE) for index in range(4)]
    frame = fit("fcn", demos, epochs=20, image_size=SIZE, width=4, progress=False, seed=0)
    filtered = fit("fcn", demos, epochs=20, image_size=SIZE, width=4, progress=False, seed=0, decoder="filter")
    return {"frame": frame, "filter": filtered}


def single_rewards(classifier, seeds, steps: int, same_step: bool, **options):
    """What N single wrappers give, reset by hand as the vector env's autoreset mode would."""
    rewards, probabilities = np.zeros((steps, len(seeds))), np.zeros((steps, len(seeds)))
    for column, seed in enumerate(seeds):
        env = SuccessReward(Recording(seed), classifier, **options)
        env.reset(seed=seed)
        restart = False
        for step in range(steps):
            if restart:  # NextStep: this step returns the next episode's first frame, reward 0
                _, info = env.reset()
                reward = 0.0
            else:
                _, reward, terminated, truncated, info = env.step(np.zeros(1))
            rewards[step, column], probabilities[step, column] = reward, info["success_probability"]
            ended = not restart and (terminated or truncated)
            if ended and same_step:
                env.reset()
            restart = ended and not same_step
    return rewards, probabilities


@pytest.mark.parametrize("decoder", ["frame", "filter"])
@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_vector_rewards_equal_single_wrappers_and_each_stream_restarts_with_its_episode(classifiers, decoder, mode):
    seeds, steps = [0, 1, 2], 40
    terminate = mode == AutoresetMode.SAME_STEP
    options = dict(reward="probability", terminate_on_success=terminate)
    expected, expected_probability = single_rewards(classifiers[decoder], seeds, steps, terminate, **options)
    vector = SuccessRewardVector(SyncVectorEnv([lambda seed=seed: Recording(seed) for seed in seeds],
                                               autoreset_mode=mode), classifiers[decoder], **options)
    vector.reset(seed=seeds)
    got, probability, ends = np.zeros((steps, 3)), np.zeros((steps, 3)), 0
    for step in range(steps):
        _, rewards, terminations, truncations, info = vector.step(np.zeros((3, 1)))
        ended = terminations | truncations
        if mode == AutoresetMode.SAME_STEP and ended.any():  # the ended episodes' numbers are in final_info
            assert (info["_final_info"] == ended).all() and (info["_final_obs"] == ended).all()
            assert (info.get("_success_probability", np.zeros(3, bool)) == ~ended).all()
            probability[step] = np.where(ended, info["final_info"]["success_probability"],
                                         info.get("success_probability", np.zeros(3)))
            ends += int(ended.sum())
        else:
            assert info["_success_probability"].all() and info["env_reward"].shape == (3,)
            probability[step] = info["success_probability"]
        got[step] = rewards
    np.testing.assert_allclose(got, expected, atol=1e-5)
    np.testing.assert_allclose(probability, expected_probability, atol=1e-5)
    assert mode == AutoresetMode.NEXT_STEP or ends >= 6  # episodes did restart, by truncation or success


def test_a_success_call_resets_that_sub_environment_and_reports_its_last_step(classifiers):
    vector = SuccessRewardVector(SyncVectorEnv([lambda: Recording(4), lambda: Recording(5)],
                                               autoreset_mode=AutoresetMode.SAME_STEP), classifiers["frame"])
    _, info = vector.reset(seed=0)
    assert info["episode"].tolist() == [1, 1]
    for _ in range(30):
        _, rewards, terminations, truncations, info = vector.step(np.zeros((2, 1)))
        if terminations.any():
            break
    index = int(np.flatnonzero(terminations)[0])
    assert rewards[index] == 1.0 and info["final_info"]["success"][index]  # the classifier's call ended it
    assert info["episode"][index] == 2 and info["_episode"][index]  # the reset's own info, as SameStep reports it
    assert info["final_obs"][index]["image"].shape == (SIZE, SIZE, 3)
    assert vector.functions[index].stream.frames_seen == 1  # its stream restarted on the new first frame


def test_async_environments_give_the_sync_rewards(classifiers):
    def run(vector_class):
        vector = SuccessRewardVector(vector_class([lambda seed=seed: Recording(seed) for seed in (0, 1)]),
                                     classifiers["frame"], terminate_on_success=False, reward="probability")
        vector.reset(seed=[0, 1])
        rewards = [vector.step(np.zeros((2, 1)))[1] for _ in range(15)]
        vector.close()
        return np.array(rewards)

    np.testing.assert_allclose(run(AsyncVectorEnv), run(SyncVectorEnv), atol=1e-6)


def test_terminating_on_success_with_next_step_autoreset_is_refused(classifiers):
    with pytest.raises(ConfigError, match="NextStep autoreset cannot"):
        SuccessRewardVector(SyncVectorEnv([lambda: Recording(0)]), classifiers["frame"])


@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_a_success_reward_that_is_not_finite_is_refused_when_the_vector_wrapper_is_made(classifiers, value):
    env = SyncVectorEnv([lambda: Recording(0)], autoreset_mode=AutoresetMode.SAME_STEP)
    with pytest.raises(ConfigError, match=f"success_reward must be a finite number, got {value!r}"):
        SuccessRewardVector(env, classifiers["frame"], success_reward=value)


def test_a_masked_reset_restarts_only_the_streams_it_resets(classifiers):
    vector = SuccessRewardVector(SyncVectorEnv([lambda: Recording(0), lambda: Recording(1)],
                                               autoreset_mode=AutoresetMode.DISABLED), classifiers["filter"])
    vector.reset(seed=0)
    for _ in range(3):
        vector.step(np.zeros((2, 1)))
    _, info = vector.reset(options={"reset_mask": np.array([False, True])})
    assert info["_success_probability"].tolist() == [False, True]
    assert [function.stream.frames_seen for function in vector.functions] == [4, 1]


def test_the_batched_call_gives_each_streams_own_numbers_for_a_sequence_model():
    classifier = untrained_classifier("attention-rnn", SIZE, precision="fp32", window=4)
    episodes = [square_demo(index, frames=7, size=SIZE).frames for index in range(3)]
    alone = [classifier.stream() for _ in episodes]
    together = [classifier.stream() for _ in episodes]
    for t in range(7):
        expected = np.stack([stream.member_probabilities(episode[t]) for stream, episode in zip(alone, episodes)], 1)
        got = together[0].batch_member_probabilities(together, [episode[t] for episode in episodes])
        np.testing.assert_allclose(got, expected, atol=1e-6)
