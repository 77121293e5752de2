"""Scene conditions: how a scene looks, never how it behaves.

A condition name ("train", "unseen", a preset, "random:SEED"; read by
demos/conditions.py, which the synthetic demos share) and a seed give a `Look`. A look only holds visual choices (textures, colours, lights, camera
offset, visual-only distractor objects), so a condition cannot change the
physics or the labels; `scene.py` applies it to a render-only copy of the model.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field, replace

import numpy as np

from tasksuccess.demos.conditions import PRESETS, RANDOM, TRAIN, UNSEEN, parse_condition
from tasksuccess.sim.camera import CameraPose, CameraShift

Colour = tuple[float, float, float]

# Meta-World's own texture files (metaworld/assets/textures), chosen to look unlike
# the train scene's brown wood table and grey tiled floor.
UNSEEN_TABLE_TEXTURES = (
    "granite", "marble", "brick1", "navy_blue", "plaster1", "metal1",
    "light_wood_v2", "wood_light", "floor1", "light_wood",
)
UNSEEN_FLOOR_TEXTURES = ("wood4", "darkwood", "brick1", "light_wood", "marble", "navy_blue", "wood")
DISTRACTOR_TEXTURES = ("tennis", "brick1", "metal2", "wood4", "granite", "navy_blue")
DISTRACTOR_SHAPES = ("box", "sphere", "cylinder", "capsule", "ellipsoid")

# Table-top spots (x, y) towards the table's ends, clear of every task's objects and of
# the robot's path; each look keeps those its camera sees away from the frame's centre.
DISTRACTOR_SPOTS = tuple((x, y) for x in (-0.6, -0.48, -0.36, 0.36, 0.48, 0.6) for y in (0.3, 0.45, 0.6, 0.75, 0.9))
SPOT_HEIGHT = 0.04
FRAME_MARGIN = 0.12  # keep a distractor this far (of the half-frame) inside the edge
CLEAR_CENTRE = 0.3  # and this far from the centre, where the task happens


@dataclass(frozen=True)
class Distractor:
    """A visual-only object on the table (no collisions, no joint)."""

    shape: str
    size: tuple[float, float, float]
    position: tuple[float, float, float]
    rgba: tuple[float, float, float, float]
    texture: str | None = None


@dataclass(frozen=True)
class Lighting:
    """Directional lights turned about the vertical, tinted and scaled; the headlight's ambient part."""

    yaw_degrees: float = 0.0
    tilt: float = 1.0  # scales how steeply the lights point down
    colour: Colour = (1.0, 1.0, 1.0)
    brightness: float = 1.0
    ambient: Colour = (0.4, 0.4, 0.4)


@dataclass(frozen=True)
class Look:
    """Every visual choice of a condition; None keeps Meta-World's own look."""

    condition: str
    table_texture: str | None = None
    table_tint: Colour = (1.0, 1.0, 1.0)
    floor_texture: str | None = None
    floor_tint: Colour = (1.0, 1.0, 1.0)
    wall_colour: Colour | None = None
    background: tuple[Colour, Colour] | None = None  # (top, bottom) of the sky gradient
    lighting: Lighting = field(default_factory=Lighting)
    camera_shift: CameraShift = field(default_factory=CameraShift)
    distractors: tuple[Distractor, ...] = ()

    def describe(self) -> dict:
        """A JSON-friendly record of the look, for demo.json."""
        return {
            "table_texture": self.table_texture,
            "floor_texture": self.floor_texture,
            "wall_colour": self.wall_colour,
            "background": self.background,
            "light_yaw_degrees": round(self.lighting.yaw_degrees, 2),
            "light_colour": self.lighting.colour,
            "camera_shift": {
                "azimuth": round(self.camera_shift.azimuth, 2),
                "elevation": round(self.camera_shift.elevation, 2),
                "distance": round(self.camera_shift.distance, 3),
                "lookat": [round(value, 3) for value in self.camera_shift.lookat],
            },
            "distractors": [distractor.shape for distractor in self.distractors],
        }


