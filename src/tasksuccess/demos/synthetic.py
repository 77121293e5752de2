"""Synthetic push-block demonstrations, drawn with numpy alone: no simulator needed.

A fixed camera looks down on a table. A round gripper comes to a square block
and pushes it in a straight line into a marked square goal near the table's
centre (the goal moves a little between demos, the start a lot). A frame is a
success from the first frame at which the block lies wholly inside the goal; the
block stays there and the demo runs on, so 15-30% of each demo's frames are
success frames, as in the paper's Kitchen data.

The condition (demos/conditions.py) changes only the look, never the motion or
the labels. `unseen` is the paper's unseen split: another table, light and
distractors around the same block, goal and gripper. Each preset changes one of
those (the table's texture or colour, the light, the camera, the distractors).
`random:N` looks recolour the block, goal and gripper too, a harder shift than
any of the paper's. Demos made with one seed are the same episodes
seen in every condition, which is the setting domain adaptation is meant for.
Every random choice is seeded, and the motion is drawn from its own stream, so
it does not depend on the condition.
"""

from __future__ import annotations

import colorsys
import math
from dataclasses import dataclass, replace

import numpy as np
from PIL import Image

from tasksuccess.demos.conditions import RANDOM, parse_condition
from tasksuccess.demos.demo import Demo
from tasksuccess.core.errors import ConfigError

SOURCE = "synthetic"
SMALLEST_SIZE = 32
FEWEST_FRAMES = 20

# Sizes as fractions of the image side, so a scene looks alike at any resolution.
OBJECT_HALF_SIZE = 0.06
GOAL_HALF_SIZE = 0.15
GOAL_BORDER_WIDTH = 0.025
GRIPPER_RADIUS = 0.065
EDGE_MARGIN = 0.04
GOAL_JITTER = 0.08  # the goal sits near the table's centre, as a task's goal does in its workspace
SENSOR_NOISE = 3.0  # standard deviation, 0-255 scale
DISTRACTOR_REACH = 1.2  # every distractor shape fits in a circle of this many radii (a triangle's tip: 1.155)
FLOOR_COLOUR = (92.0, 88.0, 84.0)  # what a camera moved back sees beyond the table's edge

SUCCESS_FRACTION_RANGE = (0.18, 0.27)
APPROACH_FRACTION_RANGE = (0.10, 0.50)
RETREAT_FRAMES = 5

# Separate random streams: the motion must not change when only the look does.
_TRAJECTORY_STREAM = 0
_NOISE_STREAM = 1
_LOOK_STREAM = 2
_DISTRACTOR_STREAM = 3

Colour = tuple[float, float, float]


@dataclass(frozen=True)
class DistractorStyle:
    """How one distractor looks; where it goes is drawn per demo, away from the goal."""

    shape: str  # "disc", "ring", "cross" or "triangle": never a square, which is the block's shape
    colour: Colour
    radius: float  # fraction of the image side
    moving: bool


@dataclass(frozen=True)
class SyntheticLook:
    """Everything a condition changes. The block stays a square and the goal a marked square."""

    table_colour: Colour
    texture_colour: Colour
    texture: str  # "plain", "stripes", "checker" or "noise"
    texture_scale: float  # stripes, cells or noise blobs across the image
    texture_angle: float
    texture_seed: int
    object_colour: Colour
    goal_colour: Colour
    gripper_colour: Colour
    brightness: float
    colour_cast: Colour
    gradient_strength: float  # how much brighter the lit side is than the middle
    gradient_angle: float  # direction the light comes from, radians
    distractors: tuple[DistractorStyle, ...]
    camera_shift: tuple[float, float] = (0.0, 0.0)  # the camera moved across and down, fractions of the image side
    camera_distance: float = 1.0  # how much wider the camera sees than the train camera, moved back

    @property
    def camera_moved(self) -> bool:
        return self.camera_shift != (0.0, 0.0) or self.camera_distance != 1.0


