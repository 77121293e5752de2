"""Scene conditions: how a scene looks, never how it behaves.

A condition name ("train", "unseen", a preset, "random:SEED") and a seed give a
`Look`. A look only holds visual choices (textures, colours, lights, camera
offset, visual-only distractor objects), so a condition cannot change the
physics or the labels; `scene.py` applies it to a render-only copy of the model.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field, replace

import numpy as np

from tasksuccess.errors import ConfigError
from tasksuccess.sim.camera import CameraShift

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

# Table-top spots (x, y) at the table's edges, clear of every task's objects and of
# the robot's usual path, yet inside the task cameras' view.
DISTRACTOR_SPOTS = (
    (0.42, 0.50), (0.45, 0.78), (0.36, 0.98), (-0.40, 0.98),
    (0.30, 0.38), (-0.45, 0.80), (0.55, 0.64), (0.18, 1.00),
)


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


def _fixed_distractors() -> tuple[Distractor, ...]:
    return (
        Distractor("box", (0.04, 0.04, 0.04), (0.42, 0.50, 0.04), (0.9, 0.2, 0.2, 1.0)),
        Distractor("cylinder", (0.035, 0.06, 0.0), (0.45, 0.78, 0.06), (0.2, 0.4, 0.9, 1.0)),
        Distractor("sphere", (0.045, 0.0, 0.0), (-0.40, 0.98, 0.045), (0.95, 0.85, 0.2, 1.0)),
    )


PRESETS: dict[str, tuple[str, Look]] = {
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
        "only the camera moves: 6 degrees round, 4 degrees down, 4 cm aside",
        Look("camera", camera_shift=CameraShift(lookat=(0.04, -0.03, 0.0), distance=0.05,
                                                azimuth=6.0, elevation=-4.0)),
    ),
    "distractors": (
        "only three distractor objects are added on the table",
        Look("distractors", distractors=_fixed_distractors()),
    ),
}

CONDITIONS = {
    "train": "Meta-World's own look, the same for every demo (goal markers hidden)",
    "unseen": "for each task and seed a clearly different look: textures, colours, lights, "
              "camera moved a few degrees and centimetres, 1-4 distractor objects",
    **{name: description for name, (description, _) in PRESETS.items()},
    "random:SEED": "a look drawn at random like 'unseen', from SEED alone (the same for every task and seed)",
}


def list_conditions() -> dict[str, str]:
    return dict(CONDITIONS)


def _colour(rng: np.random.Generator, low: float, high: float) -> Colour:
    return tuple(float(value) for value in rng.uniform(low, high, size=3))


def _signed(rng: np.random.Generator, low: float, high: float) -> float:
    return float(rng.choice((-1.0, 1.0)) * rng.uniform(low, high))


def _resting_height(shape: str, size: tuple[float, float, float]) -> float:
    """Centre height that stands the upright shape on the table top (z = 0), in MuJoCo's size convention."""
    radius, second, third = size
    return {"box": third, "ellipsoid": third, "sphere": radius, "cylinder": second, "capsule": radius + second}[shape]


def _random_distractors(rng: np.random.Generator) -> tuple[Distractor, ...]:
    count = int(rng.integers(1, 5))
    spots = rng.choice(len(DISTRACTOR_SPOTS), size=count, replace=False)
    distractors = []
    for spot in spots:
        x, y = DISTRACTOR_SPOTS[int(spot)]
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


def random_look(condition: str, rng: np.random.Generator) -> Look:
    """A look unlike the train look in every visual factor at once."""
    top = _colour(rng, 0.05, 0.9)
    return Look(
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
        distractors=_random_distractors(rng),
    )


def _stable_hash(text: str) -> int:
    return zlib.crc32(text.encode("utf-8"))


_LOOK_STREAM = 7  # keeps look draws apart from placement draws that use the same seed


def look_for(condition: str, task: str, seed: int) -> Look:
    """The look of `condition`; 'unseen' differs per task and seed, the others do not."""
    name = condition.strip().lower()
    if name == "train":
        return Look("train")
    if name == "unseen":
        return random_look("unseen", np.random.default_rng([_LOOK_STREAM, _stable_hash(task), int(seed)]))
    if name in PRESETS:
        return replace(PRESETS[name][1])
    if name.startswith("random:"):
        text = name.split(":", 1)[1]
        try:
            look_seed = int(text)
        except ValueError:
            raise ConfigError(f"condition {condition!r}: the part after 'random:' must be an integer seed") from None
        if look_seed < 0:
            raise ConfigError(f"condition {condition!r}: the seed must not be negative")
        return random_look(f"random:{look_seed}", np.random.default_rng([_LOOK_STREAM, look_seed]))
    options = ", ".join(CONDITIONS)
    raise ConfigError(f"unknown condition {condition!r}; choose one of: {options}")
