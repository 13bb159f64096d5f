"""Cluttered rooms of the kind a ward or an office has, a SICK-like laser among them, and
the ground truth of which doors a scan sees (issue 14, the perception benchmark).

Independent of MuJoCo and of the twin's room generator: the walls are 2-D segments cast
against by :func:`raycast2d.true_ranges`.

**A room** (:func:`clutter_room`, one seed one room) is a convex quadrilateral, 3.5–8 m a
side, a rectangle or one with a corner pulled out of square (interior angles 60–120°),
turned by any angle. Each side is a wall 0.1–0.35 m thick (a solid rectangle, so an
opening cut through it shows its reveals). Cut into the walls, or built onto them:

* 0–2 **doors** (0.8–1.2 m; about a third of them flush with a square corner, the
  paper's Fig. 3a/3c, the rest at least 0.3 m from a corner, Fig. 3b);
* **wide openings** (1.6–3 m) that are not doors; **slots** through a wall too narrow for
  the chair (0.25–0.6 m); **recesses** (niches) that do not go through: narrow ones
  (0.25–0.65 m wide, up to 1.2 m deep) and door-wide shallow ones (0.7–1.6 m wide,
  0.1–0.45 m deep);
* behind each wall with an opening, a space reached through it: a corridor or the next
  room 1.2–4 m deep, or (one in five) nothing within the laser's range;
* **furniture** that keeps a door's approach free (0.3 m either side, 1 m into the
  room): cabinets and beds against the walls and in square corners, free-standing boxes
  and round bins; and on purpose the two look-alikes that fooled the detector —
  two cabinets against a wall with a door-wide gap between them, and a box a door's
  width from a wall.

**The laser** (:func:`sick_scan`) follows the SICK LMS-200 class: 181 beams over 180°,
10 m range, range noise ``N(0, σ)`` with σ = 1 cm, readings quantised to 1 cm (the
scanner's cm mode, as in the 80 m CARMEN logs), *mixed pixels* — where an edge falls
inside the beam's spot (modelled as three rays across ``spot`` = 0.5°) the reading is,
with probability ``mixed``, anywhere between the near and the far surface — and
dropouts (``nan``) with probability ``dropout`` a beam. REP 117 as the twin: ``inf``
beyond range.

**Ground truth** (:func:`visible_doors`): a door is *fully visible* from a laser pose when

1. both jambs (the room-side edges of the opening) lie in the field of view and within
   ``detect_range`` (8 m: a 0.8 m door still spans five 1° beams there);
2. the lines of sight to both jambs, and to the wall each jamb ends over ``beside``
   (0.25 m) next to it, are free (otherwise nothing tells the wall's end from the edge
   of whatever hides it);
3. nothing stands in front of the opening (every beam between the jambs reaches the
   door line), and at least ``through`` (2) beams pass through the opening past its
   far face (a door seen so obliquely that its reveal hides it is not seen).

:func:`score` matches a detector's doorways to the room's doors (midpoints within
``match`` = 0.2 m, any door, fully visible or not); a doorway that matches no door is an
*invented* one.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from wheelchair_twin.pipeline.bench.raycast2d import beam_angles, true_ranges
from wheelchair_twin.twin.observation import Scan

MAX_RANGE = 10.0
DETECT_RANGE = 8.0
MATCH = 0.2


@dataclass(frozen=True)
class Door:
    """A doorway of a room (world frame).

    Attributes:
        jambs: (2, 2) the room-side edges of the opening.
        normal: unit vector out of the room through the door.
        thickness: depth of the wall, i.e. of the reveals (m).
        beside: (2, 2) for each jamb, the point ``beside`` along the wall that the jamb
            ends (the door's own wall, or for a door flush with a corner the side wall).
        flush: whether the door abuts a side wall (Fig. 3a, 3c).
    """

    jambs: np.ndarray
    normal: np.ndarray
    thickness: float
    beside: np.ndarray
    flush: bool

    @property
    def midpoint(self) -> np.ndarray:
        return self.jambs.mean(axis=0)

    @property
    def width(self) -> float:
        return float(np.linalg.norm(self.jambs[1] - self.jambs[0]))


@dataclass(frozen=True)
class ClutterRoom:
    """One generated room (world frame).

    Attributes:
        walls: (k, 2, 2) every segment the laser can hit.
        doors: the room's doorways.
        inner: (4, 2) the room's inner outline, counter-clockwise.
        furniture: the furniture's outlines (each (c, 2), closed implicitly).
        decoys: ``(kind, (2, 2) edges)`` of the openings and recesses that are not doors
            (``wide``, ``slot``, ``recess``), for diagnostics.
        seed: the seed it was made from.
    """

    walls: np.ndarray
    doors: tuple[Door, ...]
    inner: np.ndarray
    furniture: tuple[np.ndarray, ...]
    decoys: tuple[tuple[str, np.ndarray], ...]
    seed: int


@dataclass(frozen=True)
class _Cut:
    """An opening or recess along one wall, in the wall's coordinate ``s`` (m)."""

    kind: str  # door, wide, slot, recess
    s0: float
    s1: float
    depth: float = 0.0  # recesses: how deep (m)
    flush: int = 0  # doors: −1 flush with the corner at s = 0, +1 at s = L, 0 neither


@dataclass(eq=False)
class _Edge:
    """One side of the room: from ``a`` along ``u`` for ``length``, ``n`` outward."""

    a: np.ndarray
    u: np.ndarray
    n: np.ndarray
    length: float
    thickness: float
    square_start: bool  # the interior angle at ``a`` is a right angle
    square_end: bool
    cuts: list[_Cut] = field(default_factory=list)

    def at(self, s: float, depth: float = 0.0) -> np.ndarray:
        """The point ``s`` along the inner face, ``depth`` outward."""
        return self.a + s * self.u + depth * self.n


def _rect(e: _Edge, s0: float, s1: float, d0: float, d1: float) -> list[np.ndarray]:
    """The four sides of the rectangle ``[s0, s1] × [d0, d1]`` in the frame of ``e``."""
    c = [e.at(s0, d0), e.at(s1, d0), e.at(s1, d1), e.at(s0, d1)]
    return [np.array([c[k], c[(k + 1) % 4]]) for k in range(4)]


def _polygon(c: np.ndarray) -> list[np.ndarray]:
    return [np.array([c[k], c[(k + 1) % len(c)]]) for k in range(len(c))]


# ---------------------------------------------------------------- the room's outline


def _outline(rng: np.random.Generator) -> np.ndarray:
    """A rectangle, or (one in three) one with its third corner pulled out of square."""
    w, d = rng.uniform(3.5, 8.0, 2)
    c = np.array([[0.0, 0.0], [w, 0.0], [w, d], [0.0, d]])
    if rng.random() < 0.35:
        for _ in range(50):
            q = c.copy()
            q[2] += rng.uniform(-1.2, 1.2, 2)
            if all(60.0 <= a <= 120.0 for a in _angles(q)) and \
                    min(np.linalg.norm(q - np.roll(q, -1, 0), axis=1)) >= 3.5:
                c = q
                break
    return c


def _angles(c: np.ndarray) -> list[float]:
    """Interior angles (degrees) of the polygon ``c`` (counter-clockwise)."""
    out = []
    for k in range(len(c)):
        p, q, r = c[k - 1], c[k], c[(k + 1) % len(c)]
        a, b = p - q, r - q
        out.append(math.degrees(math.acos(np.clip(a @ b / np.linalg.norm(a) /
                                                  np.linalg.norm(b), -1, 1))))
    return out


def _edges(c: np.ndarray, rng: np.random.Generator) -> list[_Edge]:
    ang = _angles(c)
    out = []
    for k in range(len(c)):
        a, b = c[k], c[(k + 1) % len(c)]
        L = float(np.linalg.norm(b - a))
        u = (b - a) / L
        out.append(_Edge(a, u, np.array([u[1], -u[0]]), L, float(rng.uniform(0.1, 0.35)),
                         abs(ang[k] - 90.0) < 1e-6,
                         abs(ang[(k + 1) % len(c)] - 90.0) < 1e-6))
    return out


# ---------------------------------------------------------------- openings and recesses


def _free(e: _Edge, s0: float, s1: float, gap: float = 0.4) -> bool:
    return all(s1 + gap <= c.s0 or s0 >= c.s1 + gap for c in e.cuts)


def _place_cut(rng: np.random.Generator, edges: list[_Edge], kind: str) -> bool:
    """One more opening or recess of ``kind`` on a wall that can take it."""
    for _ in range(30):
        k = int(rng.integers(len(edges)))
        e = edges[k]
        deep = [c for c in e.cuts if c.kind == "recess" and c.depth > e.thickness]
        through = [c for c in e.cuts if c.kind != "recess"]
        flush, depth = 0, 0.0
        if kind == "door":
            a = rng.uniform(0.8, 1.2)
        elif kind == "wide":
            a = rng.uniform(1.6, 3.0)
        elif kind == "slot":
            a = rng.uniform(0.25, 0.6)
        else:
            if rng.random() < 0.5:
                a, depth = rng.uniform(0.25, 0.65), rng.uniform(0.15, 1.2)
            else:
                a, depth = rng.uniform(0.7, 1.6), rng.uniform(0.1, 0.45)
            if through:  # a wall with a space behind it: niches within its thickness
                depth = min(depth, 0.8 * e.thickness)
        if kind != "recess" and deep:
            continue  # a deep recess pokes out where the space behind this wall would be
        if a + 0.6 > e.length:
            continue
        # a corner keeps a wall: one flush door at most
        start_free = e.square_start and not any(c.flush > 0 for c in edges[k - 1].cuts)
        end_free = e.square_end and not any(c.flush < 0 for c in edges[(k + 1) % 4].cuts)
        if kind == "door" and rng.random() < 0.35 and (start_free or end_free):
            flush = -1 if start_free and (not end_free or rng.random() < 0.5) else 1
            s0 = 0.0 if flush < 0 else e.length - a
        else:
            s0 = rng.uniform(0.3, e.length - 0.3 - a)
        if _free(e, s0, s0 + a):
            e.cuts.append(_Cut(kind, s0, s0 + a, depth, flush))
            return True
    return False


_EXT = 0.45  # walls run this far past the corners, so that thick walls meet


def _wall(e: _Edge, out: list[np.ndarray]) -> None:
    """The wall of ``e`` with its cuts, and what lies behind the openings."""
    t = e.thickness
    s = -_EXT
    for c in sorted(e.cuts, key=lambda c: c.s0):
        lo = c.s0 if c.flush >= 0 else -_EXT
        hi = c.s1 if c.flush <= 0 else e.length + _EXT
        if lo > s:
            out += _rect(e, s, lo, 0.0, t)
        s = hi
        if c.kind == "recess":
            d = c.depth
            if d < t:
                out += _rect(e, c.s0, c.s1, d, t)
            else:
                out += _rect(e, c.s0 - 0.1, c.s0, t, d + 0.1)
                out += _rect(e, c.s1, c.s1 + 0.1, t, d + 0.1)
                out += _rect(e, c.s0 - 0.1, c.s1 + 0.1, d, d + 0.1)
    if s < e.length + _EXT:
        out += _rect(e, s, e.length + _EXT, 0.0, t)


def _behind(rng: np.random.Generator, e: _Edge, out: list[np.ndarray]) -> None:
    """The corridor or room reached through the openings of ``e`` (none: no wall)."""
    through = [c for c in e.cuts if c.kind != "recess"]
    if not through:
        return
    t = e.thickness
    lo = min(c.s0 for c in through)
    hi = max(c.s1 for c in through)
    # flush with a corner: the side wall runs on as the space's side wall
    s0 = 0.0 if any(c.flush < 0 for c in through) else max(0.0, lo - rng.uniform(0.3, 2.5))
    s1 = e.length if any(c.flush > 0 for c in through) else \
        min(e.length, hi + rng.uniform(0.3, 2.5))
    depth = 14.0 if rng.random() < 0.2 else rng.uniform(1.2, 4.0)
    out += _rect(e, s0 - 0.1, s0, t, t + depth + 0.1)
    out += _rect(e, s1, s1 + 0.1, t, t + depth + 0.1)
    out += _rect(e, s0 - 0.1, s1 + 0.1, t + depth, t + depth + 0.1)


def _run(e: _Edge, s: float, step: int) -> float:
    """How far the inner face of ``e`` runs from ``s`` (``step`` −1 towards its start, +1
    towards its end) before the next cut or corner, at most ``_BESIDE``."""
    if step < 0:
        stop = max([c.s1 for c in e.cuts if c.s1 <= s + 1e-9] + [0.0])
    else:
        stop = min([c.s0 for c in e.cuts if c.s0 >= s - 1e-9] + [e.length])
    return min(_BESIDE, abs(s - stop))


_BESIDE = 1.0  # how much of the wall beside a jamb is looked at for its returns (m)


def _door(e: _Edge, c: _Cut, prev: _Edge, nxt: _Edge) -> Door:
    p, q = e.at(c.s0), e.at(c.s1)
    if c.flush < 0:  # the side wall, from the corner into the room
        bp = prev.at(prev.length - _run(prev, prev.length, -1))
    else:
        bp = e.at(c.s0 - _run(e, c.s0, -1))
    if c.flush > 0:
        bq = nxt.at(_run(nxt, 0.0, 1))
    else:
        bq = e.at(c.s1 + _run(e, c.s1, 1))
    return Door(np.array([p, q]), e.n.copy(), e.thickness, np.array([bp, bq]), c.flush != 0)


# ---------------------------------------------------------------- furniture


def _inside(poly: np.ndarray, inner: np.ndarray, tol: float = 1e-9) -> bool:
    """Every vertex of ``poly`` inside the convex counter-clockwise outline ``inner``."""
    for k in range(len(inner)):
        a, b = inner[k], inner[(k + 1) % len(inner)]
        d = b - a
        cross = d[0] * (poly[:, 1] - a[1]) - d[1] * (poly[:, 0] - a[0])
        if np.any(cross < -tol * np.linalg.norm(d)):
            return False
    return True


def _overlap(p: np.ndarray, q: np.ndarray, margin: float = 0.0) -> bool:
    """Whether two convex polygons come within ``margin`` of each other (separating
    axes, the margin added to the gap along each axis)."""
    for poly in (p, q):
        for k in range(len(poly)):
            d = poly[(k + 1) % len(poly)] - poly[k]
            ax = np.array([-d[1], d[0]]) / np.linalg.norm(d)
            a, b = p @ ax, q @ ax
            if a.max() + margin <= b.min() or b.max() + margin <= a.min():
                return False
    return True


def _box(e: _Edge, s0: float, s1: float, d0: float, d1: float) -> np.ndarray:
    """A box against the inner side of wall ``e``: ``d`` counts into the room."""
    return np.array([e.at(s0, -d0), e.at(s1, -d0), e.at(s1, -d1), e.at(s0, -d1)])


def _free_box(rng: np.random.Generator, inner: np.ndarray) -> np.ndarray:
    lo, hi = inner.min(axis=0), inner.max(axis=0)
    cx, cy = rng.uniform(lo, hi)
    a, b = rng.uniform(0.2, 0.7), rng.uniform(0.2, 0.5)
    th = rng.uniform(-math.pi, math.pi)
    c, s = math.cos(th), math.sin(th)
    pts = np.array([[-a, -b], [a, -b], [a, b], [-a, b]])
    return pts @ np.array([[c, s], [-s, c]]) + (cx, cy)


def _bin(rng: np.random.Generator, inner: np.ndarray) -> np.ndarray:
    lo, hi = inner.min(axis=0), inner.max(axis=0)
    r = rng.uniform(0.12, 0.3)
    k = np.arange(12) * (2 * math.pi / 12)
    return rng.uniform(lo, hi) + r * np.column_stack((np.cos(k), np.sin(k)))


def _furniture(rng: np.random.Generator, edges: list[_Edge], inner: np.ndarray,
               keep_out: list[np.ndarray]) -> list[np.ndarray]:
    items: list[np.ndarray] = []

    def add(poly: np.ndarray, gap: float = 0.05) -> bool:
        if not _inside(poly, inner):
            return False
        if any(_overlap(poly, k) for k in keep_out) or \
                any(_overlap(poly, k, gap) for k in items):
            return False
        items.append(poly)
        return True

    def against(e: _Edge, s0: float, length: float, depth: float) -> bool:
        off = rng.uniform(0.0, 0.03)
        return add(_box(e, s0, s0 + length, off, off + depth))

    for _ in range(int(rng.integers(2, 11))):
        kind = rng.choice(["wall", "corner", "free", "bin"], p=[0.45, 0.2, 0.2, 0.15])
        for _try in range(20):
            e = edges[int(rng.integers(len(edges)))]
            length, depth = rng.uniform(0.4, 2.0), rng.uniform(0.3, 0.7)
            if kind == "wall":
                ok = against(e, rng.uniform(0.0, max(e.length - length, 0.0)), length, depth)
            elif kind == "corner":
                if not (e.square_start or e.square_end):
                    continue
                s0 = 0.0 if e.square_start and (not e.square_end or rng.random() < 0.5) \
                    else e.length - length
                ok = against(e, s0, length, depth)
            elif kind == "free":
                ok = add(_free_box(rng, inner), 0.3)
            else:
                ok = add(_bin(rng, inner), 0.3)
            if ok:
                break
    if rng.random() < 0.5:  # two cabinets a door's width apart along one wall
        for _try in range(20):
            e = edges[int(rng.integers(len(edges)))]
            l1, l2, gap = rng.uniform(0.5, 1.5), rng.uniform(0.5, 1.5), rng.uniform(0.75, 1.25)
            depth = rng.uniform(0.35, 0.7)
            s0 = rng.uniform(0.0, max(e.length - l1 - l2 - gap, 0.0))
            a = _box(e, s0, s0 + l1, 0.01, depth)
            b = _box(e, s0 + l1 + gap, s0 + l1 + gap + l2, 0.01, depth + rng.uniform(-0.05, 0.05))
            n0 = len(items)
            if add(a) and add(b, gap - 0.01):
                break
            del items[n0:]
    if rng.random() < 0.5:  # a box a door's width out from a wall
        for _try in range(20):
            e = edges[int(rng.integers(len(edges)))]
            gap, length, depth = rng.uniform(0.75, 1.25), rng.uniform(0.5, 1.6), \
                rng.uniform(0.4, 0.9)
            s0 = rng.uniform(0.0, max(e.length - length, 0.0))
            if add(_box(e, s0, s0 + length, gap, gap + depth), 0.3):
                break
    return items


# ---------------------------------------------------------------- the room


def clutter_room(seed: int, doors: int | None = None) -> ClutterRoom:
    """The cluttered room of ``seed`` (module docstring); ``doors`` fixes their number."""
    rng = np.random.default_rng(seed)
    inner = _outline(rng)
    edges = _edges(inner, rng)
    n_doors = int(rng.choice([0, 1, 2], p=[0.1, 0.5, 0.4])) if doors is None else doors
    for kind, n in (("door", n_doors), ("wide", int(rng.integers(0, 2))),
                    ("slot", int(rng.integers(0, 2))), ("recess", int(rng.integers(0, 3)))):
        for _ in range(n):
            _place_cut(rng, edges, kind)
    walls: list[np.ndarray] = []
    for e in edges:
        _wall(e, walls)
        _behind(rng, e, walls)
    found, decoys, keep_out = [], [], []
    for k, e in enumerate(edges):
        for c in e.cuts:
            if c.kind == "door":
                found.append(_door(e, c, edges[k - 1], edges[(k + 1) % len(edges)]))
            else:
                decoys.append((c.kind, np.array([e.at(c.s0), e.at(c.s1)])))
            if c.kind in ("door", "wide"):  # the approach stays free
                keep_out.append(_box(e, c.s0 - 0.5, c.s1 + 0.5, -0.01, 1.0))
    furniture = _furniture(rng, edges, inner, keep_out)
    for f in furniture:
        walls += _polygon(f)
    # the whole room at any angle, anywhere
    th = rng.uniform(-math.pi, math.pi)
    c, s = math.cos(th), math.sin(th)
    rot = np.array([[c, s], [-s, c]])  # row vectors: p @ rot turns p by th
    off = rng.uniform(-20.0, 20.0, 2)

    def move(p):
        return np.asarray(p) @ rot + off

    doors_w = tuple(Door(move(d.jambs), d.normal @ rot, d.thickness, move(d.beside), d.flush)
                    for d in found)
    return ClutterRoom(move(np.array(walls)), doors_w, move(inner),
                       tuple(move(f) for f in furniture),
                       tuple((k, move(p)) for k, p in decoys), seed)


# ---------------------------------------------------------------- poses and scans


def _seg_dist(p: np.ndarray, walls: np.ndarray) -> float:
    a, b = walls[:, 0], walls[:, 1]
    d = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, d) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
    q = a + t[:, None] * d
    return float(np.min(np.hypot(*(p - q).T)))