TRAIN_LOOK = SyntheticLook(
    table_colour=(196.0, 172.0, 136.0),
    texture_colour=(196.0, 172.0, 136.0),
    texture="plain",
    texture_scale=1.0,
    texture_angle=0.0,
    texture_seed=0,
    object_colour=(200.0, 40.0, 40.0),
    goal_colour=(60.0, 150.0, 80.0),
    gripper_colour=(55.0, 58.0, 66.0),
    brightness=1.0,
    colour_cast=(1.0, 1.0, 1.0),
    gradient_strength=0.0,
    gradient_angle=0.0,
    distractors=(),
)

UNSEEN_LOOK = SyntheticLook(  # the Kitchen data's unseen split: new table, light and distractors, the same task objects
    table_colour=(46.0, 60.0, 92.0),
    texture_colour=(84.0, 102.0, 142.0),
    texture="checker",
    texture_scale=8.0,
    texture_angle=0.0,
    texture_seed=0,
    object_colour=TRAIN_LOOK.object_colour,
    goal_colour=TRAIN_LOOK.goal_colour,
    gripper_colour=TRAIN_LOOK.gripper_colour,
    brightness=1.0,
    colour_cast=(1.10, 1.0, 0.88),
    gradient_strength=0.35,
    gradient_angle=math.pi,  # light from the left
    distractors=(
        DistractorStyle("disc", (236.0, 196.0, 44.0), 0.06, moving=True),
        DistractorStyle("triangle", (60.0, 200.0, 205.0), 0.07, moving=False),
        DistractorStyle("ring", (232.0, 232.0, 232.0), 0.06, moving=True),
    ),
)


# Each preset changes one factor of the train look, as the simulator's presets do (sim/conditions.py).
PRESET_LOOKS = {
    "textures": replace(TRAIN_LOOK, texture_colour=(150.0, 118.0, 82.0), texture="stripes", texture_scale=10.0,
                        texture_angle=0.4),  # dark stripes on the train table's colour
    "colours": replace(TRAIN_LOOK, table_colour=(140.0, 170.0, 215.0), texture_colour=(140.0, 170.0, 215.0)),
    "lighting": replace(TRAIN_LOOK, brightness=0.75, colour_cast=(1.1, 0.95, 0.8), gradient_strength=0.35,
                        gradient_angle=math.pi),  # dim, warm and from the left
    "camera": replace(TRAIN_LOOK, camera_shift=(0.03, -0.03), camera_distance=1.1),  # the whole table still in view
    "distractors": replace(TRAIN_LOOK, distractors=UNSEEN_LOOK.distractors),
}
NAMED_LOOKS = {"train": TRAIN_LOOK, "unseen": UNSEEN_LOOK, **PRESET_LOOKS}


def _colour_distance(first: Colour, second: Colour) -> float:
    return float(np.linalg.norm(np.subtract(first, second)))


def _vivid_colour(rng: np.random.Generator) -> Colour:
    red, green, blue = colorsys.hsv_to_rgb(rng.uniform(0, 1), rng.uniform(0.55, 1.0), rng.uniform(0.6, 1.0))
    return (red * 255.0, green * 255.0, blue * 255.0)


def _mean_table_colour(look: SyntheticLook) -> np.ndarray:
    """Average lit table colour: the lighting gradient averages out to 1 over the image."""
    texture_share = 0.0 if look.texture == "plain" else 0.5
    mixed = np.multiply(look.table_colour, 1 - texture_share) + np.multiply(look.texture_colour, texture_share)
    return mixed * look.brightness * np.asarray(look.colour_cast)


