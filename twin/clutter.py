"""Clutter for the generated rooms: furniture against the walls and in the corners, narrow
recesses and wide alcoves that are not doors, thick walls with a stepped reveal at the
doorway, a second doorway, and the whole room turned to any angle.

:func:`draw` draws it, in the room's frame, from its own random stream (so that a room's
size, doorway and start are those of the same seed without clutter), each feature with the
probability :class:`Clutter` gives it. What it draws never blocks the chair: furniture
keeps out of a disc around the start (where the chair may turn in place), of a corridor
from the start to the doorway, of the approach to each doorway, and of the mouth of every
opening. :func:`twin.scenario.random_scenario` builds the room from it.

Sizes (m): cabinets 0.4–1.6 long, 0.3–0.65 deep, 0.5–2 high, standing 0–6 cm off the wall;
corner pieces 0.4–0.9 square; tables 0.6–1.2 × 0.5–0.8 boxes or 0.3–0.5 m radius
cylinders, 0.75 high; small boxes 0.2–0.5, 0.35–0.7 high. Recesses 0.25–0.5 wide (less than
the chair's 0.62 m), 0.2–0.6 deep; wide openings 1.5–2.5 wide (more than the widest
doorway the detector accepts, 1.3 m), alcoves 0.6–1.5 deep; thick walls 0.2–0.4 with a
0.03–0.1 reveal; the second doorway as wide as the first's range allows, through a side or
the back wall.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from wheelchair_twin.twin.walls import Opening

#: keep-outs (m): around the start (turning in place sweeps ≈ 0.81 m), the corridor's
#: half width, and the approach to a doorway (depth before it, margin beside it)
START_CLEAR = 1.0
CORRIDOR = 0.7
APPROACH = (1.8, 0.4)
#: the mouth of an opening kept free, and the spacing between two pieces (m)
MOUTH = 0.6
SPACING = 0.02
END = 0.3  # an opening keeps this much wall to the ends of its wall (m)
TRIES = 30

Rect = tuple[float, float, float, float]  # x0, y0, x1, y1


@dataclass(frozen=True)
class Clutter:
    """Probabilities (0–1) of each kind of clutter in a random room, and how much.

    Attributes:
        furniture: chance of furniture against the walls and in the corners.
        pieces: (fewest, most) pieces in a furnished room, uniform.
        recess: chance of a recess narrower than the chair.
        wide_opening: chance of an opening wider than a door, into an alcove.
        rotate: chance that the room is turned by a uniform angle.
        thick_walls: chance of thick walls with a stepped reveal at the doorway.
        second_door: chance of a second doorway.
    """

    furniture: float = 0.0
    pieces: tuple[int, int] = (2, 6)
    recess: float = 0.0
    wide_opening: float = 0.0
    rotate: float = 0.0
    thick_walls: float = 0.0
    second_door: float = 0.0

    @property
    def any(self) -> bool:
        return max(self.furniture, self.recess, self.wide_opening, self.rotate,
                   self.thick_walls, self.second_door) > 0.0


@dataclass(frozen=True)
class Piece:
    """A piece of furniture: centre, half sizes, height, ``box`` or ``cylinder`` (radius
    sx)."""

    x: float
    y: float
    sx: float
    sy: float
    height: float
    shape: str = "box"

    @property
    def rect(self) -> Rect:
        return (self.x - self.sx, self.y - self.sy, self.x + self.sx, self.y + self.sy)


@dataclass
class Drawn:
    """What :func:`draw` drew (room frame)."""

    wall_thickness: float
    door_reveal: float = 0.0
    rotation: float = 0.0
    openings: list[Opening] = field(default_factory=list)
    furniture: list[Piece] = field(default_factory=list)


@dataclass(frozen=True)
class Layout:
    """The room :func:`draw` clutters (room frame): interior ``width`` × ``depth``, wall
    thickness, the doorway's x span (None: none), the start, the door widths drawn from."""

    width: float
    depth: float
    wall_thickness: float
    door: tuple[float, float] | None
    start: np.ndarray
    door_widths: tuple[float, float] = (0.8, 1.1)


