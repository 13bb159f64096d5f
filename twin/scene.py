"""Scene assembly with MuJoCo's own model editing (``mujoco.MjSpec``): the chair, a room
(generated, or a user's MJCF file attached the way MuJoCo attaches models) and people.

A user room is parsed on its own with ``MjSpec.from_file`` — its ``<compiler>`` settings
(angle unit, degrees being the MJCF default; euler sequence; meshdir and texturedir),
relative asset paths and ``<include>`` files are read as MuJoCo reads that file alone —
and then attached into a frame of the scene with ``MjSpec.attach``, which keeps what the
child's compiler settings made of it. (Merging the file into one MJCF tree, as
``dm_control.mjcf`` does, reads its angles with the scene's compiler settings: a room in
degrees came out rotated by radians.) The chair's file is attached the same way, and its
``<option>`` (timestep, integrator) is the scene's: the chair's physics is what its θ was
identified on. A user room's own ``<option>``, ``<size>``, ``<visual>`` and ``<statistic>``
are not used.

Geom groups: 0 walls and furniture, 1 people, 2 floor and floor patches, 3 the chair.
The laser sees groups 0–2. Collision bits: obstacles use contype = conaffinity = 3 so that
they meet both the chair's wheels (bit 1) and its footprint box (bit 2); the floor uses 1.
A user room's geoms are sorted into these: a plane, a height field, or a geom whose top is
at most :data:`FLOOR_TOP` above z = 0 is floor (it carries the chair, it cannot block it);
every other geom is an obstacle, whatever group or collision bits the file gave it. A room
without a floor gets a plane at z = 0. Its names are prefixed with :data:`ROOM_PREFIX`.

A generated room (:class:`twin.scenario.RoomSpec`) is built in its own frame, rotated by
``RoomSpec.rotation`` about the world origin; its fields are in that room frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from wheelchair_twin.twin.chair import ChairParameters, chair_mjcf
from wheelchair_twin.twin.errors import InputError
from wheelchair_twin.twin.scenario import Box, RoomSpec, Scenario

CHAIR_PREFIX = "wheelchair/"
ROOM_PREFIX = "room/"
#: a user geom whose top is at most this high (m) is floor, not an obstacle
FLOOR_TOP = 0.01
WALL_RGBA = (0.86, 0.84, 0.78, 1.0)
FLOOR_RGBA = (0.55, 0.5, 0.45, 1.0)
PERSON_RGBA = (0.8, 0.3, 0.2, 1.0)
FURNITURE_RGBA = (0.55, 0.4, 0.3, 1.0)
PATCH_RGBA = (0.6, 0.75, 0.9, 1.0)
_G = mujoco.mjtGeom
OBSTACLE = {"group": 0, "contype": 3, "conaffinity": 3}
FLOOR = {"group": 2, "contype": 1, "conaffinity": 1}


@dataclass
class SceneModel:
    """The assembled scene: the model spec, obstacle geom names and the person bodies."""

    spec: mujoco.MjSpec
    obstacles: list[str]
    people: list[str]


def _parse(path: Path, field: str, *, source: str | Path | None = None) -> mujoco.MjSpec:
    """``MjSpec.from_file`` with a missing or broken file as :class:`InputError`."""
    if not path.exists():
        raise InputError(source or path, field, f"MJCF file not found: {path}")
    try:
        return mujoco.MjSpec.from_file(str(path))
    except ValueError as exc:
        raise InputError(path, field, f"not a valid MJCF file ({_one_line(exc)})") from None


def _one_line(exc: Exception) -> str:
    return " ".join(str(exc).split())


def load_chair(scenario: Scenario) -> mujoco.MjSpec:
    """The chair's spec: the scenario's own file, else the default one with its occupant."""
    if scenario.chair_xml is not None:
        return _parse(Path(scenario.chair_xml), "chair.xml")
    params = ChairParameters(occupant_mass=scenario.occupant_mass)
    return mujoco.MjSpec.from_string(chair_mjcf(params))


def build(scenario: Scenario) -> SceneModel:
    """Chair + room (+ people) as one model spec (module doc)."""
    chair = load_chair(scenario)
    spec = mujoco.MjSpec()
    spec.modelname = scenario.name
    spec.option = chair.option
    spec.compiler.degree = False  # what is added here is in radians
    spec.visual.headlight.ambient = (0.4, 0.4, 0.4)
    _attach_chair(spec, chair, scenario)
    if scenario.mjcf is not None:
        obstacles = _attach_user_room(spec, Path(scenario.mjcf))
    else:
        obstacles = _generate_room(spec, scenario.room)
    people = []
    for i, person in enumerate(scenario.people):
        name = "person" if i == 0 else f"person_{i}"  # the first keeps its old name
        p0 = person.position(0.0)
        body = spec.worldbody.add_body(name=name, mocap=True, pos=[p0[0], p0[1], 0.0])
        r = person.radius
        body.add_geom(name=name, type=_G.mjGEOM_CAPSULE, size=[r, 0.8, 0.0],
                      pos=[0.0, 0.0, 0.85 + r], rgba=PERSON_RGBA, group=1, contype=3,
                      conaffinity=3)
        obstacles.append(name)
        people.append(name)
    return SceneModel(spec, obstacles, people)


def compile_scene(scene: SceneModel, source: str | Path) -> mujoco.MjModel:
    """The compiled model; a scene MuJoCo refuses is :class:`InputError` on ``source``."""
    try:
        return scene.spec.compile()
    except ValueError as exc:
        raise InputError(source, "mjcf", f"MuJoCo cannot compile the scene: "
                         f"{_one_line(exc)}") from None


def _attach_chair(spec: mujoco.MjSpec, chair: mujoco.MjSpec, scenario: Scenario) -> None:
    """The chair at its start pose: a free body ``wheelchair/`` on the floor there, and
    in it the chair's world body contents (its own free joint removed), names prefixed."""
    body = chair.body("chair")
    root = [j for j in chair.joints if j.name == "chair_root"]
    if body is None or not root or root[0].type != mujoco.mjtJoint.mjJNT_FREE \
            or root[0].parent.name != "chair":
        raise InputError(scenario.chair_xml or "<chair>", "chair_root",
                         "the chair MJCF needs a freejoint named chair_root on body 'chair'")
    chair.delete(root[0])
    x, y, psi = (float(v) for v in scenario.start)
    base = spec.worldbody.add_body(name=CHAIR_PREFIX, pos=[x, y, 0.0],
                                   quat=[math.cos(psi / 2), 0.0, 0.0, math.sin(psi / 2)])
    base.add_freejoint(name=CHAIR_PREFIX + "root")
    spec.attach(chair, prefix=CHAIR_PREFIX, frame=base.add_frame())


