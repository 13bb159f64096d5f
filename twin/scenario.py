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
from wheelchair_twin.twin.clutter import Clutter, Layout
from wheelchair_twin.twin.clutter import draw as draw_clutter
from wheelchair_twin.twin.errors import InputError, read_toml
from wheelchair_twin.twin.schema import (
    OCCUPANT_MASS,
    REQUIRED,
    SEED,
    Choice,
    FilePath,
    Flag,
    Number,
    Rows,
    Table,
    TableList,
    Text,
)
from wheelchair_twin.twin.walls import WALLS, Opening, through_door
from wheelchair_twin.twin.walls import pieces as wall_pieces

DISPOSITIONS = ("left", "middle", "right")
#: what the people of a random room do (:func:`_random_people`)
PERSON_KINDS = ("beside", "doorway", "across_room", "across_door", "toward")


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
    """A piece of furniture or a floor patch, upright, its sides along the room's axes:
    centre (x, y), half sizes (sx, sy); a ``cylinder`` (furniture only) has radius sx."""

    x: float
    y: float
    sx: float
    sy: float
    height: float = 0.8
    friction: float = 1.0
    shape: str = "box"  # "box" or "cylinder"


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
    """A generated room with one doorway (or none) and a room beyond it.

    Its fields are in the room's frame (module doc), which is turned by ``rotation`` about
    the world origin: :meth:`door`, :meth:`doors` and :meth:`to_world` give world
    coordinates. ``openings`` cut its walls (:class:`twin.walls.Opening`: recesses,
    alcoves, second doorways); ``door_reveal`` widens the doorway on each side through the
    inner half of its wall (a stepped reveal in a thick wall).
    """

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
    rotation: float = 0.0  # rad, the room frame in the world, about the origin
    door_reveal: float = 0.0  # m
    openings: tuple[Opening, ...] = ()

    def door_span(self) -> tuple[float, float] | None:
        """The doorway's x range in the room frame (None: no doorway)."""
        if self.door_width is None:
            return None
        w = self.door_width
        if self.disposition == "left":
            x0 = 0.0
        elif self.disposition == "right":
            x0 = self.width - w
        else:
            x0 = self.width / 2 + self.door_offset - w / 2
        return (x0, x0 + w)

    def door(self) -> Door | None:
        """The doorway (world frame), None for a room without one."""
        span = self.door_span()
        if span is None:
            return None
        x0, x1 = span
        y = self.depth
        # crossing along +y, the chair's left is −x: the left jamb has the smaller x
        jambs = np.array([[x0, y], [x1, y]])
        return self._world_door(Door(jambs, np.array([0.0, 1.0]), self.wall_thickness,
                                     self.disposition))

    def doors(self) -> tuple[Door, ...]:
        """Every doorway (world frame): :meth:`door` and the openings through a wall that
        are at least :data:`MIN_DOOR_WIDTH` wide."""
        out = [] if self.door_width is None else [self.door()]
        for o in self.openings:
            if o.depth <= 0.0 and o.width >= MIN_DOOR_WIDTH:
                jambs, normal = through_door(o.wall, self.width, self.depth, o.span)
                out.append(self._world_door(Door(jambs, normal, self.wall_thickness,
                                                 "second")))
        return tuple(out)

    def wall_pieces(self) -> list[tuple[str, tuple[float, float, float, float]]]:
        """Named wall boxes (x0, y0, x1, y1) in the room frame (:func:`twin.walls.pieces`)."""
        return wall_pieces(self.width, self.depth, self.beyond, self.wall_thickness,
                           self.door_span(), self.door_reveal, self.openings)

    def to_world(self, points: np.ndarray) -> np.ndarray:
        """Room-frame points (…, 2) in the world frame."""
        p = np.asarray(points, float)
        if self.rotation == 0.0:
            return p
        c, s = math.cos(self.rotation), math.sin(self.rotation)
        return p @ np.array([[c, s], [-s, c]])

    def to_room(self, points: np.ndarray) -> np.ndarray:
        """World points (…, 2) in the room frame."""
        p = np.asarray(points, float)
        if self.rotation == 0.0:
            return p
        c, s = math.cos(self.rotation), math.sin(self.rotation)
        return p @ np.array([[c, -s], [s, c]])

    def _world_door(self, d: Door) -> Door:
        if self.rotation == 0.0:
            return d
        return replace(d, jambs=self.to_world(d.jambs), normal=self.to_world(d.normal))


