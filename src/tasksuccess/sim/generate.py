"""Demonstrations from Meta-World's scripted experts, labelled by the simulator at every frame.

Frame j shows the scene after environment step (j + 1) * stride, and its label
is that step's info["success"]. Each demo draws its own placement, expert
speed and success share from (seed, demo index), never from the condition, so
the same seed gives the same trajectories under every look.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field

import numpy as np

from tasksuccess.demos.demo import Demo
from tasksuccess.core.errors import ConfigError
from tasksuccess.core.progress import progress_bar
from tasksuccess.sim.camera import VIEWS, view_names
from tasksuccess.sim.conditions import Look, list_conditions, look_for
from tasksuccess.sim.environment import (
    MAX_STEPS,
    control_rate,
    expert_action,
    make_environment,
    make_expert,
    reset_to_placement,
)
from tasksuccess.sim.render import OffscreenRenderer, settle_backend
from tasksuccess.sim.scene import LookScene
from tasksuccess.sim.tasks import SimTask, list_tasks, task_named

__all__ = ["generate", "list_tasks", "list_conditions"]

SUCCESS_SHARE = (0.15, 0.30)  # share of success frames per demo, as in the paper's Kitchen data
FAILURE_STOP = (0.25, 0.75)  # where the expert is stopped, as a share of its steps to success
PLACEMENT_ATTEMPTS = 5
_DEMO_STREAM, _FAILURE_STREAM = 1, 2
MIN_FPS = 5
_EXPECTED_STEPS_TO_SUCCESS = 150  # stands in when a stopped expert would never have succeeded


@dataclass
class _Plan:
    """The random choices of one demo, all drawn before anything is simulated."""

    placement_seed: int
    speed: float
    success_share: float
    stop_share: float


def _plan(seed: int, stream: int, index: int, attempt: int, task: SimTask) -> _Plan:
    rng = np.random.default_rng([int(seed), stream, index, attempt])
    return _Plan(
        placement_seed=int(rng.integers(0, 2**31 - 1)),
        speed=float(rng.uniform(task.slowest_speed, 1.0)),
        success_share=float(rng.uniform(*SUCCESS_SHARE)),
        stop_share=float(rng.uniform(*FAILURE_STOP)),
    )


@dataclass
class _Recording:
    frames: list[dict[str, np.ndarray]] = field(default_factory=list)  # camera name -> frame, per recorded step
    labels: list[bool] = field(default_factory=list)
    expert_first_success_step: int | None = None


class Simulator:
    """One environment, expert, dressed scene and renderer, reused for every demo of a call."""

    def __init__(self, task: SimTask, look: Look, size: int, fps: float, cameras=("main",)) -> None:
        self.task = task
        camera_names = view_names(cameras)  # checked before the environment is built
        self.environment = make_environment(task.env_name)
        try:
            self.expert = make_expert(task.env_name)
            self.stride = max(1, round(control_rate(self.environment) / fps))
            self.fps = control_rate(self.environment) / self.stride
            self.scene = LookScene(self.environment.model_name, self.environment.model, look)
            pose = task.camera.moved(look.camera_shift)
            self.cameras = {name: pose.moved(VIEWS[name]).to_mujoco() for name in camera_names}
            self.renderer = OffscreenRenderer(self.scene.model, size, size)
        except BaseException:
            self.environment.close()
            raise
        self.frames_rendered = 0
        self.render_seconds = 0.0

    @property
    def frame_rate(self) -> float:
        """Frames rendered per second of rendering (scene update, draw and read-back)."""
        return self.frames_rendered / self.render_seconds if self.render_seconds > 0 else 0.0

    def close(self) -> None:
        self.renderer.close()
        self.environment.close()

    def __enter__(self) -> Simulator:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def views(self) -> dict[str, np.ndarray]:
        """The scene now, from every camera (the main one first)."""
        start = time.perf_counter()
        self.scene.follow(self.environment.model, self.environment.data)
        frames = {name: self.renderer.render(self.scene.data, camera) for name, camera in self.cameras.items()}
        self.render_seconds += time.perf_counter() - start
        self.frames_rendered += len(frames)
        return frames

    def roll_out(self, plan: _Plan, *, stop_expert_at: int | None = None, frames_wanted=None,
                 render: bool = True) -> _Recording:
        """Run the expert; record a frame every `stride` steps until `frames_wanted(recording)` is met.

        After `stop_expert_at` steps the hand holds still and keeps its grip: a
        demonstrator who gave up. Labels stay the simulator's either way.
        """
        environment = self.environment
        observation = reset_to_placement(environment, plan.placement_seed)
        recording = _Recording()
        grip = -1.0
        for step in range(1, MAX_STEPS + 1):
            if stop_expert_at is not None and step > stop_expert_at:
                action = np.array([0.0, 0.0, 0.0, grip])
            else:
                action = expert_action(self.expert, observation)
                action[:3] = np.clip(action[:3], -1.0, 1.0) * plan.speed
                grip = float(action[3])
            observation, _, _, _, info = environment.step(action)
            success = bool(info["success"])
            if success and recording.expert_first_success_step is None:
                recording.expert_first_success_step = step
                if not render:
                    return recording
            if render and step % self.stride == 0:
                recording.frames.append(self.views())
                recording.labels.append(success)
                if frames_wanted is not None and len(recording.frames) >= frames_wanted(recording):
                    return recording
        return recording


def _frames_after_success(first_success_frame: int, share: float, success_frames: int | None) -> int:
    if success_frames is not None:
        return success_frames
    return max(1, round(first_success_frame * share / (1.0 - share)))


def _length_once_successful(success_frames: int | None, share: float):
    """Stop rule for a successful demo: a fixed number of frames from the first success frame on."""

    def wanted(recording: _Recording) -> int:
        if True not in recording.labels:
            return MAX_STEPS + 1
        first = recording.labels.index(True)
        return first + _frames_after_success(first, share, success_frames)

    return wanted


def _demo(recording: _Recording, simulator: Simulator, look: Look, name: str, plan: _Plan, metadata: dict) -> Demo:
    labels = np.array(recording.labels, dtype=bool)
    first = int(np.argmax(labels)) if labels.any() else None
    names = list(simulator.cameras)
    return Demo(
        frames=np.stack([views["main"] for views in recording.frames]),
        views={name: np.stack([views[name] for views in recording.frames]) for name in names[1:]},
        success=labels,
        fps=simulator.fps,
        task=simulator.task.name,
        condition=look.condition,
        name=name,
        source="metaworld",
        metadata={
            "env_name": simulator.task.env_name,
            "first_success": first,
            "expert_first_success_step": recording.expert_first_success_step,
            "placement_seed": plan.placement_seed,
            "action_scale": plan.speed,  # full precision, so a replay is exact
            "stride": simulator.stride,
            "size": simulator.renderer.width,
            "look": look.describe(),
            **metadata,
        },
    )


def _succeeds_and_stays(labels: list[bool]) -> bool:
    """A successful demo's success, once reached, lasts to its end (a ball that bounces out is another placement)."""
    return True in labels and all(labels[labels.index(True):])


