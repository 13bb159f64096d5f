"""Which doorway a run went through, found from the room's geometry (ground truth, for the
judgement of runs in rooms that declare no doorway).

The room is the 2-D outlines of its static obstacles where the laser's plane cuts them
(``twin.sim.Twin.obstacle_sections``: convex polygons, world frame). A *doorway the path
went through* is a gap between two of them, A and B, such that

* the gap ``ab`` (the closest points of A and B) is between the chair's width and
  :data:`MAX_WIDTH` wide, nothing else stands in it, and the path of the axle centre
  crosses the segment ``ab``;
* it is an opening in a wall, not a corridor: along the crossing direction ``n`` (normal
  to ``ab``) A and B face each other over a depth — the overlap of their extents along
  ``n``, the wall's thickness — of more than 0 and at most :data:`MAX_DEPTH`;
* it separates: with the opening closed (the quadrilateral between A and B over that
  depth), the chair's start and its end position are no longer connected through the
  free space of the room (flood fill on a :data:`CELL` grid over the outlines' bounds
  and :data:`MARGIN` around them).

* it leads somewhere: :data:`CLEAR` beyond each face of its wall the free width across it
  exceeds the gap's width + :data:`REVEAL` (a room or a corridor; the space between a
  cabinet and a side wall in front of a door opens onto that door's wall, not a room).

Of the doorways the path went through, the narrowest counts (the bottleneck between
the start and the end; of equal ones the last). Its wall reaches along ``n`` from the gap
as far as the free width across the opening stays within the gap's width + 2
:data:`REVEAL` (a thick wall with a stepped reveal is several pairs of boxes), and the
doorway's jambs are the gap's ends moved to the near face of that wall. The result is a
:class:`twin.scenario.Door` there, its normal the direction the chair crossed, so that
:func:`pipeline.evaluation.metrics.compute` judges it like a declared one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from wheelchair_twin.twin.scenario import Door

MAX_WIDTH = 2.0  # m: the widest gap taken for a doorway (wider: declare it in [door])
MAX_DEPTH = 1.0  # m: the thickest wall a scenario file may declare
REVEAL = 0.15  # m: within its wall, an opening may be this much wider on each side
CELL = 0.05  # m
MARGIN = 2.5  # m of free space around the room (the outside is one open region)
CLEAR = 0.3  # m beyond each face of an opening where the space must open up


@dataclass(frozen=True)
class Gap:
    """A gap between two outlines: closest points ``a`` (on A) and ``b`` (on B), and the
    extent ``[lo, hi]`` along ``n`` (unit normal of ab) over which A and B face each other,
    measured from ``a``."""

    a: np.ndarray
    b: np.ndarray
    n: np.ndarray
    lo: float
    hi: float
    names: tuple[str, str]

    @property
    def width(self) -> float:
        return float(np.hypot(*(self.b - self.a)))


def doorway_crossed(outlines: dict[str, np.ndarray], path: np.ndarray,
                    chair_width: float) -> Door | None:
    """The doorway the path (axle centre, (k, 2) world) went through (module doc), or
    None."""
    path = np.asarray(path, float)
    if len(path) < 2 or len(outlines) < 2:
        return None
    polys = [np.asarray(p, float) for p in outlines.values()]
    crossed: list[tuple[int, Gap]] = []
    grid = _Grid(polys, path)
    for gap in candidate_gaps(outlines, chair_width):
        k = _crossing(path, gap.a, gap.b)
        if k is None:
            continue
        if (path[0] - gap.a) @ gap.n > 0:  # orient n along the crossing
            gap = Gap(gap.a, gap.b, -gap.n, -gap.hi, -gap.lo, gap.names)
        if grid.open_between(gap.a, gap.b) and grid.separates(gap, path[0], path[-1]):
            crossed.append((k, gap))
    if not crossed:
        return None
    edges = [(p, np.roll(p, -1, axis=0) - p) for p in polys]
    doors = []
    for k, gap in crossed:
        lo, hi = _opening_depth(gap, polys)
        if _opens_up(gap, lo - CLEAR, edges) and _opens_up(gap, hi + CLEAR, edges):
            doors.append((k, gap, lo, hi))
    if not doors:
        return None
    _, best, lo, hi = min(doors, key=lambda d: (d[1].width, -d[0]))
    n = best.n
    a, b = best.a + lo * n, best.b + lo * n
    left = np.array([-n[1], n[0]])
    jambs = np.array([a, b]) if (a - b) @ left > 0 else np.array([b, a])
    return Door(jambs, n.copy(), hi - lo, "found")


def _opening_depth(gap: Gap, polys: list[np.ndarray]) -> tuple[float, float]:
    """How far the opening of ``gap`` reaches along its normal either way (from its
    line): as long as the free width across it, along the wall, is at most its width +
    2 :data:`REVEAL` (within the wall; beyond it the room opens up)."""
    u = (gap.b - gap.a) / gap.width
    mid = (gap.a + gap.b) / 2
    limit = gap.width + 2 * REVEAL
    edges = [(p, np.roll(p, -1, axis=0) - p) for p in polys]

    def inside(s: float) -> bool:
        q = mid + s * gap.n
        return _ray(q, u, edges) + _ray(q, -u, edges) <= limit

    out = []
    for sign in (-1.0, 1.0):
        step, s = 0.01, 0.0
        while abs(s) < MAX_DEPTH and inside(s + sign * step):
            s += sign * step
        a, b = s, s + sign * step  # inside at a, not at b: the face is between them
        for _ in range(40):
            m = (a + b) / 2
            a, b = (m, b) if inside(m) else (a, m)
        out.append(a)
    return out[0], out[1]


def _opens_up(gap: Gap, s: float, edges) -> bool:
    """Is the free width across the gap's line, ``s`` m along its normal, more than the
    gap's width + :data:`REVEAL` (a room or a corridor, not the inside of a wall; a door
    flush with a corner and furniture 0.3 m from its other jamb still opens up)?"""
    u = (gap.b - gap.a) / gap.width
    q = (gap.a + gap.b) / 2 + s * gap.n
    return _ray(q, u, edges) + _ray(q, -u, edges) > gap.width + REVEAL


def _ray(q: np.ndarray, d: np.ndarray, edges) -> float:
    """Distance from q along the unit direction d to the first polygon edge (inf if
    none)."""
    best = math.inf
    for p, e in edges:
        w = p - q
        den = d[0] * e[:, 1] - d[1] * e[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (w[:, 0] * e[:, 1] - w[:, 1] * e[:, 0]) / den
            s = (w[:, 0] * d[1] - w[:, 1] * d[0]) / den
        ok = (np.abs(den) > 1e-15) & (t >= 0.0) & (s >= 0.0) & (s <= 1.0)
        if ok.any():
            best = min(best, float(t[ok].min()))
    return best


def candidate_gaps(outlines: dict[str, np.ndarray], chair_width: float) -> list[Gap]:
    """Gaps between pairs of outlines that could be doorways: wide enough for the chair,
    at most :data:`MAX_WIDTH`, facing each other over a depth in (0, :data:`MAX_DEPTH`]."""
    names = list(outlines)
    polys = [np.asarray(outlines[k], float) for k in names]
    lo = np.array([p.min(axis=0) for p in polys])
    hi = np.array([p.max(axis=0) for p in polys])
    out = []
    for i in range(len(polys)):
        for j in range(i + 1, len(polys)):
            # bounding boxes farther apart than the widest doorway: not a doorway
            sep = np.maximum(np.maximum(lo[j] - hi[i], lo[i] - hi[j]), 0.0)
            if np.hypot(*sep) > MAX_WIDTH:
                continue
            a, b = closest_points(polys[i], polys[j])
            w = float(np.hypot(*(b - a)))
            if not chair_width <= w <= MAX_WIDTH:
                continue
            u = (b - a) / w
            n = np.array([-u[1], u[0]])
            ea = (polys[i] - a) @ n
            eb = (polys[j] - a) @ n
            top, bottom = min(ea.max(), eb.max()), max(ea.min(), eb.min())
            if not 1e-6 < top - bottom <= MAX_DEPTH:
                continue
            out.append(Gap(a, b, n, float(bottom), float(top), (names[i], names[j])))
    return out


def closest_points(p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closest points (on p, on q) of two disjoint convex polygons (vertices (k, 2)): the
    nearest vertex–edge pair, either way round."""
    d1, v1, c1 = _vertex_edge(p, q)
    d2, v2, c2 = _vertex_edge(q, p)
    return (v1, c1) if d1 <= d2 else (c2, v2)