@dataclass(frozen=True)
class Scenario:
    """Everything a run needs besides the pipeline's own settings."""

    name: str
    start: np.ndarray  # (x, y, psi) of the axle centre
    door: Door | None
    room: RoomSpec | None = None  # generated room, or
    mjcf: Path | None = None  # a user room file
    people: tuple[PersonPath, ...] = ()  # [person] and [[people]], walking or standing
    noise: SensorNoise = field(default_factory=SensorNoise)
    occupant_mass: float = 55.0
    chair_xml: Path | None = None
    seed: int = 0
    time_limit: float = 90.0
    source: str = "<scenario>"

    @property
    def person(self) -> PersonPath | None:
        """The first person (``None`` without people): the one of a ``[person]`` table."""
        return self.people[0] if self.people else None

    def with_(self, **changes) -> Scenario:
        """A copy with ``changes``; ``person=P`` (one person, or ``None``) sets ``people``."""
        if "person" in changes:
            one = changes.pop("person")
            changes["people"] = () if one is None else (one,)
        if "people" in changes:
            changes["people"] = tuple(changes["people"])
        return replace(self, **changes)

    def doorways(self) -> tuple[Door, ...]:
        """The doorways the room declares (world frame): a generated room's (its doorway
        and any second one), a user room's ``[door]``; none for a user room without
        ``[door]``, whose doorways only its geometry shows (``pipeline.evaluation``)."""
        if self.room is not None:
            return self.room.doors()
        return (self.door,) if self.door is not None else ()


# --------------------------------------------------------------------------- the schema

#: a coordinate in the world frame (m)
_COORD = Number(lo=-1000.0, hi=1000.0, unit="m")
#: the narrowest doorway a run may ask for: the default chair's width (0.62 m) + 8 cm
MIN_DOOR_WIDTH = 0.70


def _box(what: str) -> Table:
    return Table(fields={
        "x": replace(_COORD, default=REQUIRED, doc=f"centre of the {what}, x"),
        "y": replace(_COORD, default=REQUIRED, doc=f"centre of the {what}, y"),
        "sx": Number(lo=0.0, hi=25.0, lo_open=True, unit="m", default=REQUIRED,
                     doc="half size along x"),
        "sy": Number(lo=0.0, hi=25.0, lo_open=True, unit="m", default=REQUIRED,
                     doc="half size along y"),
        "height": Number(lo=0.0, hi=5.0, lo_open=True, unit="m", default=0.8,
                         doc="height (furniture)"),
        "friction": Number(lo=0.0, hi=10.0, lo_open=True, default=1.0,
                           doc="sliding friction (floor patches)"),
        **({"shape": Choice(options=("box", "cylinder"), default="box",
                            doc="a box, or a cylinder of radius sx (sy = sx)")}
           if what == "box" else {}),
    })


OPENING = Table(fields={
    "wall": Choice(options=WALLS, default=REQUIRED,
                   doc="the wall it is in (back: y = 0, left: x = 0, right: x = width, "
                   "door: the doorway's)"),
    "at": replace(_COORD, default=REQUIRED,
                  doc="its centre along the wall: x (back, door) or y (left, right)"),
    "width": Number(lo=0.05, hi=20.0, unit="m", default=REQUIRED, doc="its width"),
    "depth": Number(lo=0.0, hi=5.0, unit="m", default=0.0,
                    doc="0: through the wall (a second doorway if at least a door's "
                    "width); else an alcove this deep from the wall's face, closed behind"),
})


