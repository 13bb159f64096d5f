"""Which doorway a run went through, found from the room's geometry (ground truth, for the
judgement of runs in rooms that declare no doorway).

The room is the 2-D outlines of its static obstacles where the laser's plane cuts them
(``twin.sim.Twin.obstacle_sections``: convex polygons, world frame). A *doorway the path
went through* is a gap between two of them, A and B, such that

* the gap ``ab`` (the closest points of A and B) is between the chair's width and
  :data:`MAX_WIDTH` wide, and the path of the axle centre crosses the segment ``ab``;
* it is an opening in a wall, not a corridor: along the crossing direction ``n`` (normal
  to ``ab``) A and B face each other over a depth — the overlap of their extents along
  ``n``, the wall's thickness — of more than 0 and at most :data:`MAX_DEPTH`;
* it separates: with the opening closed (the quadrilateral between A and B over that
  depth), the chair's start and its end position are no longer connected through the
  free space of the room (flood fill on a :data:`CELL` grid over the outlines' bounds).

Of the doorways the path went through, the last one counts; gaps crossed within
:data:`SAME_DOOR` s of it are the same opening (a thick wall with a stepped reveal is
several pairs of boxes): the narrowest gives the doorway's jambs and width, the union of
their depths the wall's thickness. The result is a :class:`twin.scenario.Door` on the near
face of that wall, its normal the direction the chair crossed, so that
:func:`pipeline.evaluation.metrics.compute` judges it like a declared one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from wheelchair_twin.twin.scenario import Door

MAX_WIDTH = 5.0  # m: the widest doorway a scenario file may declare
MAX_DEPTH = 1.0  # m: the thickest wall a scenario file may declare
CELL = 0.05  # m
SAME_DOOR = 2.0  # s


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


def doorway_crossed(outlines: dict[str, np.ndarray], path: np.ndarray, chair_width: float,
                    dt: float = 0.1) -> Door | None:
    """The doorway the path (axle centre, (k, 2) world, one row per ``dt``) went through
    last (module doc), or None."""
    path = np.asarray(path, float)
    if len(path) < 2 or len(outlines) < 2:
        return None
    crossed: list[tuple[int, Gap]] = []
    grid = _Grid(list(outlines.values()), path)
    for gap in candidate_gaps(outlines, chair_width):
        k = _crossing(path, gap.a, gap.b)
        if k is None:
            continue
        if (path[0] - gap.a) @ gap.n > 0:  # orient n along the crossing
            gap = Gap(gap.a, gap.b, -gap.n, -gap.hi, -gap.lo, gap.names)
        if grid.separates(gap, path[0], path[-1]):
            crossed.append((k, gap))
    if not crossed:
        return None
    last = max(k for k, _ in crossed)
    same = [g for k, g in crossed if k >= last - SAME_DOOR / dt]
    best = min(same, key=lambda g: g.width)
    n = best.n
    lo = min(float((g.a - best.a) @ n) + g.lo for g in same)
    hi = max(float((g.a - best.a) @ n) + g.hi for g in same)
    a, b = best.a + lo * n, best.b + lo * n
    left = np.array([-n[1], n[0]])
    jambs = np.array([a, b]) if (a - b) @ left > 0 else np.array([b, a])
    return Door(jambs, n.copy(), hi - lo, "found")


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
        self.origin = pts.min(axis=0) - CELL
        size = np.ceil((pts.max(axis=0) + CELL - self.origin) / CELL).astype(int) + 1
        xs = self.origin[0] + CELL * np.arange(size[0])
        ys = self.origin[1] + CELL * np.arange(size[1])
        self.centres = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1)
        self.blocked = np.zeros(tuple(size), bool)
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

    def separates(self, gap: Gap, start: np.ndarray, end: np.ndarray) -> bool:
        """Closing the gap leaves start and end in different parts of the free space, and
        they are connected while it is open."""
        quad = np.array([gap.a + gap.lo * gap.n, gap.b + gap.lo * gap.n,
                         gap.b + gap.hi * gap.n, gap.a + gap.hi * gap.n])
        closed = self.blocked | self._inside(quad)
        for grid in (self.blocked, closed):
            s, e = self._cell(start, grid), self._cell(end, grid)
            if s is None or e is None:
                return False
            labels, _ = ndimage.label(~grid)
            together = labels[s] == labels[e]
            if grid is self.blocked and not together:
                return False
        return not together
