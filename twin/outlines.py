"""2-D outlines of a compiled model's geoms, cut at a height: the room as the laser's plane
sees it, for plots and for the judgement of runs (``pipeline.evaluation``).

One source for every room, generated or a user's file: the geoms of the compiled model at
their world poses. A geom is taken as the convex hull of points on its surface — a box's
corners, a mesh's vertices (MuJoCo collides meshes as their convex hull too), rings of
points on cylinders, capsules, spheres and ellipsoids — and the plane z = height cuts that
hull in a convex polygon: the convex hull of the points where the segments between points
below and above the plane cross it. Planes and height fields (floors) have no outline.
"""

from __future__ import annotations

import functools
import math

import mujoco
import numpy as np

_G = mujoco.mjtGeom
RING = 24  # points per ring on round geoms


@functools.lru_cache(maxsize=8)
def _circle(n: int = RING) -> np.ndarray:
    a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    out = np.column_stack((np.cos(a), np.sin(a)))
    out.setflags(write=False)
    return out


def _rings(radii_z: list[tuple[float, float]], scale=(1.0, 1.0)) -> np.ndarray:
    c = _circle()
    return np.vstack([np.column_stack((r * scale[0] * c[:, 0], r * scale[1] * c[:, 1],
                                       np.full(len(c), z))) for r, z in radii_z])


def _local_points(m: mujoco.MjModel, g: int) -> np.ndarray | None:
    """Points in geom ``g``'s frame whose convex hull is (about) the geom; None for
    planes and height fields."""
    kind = int(m.geom_type[g])
    s = m.geom_size[g]
    if kind == _G.mjGEOM_BOX:
        return np.array([[x, y, z] for x in (-s[0], s[0]) for y in (-s[1], s[1])
                         for z in (-s[2], s[2])])
    if kind == _G.mjGEOM_CYLINDER:
        return _rings([(s[0], -s[1]), (s[0], s[1])])
    if kind in (_G.mjGEOM_SPHERE, _G.mjGEOM_CAPSULE, _G.mjGEOM_ELLIPSOID):
        r, half = s[0], (s[1] if kind == _G.mjGEOM_CAPSULE else 0.0)
        lat = np.linspace(-math.pi / 2, math.pi / 2, 9)
        rows = [(r * math.cos(b), math.copysign(half, b) + r * math.sin(b)) for b in lat]
        if kind == _G.mjGEOM_CAPSULE:
            rows.append((r, -half))
            rows.append((r, half))
        pts = _rings(rows)
        if kind == _G.mjGEOM_ELLIPSOID:
            pts = pts / max(r, 1e-12) * np.asarray(s)
        return pts
    if kind == _G.mjGEOM_MESH:
        mid = int(m.geom_dataid[g])
        a, n = int(m.mesh_vertadr[mid]), int(m.mesh_vertnum[mid])
        return np.asarray(m.mesh_vert[a:a + n], float)
    return None


def world_points(m: mujoco.MjModel, d: mujoco.MjData, g: int) -> np.ndarray | None:
    """:func:`_local_points` of geom ``g`` in the world frame (needs ``d``'s kinematics)."""
    p = _local_points(m, g)
    if p is None:
        return None
    return d.geom_xpos[g] + p @ d.geom_xmat[g].reshape(3, 3).T


def convex_hull(points: np.ndarray) -> np.ndarray:
    """(k, 2) convex hull of 2-D points, counter-clockwise (Andrew's monotone chain),
    without points on its edges (within rounding)."""
    pts = np.unique(np.round(np.asarray(points, float), 12), axis=0)
    if len(pts) < 3:
        return pts
    eps = 1e-9 * float(np.ptp(pts, axis=0).max()) ** 2  # collinear within rounding

    def half(seq):
        out: list[np.ndarray] = []
        for p in seq:
            while len(out) >= 2 and _cross(out[-2], out[-1], p) <= eps:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _cross(o, a, b) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def section(points: np.ndarray, z: float) -> np.ndarray | None:
    """The convex polygon (k, 2) where the plane at height ``z`` cuts the convex hull of
    the 3-D ``points``; None when the plane misses it."""
    h = points[:, 2] - z
    lo, hi = h < 0.0, h > 0.0
    on = points[~lo & ~hi, :2]
    if not (lo.any() and hi.any()) and len(on) == 0:
        return None
    a, b = points[lo], points[hi]
    ha, hb = h[lo][:, None], h[hi][None, :]
    frac = (-ha / (hb - ha))[..., None]  # (na, nb, 1): where each segment a→b meets z
    cut = a[:, None, :2] + frac * (b[None, :, :2] - a[:, None, :2])
    pts = np.vstack((cut.reshape(-1, 2), on))
    if len(pts) < 3:
        return None
    hull = convex_hull(pts)
    return hull if len(hull) >= 3 else None


def geom_outline(m: mujoco.MjModel, d: mujoco.MjData, g: int, z: float) -> np.ndarray | None:
    """Outline of geom ``g`` at height ``z``; a geom entirely below or above that height
    is cut at its own mid-height instead (it is drawn, though the laser passes it). None
    for planes and height fields."""
    p = world_points(m, d, g)
    if p is None:
        return None
    zlo, zhi = float(p[:, 2].min()), float(p[:, 2].max())
    return section(p, z if zlo < z < zhi else (zlo + zhi) / 2)


def outlines(m: mujoco.MjModel, d: mujoco.MjData, geoms, z: float) -> dict[str, np.ndarray]:
    """Outlines at height ``z`` (:func:`geom_outline`) of ``geoms`` (ids), by geom name."""
    out = {}
    for g in geoms:
        poly = geom_outline(m, d, int(g), z)
        if poly is not None:
            out[m.geom(int(g)).name or f"geom{int(g)}"] = poly
    return out