ROOM = Table(doc="a generated room", default=REQUIRED, fields={
    "width": Number(lo=1.5, hi=50.0, unit="m", default=4.0, doc="interior along x"),
    "depth": Number(lo=1.5, hi=50.0, unit="m", default=5.0,
                    doc="interior along y, up to the wall with the doorway"),
    "wall_thickness": Number(lo=0.02, hi=1.0, unit="m", default=0.12, doc="walls"),
    "wall_height": Number(lo=0.4, hi=5.0, unit="m", default=1.2,
                          doc="walls (the laser is 0.32 m above the floor)"),
    "door_width": Number(lo=MIN_DOOR_WIDTH, hi=5.0, unit="m",
                         doc="width of the doorway (required unless no_door); at most "
                         "the wall's width − 0.1 m"),
    "disposition": Choice(options=("left", "middle", "right"), default="middle",
                          doc="where the doorway is (paper Fig. 3)"),
    "door_offset": Number(lo=-25.0, hi=25.0, unit="m", default=0.0,
                          doc="middle: shift of the doorway's centre along x"),
    "beyond": Number(lo=0.5, hi=50.0, unit="m", default=3.0,
                     doc="depth of the room behind the doorway"),
    "furniture": TableList(table=_box("box"), default=(), doc="boxes on the floor"),
    "patches": TableList(table=_box("patch"), default=(), doc="floor patches"),
    "no_door": Flag(default=False, doc="a room without a doorway"),
    "rotation_deg": Number(lo=-360.0, hi=360.0, unit="°", default=0.0,
                           doc="the room turned about the world origin; its own fields "
                           "(sizes, furniture, openings) are in the room's frame"),
    "door_reveal": Number(lo=0.0, hi=0.5, unit="m", default=0.0,
                          doc="the doorway this much wider on each side through the inner "
                          "half of its wall (a stepped reveal)"),
    "openings": TableList(table=OPENING, default=(),
                          doc="gaps in the walls: recesses, alcoves, second doorways"),
})
USER_ROOM = Table(doc="a user MJCF room", default=REQUIRED, fields={
    "mjcf": FilePath(what="MJCF file", default=REQUIRED,
                     doc="the room's MJCF; [door] optional (without it the chair looks "
                     "for a doorway)"),
})
DOOR = Table(doc="the doorway of a user room", fields={
    "jambs": Rows(cols=(_COORD, _COORD), names="[x, y]", min_rows=2, max_rows=2,
                  default=REQUIRED, doc="the two jambs, left first as seen when crossing"),
    "wall_thickness": Number(lo=0.02, hi=1.0, unit="m", default=0.12,
                             doc="thickness of the wall with the doorway"),
})
START = Table(doc="start pose of the axle centre", default=REQUIRED, fields={
    "x": replace(_COORD, default=REQUIRED, doc="start, x"),
    "y": replace(_COORD, default=REQUIRED, doc="start, y"),
    "psi_deg": Number(lo=-360.0, hi=360.0, unit="°", default=90.0, doc="start heading"),
})
PERSON = Table(doc="a person walking through waypoints", fields={
    "waypoints": Rows(cols=(_COORD, _COORD, Number(lo=0.0, hi=3600.0, unit="s")),
                      names="[x, y, t]", min_rows=1, max_rows=1000, default=REQUIRED,
                      doc="[x, y, t] rows, t non-decreasing; a pause is two rows at one "
                      "place"),
    "radius": Number(lo=0.1, hi=0.5, unit="m", default=0.22, doc="the person's radius"),
})
SENSOR = Table(doc="laser and encoders", default={}, fields={
    "range_sigma": Number(lo=0.0, hi=0.5, unit="m", default=0.01, doc="range noise σ"),
    "dropout": Number(lo=0.0, hi=1.0, hi_open=True, default=0.0,
                      doc="probability that a beam returns nothing"),
    "max_range": Number(lo=1.0, hi=80.0, unit="m", default=10.0, doc="laser range"),
    "beams": Number(lo=91, hi=1081, integer=True, default=181, doc="beams a scan"),
    "fov_deg": Number(lo=90.0, hi=270.0, unit="°", default=180.0, doc="field of view"),
    "encoder_ticks": Number(lo=256, hi=2**24, integer=True, default=65536,
                            doc="encoder ticks a wheel revolution"),
})
CHAIR = Table(doc="the chair", default={}, fields={
    "occupant_mass": OCCUPANT_MASS,
    "xml": FilePath(what="chair MJCF file", doc="a chair MJCF (`wheelchair-twin calibrate`)"),
})
#: a scenario file; ``[room]`` is :data:`ROOM` or, with ``mjcf``, :data:`USER_ROOM`
SCENARIO = Table(fields={
    "name": Text(max_len=100, doc="shown in summaries (default: the file's name)"),
    "seed": SEED,
    "time_limit": Number(lo=0.0, hi=3600.0, lo_open=True, unit="s", default=90.0,
                         doc="the run stops after this"),
    "room": ROOM,
    "door": DOOR,
    "start": START,
    "person": PERSON,
    "people": TableList(table=PERSON, default=(), max_items=20,
                        doc="more people, one [[people]] table each (with [person]: after it)"),
    "sensor": SENSOR,
    "chair": CHAIR,
})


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


