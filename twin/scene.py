"""Scene assembly with ``dm_control.mjcf``: a room (generated or a user file) plus the chair.

Geom groups: 0 walls and furniture, 1 people, 2 floor and floor patches, 3 the chair.
The laser sees groups 0–2. Collision bits: obstacles use contype = conaffinity = 3 so that
they meet both the chair's wheels (bit 1) and its footprint box (bit 2); the floor uses 1.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from dm_control import mjcf

from wheelchair_twin.twin.chair import ChairParameters, chair_mjcf
from wheelchair_twin.twin.errors import InputError
from wheelchair_twin.twin.scenario import Box, RoomSpec, Scenario

CHAIR_PREFIX = "wheelchair/"
WALL_RGBA = (0.86, 0.84, 0.78, 1.0)
FLOOR_RGBA = (0.55, 0.5, 0.45, 1.0)
PERSON_RGBA = (0.8, 0.3, 0.2, 1.0)


@dataclass
class SceneModel:
    """The assembled scene: the MJCF root, obstacle geom names and the person bodies."""

    root: mjcf.RootElement
    obstacles: list[str]
    people: list[str]


def load_chair(scenario: Scenario) -> mjcf.RootElement:
    """The chair's MJCF: the scenario's own file, else the default one with its occupant."""
    if scenario.chair_xml is not None:
        return _load_mjcf(Path(scenario.chair_xml), "chair.xml")
    params = ChairParameters(occupant_mass=scenario.occupant_mass)
    return mjcf.from_xml_string(chair_mjcf(params), model_dir=".")


def _load_mjcf(path: Path, field: str) -> mjcf.RootElement:
    if not path.exists():
        raise InputError(path, field, "MJCF file not found")
    try:
        return mjcf.from_path(str(path))
    except Exception as exc:  # dm_control raises many kinds for a broken file
        raise InputError(path, field, f"not a valid MJCF file ({type(exc).__name__}: {exc})") \
            from None


def build(scenario: Scenario) -> SceneModel:
    """Room + chair (+ people) as one MJCF model."""
    if scenario.mjcf is not None:
        root = _load_mjcf(Path(scenario.mjcf), "room.mjcf")
        obstacles = _tag_user_room(root)
    else:
        root = mjcf.RootElement(model=scenario.name)
        obstacles = _generate_room(root, scenario.room)
    root.visual.headlight.ambient = (0.4, 0.4, 0.4)
    chair = load_chair(scenario)
    root_joint = chair.find("joint", "chair_root")
    if root_joint is None:
        raise InputError(scenario.chair_xml or "<chair>", "chair_root",
                         "the chair MJCF needs a freejoint named chair_root on body 'chair'")
    root_joint.remove()
    x, y, psi = scenario.start
    frame = root.attach(chair)
    frame.pos = (x, y, 0.0)
    frame.quat = (np.cos(psi / 2), 0.0, 0.0, np.sin(psi / 2))
    frame.add("freejoint", name="root")
    people = []
    for i, person in enumerate(scenario.people):
        name = "person" if i == 0 else f"person_{i}"  # the first keeps its old name
        p0 = person.position(0.0)
        body = root.worldbody.add("body", name=name, mocap=True, pos=(p0[0], p0[1], 0.0))
        r = person.radius
        body.add("geom", name=name, type="capsule", size=(r, 0.8), pos=(0, 0, 0.85 + r),
                 rgba=PERSON_RGBA, group=1, contype=3, conaffinity=3)
        obstacles.append(name)
        people.append(name)
    return SceneModel(root, obstacles, people)


def _tag_user_room(root: mjcf.RootElement) -> list[str]:
    """Make a user room's static geoms obstacles the laser sees (groups 0–2, contype 3)."""
    names = []
    for i, geom in enumerate(root.worldbody.find_all("geom")):
        if geom.name is None:
            geom.name = f"user_geom_{i}"
        if geom.type == "plane":
            geom.contype, geom.conaffinity, geom.group = 1, 1, 2
            continue
        geom.contype, geom.conaffinity = 3, 3
        if geom.group is None or geom.group > 2:
            geom.group = 0
        names.append(geom.name)
    if not any(g.type == "plane" for g in root.worldbody.find_all("geom")):
        root.worldbody.add("geom", name="floor", type="plane", size=(50, 50, 0.1),
                           rgba=FLOOR_RGBA, contype=1, conaffinity=1, group=2)
    return names


def _wall(root, name: str, x0: float, y0: float, x1: float, y1: float, h: float) -> str:
    """A wall box spanning the rectangle [x0, x1] × [y0, y1]."""
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    sx, sy = abs(x1 - x0) / 2, abs(y1 - y0) / 2
    root.worldbody.add("geom", name=name, type="box", size=(sx, sy, h / 2),
                       pos=(cx, cy, h / 2), rgba=WALL_RGBA, group=0, contype=3, conaffinity=3)
    return name


def _generate_room(root: mjcf.RootElement, spec: RoomSpec) -> list[str]:
    """Walls of the room and of the room beyond its doorway (paper Fig. 3 layouts)."""
    t, h = spec.wall_thickness, spec.wall_height
    W, D, B = spec.width, spec.depth, spec.beyond
    root.worldbody.add("geom", name="floor", type="plane", size=(W + 10, D + B + 10, 0.1),
                       pos=(W / 2, D / 2, 0), rgba=FLOOR_RGBA, group=2, contype=1,
                       conaffinity=1)
    names = [
        _wall(root, "wall_back", -t, -t, W + t, 0.0, h),
        _wall(root, "wall_left", -t, 0.0, 0.0, D + t + B, h),
        _wall(root, "wall_right", W, 0.0, W + t, D + t + B, h),
        _wall(root, "wall_far", -t, D + t + B, W + t, D + 2 * t + B, h),
    ]
    door = spec.door()
    if door is None:
        names.append(_wall(root, "wall_door", 0.0, D, W, D + t, h))
    else:
        (xl, _), (xr, _) = door.jambs
        if xl > 1e-9:
            names.append(_wall(root, "wall_door_left", 0.0, D, xl, D + t, h))
        if xr < W - 1e-9:
            names.append(_wall(root, "wall_door_right", xr, D, W, D + t, h))
    for i, box in enumerate(spec.furniture):
        names.append(_box(root, f"furniture_{i}", box))
    for i, patch in enumerate(spec.patches):
        root.worldbody.add("geom", name=f"patch_{i}", type="box",
                           size=(patch.sx, patch.sy, 0.001), pos=(patch.x, patch.y, 0.0),
                           friction=(patch.friction, 0.005, 0.0001), rgba=(0.6, 0.75, 0.9, 1),
                           group=2, contype=1, conaffinity=1)
    return names


def _box(root, name: str, box: Box) -> str:
    root.worldbody.add("geom", name=name, type="box", size=(box.sx, box.sy, box.height / 2),
                       pos=(box.x, box.y, box.height / 2), rgba=(0.55, 0.4, 0.3, 1), group=0,
                       contype=3, conaffinity=3)
    return name
