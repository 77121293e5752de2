"""The Meta-World tasks we generate demos for, and what each needs.

Only tasks whose success a camera can see (a drawer open, a ball in the net)
and whose scripted expert succeeded on every placement and speed we tried
(`benchmarks/sim_tasks.py`: 6 placements x speeds from the slowest allowed up,
the success flag staying up for as long as a demo lasts after it; the rare
roll-out that loses its success is redrawn on another placement). Tasks whose
goal is only a floating marker (reach, pick-place) are left out: markers are
hidden, as a real scene has none; so are tasks the experts fail on at some
speeds (button-press-wall), whose success the arm hides (hand-insert), or whose
goal lies where the distractors of the unseen looks stand (sweep).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from tasksuccess.core.errors import ConfigError
from tasksuccess.sim.camera import CameraPose


@dataclass(frozen=True)
class SimTask:
    """One task: its Meta-World environment, its camera and how slow its expert may go.

    `slowest_speed` is the smallest factor on the expert's hand speed at which it
    still succeeds; grasping experts lose their grip when slowed much.
    """

    name: str
    env_name: str
    success_looks_like: str
    camera: CameraPose = field(default_factory=CameraPose)
    slowest_speed: float = 0.4


TASKS: dict[str, SimTask] = {
    task.name: task
    for task in (
        SimTask("drawer-open", "drawer-open-v3", "the drawer stands open",
                CameraPose(lookat=(0.0, 0.78, 0.08), distance=1.0, azimuth=140.0, elevation=-30.0)),
        SimTask("drawer-close", "drawer-close-v3", "the drawer is shut",
                CameraPose(lookat=(0.0, 0.78, 0.08), distance=1.0, azimuth=140.0, elevation=-30.0)),
        # Seen from beyond the window, so the pane slides across the image, not towards the camera.
        SimTask("window-open", "window-open-v3", "the pane is slid aside",
                CameraPose(lookat=(0.0, 0.75, 0.15), distance=1.0, azimuth=250.0, elevation=-35.0)),
        SimTask("window-close", "window-close-v3", "the pane is slid shut",
                CameraPose(lookat=(0.0, 0.75, 0.15), distance=1.0, azimuth=250.0, elevation=-35.0)),
        SimTask("door-close", "door-close-v3", "the door is shut",
                CameraPose(lookat=(0.0, 0.75, 0.12), distance=1.05, azimuth=140.0, elevation=-30.0)),
        SimTask("door-lock", "door-lock-v3", "the lock's lever is turned down",
                CameraPose(lookat=(0.0, 0.8, 0.12), distance=0.9, azimuth=160.0, elevation=-20.0)),
        SimTask("button-press-topdown", "button-press-topdown-v3", "the button is pushed into its box",
                CameraPose(lookat=(0.0, 0.8, 0.1), distance=0.85, azimuth=170.0, elevation=-15.0)),
        SimTask("handle-pull", "handle-pull-v3", "the handle is pulled up",
                CameraPose(lookat=(0.0, 0.8, 0.1), distance=0.85, azimuth=170.0, elevation=-15.0),
                slowest_speed=0.5),
        SimTask("faucet-close", "faucet-close-v3", "the faucet's handle is turned shut",
                CameraPose(lookat=(0.0, 0.8, 0.1), distance=0.9, azimuth=140.0, elevation=-35.0)),
        SimTask("bin-picking", "bin-picking-v3", "the cube sits in the blue bin",
                CameraPose(lookat=(0.0, 0.7, 0.05), distance=1.0, azimuth=140.0, elevation=-40.0)),
        SimTask("plate-slide", "plate-slide-v3", "the puck is inside the goal frame",
                CameraPose(lookat=(0.0, 0.75, 0.05), distance=1.0, azimuth=140.0, elevation=-35.0)),
        # From beyond the goal's corner: from the side the arm hides the goal mouth.
        SimTask("soccer", "soccer-v3", "the ball is in the net",
                CameraPose(lookat=(0.0, 0.8, 0.05), distance=0.9, azimuth=200.0, elevation=-35.0),
                slowest_speed=0.5),
        SimTask("assembly", "assembly-v3", "the ring is lowered over the peg",
                CameraPose(lookat=(0.0, 0.72, 0.06), distance=0.8, azimuth=140.0, elevation=-30.0),
                slowest_speed=0.8),
        SimTask("button-press", "button-press-v3", "the button is pushed into its box",
                CameraPose(lookat=(0.0, 0.7, 0.12), distance=0.7, azimuth=180.0, elevation=-10.0)),
        SimTask("button-press-topdown-wall", "button-press-topdown-wall-v3", "the button behind the wall is pushed down",
                CameraPose(lookat=(0.0, 0.85, 0.2), distance=0.85, azimuth=170.0, elevation=-15.0)),
        SimTask("coffee-pull", "coffee-pull-v3", "the mug is pulled out from under the machine",
                CameraPose(lookat=(0.0, 0.68, 0.05), distance=0.75, azimuth=150.0, elevation=-30.0),
                slowest_speed=0.6),
        SimTask("coffee-push", "coffee-push-v3", "the mug stands under the machine's spout",
                CameraPose(lookat=(0.0, 0.68, 0.05), distance=0.75, azimuth=150.0, elevation=-30.0),
                slowest_speed=0.5),
        SimTask("dial-turn", "dial-turn-v3", "the dial's pointer is turned round",
                CameraPose(lookat=(0.0, 0.72, 0.03), distance=0.65, azimuth=230.0, elevation=-45.0)),
        SimTask("hammer", "hammer-v3", "the nail is driven into the box",
                CameraPose(lookat=(0.2, 0.7, 0.1), distance=0.7, azimuth=180.0, elevation=-20.0),
                slowest_speed=0.7),
    )
}


def list_tasks() -> list[str]:
    return list(TASKS)


def task_named(name: str) -> SimTask:
    """The task called `name`; Meta-World's own spelling ('drawer-open-v3') works too."""
    key = name.strip().lower()
    if key.endswith("-v3"):
        key = key[: -len("-v3")]
    if key not in TASKS:
        raise ConfigError(f"unknown simulator task {name!r}; choose one of: {', '.join(TASKS)}")
    return TASKS[key]
