"""A render-only copy of a task's scene, dressed in a condition's look.

The physics runs on Meta-World's own model, untouched. The look is applied to
a second model compiled from the same XML (extra bodies only appended), and
each frame copies the physical state into it before rendering. A condition
therefore cannot change a trajectory or a label, by construction.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from tasksuccess.sim.conditions import Lighting, Look

TABLE_MATERIAL = "table_wood"
FLOOR_MATERIAL = "basic_floor"
WALL_MATERIAL = "wall_metal"


def texture_folder() -> Path:
    import metaworld

    return Path(metaworld.__file__).parent / "assets" / "textures"


def texture_file(name: str) -> Path:
    folder = texture_folder()
    for candidate in (folder / f"{name}.png", folder / f"{name}.jpeg", folder / name):
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f"{folder}: no texture named {name!r}")


def _tint(rgba, tint) -> list[float]:
    return [float(rgba[0]) * tint[0], float(rgba[1]) * tint[1], float(rgba[2]) * tint[2], float(rgba[3])]


def _set_colour_texture(material, texture_name: str) -> None:
    """Point the material's colour (RGB) texture slot at `texture_name` ('' for none)."""
    import mujoco

    textures = list(material.textures)
    textures[int(mujoco.mjtTextureRole.mjTEXROLE_RGB)] = texture_name
    material.textures = textures


def _retexture(spec, material_name: str, texture: str | None, tint, texture_type) -> None:
    material = spec.material(material_name)
    if material is None:
        return
    if texture is not None:
        added = spec.add_texture(name=f"look_{material_name}", type=texture_type, file=str(texture_file(texture)))
        _set_colour_texture(material, added.name)
    material.rgba = _tint(material.rgba, tint)


def _turned(direction, yaw_degrees: float, tilt: float) -> list[float]:
    """The light direction turned about the vertical axis, its downward part scaled by `tilt`."""
    x, y, z = (float(value) for value in direction)
    angle = math.radians(yaw_degrees)
    turned = [x * math.cos(angle) - y * math.sin(angle), x * math.sin(angle) + y * math.cos(angle), z * tilt]
    norm = math.sqrt(sum(value * value for value in turned)) or 1.0
    return [value / norm for value in turned]


def _add_distractors(spec, look: Look) -> None:
    """Static bodies appended to the world: no joint, no collision, so nothing can touch them."""
    import mujoco

    for index, distractor in enumerate(look.distractors):
        body = spec.worldbody.add_body(name=f"look_distractor_{index}", pos=list(distractor.position))
        geom = body.add_geom(
            name=f"look_distractor_{index}_geom",
            type=getattr(mujoco.mjtGeom, f"mjGEOM_{distractor.shape.upper()}"),
            size=list(distractor.size),
            rgba=list(distractor.rgba),
            contype=0,
            conaffinity=0,
            group=1,
        )
        if distractor.texture is not None:
            texture = spec.add_texture(
                name=f"look_distractor_{index}_texture",
                type=mujoco.mjtTexture.mjTEXTURE_CUBE,
                file=str(texture_file(distractor.texture)),
            )
            material = spec.add_material(name=f"look_distractor_{index}_material", rgba=list(distractor.rgba))
            _set_colour_texture(material, texture.name)
            geom.material = material.name


def dress(spec, look: Look) -> None:
    """Apply every visual choice of `look` to a spec; nothing that moves is touched."""
    import mujoco

    _retexture(spec, TABLE_MATERIAL, look.table_texture, look.table_tint, mujoco.mjtTexture.mjTEXTURE_CUBE)
    _retexture(spec, FLOOR_MATERIAL, look.floor_texture, look.floor_tint, mujoco.mjtTexture.mjTEXTURE_2D)
    if look.wall_colour is not None:
        wall = spec.material(WALL_MATERIAL)
        if wall is not None:
            _set_colour_texture(wall, "")
            wall.rgba = [*look.wall_colour, 1.0]
    if look.background is not None:
        for texture in spec.textures:
            if texture.type == mujoco.mjtTexture.mjTEXTURE_SKYBOX:
                texture.builtin = mujoco.mjtBuiltin.mjBUILTIN_GRADIENT
                texture.rgb1 = list(look.background[0])
                texture.rgb2 = list(look.background[1])
    lighting = look.lighting
    if lighting != Lighting():
        _relight(spec, lighting)
    _add_distractors(spec, look)


def _relight(spec, lighting: Lighting) -> None:
    for light in spec.lights:
        light.dir = _turned(light.dir, lighting.yaw_degrees, lighting.tilt)
        light.diffuse = [float(value) * colour * lighting.brightness for value, colour in zip(light.diffuse, lighting.colour)]
        light.specular = [float(value) * colour * lighting.brightness for value, colour in zip(light.specular, lighting.colour)]
    spec.visual.headlight.ambient = list(lighting.ambient)


class LookScene:
    """The scene as the camera sees it under one look, following a physics model it never changes."""

    def __init__(self, xml_path: str, physics_model, look: Look) -> None:
        import mujoco

        self._mujoco = mujoco
        spec = mujoco.MjSpec.from_file(str(xml_path))
        dress(spec, look)
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self._bodies = physics_model.nbody
        self._check_same_layout(physics_model)

    def _check_same_layout(self, physics_model) -> None:
        """The copy must share the physics model's bodies and state layout, or frames would lie."""
        model = self.model
        same = (
            model.nq == physics_model.nq
            and model.nmocap == physics_model.nmocap
            and model.nsite == physics_model.nsite
            and model.nbody >= physics_model.nbody
            and all(model.body(index).name == physics_model.body(index).name for index in range(self._bodies))
        )
        if not same:
            raise RuntimeError("the dressed scene does not match the physics model's layout; this is a bug")

    def follow(self, physics_model, physics_data) -> None:
        """Copy the physical state (and Meta-World's per-reset object placements) into the copy."""
        mujoco = self._mujoco
        model, data = self.model, self.data
        model.body_pos[: self._bodies] = physics_model.body_pos
        model.body_quat[: self._bodies] = physics_model.body_quat
        model.site_pos[:] = physics_model.site_pos
        data.qpos[:] = physics_data.qpos
        data.mocap_pos[:] = physics_data.mocap_pos
        data.mocap_quat[:] = physics_data.mocap_quat
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_camlight(model, data)

    def matches_physics(self, physics_data) -> bool:
        """Whether the copy's geometry sits where the physics puts it (a self-check for tests)."""
        return bool(np.array_equal(self.data.xpos[: self._bodies], physics_data.xpos[: self._bodies]))