def _vertex_edge(src: np.ndarray, dst: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """The vertex of ``src`` nearest an edge of ``dst``: distance, vertex, point on edge."""
    e = np.roll(dst, -1, axis=0) - dst
    ee = np.maximum(np.einsum("ij,ij->i", e, e), 1e-18)
    rel = src[:, None, :] - dst[None, :, :]  # (vertices, edges, 2)
    t = np.clip(np.einsum("vei,ei->ve", rel, e) / ee, 0.0, 1.0)
    c = dst[None, :, :] + t[..., None] * e[None, :, :]
    d = np.hypot(*(c - src[:, None, :]).transpose(2, 0, 1))
    v, k = np.unravel_index(int(np.argmin(d)), d.shape)
    return float(d[v, k]), src[v].copy(), c[v, k].copy()


def _crossing(path: np.ndarray, a: np.ndarray, b: np.ndarray) -> int | None:
    """Index of the last path step that crosses the segment a–b, None if none does."""
    p, q = path[:-1], path[1:]
    d = q - p
    e = b - a
    den = d[:, 0] * e[1] - d[:, 1] * e[0]
    w = a - p
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[:, 0] * e[1] - w[:, 1] * e[0]) / den
        s = (w[:, 0] * d[:, 1] - w[:, 1] * d[:, 0]) / den
    hit = np.flatnonzero((np.abs(den) > 1e-15) & (t >= 0) & (t < 1) & (s >= 0) & (s <= 1))
    return int(hit[-1]) + 1 if hit.size else None