def _in_polygon(p: np.ndarray, poly: np.ndarray) -> bool:
    """Even-odd test (any simple polygon)."""
    x, y = p
    inside = False
    for k in range(len(poly)):
        (x0, y0), (x1, y1) = poly[k], poly[(k + 1) % len(poly)]
        if (y0 > y) != (y1 > y) and x < x0 + (y - y0) * (x1 - x0) / (y1 - y0):
            inside = not inside
    return inside


def sample_pose(rng: np.random.Generator, room: ClutterRoom, clearance: float = 0.45,
                toward_door: float = 0.6) -> np.ndarray:
    """A laser pose (x, y, ψ) in the room's free space, ``clearance`` from everything;
    with probability ``toward_door`` facing a door (within ±60°), else any heading."""
    lo, hi = room.inner.min(axis=0), room.inner.max(axis=0)
    for _ in range(2000):
        p = rng.uniform(lo, hi)
        if not _inside(p[None], room.inner) or _seg_dist(p, room.walls) < clearance:
            continue
        if any(_in_polygon(p, f) for f in room.furniture):
            continue
        if room.doors and rng.random() < toward_door:
            d = room.doors[int(rng.integers(len(room.doors)))].midpoint - p
            psi = math.atan2(d[1], d[0]) + rng.uniform(-math.radians(60), math.radians(60))
        else:
            psi = rng.uniform(-math.pi, math.pi)
        return np.array([p[0], p[1], math.remainder(psi, 2 * math.pi)])
    raise RuntimeError(f"no free pose in room {room.seed}")