def visible_spots(camera: CameraPose) -> list[tuple[float, float]]:
    """Distractor spots inside the frame and off its centre; every spot when the camera sees none."""
    seen = []
    for x, y in DISTRACTOR_SPOTS:
        where = camera.image_position((x, y, SPOT_HEIGHT))
        if where is None:
            continue
        inside = max(abs(where[0]), abs(where[1])) <= 1.0 - FRAME_MARGIN
        if inside and (where[0] ** 2 + where[1] ** 2) ** 0.5 >= CLEAR_CENTRE:
            seen.append((x, y))
    return seen or list(DISTRACTOR_SPOTS)


_FIXED_DISTRACTORS = (
    Distractor("box", (0.04, 0.04, 0.04), (0.0, 0.0, 0.04), (0.9, 0.2, 0.2, 1.0)),
    Distractor("cylinder", (0.035, 0.06, 0.0), (0.0, 0.0, 0.06), (0.2, 0.4, 0.9, 1.0)),
    Distractor("sphere", (0.045, 0.0, 0.0), (0.0, 0.0, 0.045), (0.95, 0.85, 0.2, 1.0)),
)


def _fixed_distractors(camera: CameraPose) -> tuple[Distractor, ...]:
    """The preset's three objects, on spots spread over what this task's camera sees."""
    spots = visible_spots(camera)
    picks = [spots[index] for index in sorted({round(k * (len(spots) - 1) / 2) for k in range(3)})]
    return tuple(
        replace(distractor, position=(x, y, distractor.position[2]))
        for distractor, (x, y) in zip(_FIXED_DISTRACTORS, picks)
    )


PRESET_LOOKS: dict[str, tuple[str, Look]] = {
    "textures": (
        "only the table and floor textures change (granite table, dark wood floor)",
        Look("textures", table_texture="granite", floor_texture="darkwood"),
    ),
    "colours": (
        "only the wall and background colours change (teal wall, dusk-blue background)",
        Look("colours", wall_colour=(0.1, 0.55, 0.5), background=((0.15, 0.2, 0.45), (0.35, 0.3, 0.5))),
    ),
    "lighting": (
        "only the lights change: dim, warm and from the side",
        Look("lighting", lighting=Lighting(yaw_degrees=110.0, tilt=0.5, colour=(1.0, 0.75, 0.45),
                                           brightness=0.8, ambient=(0.18, 0.15, 0.12))),
    ),
    "camera": (
        "only the camera moves: 6 degrees round, 4 degrees down, 5 cm aside and 5 cm back",
        Look("camera", camera_shift=CameraShift(lookat=(0.04, -0.03, 0.0), distance=0.05,
                                                azimuth=6.0, elevation=-4.0)),
    ),
    "distractors": (
        "only three distractor objects are added on the table (placed where the task's camera sees them)",
        Look("distractors"),  # the objects are placed per task camera in look_for
    ),
}

DESCRIPTIONS = {
    TRAIN: "Meta-World's own look, the same for every demo (goal markers hidden)",
    UNSEEN: "for each task and seed a clearly different look: textures, colours, lights, "
            "camera moved a few degrees and centimetres, 1-4 distractor objects",
    **{name: PRESET_LOOKS[name][0] for name in PRESETS},
    "random:SEED": "a look drawn at random like 'unseen', from SEED alone (the same whatever the generation seed)",
}


def list_conditions() -> dict[str, str]:
    return dict(DESCRIPTIONS)


def _colour(rng: np.random.Generator, low: float, high: float) -> Colour:
    return tuple(float(value) for value in rng.uniform(low, high, size=3))


def _signed(rng: np.random.Generator, low: float, high: float) -> float:
    return float(rng.choice((-1.0, 1.0)) * rng.uniform(low, high))


def _resting_height(shape: str, size: tuple[float, float, float]) -> float:
    """Centre height that stands the upright shape on the table top (z = 0), in MuJoCo's size convention."""
    radius, second, third = size
    return {"box": third, "ellipsoid": third, "sphere": radius, "cylinder": second, "capsule": radius + second}[shape]