def draw(rng: np.random.Generator, c: Clutter, room: Layout) -> Drawn:
    """Clutter for ``room`` (module doc); the same generator state, the same clutter."""
    W, D = room.width, room.depth
    out = Drawn(room.wall_thickness)
    u = rng.uniform(size=6)  # one decision per feature, always drawn
    if u[0] < c.thick_walls:
        out.wall_thickness = float(rng.uniform(0.2, 0.4))
        if room.door is not None:
            reveal = float(rng.uniform(0.03, 0.1))
            sides = [a for a in (room.door[0], W - room.door[1]) if a > 1e-9]
            if all(a >= reveal + 0.05 for a in sides):
                out.door_reveal = reveal
    taken = _taken(room)
    approaches = [_approach_main(room)]
    room = replace(room, wall_thickness=out.wall_thickness)
    if u[1] < c.second_door:
        o = _place_opening(rng, room, taken, ("back", "left", "right"),
                           room.door_widths, (0.0, 0.0))
        if o is not None:
            out.openings.append(o)
            approaches.append(_mouth(o, W, D, APPROACH[0] * 2 / 3))
    if u[2] < c.recess:
        o = _place_opening(rng, room, taken, ("back", "left", "right", "door"),
                           (0.25, 0.5), (0.2, 0.6))
        if o is not None:
            out.openings.append(o)
    if u[3] < c.wide_opening:
        o = _place_opening(rng, room, taken, ("back", "left", "right"), (1.5, 2.5),
                           (0.6, 1.5))
        if o is not None:
            out.openings.append(o)
    if u[4] < c.rotate:
        # drawn in degrees: a scenario file (in degrees) gives the same angle exactly
        out.rotation = math.radians(float(rng.uniform(-180.0, 180.0)))
    if u[5] < c.furniture:
        n = int(rng.integers(c.pieces[0], c.pieces[1] + 1))
        keep_out = approaches + [_mouth(o, W, D, MOUTH) for o in out.openings]
        for _ in range(n):
            p = _place_piece(rng, room, keep_out, out.furniture)
            if p is not None:
                out.furniture.append(p)
    return out


# --------------------------------------------------------------------------- openings

def _length(wall: str, room: Layout) -> float:
    return room.width if wall in ("back", "door") else room.depth


def _taken(room: Layout) -> dict[str, list[tuple[float, float]]]:
    out: dict[str, list[tuple[float, float]]] = {w: [] for w in ("back", "left", "right",
                                                                 "door")}
    if room.door is not None:
        out["door"].append((room.door[0] - 0.3, room.door[1] + 0.3))
        # the doorway's jamb corners: keep the side walls' ends beside it whole
        if room.door[0] < 1e-9:
            out["left"].append((room.depth - 1.0, room.depth))
        if room.door[1] > room.width - 1e-9:
            out["right"].append((room.depth - 1.0, room.depth))
    return out


def _place_opening(rng, room: Layout, taken, walls, widths, depths) -> Opening | None:
    """An opening of a width and depth drawn from the ranges, on one of ``walls``, clear
    of what is ``taken`` (updated); None if it does not fit after a few tries."""
    for _ in range(TRIES):
        wall = str(walls[int(rng.integers(len(walls)))])
        width = float(rng.uniform(*widths))
        depth = float(rng.uniform(*depths)) if depths[1] > 0 else 0.0
        lo, hi = END + width / 2, _length(wall, room) - END - width / 2
        if hi <= lo:
            continue
        at = float(rng.uniform(lo, hi))
        # an alcove's closing boxes reach a wall's thickness beyond its gap
        a0, a1 = at - width / 2, at + width / 2
        gap = 0.1 + room.wall_thickness
        if any(a0 < b1 + gap and b0 < a1 + gap for b0, b1 in taken[wall]):
            continue
        o = Opening(wall, at, width, depth)
        if _rect_point(_mouth(o, room.width, room.depth, START_CLEAR - 0.3), room.start[:2]) \
                <= 0.0:
            continue  # not right behind or beside the chair's start
        taken[wall].append((a0, a1))
        return o
    return None


def _mouth(o: Opening, W: float, D: float, reach: float) -> Rect:
    """The rectangle ``reach`` deep in front of an opening (room frame)."""
    a0, a1 = o.span
    if o.wall == "back":
        return (a0 - 0.05, 0.0, a1 + 0.05, reach)
    if o.wall == "left":
        return (0.0, a0 - 0.05, reach, a1 + 0.05)
    if o.wall == "right":
        return (W - reach, a0 - 0.05, W, a1 + 0.05)
    return (a0 - 0.05, D - reach, a1 + 0.05, D)


def _approach_main(room: Layout) -> Rect:
    if room.door is None:
        return (0.0, 0.0, 0.0, 0.0)
    depth, side = APPROACH
    return (room.door[0] - side, room.depth - depth, room.door[1] + side, room.depth)


# --------------------------------------------------------------------------- furniture

_KINDS = ("cabinet", "corner", "table", "round", "box")
_WEIGHTS = np.array([0.35, 0.2, 0.2, 0.15, 0.1])


def _place_piece(rng, room: Layout, keep_out: list[Rect], placed: list[Piece]) \
        -> Piece | None:
    """A piece of furniture against a wall or in a corner, clear of the keep-outs and of
    the pieces already placed; None if none fits after a few tries."""
    W, D = room.width, room.depth
    mid = _door_mid(room)
    for _ in range(TRIES):
        kind = _KINDS[int(rng.choice(len(_KINDS), p=_WEIGHTS))]
        piece = _draw_piece(rng, kind, W, D)
        r = piece.rect
        if r[0] < -1e-9 or r[1] < -1e-9 or r[2] > W + 1e-9 or r[3] > D + 1e-9:
            continue
        if _rect_point(r, room.start[:2]) < START_CLEAR:
            continue
        if mid is not None and _rect_segment(r, room.start[:2], mid) < CORRIDOR:
            continue
        if any(_overlap(r, k) for k in keep_out):
            continue
        if any(_overlap(r, p.rect, SPACING) for p in placed):
            continue
        return piece
    return None