def random_look(look_seed: int) -> SyntheticLook:
    """A look far enough from `train` to be a real domain shift, with the block and goal still easy to tell apart."""
    rng = np.random.default_rng([_LOOK_STREAM, look_seed])
    train_table = _mean_table_colour(TRAIN_LOOK)
    while True:  # each try passes with a good chance; the seed makes the result fixed
        texture = str(rng.choice(["plain", "stripes", "checker", "noise"]))
        table = rng.uniform(15, 240, 3)
        contrast = rng.choice([-1.0, 1.0]) * rng.uniform(25, 70) + rng.uniform(-15, 15, 3)
        texture_colour = np.clip(table + contrast, 0, 255)
        object_colour = _vivid_colour(rng)
        goal_colour = _vivid_colour(rng)
        gripper_colour = tuple(rng.uniform(20, 235, 3))
        look = SyntheticLook(
            table_colour=tuple(table),
            texture_colour=tuple(texture_colour) if texture != "plain" else tuple(table),
            texture=texture,
            texture_scale=float(rng.uniform(4, 12)),
            texture_angle=float(rng.uniform(0, math.pi)),
            texture_seed=int(rng.integers(2**31)),
            object_colour=object_colour,
            goal_colour=goal_colour,
            gripper_colour=gripper_colour,
            brightness=float(rng.uniform(0.7, 1.25)),
            colour_cast=tuple(rng.uniform(0.85, 1.15, 3)),
            gradient_strength=float(rng.uniform(0.15, 0.4)),
            gradient_angle=float(rng.uniform(0, 2 * math.pi)),
            distractors=(),
        )
        table_colours = (look.table_colour, look.texture_colour)
        distinct = (
            all(_colour_distance(object_colour, colour) >= 100 for colour in table_colours)
            and all(_colour_distance(goal_colour, colour) >= 110 for colour in table_colours)
            and _colour_distance(object_colour, goal_colour) >= 120
            and _colour_distance(gripper_colour, object_colour) >= 80
            and all(_colour_distance(gripper_colour, colour) >= 70 for colour in table_colours)
        )
        shifted = float(np.abs(_mean_table_colour(look) - train_table).mean()) >= 50
        if distinct and shifted:
            break
    distractors = []
    for _ in range(int(rng.integers(1, 5))):
        while True:
            colour = tuple(rng.uniform(0, 255, 3))
            if all(_colour_distance(colour, table_colour) >= 60 for table_colour in table_colours):
                break
        shape = str(rng.choice(["disc", "ring", "cross", "triangle"]))
        distractors.append(DistractorStyle(shape, colour, float(rng.uniform(0.04, 0.08)), bool(rng.random() < 0.5)))
    return SyntheticLook(**{**look.__dict__, "distractors": tuple(distractors)})


def synthetic_look_for(condition: str | int) -> SyntheticLook:
    parsed = parse_condition(condition)
    return random_look(parsed.look_seed) if parsed.kind == RANDOM else NAMED_LOOKS[parsed.kind]


@dataclass(frozen=True)
class Trajectory:
    """The motion of one demo in pixel units (x, y), the same for every condition."""

    size: int
    goal_centre: np.ndarray  # (2,)
    goal_half_size: float
    object_half_size: float
    gripper_radius: float
    object_centres: np.ndarray  # (T, 2)
    gripper_centres: np.ndarray  # (T, 2)

    @property
    def success(self) -> np.ndarray:
        return object_inside_goal(self.object_centres, self.goal_centre, self.goal_half_size, self.object_half_size)


def object_inside_goal(
    object_centres: np.ndarray, goal_centre: np.ndarray, goal_half_size: float, object_half_size: float
) -> np.ndarray:
    """The task's success test: the whole block lies inside the goal square (border included)."""
    offset = np.abs(np.asarray(object_centres) - np.asarray(goal_centre)).max(axis=-1)
    return offset <= goal_half_size - object_half_size


def _smoothstep(fraction: np.ndarray) -> np.ndarray:
    fraction = np.clip(fraction, 0.0, 1.0)
    return fraction * fraction * (3.0 - 2.0 * fraction)


def _inverse_smoothstep(value: float) -> float:
    return 0.5 - math.sin(math.asin(1.0 - 2.0 * value) / 3.0)


