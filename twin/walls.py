"""The walls of a generated room as boxes, in the room's frame: the room, its doorway, the
room beyond the doorway, and the openings in its walls (recesses, alcoves, second doors).

The room's interior is x ∈ [0, width], y ∈ [0, depth]; the wall with the doorway has its
inner face at y = depth and the room beyond it reaches ``beyond`` further (as
:mod:`twin.scenario` describes). Each wall is described in its own coordinates: ``u``
along its inner face, ``v`` into the wall from that face (0 … thickness), so that an
opening is a span of ``u`` and an alcove reaches to ``v = depth``:

========  ====================  ===============================
wall      inner face            u runs along
========  ====================  ===============================
back      y = 0 (v towards −y)  x, from −t to width + t
left      x = 0 (v towards −x)  y, from 0 to depth + t + beyond
right     x = width (v → +x)    y, from 0 to depth + t + beyond
door      y = depth (v → +y)    x, from 0 to width
========  ====================  ===============================

Only :func:`pieces` builds boxes; :mod:`twin.scene` turns them into geoms and
:class:`twin.scenario.RoomSpec` knows which openings are doorways.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

WALLS = ("back", "left", "right", "door")

Rect = tuple[float, float, float, float]  # x0, y0, x1, y1 (room frame)


@dataclass(frozen=True)
class Opening:
    """A gap in one of the room's walls.

    Attributes:
        wall: ``back``, ``left``, ``right`` or ``door`` (module doc).
        at: centre of the gap along the wall's inner face (x for back and door, y for
            left and right), in the room frame (m).
        width: of the gap (m).
        depth: 0: the gap goes through the wall (to the outside, or for the door wall
            into the room beyond: a second doorway when it is a door's width); > 0: an
            alcove this deep behind the wall's inner face, closed at its back (m).
    """

    wall: str
    at: float
    width: float
    depth: float = 0.0

    @property
    def span(self) -> tuple[float, float]:
        return (self.at - self.width / 2, self.at + self.width / 2)


def wall_span(wall: str, width: float, depth: float, beyond: float, t: float) \
        -> tuple[float, float]:
    """The ``u`` range of ``wall`` (module doc)."""
    if wall == "back":
        return (-t, width + t)
    if wall in ("left", "right"):
        return (0.0, depth + t + beyond)
    return (0.0, width)


def to_room(wall: str, width: float, depth: float, u0: float, u1: float, v0: float,
            v1: float) -> Rect:
    """The room-frame rectangle of the wall-frame box u ∈ [u0, u1], v ∈ [v0, v1]."""
    if wall == "back":
        return (u0, -v1, u1, -v0)
    if wall == "left":
        return (-v1, u0, -v0, u1)
    if wall == "right":
        return (width + v0, u0, width + v1, u1)
    return (u0, depth + v0, u1, depth + v1)


def through_door(wall: str, width: float, depth: float, span: tuple[float, float]) \
        -> tuple[np.ndarray, np.ndarray]:
    """Jambs (left first, as seen when crossing outwards) and crossing direction of a
    through opening spanning ``span`` of ``wall``, on the wall's inner face."""
    a0, a1 = span
    if wall == "back":
        return np.array([[a1, 0.0], [a0, 0.0]]), np.array([0.0, -1.0])
    if wall == "left":
        return np.array([[0.0, a0], [0.0, a1]]), np.array([-1.0, 0.0])
    if wall == "right":
        return np.array([[width, a1], [width, a0]]), np.array([1.0, 0.0])
    return np.array([[a0, depth], [a1, depth]]), np.array([0.0, 1.0])


def _split(u0: float, u1: float, gaps: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The pieces of [u0, u1] between the gaps."""
    out, at = [], u0
    for g0, g1 in sorted(gaps):
        if g0 - at > 1e-9:
            out.append((at, g0))
        at = max(at, g1)
    if u1 - at > 1e-9:
        out.append((at, u1))
    return out


def pieces(width: float, depth: float, beyond: float, t: float,
           door: tuple[float, float] | None, reveal: float = 0.0,
           openings: tuple[Opening, ...] = ()) -> list[tuple[str, Rect]]:
    """Named wall boxes of a room (module doc): ``door`` is the doorway's span of x
    (None: no doorway), ``reveal`` widens it on each side where it has a wall piece through
    the inner half of the door wall (a stepped reveal), ``openings`` cut the walls.

    Without openings and reveal the boxes are those of the plain room, in the same order
    and with the same names: back, left, right, far, then the door wall's pieces
    (``wall_door_left``/``wall_door_right``, or ``wall_door`` when there is no doorway).
    """
    W, D, B = width, depth, beyond
    by_wall = {w: [o for o in openings if o.wall == w] for w in WALLS}
    out: list[tuple[str, Rect]] = []
    for wall in ("back", "left", "right"):
        u0, u1 = wall_span(wall, W, D, B, t)
        gaps = [o.span for o in by_wall[wall]]
        parts = _split(u0, u1, gaps)
        for k, (a, b) in enumerate(parts):
            name = f"wall_{wall}" if not gaps else f"wall_{wall}_{k}"
            out.append((name, to_room(wall, W, D, a, b, 0.0, t)))
        if wall == "right":
            out.append(("wall_far", (-t, D + t + B, W + t, D + 2 * t + B)))
    others = [o.span for o in by_wall["door"]]
    if door is not None and not others and reveal <= 0.0:
        xl, xr = door
        if xl > 1e-9:
            out.append(("wall_door_left", (0.0, D, xl, D + t)))
        if xr < W - 1e-9:
            out.append(("wall_door_right", (xr, D, W, D + t)))
    elif door is None and not others:
        out.append(("wall_door", (0.0, D, W, D + t)))
    else:
        inner = list(others)
        outer = list(others)
        if door is not None:
            xl, xr = door
            outer.append(door)
            inner.append((xl - reveal if xl > 1e-9 else xl, xr + reveal if xr < W - 1e-9
                           else xr))
        layers = [("", 0.0, t)] if reveal <= 0.0 or door is None else \
            [("", 0.0, t / 2), ("_outer", t / 2, t)]
        for suffix, v0, v1 in layers:
            gaps = inner if suffix == "" and len(layers) == 2 else outer
            for k, (a, b) in enumerate(_split(0.0, W, gaps)):
                out.append((f"wall_door{suffix}_{k}", to_room("door", W, D, a, b, v0, v1)))
    for i, o in enumerate(openings):
        out += [(f"opening_{i}_{part}", rect) for part, rect in _alcove(o, W, D, t)]
    return out


def _alcove(o: Opening, W: float, D: float, t: float) -> list[tuple[str, Rect]]:
    """The boxes that close an alcove behind an opening (none for a through opening)."""
    if o.depth <= 0.0:
        return []
    a0, a1 = o.span
    d = o.depth
    if d < t:
        return [("back", to_room(o.wall, W, D, a0, a1, d, t))]
    out = [("back", to_room(o.wall, W, D, a0 - t, a1 + t, d, d + t))]
    if d > t:
        out += [("side_a", to_room(o.wall, W, D, a0 - t, a0, t, d)),
                ("side_b", to_room(o.wall, W, D, a1, a1 + t, t, d))]
    return out