def _door_mid(room: Layout) -> np.ndarray | None:
    if room.door is None:
        return None
    return np.array([(room.door[0] + room.door[1]) / 2, room.depth])


def _draw_piece(rng, kind: str, W: float, D: float) -> Piece:
    """A piece of ``kind`` at a wall or corner drawn uniformly (it may not fit: the
    caller checks)."""
    off = float(rng.uniform(0.0, 0.06))  # off the wall
    if kind == "cabinet":
        length, deep = float(rng.uniform(0.4, 1.6)), float(rng.uniform(0.3, 0.65))
        height = float(rng.uniform(0.5, 2.0))
    elif kind == "corner":
        length, deep = float(rng.uniform(0.4, 0.9)), float(rng.uniform(0.4, 0.9))
        height = float(rng.uniform(0.6, 2.0))
    elif kind == "table":
        length, deep, height = float(rng.uniform(0.6, 1.2)), float(rng.uniform(0.5, 0.8)), 0.75
    elif kind == "round":
        radius = float(rng.uniform(0.3, 0.5))
        length = deep = 2 * radius
        height = 0.75
        off = float(rng.uniform(0.0, 0.5))
    else:
        length, deep = float(rng.uniform(0.2, 0.5)), float(rng.uniform(0.2, 0.5))
        height = float(rng.uniform(0.35, 0.7))
    if kind == "corner":
        cx = int(rng.integers(2))
        cy = int(rng.integers(2))
        off2 = float(rng.uniform(0.0, 0.06))
        x = off + length / 2 if cx == 0 else W - off - length / 2
        y = off2 + deep / 2 if cy == 0 else D - off2 - deep / 2
        return Piece(x, y, length / 2, deep / 2, height)
    wall = int(rng.integers(4))  # back, left, right, door
    along = float(rng.uniform(0.0, 1.0))
    if wall in (0, 3):  # length along x
        x = length / 2 + along * (W - length)
        y = off + deep / 2 if wall == 0 else D - off - deep / 2
        sx, sy = length / 2, deep / 2
    else:
        y = length / 2 + along * (D - length)
        x = off + deep / 2 if wall == 1 else W - off - deep / 2
        sx, sy = deep / 2, length / 2
    if kind == "round":
        return Piece(x, y, length / 2, length / 2, height, "cylinder")
    return Piece(x, y, sx, sy, height)


# --------------------------------------------------------------------------- 2-D tests

def _overlap(a: Rect, b: Rect, gap: float = 0.0) -> bool:
    return a[0] < b[2] + gap and b[0] < a[2] + gap and a[1] < b[3] + gap and b[1] < a[3] + gap


def _rect_point(r: Rect, p) -> float:
    """Distance from a point to a rectangle (negative inside: minus the depth)."""
    dx = max(r[0] - p[0], p[0] - r[2])
    dy = max(r[1] - p[1], p[1] - r[3])
    if dx <= 0 and dy <= 0:
        return max(dx, dy)
    return math.hypot(max(dx, 0.0), max(dy, 0.0))


def _rect_segment(r: Rect, a, b) -> float:
    """Distance from the segment a–b to a rectangle (0 when they meet)."""
    if _clips(r, a, b):
        return 0.0
    corners = [(r[0], r[1]), (r[2], r[1]), (r[2], r[3]), (r[0], r[3])]
    return min(max(_rect_point(r, a), 0.0), max(_rect_point(r, b), 0.0),
               *(_segment_point(a, b, c) for c in corners))


def _segment_point(a, b, p) -> float:
    a, b, p = (np.asarray(v, float) for v in (a, b, p))
    ab = b - a
    t = float(np.clip((p - a) @ ab / max(ab @ ab, 1e-18), 0.0, 1.0))
    return float(np.hypot(*(a + t * ab - p)))


def _clips(r: Rect, a, b) -> bool:
    """Does the segment a–b pass through the rectangle (Liang–Barsky)?"""
    t0, t1 = 0.0, 1.0
    dx, dy = b[0] - a[0], b[1] - a[1]
    for p, q in ((-dx, a[0] - r[0]), (dx, r[2] - a[0]), (-dy, a[1] - r[1]),
                 (dy, r[3] - a[1])):
        if p == 0:
            if q < 0:
                return False
            continue
        t = q / p
        if p < 0:
            t0 = max(t0, t)
        else:
            t1 = min(t1, t)
        if t0 > t1:
            return False
    return True