class _Grid:
    """Free space of the room on a grid over the outlines' (and the path's) bounds."""

    def __init__(self, polys: list[np.ndarray], path: np.ndarray) -> None:
        pts = np.vstack([*polys, path])
        self.origin = pts.min(axis=0) - MARGIN
        size = np.ceil((pts.max(axis=0) + MARGIN - self.origin) / CELL).astype(int) + 1
        xs = self.origin[0] + CELL * np.arange(size[0])
        ys = self.origin[1] + CELL * np.arange(size[1])
        self.centres = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1)
        self.blocked = np.zeros(tuple(size), bool)
        self._labels: np.ndarray | None = None  # of the free space, computed once
        for p in polys:
            self.blocked |= self._inside(p)

    def _inside(self, poly: np.ndarray) -> np.ndarray:
        """Cells within half a cell's diagonal of the convex polygon (a full-grid mask)."""
        grow = CELL * math.sqrt(0.5)
        mask = np.zeros(self.blocked.shape, bool)
        i0, j0 = np.maximum(np.floor((poly.min(axis=0) - grow - self.origin) / CELL), 0)\
            .astype(int)
        i1, j1 = np.minimum(np.ceil((poly.max(axis=0) + grow - self.origin) / CELL) + 1,
                            self.blocked.shape).astype(int)
        if i1 <= i0 or j1 <= j0:
            return mask
        e = np.roll(poly, -1, axis=0) - poly
        out = np.stack((e[:, 1], -e[:, 0]), axis=1)
        out /= np.maximum(np.hypot(*out.T), 1e-18)[:, None]
        area2 = np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) - np.roll(poly[:, 0], -1) * poly[:, 1])
        if area2 < 0:
            out = -out  # clockwise: outward normals the other way
        rel = self.centres[i0:i1, j0:j1, None, :] - poly[None, None, :, :]
        mask[i0:i1, j0:j1] = np.einsum("xyki,ki->xyk", rel, out).max(axis=-1) <= grow
        return mask

    def _cell(self, p: np.ndarray, blocked: np.ndarray) -> tuple[int, int] | None:
        """The free cell nearest ``p`` within 0.2 m, None if there is none."""
        i, j = np.floor((np.asarray(p) - self.origin) / CELL + 0.5).astype(int)
        r = int(math.ceil(0.2 / CELL))
        best = None
        for di in range(-r, r + 1):
            for dj in range(-r, r + 1):
                x, y = i + di, j + dj
                if 0 <= x < blocked.shape[0] and 0 <= y < blocked.shape[1] and not blocked[x, y]:
                    d = di * di + dj * dj
                    if best is None or d < best[0]:
                        best = (d, (x, y))
        return best[1] if best else None

    def open_between(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Is the segment a–b free of obstacles, but for a cell at each end (a gap is
        not one when the segment between its sides runs through something else)?"""
        n = max(2, int(np.ceil(np.hypot(*(b - a)) / (CELL / 2))))
        t = np.linspace(0.0, 1.0, n + 1)
        pts = a + t[:, None] * (b - a)
        keep = (np.hypot(*(pts - a).T) > 1.5 * CELL) & (np.hypot(*(pts - b).T) > 1.5 * CELL)
        idx = np.floor((pts[keep] - self.origin) / CELL + 0.5).astype(int)
        return not self.blocked[idx[:, 0], idx[:, 1]].any()

    def separates(self, gap: Gap, start: np.ndarray, end: np.ndarray) -> bool:
        """Closing the gap leaves start and end in different parts of the free space,
        they are connected while it is open, and neither is in the closed gap itself."""
        s, e = self._cell(start, self.blocked), self._cell(end, self.blocked)
        if s is None or e is None:
            return False
        if self._labels is None:
            self._labels = ndimage.label(~self.blocked)[0]
        if self._labels[s] != self._labels[e]:
            return False
        quad = np.array([gap.a + gap.lo * gap.n, gap.b + gap.lo * gap.n,
                         gap.b + gap.hi * gap.n, gap.a + gap.hi * gap.n])
        closed = self.blocked | self._inside(quad)
        if closed[s] or closed[e]:
            return False
        labels = ndimage.label(~closed)[0]
        return bool(labels[s] != labels[e])
