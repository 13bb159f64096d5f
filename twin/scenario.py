"""Scenarios: a room (generated or a user MJCF file), the door, the start, people, noise.

A scenario is a plain dataclass, loaded from TOML (a preset in ``models/scenarios/`` or a
user file) and validated on load: every problem raises :class:`twin.errors.InputError`
naming the file and the field. ``random_scenario(seed, …)`` draws the randomized rooms
used by tests, Monte Carlo runs and gain sweeps.

World frame of generated rooms: the room's interior spans x ∈ [0, width], y ∈ [0, depth];
the wall with the doorway has its inner face at y = depth, so the door's crossing
direction (its normal) is +y. Dispositions (paper Fig. 3), as seen by a chair facing +y:
``left`` — the opening abuts the left side wall (x = 0), ``right`` — it abuts the right side
wall (x = width), ``middle`` — wall on both sides of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from wheelchair_twin import models
from wheelchair_twin.twin.errors import InputError, read_toml

DISPOSITIONS = ("left", "middle", "right")


@dataclass(frozen=True)
class Door:
    """A doorway in world coordinates.

    Attributes:
        jambs: (2, 2) the two jamb points (inner-face corners of the opening), first the
            one on the left as seen when crossing along ``normal``.
        normal: unit vector along which the chair crosses.
        wall_thickness: m; the door line is the inner face, the far side is this much on.
        disposition: ``left``, ``middle``, ``right`` or ``user``.
    """

    jambs: np.ndarray
    normal: np.ndarray
    wall_thickness: float = 0.12
    disposition: str = "middle"

    @property
    def midpoint(self) -> np.ndarray:
        return self.jambs.mean(axis=0)

    @property
    def width(self) -> float:
        return float(np.linalg.norm(self.jambs[1] - self.jambs[0]))


@dataclass(frozen=True)
class Box:
    """An axis-aligned box obstacle or floor patch: centre (x, y), half sizes (sx, sy)."""

    x: float
    y: float
    sx: float
    sy: float
    height: float = 0.8
    friction: float = 1.0


@dataclass(frozen=True)
class PersonPath:
    """A person walking through time-stamped waypoints (x, y, t), piecewise linear.

    Before the first and after the last time stamp the person stands at the end points.
    A pause is two waypoints at the same place.
    """

    waypoints: np.ndarray  # (k, 3)
    radius: float = 0.22

    def position(self, t: float) -> np.ndarray:
        w = self.waypoints
        x = np.interp(t, w[:, 2], w[:, 0])
        y = np.interp(t, w[:, 2], w[:, 1])
        return np.array([x, y])


@dataclass(frozen=True)
class SensorNoise:
    """Laser noise model (SICK LMS-200 class): Gaussian range noise, random dropouts."""

    range_sigma: float = 0.01  # m
    dropout: float = 0.0  # probability that a beam returns nan
    max_range: float = 10.0  # m
    beams: int = 181
    fov_deg: float = 180.0
    encoder_ticks: int = 65536  # per wheel revolution


@dataclass(frozen=True)
class RoomSpec:
    """A generated room with one doorway (or none) and a room beyond it."""

    width: float = 4.0
    depth: float = 5.0
    wall_thickness: float = 0.12
    wall_height: float = 1.2
    door_width: float | None = 0.9  # None: no doorway
    disposition: str = "middle"
    door_offset: float = 0.0  # m, middle: shift of the door centre along x from the centre
    beyond: float = 3.0  # m, depth of the room behind the doorway
    furniture: tuple[Box, ...] = ()
    patches: tuple[Box, ...] = ()

    def door(self) -> Door | None:
        if self.door_width is None:
            return None
        w = self.door_width
        if self.disposition == "left":
            x0 = 0.0
        elif self.disposition == "right":
            x0 = self.width - w
        else:
            x0 = self.width / 2 + self.door_offset - w / 2
        y = self.depth
        # crossing along +y, the chair's left is −x: the left jamb has the smaller x
        jambs = np.array([[x0, y], [x0 + w, y]])
        return Door(jambs, np.array([0.0, 1.0]), self.wall_thickness, self.disposition)


@dataclass(frozen=True)
class Scenario:
    """Everything a run needs besides the pipeline's own settings."""

    name: str
    start: np.ndarray  # (x, y, psi) of the axle centre
    door: Door | None
    room: RoomSpec | None = None  # generated room, or
    mjcf: Path | None = None  # a user room file
    person: PersonPath | None = None
    noise: SensorNoise = field(default_factory=SensorNoise)
    occupant_mass: float = 55.0
    chair_xml: Path | None = None
    seed: int = 0
    time_limit: float = 90.0
    source: str = "<scenario>"

    def with_(self, **changes) -> Scenario:
        return replace(self, **changes)


