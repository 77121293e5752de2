"""`SuccessRewardVector`: `SuccessReward` for a gymnasium `VectorEnv`, every sub-environment's frame in one call.

A learner that steps N environments together wants N rewards per step, and one
network call for N frames costs far less than N calls of one. Each
sub-environment keeps its own stream (a sequence model's history, the filter's
belief), reset when its episode restarts, so the rewards are those of N
`SuccessReward` wrappers (tests/reward/test_vector_wrapper.py).

Episodes restart as the vector environment's autoreset mode says:

- `NextStep` (gymnasium's default): the step after an episode ends returns the
  next episode's first frame; its stream is reset before scoring it, and its
  reward is 0, as the vector environment's own is.
- `SameStep`: the ended episode's last frame (`info["final_obs"]`) earns the
  step's reward and its numbers go to `info["final_info"]`; then the stream is
  reset and the new episode's first frame starts it (a second, smaller call).
- `Disabled`: `reset(options={"reset_mask": ...})` resets the streams of the
  sub-environments it resets.

`terminate_on_success` ends a sub-environment's episode when the classifier
calls success, which needs the vector environment to reset it: with `SameStep`
this wrapper does (a masked reset, reported in `final_obs` / `final_info` as
gymnasium reports its own), with `Disabled` the caller does. With `NextStep` the
vector environment would step the ended episode on, so that pairing is refused.
"""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import iterate

from tasksuccess.core.errors import ConfigError
from tasksuccess.reward.function import RewardFunction
from tasksuccess.reward.observation_frame import ObservationFrame


class SuccessRewardVector(gymnasium.vector.VectorWrapper):
    """Replace a vector environment's rewards with the classifier's; the options are `SuccessReward`'s.

    `info` holds, per sub-environment as gymnasium lays vector infos out (an array
    and a `_key` mask per key): `success_probability`, `success`,
    `success_uncertainty` (ensembles), `progress` (models with a timing path), and the
    environment's own `env_reward` and `env_success`.
    """

    def __init__(self, env, classifier, observation_key: str | None = None, camera: str | None = None,
                 reward: str = "binary", success_reward: float = 1.0, terminate_on_success: bool = True,
                 threshold: float | None = None) -> None:
        super().__init__(env)
        self.autoreset_mode = AutoresetMode(env.metadata.get("autoreset_mode", AutoresetMode.NEXT_STEP))
        if terminate_on_success and self.autoreset_mode == AutoresetMode.NEXT_STEP:
            raise ConfigError("terminate_on_success needs the vector environment to reset a sub-environment the "
                              "classifier ended, which NextStep autoreset cannot do: make the environment with "
                              "autoreset_mode=gymnasium.vector.AutoresetMode.SAME_STEP (or DISABLED), or pass "
                              "terminate_on_success=False")
        self.functions = [RewardFunction(classifier, reward, success_reward, threshold) for _ in range(self.num_envs)]
        self.frame_of = ObservationFrame(classifier, observation_key, camera)
        self.terminate_on_success = terminate_on_success
        self.starting = np.zeros(self.num_envs, dtype=bool)  # NextStep: whose next observation starts an episode

    def _frames(self, observations, which: np.ndarray) -> list:
        single = list(iterate(self.env.single_observation_space, observations))
        rendered = []

        def render(index: int):
            if not rendered:
                rendered.append(self.env.render())
            return None if rendered[0] is None else rendered[0][index]

        return [self.frame_of(single[index], lambda index=index: render(index)) for index in which]

    def _score(self, which: np.ndarray, frames: list) -> np.ndarray:
        """Rewards of the sub-environments `which` for their next frames, from one batched network call."""
        if not len(which):
            return np.zeros(0)
        streams = [self.functions[index].stream for index in which]
        scores = streams[0].batch_member_scores(streams, frames)
        return np.array([self.functions[index].advance(scores.frame(row)) for row, index in enumerate(which)])

    def reset(self, *, seed=None, options=None):
        mask = None if options is None else options.get("reset_mask")  # read first: the vector env pops it
        observations, infos = self.env.reset(seed=seed, options=options)
        which = np.arange(self.num_envs) if mask is None else np.flatnonzero(mask)
        for index in which:
            self.functions[index].reset()
        self._score(which, self._frames(observations, which))  # the first frames start the episodes' histories
        self.starting[which] = False
        per_env = [info_of(infos, index) for index in range(self.num_envs)]
        for index in which:
            self._add_classifier_info(per_env[index], index)
        return observations, batched_info(per_env)

    def step(self, actions):
        observations, env_rewards, terminations, truncations, infos = self.env.step(actions)
        same_step = self.autoreset_mode == AutoresetMode.SAME_STEP
        everyone = np.arange(self.num_envs)
        ended = np.asarray(terminations | truncations)
        per_env = [info_of(infos, index) for index in everyone]
        frames = self._frames(observations, everyone)
        for index in np.flatnonzero(ended) if same_step else ():
            frames[index] = self.frame_of(per_env[index]["final_obs"], lambda: None)
        for index in np.flatnonzero(self.starting):
            self.functions[index].reset()
        rewards = np.where(self.starting, 0.0, self._score(everyone, frames))
        for index in everyone:
            step_info = per_env[index]["final_info"] if same_step and ended[index] else per_env[index]
            step_info["env_reward"] = env_rewards[index]
            self._add_classifier_info(step_info, index)
        called = np.array([bool(function.success) for function in self.functions]) & ~ended & ~self.starting
        terminations = np.asarray(terminations) | (called if self.terminate_on_success else False)
        restarting = np.zeros(self.num_envs, dtype=bool)
        if same_step:
            if self.terminate_on_success and called.any():
                observations = self._restart(observations, called, per_env)
            restarting = ended | (called if self.terminate_on_success else False)
            which = np.flatnonzero(restarting)
            for index in which:
                self.functions[index].reset()
            self._score(which, self._frames(observations, which))
        self.starting = ended.copy() if self.autoreset_mode == AutoresetMode.NEXT_STEP else np.zeros_like(ended)
        return observations, rewards, terminations, np.asarray(truncations), batched_info(per_env)

    def _restart(self, observations, called: np.ndarray, per_env: list[dict]):
        """Reset the sub-environments the classifier ended, reporting their last step as gymnasium's SameStep does."""
        final = list(iterate(self.env.single_observation_space, observations))
        observations, reset_infos = self.env.reset(options={"reset_mask": called.copy()})
        for index in np.flatnonzero(called):
            per_env[index] = {**info_of(reset_infos, index), "final_obs": final[index], "final_info": per_env[index]}
        return observations

    def _add_classifier_info(self, info: dict, index: int) -> None:
        if "success" in info:
            info["env_success"] = info["success"]
        info.update({key: value for key, value in self.functions[index].info().items() if value is not None})


