"""`SuccessReward`: a gymnasium wrapper whose reward and termination come from a success classifier."""

from __future__ import annotations

import gymnasium
import numpy as np

from tasksuccess.errors import DataError
from tasksuccess.reward.function import RewardFunction


class SuccessReward(gymnasium.Wrapper):
    """Replace an environment's reward with the classifier's, read from the frames it observes.

    The frame is the observation itself (an image), `observation[observation_key]`
    (default "image" when the observation is a dict holding one), or `env.render()`.
    When that is a dict of camera -> image, `camera` picks one (default: the one
    the classifier was trained on, when the dict has it); a classifier that reads
    several cameras gets the whole dict. The environment's own reward and
    success flag stay in `info["env_reward"]` and `info["env_success"]`.

    Beside vectorised environments or a learner that keep the other cores busy,
    load the classifier with `threads=1` (`ts.load(path, threads=1)`): threads that
    wait for each other on busy cores are what makes a stream collapse.
    """

    def __init__(self, env, classifier, observation_key: str | None = None, camera: str | None = None,
                 reward: str = "binary", success_reward: float = 1.0, terminate_on_success: bool = True,
                 threshold: float | None = None) -> None:
        super().__init__(env)
        self.reward_function = RewardFunction(classifier, reward, success_reward, threshold)
        self.observation_key = observation_key
        self.camera = camera
        self.terminate_on_success = terminate_on_success
        self.multi_camera = classifier.model_config.camera_names() is not None
        self.trained_cameras = (classifier.training.get("data") or {}).get("cameras") or []

    def _frame(self, observation):
        if self.observation_key is not None:
            if not isinstance(observation, dict) or self.observation_key not in observation:
                keys = ", ".join(map(str, observation)) if isinstance(observation, dict) else type(observation).__name__
                raise DataError(f"the observation has no key {self.observation_key!r} (it has: {keys})")
            frame = observation[self.observation_key]
        elif isinstance(observation, dict):
            frame = observation["image"] if "image" in observation else self.env.render()
        elif isinstance(observation, np.ndarray) and observation.ndim == 3 and observation.shape[-1] == 3:
            frame = observation
        else:
            frame = self.env.render()
        if isinstance(frame, dict) and not self.multi_camera:
            if self.camera is None:
                known = [camera for camera in self.trained_cameras if camera in frame]
                if len(known) != 1:
                    raise DataError(f"the observation holds several cameras ({', '.join(map(str, frame))}); "
                                    "pick the one the classifier was trained on with camera=...")
                self.camera = known[0]  # the camera the classifier learned from
            if self.camera not in frame:
                raise DataError(f"no camera {self.camera!r} in the observation (it has: {', '.join(map(str, frame))})")
            frame = frame[self.camera]
        elif self.camera is not None and not self.multi_camera:
            raise DataError(f"camera={self.camera!r} was given, but the observation holds one image, not a dict of "
                            "cameras; leave camera out")
        if frame is None:
            raise DataError("no frame to score: the observation holds no image and env.render() returned None "
                            "(make the environment with render_mode='rgb_array')")
        return frame

    def _score(self, observation, info: dict) -> float:
        reward = self.reward_function(self._frame(observation))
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