def from_dict(doc: dict, source: str | Path = "<scenario>") -> Scenario:
    """Build a :class:`Scenario` from a parsed TOML document, validating every field
    (:data:`SCENARIO`) and how they fit together (the doorway in its wall, the start in
    the room, the person clear of the chair)."""
    src = Path(source)
    if not isinstance(doc, dict):
        raise InputError(src, "", "expected a TOML document")
    room_doc = doc.get("room")
    user_room = isinstance(room_doc, dict) and "mjcf" in room_doc
    spec = replace(SCENARIO, fields={**SCENARIO.fields,
                                     "room": USER_ROOM if user_room else ROOM})
    v = spec.check(doc, src)
    room = None
    mjcf_path = None
    if user_room:
        mjcf_path = v["room"]["mjcf"]
        door = _door(src, v["door"]) if v["door"] is not None else None
    elif v["door"] is not None:
        raise InputError(src, "door", "[door] is only for user MJCF rooms; set room.door_width")
    else:
        room = _room(src, v["room"])
        door = room.door()
    s = v["start"]
    start = np.array([s["x"], s["y"], math.radians(s["psi_deg"])])
    if room is not None:
        sx, sy = room.to_room(start[:2])
        if not (0.3 < sx < room.width - 0.3 and 0.3 < sy < room.depth):
            frame = " in the room's frame (turned by rotation_deg)" if room.rotation else ""
            raise InputError(src, "start", f"the start pose must lie inside the room{frame}: "
                             f"x in (0.3, {room.width - 0.3:g}) m, y in (0.3, "
                             f"{room.depth:g}) m")
    tables = ([("person", v["person"])] if v["person"] is not None else []) + \
        [(f"people[{i}]", d) for i, d in enumerate(v["people"])]
    people = []
    for where, d in tables:
        arr = np.array(d["waypoints"], float)
        if np.any(np.diff(arr[:, 2]) < 0):
            raise InputError(src, f"{where}.waypoints", "the times t must not decrease")
        person = PersonPath(arr, d["radius"])
        _person_clear_of_chair(src, person, start, f"{where}.waypoints")
        people.append(person)
    n = v["sensor"]
    noise = SensorNoise(range_sigma=n["range_sigma"], dropout=n["dropout"],
                        max_range=n["max_range"], beams=n["beams"], fov_deg=n["fov_deg"],
                        encoder_ticks=n["encoder_ticks"])
    c = v["chair"]
    return Scenario(
        name=v["name"] or src.stem, start=start, door=door, room=room, mjcf=mjcf_path,
        people=tuple(people), noise=noise, occupant_mass=c["occupant_mass"],
        chair_xml=c["xml"],
        seed=v["seed"], time_limit=v["time_limit"], source=str(src),
    )