# --------------------------------------------------------------------------- loading

def preset_names() -> list[str]:
    """Names of the shipped presets (``models/scenarios/*.toml``)."""
    return sorted(p.stem for p in models.path("scenarios").glob("*.toml"))


def load(name_or_path: str | Path) -> Scenario:
    """A preset by name (``door-left``) or a scenario TOML file by path."""
    text = str(name_or_path)
    if not text.endswith(".toml") and Path(text).suffix == "" and not Path(text).exists():
        path = models.path("scenarios", f"{text}.toml")
        if not path.exists():
            raise InputError(
                "<argument>",
                "scenario",
                f"unknown preset {text!r}; presets: {', '.join(preset_names())}",
            )
        return load_file(path)
    return load_file(Path(text))


def load_file(path: Path) -> Scenario:
    """Load and validate a scenario TOML file."""
    path = Path(path)
    return from_dict(read_toml(path), path)


_TOP_KEYS = {"name", "seed", "time_limit", "room", "door", "start", "person", "sensor", "chair"}


def from_dict(doc: dict, source: str | Path = "<scenario>") -> Scenario:
    """Build a :class:`Scenario` from a parsed TOML document, validating every field."""
    src = Path(source) if not isinstance(source, Path) else source
    v = _Validator(src)
    v.only(doc, _TOP_KEYS, "")
    name = v.get(doc, "name", str, default=src.stem)
    seed = v.get(doc, "seed", int, default=0)
    time_limit = v.get(doc, "time_limit", float, default=90.0, positive=True)

    room_doc = v.table(doc, "room", required=True)
    mjcf_path = None
    room = None
    if "mjcf" in room_doc:
        v.only(room_doc, {"mjcf"}, "room")
        rel = v.get(room_doc, "mjcf", str, field="room.mjcf")
        mjcf_path = (src.parent / rel).resolve() if not Path(rel).is_absolute() else Path(rel)
        if not mjcf_path.exists():
            raise InputError(src, "room.mjcf", f"file not found: {mjcf_path}")
    else:
        room = _room(v, room_doc)

    door_doc = v.table(doc, "door", required=False)
    if mjcf_path is not None:
        if door_doc is None:
            raise InputError(
                src, "door", "a user MJCF room needs a [door] table with jambs = [[x, y], [x, y]]"
            )
        door = _door(v, door_doc)
    elif door_doc is not None:
        raise InputError(src, "door", "[door] is only for user MJCF rooms; set room.door_width")
    else:
        door = room.door()

    start_doc = v.table(doc, "start", required=True)
    v.only(start_doc, {"x", "y", "psi_deg"}, "start")
    start = np.array(
        [
            v.get(start_doc, "x", float, field="start.x"),
            v.get(start_doc, "y", float, field="start.y"),
            math.radians(v.get(start_doc, "psi_deg", float, default=90.0, field="start.psi_deg")),
        ]
    )
    if room is not None and not (0.3 < start[0] < room.width - 0.3 and 0.3 < start[1] < room.depth):
        raise InputError(src, "start", "the start pose must lie inside the room")

    person = None
    person_doc = v.table(doc, "person", required=False)
    if person_doc is not None:
        v.only(person_doc, {"waypoints", "radius"}, "person")
        wp = v.get(person_doc, "waypoints", list, field="person.waypoints")
        arr = _array(src, "person.waypoints", wp, cols=3)
        if arr.shape[0] < 1 or np.any(np.diff(arr[:, 2]) < 0):
            raise InputError(src, "person.waypoints", "need [x, y, t] rows with t non-decreasing")
        radius = v.get(person_doc, "radius", float, default=0.22, positive=True,
                       field="person.radius")
        person = PersonPath(arr, radius)

    sensor_doc = v.table(doc, "sensor", required=False) or {}
    v.only(sensor_doc, {"range_sigma", "dropout", "max_range", "beams", "fov_deg",
                        "encoder_ticks"}, "sensor")
    noise = SensorNoise(
        range_sigma=v.get(sensor_doc, "range_sigma", float, default=0.01, nonneg=True,
                          field="sensor.range_sigma"),
        dropout=v.get(sensor_doc, "dropout", float, default=0.0, nonneg=True,
                      field="sensor.dropout"),
        max_range=v.get(sensor_doc, "max_range", float, default=10.0, positive=True,
                        field="sensor.max_range"),
        beams=v.get(sensor_doc, "beams", int, default=181, positive=True, field="sensor.beams"),
        fov_deg=v.get(sensor_doc, "fov_deg", float, default=180.0, positive=True,
                      field="sensor.fov_deg"),
        encoder_ticks=v.get(sensor_doc, "encoder_ticks", int, default=65536, positive=True,
                            field="sensor.encoder_ticks"),
    )
    if noise.dropout >= 1.0:
        raise InputError(src, "sensor.dropout", "must be a probability below 1")

    chair_doc = v.table(doc, "chair", required=False) or {}
    v.only(chair_doc, {"occupant_mass", "xml"}, "chair")
    occupant = v.get(chair_doc, "occupant_mass", float, default=55.0, nonneg=True,
                     field="chair.occupant_mass")
    chair_xml = None
    if "xml" in chair_doc:
        rel = v.get(chair_doc, "xml", str, field="chair.xml")
        chair_xml = (src.parent / rel).resolve()
        if not chair_xml.exists():
            raise InputError(src, "chair.xml", f"file not found: {chair_xml}")

    return Scenario(
        name=name, start=start, door=door, room=room, mjcf=mjcf_path, person=person,
        noise=noise, occupant_mass=occupant, chair_xml=chair_xml, seed=seed,
        time_limit=time_limit, source=str(src),
    )