def sick_scan(room: ClutterRoom, pose: np.ndarray, rng: np.random.Generator,
              dropout: float = 0.0, n: int = 181, max_range: float = MAX_RANGE,
              sigma: float = 0.01, quantum: float = 0.01, spot: float = math.radians(0.5),
              mixed: float = 0.5, t: float = 0.0) -> Scan:
    """The scan of a SICK-like laser at ``pose`` (module docstring), laser frame."""
    x, y, psi = pose
    ang = beam_angles(n)
    sub = np.concatenate((ang - spot / 2, ang, ang + spot / 2)) + psi
    r3 = true_ranges(room.walls, np.array([x, y]), np.column_stack((np.cos(sub),
                                                                   np.sin(sub))), np.inf)
    r3 = r3.reshape(3, n)
    r = r3[1].copy()
    near, far = r3.min(axis=0), r3.max(axis=0)
    edge = np.isfinite(far) & (far - near > 0.05) & (rng.random(n) < mixed)
    r[edge] = near[edge] + rng.random(int(edge.sum())) * (far[edge] - near[edge])
    r = r + sigma * rng.standard_normal(n)
    r = np.round(r / quantum) * quantum
    r[~(r < max_range)] = np.inf
    if dropout > 0:
        r[rng.random(n) < dropout] = np.nan
    return Scan(t=t, ranges=r, angles=ang, max_range=max_range, mount=(0.0, 0.0))