def _room(src: Path, d: dict) -> RoomSpec:
    width, door_width, disp, offset = d["width"], d["door_width"], d["disposition"], \
        d["door_offset"]
    if d["no_door"]:
        if door_width is not None:
            raise InputError(src, "room.door_width", "a room with no_door = true has no "
                             "doorway; leave door_width out")
    elif door_width is None:
        raise InputError(src, "room.door_width", "missing; expected "
                         f"{ROOM.fields['door_width'].allowed()} (or no_door = true)")
    if door_width is not None and door_width > width - 0.1:
        raise InputError(src, "room.door_width", f"{door_width:g} m does not fit a "
                         f"{width:g} m wall; at most room.width − 0.1 m")
    if door_width is not None and disp == "middle":
        lo = door_width / 2 + 0.1
        if not (lo <= width / 2 + offset <= width - lo):
            raise InputError(src, "room.door_offset", "the doorway must lie within the wall: "
                             f"|door_offset| ≤ {width / 2 - lo:g} m")
    furniture = tuple(Box(**b) for b in d["furniture"])
    for i, b in enumerate(furniture):
        if b.shape == "cylinder" and b.sy != b.sx:
            raise InputError(src, f"room.furniture[{i}].sy", "a cylinder has radius sx; "
                             f"sy must equal it ({b.sx:g}), got {b.sy:g}")
    patches = tuple(Box(**b) for b in d["patches"])
    room = RoomSpec(width, d["depth"], d["wall_thickness"], d["wall_height"],
                    None if d["no_door"] else door_width, disp, offset, d["beyond"],
                    furniture, patches, math.radians(d["rotation_deg"]), d["door_reveal"],
                    tuple(Opening(**o) for o in d["openings"]))
    _check_openings(src, room)
    return room


def _check_openings(src: Path, room: RoomSpec) -> None:
    """Openings lie within their walls, clear of the corners, of the doorway (and its
    reveal) and of each other; a reveal leaves wall beside the doorway."""
    gap = 0.05  # m of wall that must remain between two gaps and at a corner
    span = room.door_span()
    if room.door_reveal > 0.0:
        if span is None:
            raise InputError(src, "room.door_reveal", "a room without a doorway has no "
                             "reveal; leave door_reveal out")
        sides = [a for a in (span[0], room.width - span[1]) if a > 1e-9]
        if any(a < room.door_reveal + gap for a in sides):
            raise InputError(src, "room.door_reveal", f"{room.door_reveal:g} m leaves less "
                             f"than {gap:g} m of wall beside the doorway")
    taken: dict[str, list[tuple[float, float, str]]] = {w: [] for w in WALLS}
    if span is not None:
        r = room.door_reveal
        taken["door"].append((span[0] - r, span[1] + r, "the doorway"))
    for i, o in enumerate(room.openings):
        where = f"room.openings[{i}]"
        length = room.width if o.wall in ("back", "door") else room.depth
        a0, a1 = o.span
        if not (gap <= a0 and a1 <= length - gap):
            raise InputError(src, where, f"the opening ({a0:g} … {a1:g} m along the "
                             f"{o.wall} wall) must lie within it, {gap:g} m from its ends "
                             f"(0 … {length:g} m)")
        for b0, b1, what in taken[o.wall]:
            if a0 < b1 + gap and b0 < a1 + gap:
                raise InputError(src, where, f"the opening overlaps {what} (keep {gap:g} m "
                                 "of wall between them)")
        taken[o.wall].append((a0, a1, f"room.openings[{i}]"))


