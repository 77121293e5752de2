"""A simulator task as a gymnasium environment whose observation holds our camera's frame.

The observation is a dict: `"image"`, the task's camera in the chosen look (uint8
H x W x 3, the frames demos are made of) and `"state"`, Meta-World's own vector;
with several `cameras`, also `"cameras"`: camera name -> frame (the main one too),
what a multi-camera classifier reads.
One step repeats the action for 80 / fps control steps, so an episode's frames
come at the rate demos are recorded at (10 fps by default), which is what a
sequence model's history expects. `info` keeps Meta-World's keys
(`info["success"]` is the simulator's ground truth).
"""

from __future__ import annotations

import gymnasium
import numpy as np

from tasksuccess.sim.conditions import look_for
from tasksuccess.sim.environment import MAX_STEPS, expert_action, reset_to_placement
from tasksuccess.sim.generate import Simulator, check_frame_settings
from tasksuccess.sim.render import settle_backend
from tasksuccess.sim.tasks import task_named


class SimEnv(gymnasium.Env):
    """See `make_env`."""

    metadata = {"render_modes": ["rgb_array"]}

    def __init__(self, task: str, condition: str, size: int, fps: float, seed: int, cameras=("main",)) -> None:
        check_frame_settings(size, fps)
        sim_task = task_named(task)
        settle_backend()
        look = look_for(condition, sim_task.name, seed, sim_task.camera)
        self.simulator = Simulator(sim_task, look, size, fps, cameras)
        environment = self.simulator.environment
        self.task, self.condition = sim_task.name, condition
        self.render_mode = "rgb_array"
        self.metadata = {**self.metadata, "render_fps": self.simulator.fps}
        self.max_episode_steps = MAX_STEPS // self.simulator.stride
        self.action_space = environment.action_space
        image = gymnasium.spaces.Box(0, 255, (size, size, 3), dtype=np.uint8)
        spaces = {"image": image}
        if len(self.simulator.cameras) > 1:
            spaces["cameras"] = gymnasium.spaces.Dict({name: image for name in self.simulator.cameras})
        self.observation_space = gymnasium.spaces.Dict({
            **spaces,
            # Meta-World's own space bounds the goal to zero (its goal-hidden layout); the experts read the goal
            "state": gymnasium.spaces.Box(-np.inf, np.inf, environment.observation_space.shape, dtype=np.float64),
        })
        self._state = None
        self._image = None
        self._steps = 0

    def _observation(self) -> dict:
        views = self.simulator.views()
        self._image = views["main"]
        observation = {"image": self._image, "state": self._state}
        if len(views) > 1:
            observation["cameras"] = views
        return observation

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        placement_seed = int(self.np_random.integers(0, 2**31 - 1))
        self._state = reset_to_placement(self.simulator.environment, placement_seed)
        self._steps = 0
        return self._observation(), {"placement_seed": placement_seed}

    def step(self, action):
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        action = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        total = 0.0
        for _ in range(self.simulator.stride):
            self._state, reward, _, _, info = self.simulator.environment.step(action)
            total += float(reward)
        self._steps += 1
        truncated = self._steps >= self.max_episode_steps
        return self._observation(), total, False, truncated, {**info, "success": bool(info["success"])}

    def render(self):
        return self._image

    def expert_action(self, observation: dict) -> np.ndarray:
        """What the task's scripted expert does next (the demos' demonstrator)."""
        return expert_action(self.simulator.expert, observation["state"])

    def close(self) -> None:
        if getattr(self, "simulator", None) is not None:
            self.simulator.close()
            self.simulator = None


def make_env(task: str, condition: str = "train", size: int = 160, fps: float = 10.0, seed: int = 0,
             cameras=("main",)) -> SimEnv:
    """A gymnasium environment of `task` seen in `condition` at `size` x `size` pixels (from `cameras`).

    `seed` picks the look of 'unseen' conditions (as in `generate`); placements
    come from `reset(seed=...)`. Call `close()` when done (it frees the renderer).
    """
    return SimEnv(task, condition, size, fps, seed, cameras)