def _blocked(o: np.ndarray, p: np.ndarray, walls: np.ndarray, eps: float = 1e-6) -> bool:
    """Whether a wall segment crosses the sight line from ``o`` to ``p`` (before ``p``)."""
    d = p - o
    dist = float(np.hypot(*d))
    r = true_ranges(walls, o, (d / dist)[None], np.inf)
    return bool(r[0] < dist - eps)


def _to_laser(pose: np.ndarray, p: np.ndarray) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    d = np.asarray(p, float) - pose[:2]
    return np.stack((c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]), axis=-1)


def visible_doors(room: ClutterRoom, pose: np.ndarray, n: int = 181,
                  detect_range: float = DETECT_RANGE, through: int = 2,
                  wall_beams: int = 5, wall_seen: float = 0.3) -> list[bool]:
    """For each door of ``room``, whether it is fully visible from the laser ``pose``
    (module docstring, conditions 1–3)."""
    o = pose[:2]
    half_fov = math.pi / 2 - math.radians(0.5)
    ang = beam_angles(n)
    fan = np.column_stack((np.cos(ang + pose[2]), np.sin(ang + pose[2])))
    hits = o + true_ranges(room.walls, o, fan, np.inf)[:, None] * fan
    out = []
    for d in room.doors:
        p, q = d.jambs
        u = (q - p) / d.width
        ok = True
        for point in (p, q):
            lp = _to_laser(pose, point)
            if abs(math.atan2(lp[1], lp[0])) > half_fov or np.hypot(*lp) > detect_range:
                ok = False
        # the sight lines just inside the opening are free, and the wall each jamb ends
        # has at least `wall_beams` returns beside it
        if ok and any(_blocked(o, tp, room.walls) for tp in (p + 0.02 * u, q - 0.02 * u)):
            ok = False
        for jamb, b in zip(d.jambs, d.beside, strict=True):
            run, reach = _run_of_beams(pose, ang, hits, jamb, b) if ok else (0, 0.0)
            if run < wall_beams or reach < wall_seen:
                ok = False
        if ok:
            lp, lq = _to_laser(pose, p), _to_laser(pose, q)
            a0, a1 = sorted((math.atan2(lp[1], lp[0]), math.atan2(lq[1], lq[0])))
            beams = np.flatnonzero((ang > a0) & (ang < a1))
            dirs = fan[beams]
            r = true_ranges(room.walls, o, dirs, np.inf)
            front = _line_range(o, dirs, p, d.normal)
            back = _line_range(o, dirs, p + d.thickness * d.normal, d.normal)
            ok = bool(np.all(r >= front - 1e-6)) and int(np.sum(r > back + 0.02)) >= through
        out.append(ok)
    return out