def _room(v: _Validator, d: dict) -> RoomSpec:
    v.only(d, {"width", "depth", "wall_thickness", "wall_height", "door_width", "disposition",
               "door_offset", "beyond", "furniture", "patches", "no_door"}, "room")
    width = v.get(d, "width", float, default=4.0, positive=True, field="room.width")
    depth = v.get(d, "depth", float, default=5.0, positive=True, field="room.depth")
    thick = v.get(d, "wall_thickness", float, default=0.12, positive=True,
                  field="room.wall_thickness")
    height = v.get(d, "wall_height", float, default=1.2, positive=True, field="room.wall_height")
    no_door = v.get(d, "no_door", bool, default=False, field="room.no_door")
    door_width = None if no_door else v.get(d, "door_width", float, positive=True,
                                            field="room.door_width")
    disp = v.get(d, "disposition", str, default="middle", field="room.disposition")
    if disp not in DISPOSITIONS:
        raise InputError(v.src, "room.disposition", f"{disp!r} is not one of {DISPOSITIONS}")
    offset = v.get(d, "door_offset", float, default=0.0, field="room.door_offset")
    beyond = v.get(d, "beyond", float, default=3.0, positive=True, field="room.beyond")
    if door_width is not None and door_width >= width - 0.1:
        raise InputError(v.src, "room.door_width", f"{door_width} m does not fit a {width} m wall")
    if door_width is not None and disp == "middle":
        lo = door_width / 2 + 0.1
        if not (lo <= width / 2 + offset <= width - lo):
            raise InputError(v.src, "room.door_offset", "the doorway must lie within the wall")
    furniture = tuple(_boxes(v, d.get("furniture", []), "room.furniture"))
    patches = tuple(_boxes(v, d.get("patches", []), "room.patches"))
    return RoomSpec(width, depth, thick, height, door_width, disp, offset, beyond,
                    furniture, patches)