def _door(src: Path, d: dict) -> Door:
    jambs = np.array(d["jambs"], float)
    width = float(np.linalg.norm(jambs[1] - jambs[0]))
    if not MIN_DOOR_WIDTH <= width <= 5.0:
        raise InputError(src, "door.jambs", f"the jambs are {width:.2f} m apart; a doorway "
                         f"must be {MIN_DOOR_WIDTH:g} to 5 m wide")
    t = jambs[1] - jambs[0]
    normal = np.array([-t[1], t[0]]) / width  # crossing direction: left jamb first
    return Door(jambs, normal, d["wall_thickness"], "user")


def _start_gap(point: np.ndarray, start: np.ndarray) -> float:
    """Distance from ``point`` to the default chair's footprint at the pose ``start``."""
    from wheelchair_twin.twin.chair import ChairParameters

    p = ChairParameters()
    c, s = math.cos(start[2]), math.sin(start[2])
    dx, dy = np.asarray(point, float)[:2] - start[:2]
    fx, fy = c * dx + s * dy, -s * dx + c * dy  # in the chair frame
    ex = max(-p.rear - fx, 0.0, fx - p.front)
    ey = max(abs(fy) - p.width / 2, 0.0)
    return math.hypot(ex, ey)


def _person_clear_of_chair(src: Path, person: PersonPath, start: np.ndarray,
                           where: str = "person.waypoints") -> None:
    """The person's first position must not overlap the chair's footprint at its start."""
    if _start_gap(person.waypoints[0], start) <= person.radius:
        raise InputError(src, where, "the person's first position overlaps the chair at its "
                         "start pose")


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
    clutter: Clutter | None = None,
    people: int | tuple[int, int] = 0,
    people_kinds: tuple[str, ...] = PERSON_KINDS,
) -> Scenario:
    """A seeded random room with a doorway (or none), start pose, maybe people, maybe
    clutter (:mod:`twin.clutter`: furniture, recesses, wide alcoves, thick walls, a second
    doorway, the room turned).

    The start is ``start_distance`` from the door's midpoint (axle centre), the heading is
    within ``±heading_offset`` of the bearing to the door (redrawn until the footprint
    keeps :data:`START_ROOM` from the walls); rooms are sized to fit.
    ``person_probability`` is the chance of the doorway-crossing person of the first
    sweeps; ``people`` (a count or a [low, high] range, uniform) adds that many people of
    ``people_kinds`` (:func:`_random_people`). People and clutter each come from a stream
    of their own: the room, doorway, start and first person of a seed are the same with
    them or without (turned with the room, when it turns). People are placed without
    regard to furniture.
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
    for _ in range(50):  # rare (1 seed in 100): the chair would stand in or at a wall
        if _footprint_inside(pos, psi, width, depth, dr, START_ROOM):
            break
        psi = bearing + float(rng.uniform(-heading_offset, heading_offset))
    crowd = []
    if door and rng.uniform() < person_probability:
        crowd.append(_random_person(rng, dr))
    mass = occupant_mass if np.isscalar(occupant_mass) else float(rng.uniform(*occupant_mass))
    start = np.array([pos[0], pos[1], psi])
    if door:
        crowd += _random_people(seed, people, people_kinds, spec, dr, start)
    if clutter is not None and clutter.any:
        spec, start, crowd = _cluttered(seed, clutter, spec, start, crowd, (lo, hi), door)
        dr = spec.door() if door else dr
    return Scenario(
        name=f"random-{seed}", start=start,
        door=dr if door else None, room=spec, people=tuple(crowd),
        noise=noise or SensorNoise(), occupant_mass=float(mass), seed=seed,
        source=f"random_scenario({seed})",
    )


#: m at least between the start footprint of a random room's chair and its walls: a start
#: 5 mm from a wall (seed 70461) failed the comfort criterion's clearance before it moved
START_ROOM = 0.1


def _footprint_inside(pos: np.ndarray, psi: float, width: float, depth: float,
                      door: Door, room: float = 0.0) -> bool:
    """Is the default chair's footprint at (pos, psi) clear of the room's walls by
    ``room`` (its corners that far inside the interior, or in the doorway; the nearest
    point of a rectangle to a straight wall is a corner)?"""
    from wheelchair_twin.twin.chair import ChairParameters

    p = ChairParameters()
    c, s = math.cos(psi), math.sin(psi)
    (x0, _), (x1, _) = door.jambs
    for fx in (-p.rear, p.front):
        for fy in (-p.width / 2, p.width / 2):
            x, y = pos[0] + c * fx - s * fy, pos[1] + s * fx + c * fy
            if not (room < x < width - room and room < y
                    and (y < depth - room or x0 + room < x < x1 - room)):
                return False
    return True


def _cluttered(seed: int, clutter: Clutter, spec: RoomSpec, start: np.ndarray,
               people: list[PersonPath], door_widths: tuple[float, float], door: bool) \
        -> tuple[RoomSpec, np.ndarray, list[PersonPath]]:
    """``spec`` with clutter drawn from the seed's clutter stream, and the start and the
    people turned with the room (all drawn in the room's frame)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(1,)))
    layout = Layout(spec.width, spec.depth, spec.wall_thickness,
                    spec.door_span() if door else None, start, door_widths)
    c = draw_clutter(rng, clutter, layout)
    spec = replace(spec, wall_thickness=c.wall_thickness, door_reveal=c.door_reveal,
                   rotation=c.rotation, openings=tuple(c.openings),
                   furniture=tuple(Box(p.x, p.y, p.sx, p.sy, p.height, shape=p.shape)
                                   for p in c.furniture))
    if spec.rotation != 0.0:
        # the heading as radians(a value in degrees), which a scenario file gives exactly
        psi = math.radians(math.degrees(math.remainder(start[2] + spec.rotation, 2 * math.pi)))
        start = np.array([*spec.to_world(start[:2]), psi])
        people = [replace(p, waypoints=np.column_stack((spec.to_world(p.waypoints[:, :2]),
                                                        p.waypoints[:, 2])))
                  for p in people]
    return spec, start, people


def _random_person(rng: np.random.Generator, door: Door,
                   pause: tuple[float, float] = (0.0, 6.0)) -> PersonPath:
    """A person crossing in front of or through the doorway, pausing for a while."""
    mid = door.midpoint
    side = rng.choice([-1.0, 1.0])
    t0 = float(rng.uniform(0.0, 8.0))
    pause = float(rng.uniform(*pause))
    beyond = mid + door.normal * float(rng.uniform(0.6, 1.5))
    start = beyond + np.array([side * 2.0, 0.0])
    stand = mid + door.normal * float(rng.uniform(-0.1, 0.4))
    away = beyond + np.array([-side * 2.0, 0.0])
    wps = [
        [*start, 0.0], [*beyond, t0 + 2.0], [*stand, t0 + 3.5], [*stand, t0 + 3.5 + pause],
        [*beyond, t0 + 5.0 + pause], [*away, t0 + 7.0 + pause],
    ]
    return PersonPath(np.array(wps), 0.22)


def _random_people(seed: int, count: int | tuple[int, int], kinds: tuple[str, ...],
                   room: RoomSpec, door: Door, start: np.ndarray) -> list[PersonPath]:
    """People of a random room, from their own stream of ``seed``. Each is one of

    ``beside``       stands beside the straight line from the start to the doorway
                     (0.6–1.1 m off it, 35–75 % of the way), there from the start or
                     walking there to arrive within 1–4 s; stays;
    ``doorway``      walks into the doorway and stands in it for 0–10 s, then walks on
                     (:func:`_random_person`);
    ``across_room``  walks across the room through the chair's approach, wall to wall,
                     at 0.7–1.2 m/s, setting off within 0–10 s;
    ``across_door``  walks across just before or beyond the doorway, likewise;
    ``toward``       comes through the doorway (or from in front of it) towards the
                     chair, passes 0.9–1.3 m beside its start and walks on to the back
                     of the room, setting off within 0–8 s.

    Every position lies inside the rooms, 0.3 m from their walls; none overlaps the
    chair's start footprint (at least the radius + 0.3 m from it).
    """
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x9E0913]))
    lo, hi = (count, count) if np.isscalar(count) else count
    n = int(rng.integers(int(lo), int(hi) + 1))
    W, D, B, t = room.width, room.depth, room.beyond, room.wall_thickness
    S, M = np.asarray(start[:2], float), door.midpoint
    u = (M - S) / max(float(np.hypot(*(M - S))), 1e-9)
    across = np.array([-u[1], u[0]])

    def inside(p, beyond=False):
        y0, y1 = (D + t + 0.3, D + t + B - 0.3) if beyond else (0.3, D - 0.3)
        return np.array([min(max(p[0], 0.3), W - 0.3), min(max(p[1], y0), y1)])

    def walk(points, t0, speed):
        """Waypoints through ``points`` from ``t0`` at ``speed`` (standing there before)."""
        rows, tt = [[*points[0], 0.0], [*points[0], t0]], t0
        for a, b in zip(points[:-1], points[1:], strict=True):
            tt += float(np.hypot(*(b - a))) / speed
            rows.append([*b, tt])
        return np.array(rows)

    out: list[PersonPath] = []
    for _ in range(n):
        kind = str(rng.choice(list(kinds)))
        r = 0.22
        for _try in range(20):
            side = float(rng.choice([-1.0, 1.0]))
            speed = float(rng.uniform(0.7, 1.2))
            if kind == "beside":
                stand = inside(S + rng.uniform(0.35, 0.75) * (M - S)
                               + side * rng.uniform(0.6, 1.1) * across)
                if rng.uniform() < 0.5:
                    wps = np.array([[*stand, 0.0], [*stand, 3600.0]])
                else:
                    come = inside(stand + side * 1.5 * across)
                    arrive = float(rng.uniform(1.0, 4.0))
                    wps = np.array([[*come, 0.0], [*stand, arrive], [*stand, 3600.0]])
            elif kind == "doorway":
                wps = _random_person(rng, door, pause=(0.0, 10.0)).waypoints
                wps[:, 0] = np.clip(wps[:, 0], 0.3, W - 0.3)
            elif kind == "across_room":
                y = S[1] + rng.uniform(0.3, 0.8) * (M[1] - S[1])
                a, b = inside([0.0, y]), inside([W, y])
                a, b = (a, b) if side > 0 else (b, a)
                wps = walk([a, b], float(rng.uniform(0.0, 10.0)), speed)
            elif kind == "across_door":
                if rng.uniform() < 0.5:
                    y, far = D + t + rng.uniform(0.5, 1.5), True
                else:
                    y, far = D - rng.uniform(0.6, 1.2), False
                a, b = inside([0.0, y], far), inside([W, y], far)
                a, b = (a, b) if side > 0 else (b, a)
                wps = walk([a, b], float(rng.uniform(0.0, 12.0)), speed)
            else:  # toward
                if rng.uniform() < 0.5:
                    points = [inside(M + door.normal * rng.uniform(1.0, 2.0), True), M.copy()]
                else:
                    points = [inside(M - door.normal * 0.8)]
                points += [inside(S + side * rng.uniform(0.9, 1.3) * across),
                           inside(S - 1.5 * u + side * 1.1 * across)]
                wps = walk(points, float(rng.uniform(0.0, 8.0)), speed)
            if all(_start_gap(w, start) > r + 0.3 for w in wps[:1]) and \
                    _start_gap(wps[-1], start) > r + 0.3 and \
                    (kind != "beside" or _start_gap(wps[-1], start) > r + 0.5):
                out.append(PersonPath(wps, r))
                break
    return out