def _attach_user_room(spec: mujoco.MjSpec, path: Path) -> list[str]:
    """Parse the user's room on its own, sort its geoms into floor and obstacles (module
    doc), attach it; the names of its obstacle geoms."""
    room = _parse(path, "room.mjcf")
    names = {g.name for g in room.geoms if g.name}
    for i, g in enumerate(room.geoms):
        if not g.name:
            k = i
            while f"geom{k}" in names:
                k += 1
            g.name = f"geom{k}"
            names.add(g.name)
    try:
        alone = room.compile()
    except ValueError as exc:
        raise InputError(path, "room.mjcf", f"MuJoCo cannot compile the room "
                         f"({_one_line(exc)})") from None
    data = mujoco.MjData(alone)
    mujoco.mj_kinematics(alone, data)
    floors, obstacles = [], []
    for g in range(alone.ngeom):
        name = alone.geom(g).name
        (floors if _is_floor(alone, data, g) else obstacles).append(name)
    for name in floors:
        _set(room.geom(name), FLOOR)
    for name in obstacles:
        _set(room.geom(name), OBSTACLE)
    if not any(_top(alone, data, g) >= -FLOOR_TOP for g in range(alone.ngeom)
               if alone.geom(g).name in floors):
        spec.worldbody.add_geom(name="floor", type=_G.mjGEOM_PLANE, size=[50.0, 50.0, 0.1],
                                rgba=FLOOR_RGBA, **FLOOR)
    spec.attach(room, prefix=ROOM_PREFIX, frame=spec.worldbody.add_frame())
    return [ROOM_PREFIX + n for n in obstacles]