def _random_distractors(rng: np.random.Generator, camera: CameraPose) -> tuple[Distractor, ...]:
    spots = visible_spots(camera)
    count = min(int(rng.integers(1, 5)), len(spots))
    chosen = rng.choice(len(spots), size=count, replace=False)
    distractors = []
    for spot in chosen:
        x, y = spots[int(spot)]
        shape = str(rng.choice(DISTRACTOR_SHAPES))
        radius = float(rng.uniform(0.025, 0.045))
        height = float(rng.uniform(0.03, 0.07))
        size = {
            "box": (radius, float(rng.uniform(0.025, 0.045)), height),
            "sphere": (radius, 0.0, 0.0),
            "cylinder": (radius, height, 0.0),
            "capsule": (radius * 0.8, height * 0.6, 0.0),
            "ellipsoid": (radius, radius * float(rng.uniform(0.6, 1.4)), height),
        }[shape]
        resting_height = _resting_height(shape, size)
        texture = str(rng.choice(DISTRACTOR_TEXTURES)) if rng.random() < 0.35 else None
        rgba = (*_colour(rng, 0.1, 1.0), 1.0)
        position = (x + float(rng.uniform(-0.03, 0.03)), y + float(rng.uniform(-0.03, 0.03)), resting_height)
        distractors.append(Distractor(shape, size, position, rgba, texture))
    return tuple(distractors)


def random_look(condition: str, rng: np.random.Generator, camera: CameraPose) -> Look:
    """A look unlike the train look in every visual factor at once; `camera` is the task's own."""
    top = _colour(rng, 0.05, 0.9)
    look = Look(
        condition=condition,
        table_texture=str(rng.choice(UNSEEN_TABLE_TEXTURES)),
        table_tint=_colour(rng, 0.55, 1.0),
        floor_texture=str(rng.choice(UNSEEN_FLOOR_TEXTURES)),
        floor_tint=_colour(rng, 0.5, 1.0),
        wall_colour=_colour(rng, 0.05, 0.95),
        background=(top, tuple(float(np.clip(value + rng.uniform(-0.2, 0.2), 0, 1)) for value in top)),
        lighting=Lighting(
            yaw_degrees=float(rng.uniform(30.0, 330.0)),
            tilt=float(rng.uniform(0.4, 1.6)),
            colour=_colour(rng, 0.55, 1.0),
            brightness=float(rng.uniform(0.6, 1.4)),
            ambient=tuple(float(value) for value in rng.uniform(0.08, 0.3) * np.array(_colour(rng, 0.7, 1.0))),
        ),
        camera_shift=CameraShift(
            lookat=(_signed(rng, 0.02, 0.05), _signed(rng, 0.02, 0.05), float(rng.uniform(-0.02, 0.02))),
            distance=_signed(rng, 0.02, 0.06),
            azimuth=_signed(rng, 3.0, 8.0),
            elevation=_signed(rng, 2.0, 5.0),
        ),
    )
    return replace(look, distractors=_random_distractors(rng, camera.moved(look.camera_shift)))


def _stable_hash(text: str) -> int:
    return zlib.crc32(text.encode("utf-8"))


_LOOK_STREAM = 7  # keeps look draws apart from placement draws that use the same seed


def look_for(condition: str | int, task: str, seed: int, camera: CameraPose) -> Look:
    """The look of `condition` for a task seen by `camera`; only 'unseen' also depends on the seed."""
    parsed = parse_condition(condition)
    if parsed.kind == TRAIN:
        return Look(TRAIN)
    if parsed.kind == UNSEEN:
        rng = np.random.default_rng([_LOOK_STREAM, _stable_hash(task), int(seed)])
        return random_look(UNSEEN, rng, camera)
    if parsed.kind == RANDOM:
        return random_look(parsed.name, np.random.default_rng([_LOOK_STREAM, parsed.look_seed]), camera)
    look = PRESET_LOOKS[parsed.kind][1]
    return replace(look, distractors=_fixed_distractors(camera)) if parsed.kind == "distractors" else look
