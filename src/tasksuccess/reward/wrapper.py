"""`SuccessReward`: a gymnasium wrapper whose reward and termination come from a success classifier."""

from __future__ import annotations

import gymnasium

from tasksuccess.reward.function import RewardFunction
from tasksuccess.reward.observation_frame import ObservationFrame


class SuccessReward(gymnasium.Wrapper):
    """Replace an environment's reward with the classifier's, read from the frames it observes.

    The frame is chosen as `ObservationFrame` says (the observation itself,
    `observation[observation_key]`, a dict's "image" or `env.render()`, and `camera`
    of a dict of cameras). The environment's own reward and success flag stay in
    `info["env_reward"]` and `info["env_success"]`; `info` also holds the frame's
    `success_probability`, `success` and, for a model with a timing path, its `progress`.
    `reward` is a registered shape (reward/function.py: `binary`, `probability`,
    `log-probability`, and for models with a timing path `progress` and
    `progress+success`). For a gymnasium `VectorEnv`,
    `SuccessRewardVector` scores every sub-environment's frame in one call.

    Beside vectorised environments or a learner that keep the other cores busy,
    load the classifier with `threads=1` (`ts.load(path, threads=1)`): threads that
    wait for each other on busy cores are what makes a stream collapse.
    """

    def __init__(self, env, classifier, observation_key: str | None = None, camera: str | None = None,
                 reward: str = "binary", success_reward: float = 1.0, terminate_on_success: bool = True,
                 threshold: float | None = None) -> None:
        super().__init__(env)
        self.reward_function = RewardFunction(classifier, reward, success_reward, threshold)
        self.frame_of = ObservationFrame(classifier, observation_key, camera)
        self.terminate_on_success = terminate_on_success

    def _score(self, observation, info: dict) -> float:
        reward = self.reward_function(self.frame_of(observation, self.env.render))
        if "success" in info:
            info["env_success"] = info["success"]
        info.update(self.reward_function.info())
        return reward

    def reset(self, **kwargs):
        observation, info = self.env.reset(**kwargs)
        self.reward_function.reset()
        info = dict(info)
        self._score(observation, info)  # the first frame starts the episode's history
        return observation, info

    def step(self, action):
        observation, env_reward, terminated, truncated, info = self.env.step(action)
        info = {**info, "env_reward": env_reward}
        reward = self._score(observation, info)
        if self.terminate_on_success and self.reward_function.success:
            terminated = True
        return observation, reward, terminated, truncated, info