def plan_trajectory(seed: int, demo_index: int, size: int, min_frames: int, max_frames: int) -> Trajectory:
    """Approach the block, push it into the goal (entering at a chosen frame), then back away."""
    rng = np.random.default_rng([_TRAJECTORY_STREAM, seed, demo_index])
    frame_count = int(rng.integers(min_frames, max_frames + 1))
    success_frames = max(1, round(rng.uniform(*SUCCESS_FRACTION_RANGE) * frame_count))
    first_success = frame_count - success_frames
    approach_end = max(1, round(rng.uniform(*APPROACH_FRACTION_RANGE) * first_success))

    object_half = OBJECT_HALF_SIZE * size
    goal_half = GOAL_HALF_SIZE * size
    gripper_radius = GRIPPER_RADIUS * size
    edge = EDGE_MARGIN * size
    goal_centre = size * (0.5 + rng.uniform(-GOAL_JITTER, GOAL_JITTER, 2))
    while True:  # a start outside the goal with room for the gripper behind the block
        start = rng.uniform(object_half + edge, size - object_half - edge, 2)
        travel = goal_centre - start
        if np.abs(travel).max() < goal_half + object_half + 0.06 * size:
            continue
        direction = travel / np.linalg.norm(travel)
        # The block's extent towards the gripper, so the gripper touches it without overlapping.
        contact_distance = object_half * np.abs(direction).sum() + gripper_radius + 0.5
        behind_start = start - direction * contact_distance
        if np.all(behind_start >= gripper_radius) and np.all(behind_start <= size - gripper_radius):
            break

    # Put the moment the block is wholly inside the goal half-way between two frames,
    # so the first success frame is exactly `first_success`.
    entry = 1.0 - (goal_half - object_half) / np.abs(travel).max()
    push_end = approach_end + (first_success - 0.5 - approach_end) / _inverse_smoothstep(entry)
    times = np.arange(frame_count, dtype=np.float64)
    pushed = _smoothstep((times - approach_end) / (push_end - approach_end))
    object_centres = start + pushed[:, None] * travel

    sideways = np.array([-direction[1], direction[0]])
    home = behind_start - direction * rng.uniform(0.1, 0.25) * size + sideways * rng.uniform(-0.2, 0.2) * size
    home = np.clip(home, gripper_radius, size - gripper_radius)
    approached = _smoothstep(times / approach_end)[:, None]
    gripper_centres = np.where(
        (times < approach_end)[:, None],
        home + approached * (behind_start - home),
        object_centres - direction * contact_distance,
    )
    retreated = _smoothstep((times - push_end) / RETREAT_FRAMES)[:, None]
    gripper_centres = gripper_centres - retreated * direction * rng.uniform(0.1, 0.2) * size
    gripper_centres = np.clip(gripper_centres, gripper_radius, size - gripper_radius)
    return Trajectory(size, goal_centre, goal_half, object_half, gripper_radius, object_centres, gripper_centres)


def _distance_to_square(points: np.ndarray, centre: np.ndarray, half_size: float) -> np.ndarray:
    outside = np.maximum(np.abs(points - centre) - half_size, 0.0)
    return np.hypot(outside[..., 0], outside[..., 1])


def place_distractors(
    styles: tuple[DistractorStyle, ...], trajectory: Trajectory, rng: np.random.Generator
) -> list[tuple[DistractorStyle, np.ndarray]]:
    """Centres (T, 2) per distractor, on the table and clear of the goal in every frame.

    A distractor with no such place (very unlikely) is left out rather than let into the goal.
    """
    size = trajectory.size
    times = np.arange(len(trajectory.object_centres), dtype=np.float64)[:, None]
    placed = []
    for style in styles:
        radius = style.radius * size
        for _ in range(200):
            start = rng.uniform(radius + 1, size - radius - 1, 2)
            velocity = np.zeros(2)
            if style.moving:
                angle = rng.uniform(0, 2 * math.pi)
                velocity = rng.uniform(0.001, 0.004) * size * np.array([math.cos(angle), math.sin(angle)])
            centres = start + times * velocity
            on_table = np.all((centres >= radius) & (centres <= size - radius))  # a tip may leave the image
            clear_of_goal = np.all(
                _distance_to_square(centres, trajectory.goal_centre, trajectory.goal_half_size)
                > DISTRACTOR_REACH * radius + 1
            )
            if on_table and clear_of_goal:
                placed.append((style, centres))
                break
    return placed