def _boxes(v: _Validator, items, where: str) -> list[Box]:
    if not isinstance(items, list):
        raise InputError(v.src, where, "expected an array of tables")
    out = []
    for i, item in enumerate(items):
        f = f"{where}[{i}]"
        if not isinstance(item, dict):
            raise InputError(v.src, f, "expected a table {x, y, sx, sy, ...}")
        v.only(item, {"x", "y", "sx", "sy", "height", "friction"}, f)
        out.append(Box(
            v.get(item, "x", float, field=f + ".x"), v.get(item, "y", float, field=f + ".y"),
            v.get(item, "sx", float, positive=True, field=f + ".sx"),
            v.get(item, "sy", float, positive=True, field=f + ".sy"),
            v.get(item, "height", float, default=0.8, positive=True, field=f + ".height"),
            v.get(item, "friction", float, default=1.0, positive=True, field=f + ".friction"),
        ))
    return out


def _door(v: _Validator, d: dict) -> Door:
    v.only(d, {"jambs", "wall_thickness"}, "door")
    jambs = _array(v.src, "door.jambs", v.get(d, "jambs", list, field="door.jambs"), cols=2)
    if jambs.shape != (2, 2):
        raise InputError(v.src, "door.jambs", "expected two points [[x, y], [x, y]]")
    width = float(np.linalg.norm(jambs[1] - jambs[0]))
    if width < 0.3:
        raise InputError(v.src, "door.jambs", f"the jambs are only {width:.2f} m apart")
    t = jambs[1] - jambs[0]
    normal = np.array([-t[1], t[0]]) / width  # crossing direction: left jamb first
    thick = v.get(d, "wall_thickness", float, default=0.12, positive=True,
                  field="door.wall_thickness")
    return Door(jambs, normal, thick, "user")


def _array(src: Path, field: str, value, cols: int) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(src, field, f"expected rows of {cols} numbers") from None
    if arr.ndim != 2 or arr.shape[1] != cols or not np.all(np.isfinite(arr)):
        raise InputError(src, field, f"expected rows of {cols} finite numbers")
    return arr


class _Validator:
    def __init__(self, src: Path) -> None:
        self.src = src

    def only(self, d: dict, allowed: set[str], where: str) -> None:
        for key in d:
            if key not in allowed:
                name = f"{where}.{key}" if where else key
                expected = ", ".join(sorted(allowed))
                raise InputError(self.src, name, f"unknown field; expected one of {expected}")

    def table(self, d: dict, key: str, required: bool) -> dict | None:
        if key not in d:
            if required:
                raise InputError(self.src, key, f"missing [{key}] table")
            return None
        if not isinstance(d[key], dict):
            raise InputError(self.src, key, "expected a table")
        return d[key]

    def get(self, d: dict, key: str, kind: type, *, default=..., field: str | None = None,
            positive: bool = False, nonneg: bool = False):
        name = field or key
        if key not in d:
            if default is ...:
                raise InputError(self.src, name, "missing")
            return default
        value = d[key]
        if kind is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InputError(self.src, name, f"expected a number, got {value!r}")
            value = float(value)
            if not math.isfinite(value):
                raise InputError(self.src, name, "must be finite")
        elif kind is int:
            if isinstance(value, bool) or not isinstance(value, int):
                raise InputError(self.src, name, f"expected an integer, got {value!r}")
        elif not isinstance(value, kind):
            raise InputError(self.src, name, f"expected {kind.__name__}, got {value!r}")
        if positive and value <= 0:
            raise InputError(self.src, name, f"must be positive, got {value}")
        if nonneg and value < 0:
            raise InputError(self.src, name, f"must not be negative, got {value}")
        return value