def _run_of_beams(pose: np.ndarray, ang: np.ndarray, hits: np.ndarray, jamb: np.ndarray,
                  b: np.ndarray, tol: float = 0.01) -> tuple[int, float]:
    """How many consecutive beams, from the jamb's bearing towards ``b``, land on the
    wall face from ``jamb`` to ``b`` (within ``tol``), and how far from the jamb the last
    of them lands (m)."""
    lj, lb = _to_laser(pose, jamb), _to_laser(pose, b)
    aj, ab = math.atan2(lj[1], lj[0]), math.atan2(lb[1], lb[0])
    d = b - jamb
    L2 = float(d @ d)
    if L2 == 0.0:
        return 0
    ks = np.flatnonzero(ang > aj) if ab > aj else np.flatnonzero(ang < aj)[::-1]
    run, reach = 0, 0.0
    for k in ks:
        w = hits[k] - jamb
        s = float(w @ d) / L2
        if not (np.all(np.isfinite(w)) and -0.01 <= s <= 1.0 and
                abs(w[0] * d[1] - w[1] * d[0]) / math.sqrt(L2) <= tol):
            break
        run, reach = run + 1, s * math.sqrt(L2)
    return run, reach


def _line_range(o: np.ndarray, dirs: np.ndarray, p: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Range along each ray from ``o`` to the line through ``p`` with normal ``n``."""
    with np.errstate(divide="ignore"):
        return ((p - o) @ n) / (dirs @ n)


# ---------------------------------------------------------------- the benchmark


@dataclass(frozen=True)
class Sample:
    """One benchmark scan: the room, the laser pose, the scan and which doors it sees."""

    room: ClutterRoom
    pose: np.ndarray
    scan: Scan
    visible: list[bool]


def samples(seeds, dropout: float, poses_per_room: int = 5) -> Iterator[Sample]:
    """``poses_per_room`` scans in each room of ``seeds`` (one room a seed), the
    scans' noise seeded by (seed, dropout): the same seeds give the same scans."""
    for seed in seeds:
        room = clutter_room(seed)
        rng = np.random.default_rng([seed, round(1000 * dropout)])
        for k in range(poses_per_room):
            pose = sample_pose(rng, room)
            scan = sick_scan(room, pose, rng, dropout, t=0.1 * k)
            yield Sample(room, pose, scan, visible_doors(room, pose))


@dataclass
class Score:
    """Counts over a benchmark run."""

    scans: int = 0
    visible: int = 0  # fully visible doors
    found: int = 0  # of those, matched by a doorway
    invented: int = 0  # doorways that match no door of the room
    errors: list[float] = field(default_factory=list)  # midpoint errors of the found (m)

    @property
    def recall(self) -> float:
        return self.found / self.visible if self.visible else 1.0

    @property
    def false_per_scan(self) -> float:
        return self.invented / self.scans if self.scans else 0.0


def score(sample: Sample, midpoints: np.ndarray, total: Score | None = None,
          match: float = MATCH) -> Score:
    """Add one scan's doorways (midpoints in the laser frame, (k, 2)) to ``total``;
    returns it."""
    total = total if total is not None else Score()
    total.scans += 1
    mids = np.asarray(midpoints, float).reshape(-1, 2)
    truth = np.array([_to_laser(sample.pose, d.midpoint) for d in sample.room.doors])
    if len(truth) == 0:
        total.invented += len(mids)
        return total
    dist = np.hypot(*(mids[:, None, :] - truth[None, :, :]).transpose(2, 0, 1)) \
        if len(mids) else np.zeros((0, len(truth)))
    total.invented += int(np.sum(dist.min(axis=1) > match)) if len(mids) else 0
    for k, vis in enumerate(sample.visible):
        if not vis:
            continue
        total.visible += 1
        if len(mids) and dist[:, k].min() <= match:
            total.found += 1
            total.errors.append(float(dist[:, k].min()))
    return total


# ---------------------------------------------------------------- sequences


@dataclass(frozen=True)
class Sequence:
    """Scans at 10 Hz from a chair moving through one room.

    Attributes:
        room: the room.
        poses: (k, 3) the laser's true poses (world frame).
        odometry: (k, 3) the same by dead reckoning from noisy wheel speeds, in the frame
            of the first pose (what the pipeline has before it has a map).
        scans: the scans.
        visible: for each scan, which of the room's doors it sees fully.
    """

    room: ClutterRoom
    poses: np.ndarray
    odometry: np.ndarray
    scans: tuple[Scan, ...]
    visible: tuple[list[bool], ...]


def sequence(seed: int, dropout: float, n: int = 30, dt: float = 0.1,
             clearance: float = 0.45) -> Sequence:
    """``n`` scans in the room of ``seed``: the chair turns in place at 0.35 rad/s (as in
    the pipeline's search) or drives at 0.2–0.5 m/s on a gentle curve, turning in place
    instead where it would come closer than ``clearance`` to anything; wheel speeds with
    2 % and 0.02 rad/s noise are dead-reckoned into the odometry."""
    room = clutter_room(seed)
    rng = np.random.default_rng([seed, round(1000 * dropout), 1])
    pose = sample_pose(rng, room, clearance)
    if rng.random() < 0.5:
        u, w = 0.0, float(rng.choice([-0.35, 0.35]))
    else:
        u, w = float(rng.uniform(0.2, 0.5)), float(rng.uniform(-0.3, 0.3))
    poses, odom = [pose.copy()], [np.zeros(3)]
    for _ in range(n - 1):
        nxt = _step(poses[-1], u, w, dt)
        if u > 0 and (_seg_dist(nxt[:2], room.walls) < clearance or
                      not _inside(nxt[None, :2], room.inner)):
            u, w = 0.0, 0.35 if w >= 0 else -0.35
            nxt = _step(poses[-1], u, w, dt)
        um = u * (1 + 0.02 * rng.standard_normal())
        wm = w + 0.02 * rng.standard_normal()
        poses.append(nxt)
        odom.append(_step(odom[-1], um, wm, dt))
    scans = tuple(sick_scan(room, p, rng, dropout, t=k * dt) for k, p in enumerate(poses))
    visible = tuple(visible_doors(room, p) for p in poses)
    return Sequence(room, np.array(poses), np.array(odom), scans, visible)


def _step(pose: np.ndarray, u: float, w: float, dt: float) -> np.ndarray:
    x, y, psi = pose
    return np.array([x + u * dt * math.cos(psi + 0.5 * w * dt),
                     y + u * dt * math.sin(psi + 0.5 * w * dt),
                     math.remainder(psi + w * dt, 2 * math.pi)])


def to_world(seq: Sequence, p: np.ndarray) -> np.ndarray:
    """Points ``p`` (…, 2) of the odometry frame in the world frame."""
    x, y, psi = seq.poses[0]
    c, s = math.cos(psi), math.sin(psi)
    p = np.asarray(p, float)
    return np.stack((x + c * p[..., 0] - s * p[..., 1], y + s * p[..., 0] + c * p[..., 1]),
                    axis=-1)


# ---------------------------------------------------------------- running a detector


def benchmark(detect, seeds, dropout: float, poses_per_room: int = 5) -> Score:
    """:class:`Score` of ``detect(scan) -> (k, 2) midpoints`` (laser frame) on the scans
    of :func:`samples`."""
    total = Score()
    for smp in samples(seeds, dropout, poses_per_room):
        score(smp, detect(smp.scan), total)
    return total


@dataclass
class SequenceScore:
    """Counts over sequences (:func:`sequence_benchmark`)."""

    scans: int = 0
    doors: int = 0  # doors fully visible in at least `min_visible` scans of a sequence
    found: int = 0  # of those, confirmed (a confirmed doorway within `match` of it)
    invented: int = 0  # confirmed doorways that match no door of the room

    @property
    def recall(self) -> float:
        return self.found / self.doors if self.doors else 1.0

    @property
    def false_per_scan(self) -> float:
        return self.invented / self.scans if self.scans else 0.0


def sequence_benchmark(detect, confirmer, seeds, dropout: float, n: int = 30,
                       min_visible: int = 5, match: float = 0.25) -> SequenceScore:
    """Each seed's :func:`sequence` through ``detect(scan) -> doorways`` and a fresh
    ``confirmer()`` (``update(t, pose, doorways)``, ``confirmed`` with ``ident`` and
    ``midpoint`` in the odometry frame). Every doorway confirmed at some scan counts once;
    the match allows for the odometry's drift over 3 s."""
    total = SequenceScore()
    for seed in seeds:
        seq = sequence(seed, dropout, n)
        conf = confirmer()
        confirmed: dict[int, np.ndarray] = {}
        for pose, scan in zip(seq.odometry, seq.scans, strict=True):
            conf.update(scan.t, pose, detect(scan))
            for c in conf.confirmed:
                confirmed.setdefault(c.ident, to_world(seq, c.midpoint))
        total.scans += len(seq.scans)
        truth = np.array([d.midpoint for d in seq.room.doors]).reshape(-1, 2)
        for m in confirmed.values():
            if not len(truth) or np.hypot(*(truth - m).T).min() > match:
                total.invented += 1
        vis = np.array(seq.visible, bool).reshape(len(seq.scans), -1)
        for j, d in enumerate(seq.room.doors):
            if vis[:, j].sum() >= min_visible:
                total.doors += 1
                total.found += any(np.hypot(*(m - d.midpoint)) <= match
                                   for m in confirmed.values())
    return total