def _texture(look: SyntheticLook, size: int) -> np.ndarray:
    """Share of the second table colour per pixel, 0-1."""
    across = (np.arange(size, dtype=np.float32) + 0.5) / size
    u, v = np.meshgrid(across, across)
    if look.texture == "plain":
        return np.zeros((size, size), np.float32)
    if look.texture == "stripes":
        along = u * math.cos(look.texture_angle) + v * math.sin(look.texture_angle)
        return (np.sin(2 * math.pi * look.texture_scale * along) > 0).astype(np.float32)
    if look.texture == "checker":
        cells = np.floor(u * look.texture_scale) + np.floor(v * look.texture_scale)
        return (cells % 2).astype(np.float32)
    if look.texture == "noise":
        cells = max(2, round(look.texture_scale))
        coarse = np.random.default_rng(look.texture_seed).random((cells, cells)).astype(np.float32)
        smooth = np.asarray(Image.fromarray(coarse).resize((size, size), Image.Resampling.BICUBIC), np.float32)
        return np.clip((smooth - smooth.min()) / max(float(np.ptp(smooth)), 1e-6), 0, 1)
    raise ConfigError(f"unknown table texture {look.texture!r}")


def _lighting(look: SyntheticLook, size: int) -> np.ndarray:
    """Per-pixel, per-channel gain: brightness, colour cast and a light from one side."""
    across = (np.arange(size, dtype=np.float32) + 0.5) / size - 0.5
    u, v = np.meshgrid(across, across)
    towards_light = 2 * (u * math.cos(look.gradient_angle) + v * math.sin(look.gradient_angle))
    gain = np.maximum(1.0 + look.gradient_strength * towards_light, 0.2) * look.brightness
    return (gain[..., None] * np.asarray(look.colour_cast, np.float32)).astype(np.float32)


@dataclass(frozen=True)
class _Stage:
    """What every demo of one synthesize() call shares: the look, the textured table and its lighting."""

    look: SyntheticLook
    table: np.ndarray  # (size, size, 3), before lighting
    lighting: np.ndarray  # (size, size, 3)


def _stage(look: SyntheticLook, size: int) -> _Stage:
    share = _texture(look, size)[..., None]
    first, second = np.asarray(look.table_colour, np.float32), np.asarray(look.texture_colour, np.float32)
    table = first * (1 - share) + second * share
    return _Stage(look, table.astype(np.float32), _lighting(look, size))


def _square_alpha(across: np.ndarray, down: np.ndarray, half_size: float) -> np.ndarray:
    """Anti-aliased cover of an axis-aligned square, from pixel-centre offsets to its centre."""

    def along(offset: np.ndarray) -> np.ndarray:
        return np.clip(np.minimum(offset + 0.5, half_size) - np.maximum(offset - 0.5, -half_size), 0, 1)

    return along(across) * along(down)


def _shape_alpha(shape: str, across: np.ndarray, down: np.ndarray, radius: float) -> np.ndarray:
    """Anti-aliased cover from a signed distance (negative inside)."""
    across, down = np.broadcast_arrays(across, down)
    if shape == "disc":
        distance = np.hypot(across, down) - radius
    elif shape == "ring":
        distance = np.abs(np.hypot(across, down) - 0.7 * radius) - 0.3 * radius
    elif shape == "cross":
        arm = 0.3 * radius
        distance = np.minimum(
            np.maximum(np.abs(across) - radius, np.abs(down) - arm),
            np.maximum(np.abs(across) - arm, np.abs(down) - radius),
        )
    elif shape == "triangle":  # equilateral, pointing up; exact signed distance
        root3 = math.sqrt(3.0)
        x = np.abs(across) - radius
        y = -down + radius / root3
        flip = x + root3 * y > 0
        x, y = np.where(flip, (x - root3 * y) / 2, x), np.where(flip, (-root3 * x - y) / 2, y)
        x = x - np.clip(x, -2 * radius, 0)
        distance = -np.hypot(x, y) * np.sign(y)
    else:
        raise ConfigError(f"unknown distractor shape {shape!r}")
    return np.clip(0.5 - distance, 0, 1).astype(np.float32)