def _set(geom, values: dict) -> None:
    for k, v in values.items():
        setattr(geom, k, v)


def _top(m: mujoco.MjModel, d: mujoco.MjData, g: int) -> float:
    """Highest z of geom ``g``'s world-aligned bounding box (a plane: its height)."""
    if m.geom_type[g] == _G.mjGEOM_PLANE:
        return float(d.geom_xpos[g][2])
    rot = d.geom_xmat[g].reshape(3, 3)
    centre = d.geom_xpos[g] + rot @ m.geom_aabb[g, :3]
    half = np.abs(rot) @ m.geom_aabb[g, 3:]
    return float(centre[2] + half[2])


def _is_floor(m: mujoco.MjModel, d: mujoco.MjData, g: int) -> bool:
    if m.geom_type[g] in (_G.mjGEOM_PLANE, _G.mjGEOM_HFIELD):
        return True
    return _top(m, d, g) <= FLOOR_TOP


# --------------------------------------------------------------------------- generated rooms

def _wall(frame, name: str, x0: float, y0: float, x1: float, y1: float, h: float) -> str:
    """A wall box spanning the rectangle [x0, x1] × [y0, y1] of the room frame."""
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    sx, sy = abs(x1 - x0) / 2, abs(y1 - y0) / 2
    frame.add_geom(name=name, type=_G.mjGEOM_BOX, size=[sx, sy, h / 2], pos=[cx, cy, h / 2],
                   rgba=WALL_RGBA, **OBSTACLE)
    return name


def _generate_room(spec: mujoco.MjSpec, room: RoomSpec) -> list[str]:
    """Walls of the room and of the room beyond its doorway (paper Fig. 3 layouts), its
    openings, furniture and floor patches, in the room's frame."""
    c, s = math.cos(room.rotation / 2), math.sin(room.rotation / 2)
    frame = spec.worldbody.add_frame(pos=[0.0, 0.0, 0.0], quat=[c, 0.0, 0.0, s])
    W, D, B = room.width, room.depth, room.beyond
    frame.add_geom(name="floor", type=_G.mjGEOM_PLANE, size=[W + 10, D + B + 10, 0.1],
                   pos=[W / 2, D / 2, 0.0], rgba=FLOOR_RGBA, **FLOOR)
    names = [_wall(frame, name, *rect, room.wall_height)
             for name, rect in room.wall_pieces()]
    for i, box in enumerate(room.furniture):
        names.append(_furniture(frame, f"furniture_{i}", box))
    for i, patch in enumerate(room.patches):
        frame.add_geom(name=f"patch_{i}", type=_G.mjGEOM_BOX,
                       size=[patch.sx, patch.sy, 0.001], pos=[patch.x, patch.y, 0.0],
                       friction=[patch.friction, 0.005, 0.0001], rgba=PATCH_RGBA, **FLOOR)
    return names


def _furniture(frame, name: str, box: Box) -> str:
    if box.shape == "cylinder":
        frame.add_geom(name=name, type=_G.mjGEOM_CYLINDER, size=[box.sx, box.height / 2, 0.0],
                       pos=[box.x, box.y, box.height / 2], rgba=FURNITURE_RGBA, **OBSTACLE)
    else:
        frame.add_geom(name=name, type=_G.mjGEOM_BOX, size=[box.sx, box.sy, box.height / 2],
                       pos=[box.x, box.y, box.height / 2], rgba=FURNITURE_RGBA, **OBSTACLE)
    return name