def _successful_demo(simulator: Simulator, look: Look, seed: int, index: int, success_frames: int | None):
    for attempt in range(PLACEMENT_ATTEMPTS):
        plan = _plan(seed, _DEMO_STREAM, index, attempt, simulator.task)
        recording = simulator.roll_out(plan, frames_wanted=_length_once_successful(success_frames, plan.success_share))
        if _succeeds_and_stays(recording.labels):
            return _demo(recording, simulator, look, f"demo_{index:03d}", plan,
                         {"seed": seed, "failure": False, "placement_attempt": attempt})
    raise RuntimeError(
        f"{simulator.task.name}: the scripted expert failed (or lost its success) on {PLACEMENT_ATTEMPTS} placements in a row "
        f"(seed {seed}, demo {index}); this task should not be in the task table"
    )


def _failure_demo(simulator: Simulator, look: Look, seed: int, index: int, success_frames: int | None):
    plan = _plan(seed, _FAILURE_STREAM, index, 0, simulator.task)
    unstopped = simulator.roll_out(plan, render=False)
    steps_to_success = unstopped.expert_first_success_step or _EXPECTED_STEPS_TO_SUCCESS
    stop_at = max(1, round(plan.stop_share * steps_to_success))
    frames_before = max(1, steps_to_success // simulator.stride)
    length = frames_before + _frames_after_success(frames_before, plan.success_share, success_frames)
    recording = simulator.roll_out(plan, stop_expert_at=stop_at, frames_wanted=lambda _: length)
    recording.expert_first_success_step = unstopped.expert_first_success_step
    return _demo(recording, simulator, look, f"failure_{index:03d}", plan,
                 {"seed": seed, "failure": True, "expert_stopped_at_step": stop_at})


def check_frame_settings(size: int, fps: float) -> None:
    """The frame size and rate the simulator can record (for demos and for `make_env` alike)."""
    if not 16 <= size <= 2048:
        raise ConfigError(f"frame size must be between 16 and 2048 pixels, got {size}")
    if not MIN_FPS <= fps <= 80:
        raise ConfigError(f"fps must be from {MIN_FPS} (below that a demo holds too few frames before its success) "
                          f"to 80 (the simulator's control rate), got {fps}")


def _check_arguments(num_demos: int, seed: int, size: int, fps: float, failures: int,
                     success_frames: int | None) -> None:
    if seed < 0:
        raise ConfigError(f"seed must not be negative, got {seed}")
    if num_demos < 0 or failures < 0:
        raise ConfigError(f"the numbers of demos and failures must not be negative (got {num_demos} and {failures})")
    if num_demos + failures == 0:
        raise ConfigError("asked for no demos: give num_demos or failures above 0")
    check_frame_settings(size, fps)
    if success_frames is not None and success_frames < 1:
        raise ConfigError(f"success_frames must be at least 1, got {success_frames}")


def generate(task: str, num_demos: int, condition: str = "train", seed: int = 0, size: int = 160,
             fps: float = 10.0, failures: int = 0, progress: bool = True,
             success_frames: int | None = None, cameras=("main",)) -> list[Demo]:
    """Successful expert demos (then `failures` stopped-part-way demos) of `task` under `condition`.

    `cameras` (e.g. "main,top"; see `sim.camera.VIEWS`) records more views of the
    same moments: `demo.frames` is the task's own camera, `demo.views` the others.
    `success_frames` fixes how many frames a demo keeps from its first success
    on; by default it is drawn per demo so that 15-30% of the frames are
    successes. Frames are taken every round(80 / fps) control steps, so the
    demos' fps is 80 divided by a whole number (10 stays 10). The achieved
    rendering speed is printed when `progress` is on.
    """
    sim_task = task_named(task)
    look = look_for(condition, sim_task.name, seed, sim_task.camera)
    _check_arguments(num_demos, seed, size, fps, failures, success_frames)
    settle_backend()
    simulator = Simulator(sim_task, look, size, fps, cameras)
    demos: list[Demo] = []
    bar = _progress_bar(num_demos + failures, f"{sim_task.name} [{look.condition}]", progress)
    try:
        jobs = [(_successful_demo, index) for index in range(num_demos)]
        jobs += [(_failure_demo, index) for index in range(failures)]
        for make_demo, index in jobs:
            demos.append(make_demo(simulator, look, seed, index, success_frames))
            if bar is not None:
                bar.update(1)
                bar.set_postfix_str(f"{simulator.frame_rate:.0f} frames/s rendered")
    finally:
        if bar is not None:
            bar.close()
        simulator.close()
    if progress:
        frames = sum(len(demo) for demo in demos)
        print(
            f"{sim_task.name} [{look.condition}]: {len(demos)} demos, {frames} frames of {size}x{size} "
            f"rendered at {simulator.frame_rate:.0f} frames/s ({simulator.renderer.backend}), "
            f"{simulator.fps:g} fps",
            file=sys.stderr,
        )
    return demos


def _progress_bar(total: int, description: str, enabled: bool):
    return progress_bar(total=total, desc=description, unit="demo") if enabled else None