def _paint(frames: np.ndarray, centres: np.ndarray, reach: float, alpha_of, colour) -> None:
    """Blend one shape into each frame (centres: one (x, y) per frame), touching only a window around it.

    Painting whole frames would be several times slower; `reach` bounds the shape's extent from its centre.
    """
    count, size = frames.shape[0], frames.shape[1]
    width = min(size, int(math.ceil(2 * reach)) + 3)
    centres = np.asarray(centres, np.float32).reshape(count, 2)
    origin = np.clip(np.floor(centres - reach).astype(np.int64) - 1, 0, size - width)
    steps = np.arange(width)
    columns = origin[:, 0, None] + steps
    rows = origin[:, 1, None] + steps
    where = (np.arange(count)[:, None, None], rows[:, :, None], columns[:, None, :])
    window = frames[where]
    across = (columns + np.float32(0.5) - centres[:, 0, None])[:, None, :]
    down = (rows + np.float32(0.5) - centres[:, 1, None])[:, :, None]
    alpha = alpha_of(across, down).astype(np.float32)
    window += alpha[..., None] * (np.asarray(colour, np.float32) - window)
    frames[where] = window


def _seen_from_moved_camera(frames: np.ndarray, look: SyntheticLook) -> np.ndarray:
    """The frames as the look's camera sees them, moved across, down and back from the train camera: resampled
    bilinearly, with the floor beyond the table's edge."""
    size = frames.shape[1]

    def sampled(shift: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Along one axis: the first of the two source pixels, its neighbour's weight, and what lies off the table."""
        source = (np.arange(size) + 0.5 - size / 2) * look.camera_distance + size / 2 + shift * size - 0.5
        first = np.clip(np.floor(source), 0, size - 2).astype(np.int64)
        weight = np.clip(source - first, 0, 1).astype(np.float32)
        return first, weight, (source < -0.5) | (source > size - 0.5)

    (column, across, off_x), (row, down, off_y) = sampled(look.camera_shift[0]), sampled(look.camera_shift[1])
    rows = frames[:, row] * (1 - down)[:, None, None] + frames[:, row + 1] * down[:, None, None]
    seen = rows[:, :, column] * (1 - across)[:, None] + rows[:, :, column + 1] * across[:, None]
    seen[:, off_y] = FLOOR_COLOUR
    seen[:, :, off_x] = FLOOR_COLOUR
    return seen


def _render(
    stage: _Stage,
    trajectory: Trajectory,
    distractors: list[tuple[DistractorStyle, np.ndarray]],
    noise_rng: np.random.Generator,
) -> np.ndarray:
    look, size = stage.look, trajectory.size
    table = stage.table.copy()[None]
    goal_half = trajectory.goal_half_size
    inner_half = goal_half - max(1.0, GOAL_BORDER_WIDTH * size)
    goal_centre = trajectory.goal_centre[None]
    goal_darker = np.multiply(look.goal_colour, 0.65)
    _paint(table, goal_centre, goal_half, lambda a, d: 0.45 * _square_alpha(a, d, inner_half), look.goal_colour)
    border = lambda a, d: _square_alpha(a, d, goal_half) - _square_alpha(a, d, inner_half)  # noqa: E731
    _paint(table, goal_centre, goal_half, border, goal_darker)

    def paint_distractor(images: np.ndarray, style: DistractorStyle, path: np.ndarray) -> None:
        radius = style.radius * size
        shape = lambda a, d: _shape_alpha(style.shape, a, d, radius)  # noqa: E731
        _paint(images, path, DISTRACTOR_REACH * radius + 1, shape, style.colour)

    for style, path in distractors:
        if not style.moving:  # drawn once, on the table every frame shares
            paint_distractor(table, style, path[:1])
    frames = np.repeat(table, len(trajectory.object_centres), axis=0)
    for style, path in distractors:
        if style.moving:
            paint_distractor(frames, style, path)

    object_half = trajectory.object_half_size
    top_half = object_half - max(1.0, 0.02 * size)
    centres = trajectory.object_centres
    object_edge_colour = np.multiply(look.object_colour, 0.7)
    _paint(frames, centres, object_half, lambda a, d: _square_alpha(a, d, object_half), object_edge_colour)
    _paint(frames, centres, object_half, lambda a, d: _square_alpha(a, d, top_half), look.object_colour)

    radius = trajectory.gripper_radius
    hub_colour = np.clip(np.multiply(look.gripper_colour, 0.6) + 40.0, 0, 255)
    for part_radius, colour in ((radius, look.gripper_colour), (0.45 * radius, hub_colour)):
        _paint(
            frames,
            trajectory.gripper_centres,
            part_radius + 1,
            lambda a, d: np.clip(part_radius + 0.5 - np.hypot(a, d), 0, 1),
            colour,
        )

    if look.camera_moved:
        frames = _seen_from_moved_camera(frames, look)
    frames *= stage.lighting
    frames += noise_rng.standard_normal(frames.shape, dtype=np.float32) * np.float32(SENSOR_NOISE)
    np.clip(frames, 0, 255, out=frames)
    return np.rint(frames, out=frames).astype(np.uint8)


def _require_integer(name: str, value, smallest: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < smallest:
        raise ConfigError(f"{name} must be an integer of at least {smallest}, got {value!r}")
    return int(value)


def synthesize(
    num_demos: int,
    condition: str = "train",
    seed: int = 0,
    size: int = 96,
    min_frames: int = 40,
    max_frames: int = 80,
    fps: float = 10.0,
    task: str = "push-block",
) -> list[Demo]:
    """`num_demos` labelled push-block demos seen in `condition`.

    `condition` is "train", "unseen", a preset or a seed for a random look ("random:7"
    or "7"; demos/conditions.py); it changes the look only, so demos of one seed share motion and labels across
    conditions. `task` is the name written into each Demo; the scene is always a
    block pushed into a goal. The same arguments give byte-identical frames.
    """
    num_demos = _require_integer("num_demos", num_demos, 1)
    seed = _require_integer("seed", seed, 0)
    size = _require_integer("size", size, SMALLEST_SIZE)
    min_frames = _require_integer("min_frames", min_frames, FEWEST_FRAMES)
    max_frames = _require_integer("max_frames", max_frames, min_frames)
    if not isinstance(fps, (int, float, np.number)) or not fps > 0:
        raise ConfigError(f"fps must be a positive number, got {fps!r}")
    if not isinstance(task, str) or not task:
        raise ConfigError(f"task must be a non-empty name, got {task!r}")
    parsed = parse_condition(condition)
    stage = _stage(synthetic_look_for(condition), size)
    # Distractor placement depends on the look as well as the demo; 0 marks a named look ("unseen", the
    # "distractors" preset: the same objects in the same places), n + 1 "random:n".
    look_key = 0 if parsed.look_seed is None else parsed.look_seed + 1

    demos = []
    for index in range(num_demos):
        trajectory = plan_trajectory(seed, index, size, min_frames, max_frames)
        distractor_rng = np.random.default_rng([_DISTRACTOR_STREAM, look_key, seed, index])
        distractors = place_distractors(stage.look.distractors, trajectory, distractor_rng)
        noise_rng = np.random.default_rng([_NOISE_STREAM, seed, index])
        success = trajectory.success
        demos.append(
            Demo(
                frames=_render(stage, trajectory, distractors, noise_rng),
                success=success,
                fps=float(fps),
                task=task,
                condition=str(condition),
                name=f"demo_{index:03d}",
                source=SOURCE,
                metadata={"seed": seed, "demo_index": index, "first_success": int(np.argmax(success))},
            )
        )
    return demos