# --------------------------------------------------------------------------- random rooms

def random_scenario(
    seed: int,
    *,
    door_width: float | tuple[float, float] = (0.8, 1.1),
    dispositions: tuple[str, ...] = DISPOSITIONS,
    start_distance: tuple[float, float] = (2.0, 6.0),
    heading_offset: float = math.radians(45.0),
    person_probability: float = 0.0,
    door: bool = True,
    noise: SensorNoise | None = None,
    occupant_mass: float | tuple[float, float] = 55.0,
) -> Scenario:
    """A seeded random room with a doorway (or none), start pose, maybe a person.

    The start is ``start_distance`` from the door's midpoint (axle centre), the heading is
    within ``±heading_offset`` of the bearing to the door; rooms are sized to fit.
    """
    rng = np.random.default_rng(seed)
    lo, hi = (door_width, door_width) if np.isscalar(door_width) else door_width
    w = float(rng.uniform(lo, hi))
    disp = str(rng.choice(list(dispositions)))
    dist = float(rng.uniform(*start_distance))
    width = float(rng.uniform(max(3.0, w + 1.6), 6.0))
    depth = dist + float(rng.uniform(1.0, 2.0))
    spec = RoomSpec(width=width, depth=depth, door_width=w if door else None,
                    disposition=disp, beyond=float(rng.uniform(2.5, 4.0)))
    dr = spec.door() if door else RoomSpec(width=width, depth=depth, door_width=w,
                                           disposition=disp).door()
    mid = dr.midpoint
    for _ in range(200):
        beta = float(rng.uniform(-0.6, 0.6))
        pos = mid + dist * np.array([math.sin(beta), -math.cos(beta)])
        if 0.7 < pos[0] < width - 0.7 and 0.7 < pos[1] < depth - 0.3:
            break
    else:  # pragma: no cover - sizes above always admit a start
        raise RuntimeError("could not place the chair")
    bearing = math.atan2(mid[1] - pos[1], mid[0] - pos[0])
    psi = bearing + float(rng.uniform(-heading_offset, heading_offset))
    person = None
    if door and rng.uniform() < person_probability:
        person = _random_person(rng, dr)
    mass = occupant_mass if np.isscalar(occupant_mass) else float(rng.uniform(*occupant_mass))
    return Scenario(
        name=f"random-{seed}", start=np.array([pos[0], pos[1], psi]),
        door=dr if door else None, room=spec, person=person,
        noise=noise or SensorNoise(), occupant_mass=float(mass), seed=seed,
        source=f"random_scenario({seed})",
    )


def _random_person(rng: np.random.Generator, door: Door) -> PersonPath:
    """A person crossing in front of or through the doorway, pausing for a while."""
    mid = door.midpoint
    side = rng.choice([-1.0, 1.0])
    t0 = float(rng.uniform(0.0, 8.0))
    pause = float(rng.uniform(0.0, 6.0))
    beyond = mid + door.normal * float(rng.uniform(0.6, 1.5))
    start = beyond + np.array([side * 2.0, 0.0])
    stand = mid + door.normal * float(rng.uniform(-0.1, 0.4))
    away = beyond + np.array([-side * 2.0, 0.0])
    wps = [
        [*start, 0.0], [*beyond, t0 + 2.0], [*stand, t0 + 3.5], [*stand, t0 + 3.5 + pause],
        [*beyond, t0 + 5.0 + pause], [*away, t0 + 7.0 + pause],
    ]
    return PersonPath(np.array(wps), 0.22)
