"""Analytic ray cast of rooms with a doorway, for planner tests (no MuJoCo).

Walls are segments, people circles; beams follow ``twin.observation`` (181 beams,
(i − 90)°, REP 117: ``inf`` beyond ``max_range``).
"""

from __future__ import annotations

import numpy as np

from wheelchair_twin.twin.observation import Scan


def cast(origin, psi, segments, circles=(), n=181, max_range=10.0) -> np.ndarray:
    """Ranges of ``n`` beams over 180° from ``origin`` with heading ``psi`` (global)."""
    ang = np.deg2rad(np.arange(n) - (n - 1) / 2) * (180.0 / (n - 1))
    d = np.column_stack((np.cos(ang + psi), np.sin(ang + psi)))  # (n, 2)
    best = np.full(n, np.inf)
    o = np.asarray(origin, float)
    for (ax, ay), (bx, by) in segments:
        a, e = np.array([ax, ay]), np.array([bx - ax, by - ay])
        den = d[:, 0] * (-e[1]) - d[:, 1] * (-e[0])
        rhs = a - o
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (rhs[0] * (-e[1]) - rhs[1] * (-e[0])) / den
            u = (d[:, 0] * rhs[1] - d[:, 1] * rhs[0]) / den
        hit = (np.abs(den) > 1e-12) & (t > 0) & (u >= 0) & (u <= 1)
        best = np.where(hit, np.minimum(best, t), best)
    for (cx, cy), rad in circles:
        f = o - np.array([cx, cy])
        b = d @ f
        disc = b * b - (f @ f - rad * rad)
        t = -b - np.sqrt(np.maximum(disc, 0))
        hit = (disc >= 0) & (t > 0)
        best = np.where(hit, np.minimum(best, t), best)
    best[best > max_range] = np.inf
    return best, ang


def room(door: str = "middle", width: float = 0.9, depth: float = 5.0, half: float = 2.0,
         offset: float = 0.0):
    """Room [0, depth] × [−half, half], doorway in the far wall ('middle') or a side wall
    ('left' at y = half, 'right' at y = −half), a second room beyond it.

    Returns (segments, door midpoint, door normal)."""
    w = width / 2
    segs = []
    if door == "middle":
        c = offset
        segs += [((depth, -half), (depth, c - w)), ((depth, c + w), (depth, half))]
        segs += [((0, -half), (0, half)), ((0, -half), (depth, -half)), ((0, half), (depth, half))]
        far = depth + 3
        segs += [((depth, -half - 1), (far, -half - 1)), ((depth, half + 1), (far, half + 1)),
                 ((far, -half - 1), (far, half + 1))]
        return segs, np.array([depth, c]), np.array([1.0, 0.0])
    x = depth - 1.0 + offset
    sgn = 1.0 if door == "left" else -1.0
    yw = sgn * half
    segs += [((0, yw), (x - w, yw)), ((x + w, yw), (depth, yw))]
    segs += [((0, -yw), (depth, -yw)), ((0, -half), (0, half)), ((depth, -half), (depth, half))]
    yf = yw + sgn * 3
    segs += [((x - 1.5, yf), (x + 1.5, yf)), ((x - 1.5, yw), (x - 1.5, yf)),
             ((x + 1.5, yw), (x + 1.5, yf))]
    return segs, np.array([x, yw]), np.array([0.0, sgn])


def scan_from(pose_h, segments, circles=(), a=0.7, mount=(0.62, 0.0), seed=None,
              drop=0.0) -> Scan:
    """The scan seen by a chair whose control point h has pose ``pose_h``."""
    x, y, psi = pose_h
    axle = np.array([x, y]) - a * np.array([np.cos(psi), np.sin(psi)])
    c, s = np.cos(psi), np.sin(psi)
    origin = axle + np.array([c * mount[0] - s * mount[1], s * mount[0] + c * mount[1]])
    r, ang = cast(origin, psi, segments, circles)
    if drop > 0:
        rng = np.random.default_rng(seed)
        r = r.copy()
        r[rng.random(r.size) < drop] = np.nan
    return Scan(t=0.0, ranges=r, angles=ang, max_range=10.0, mount=tuple(mount))