def info_of(infos: dict, index: int) -> dict:
    """Sub-environment `index`'s own info from a vector info (arrays with `_key` masks, nested dicts too)."""
    found = {}
    for key, value in infos.items():
        if key.startswith("_"):
            continue
        present = infos.get(f"_{key}")
        if isinstance(value, dict):
            if present is None or present[index]:
                found[key] = info_of(value, index)
        elif present is None or present[index]:
            found[key] = value[index]
    return found


def batched_info(infos: list[dict]) -> dict:
    """Per-sub-environment infos as one vector info: an array per key with a `_key` mask, as gymnasium lays it out."""
    batched = {}
    for key in dict.fromkeys(key for info in infos for key in info):
        present = np.array([key in info for info in infos])
        values = [info.get(key) for info in infos]
        if key == "final_obs":  # the observations themselves, unbatched, as gymnasium keeps them
            batched[key] = _object_array(values)
        elif all(isinstance(value, dict) for value, here in zip(values, present) if here):
            batched[key] = batched_info([value if here else {} for value, here in zip(values, present)])
        else:
            sample = np.asarray(next(value for value, here in zip(values, present) if here))
            try:
                batched[key] = np.stack([np.asarray(value) if here else np.zeros_like(sample)
                                         for value, here in zip(values, present)])
            except (ValueError, TypeError):  # values of different shapes or kinds
                batched[key] = _object_array(values)
        batched[f"_{key}"] = present
    return batched


def _object_array(values: list) -> np.ndarray:
    array = np.empty(len(values), dtype=object)
    array[:] = values
    return array
