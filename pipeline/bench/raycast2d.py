"""A small analytic 2-D ray caster and room builder for perception and SLAM tests and the
doorway benchmark — independent of MuJoCo and of the twin's rooms, so that perception is
checked on scans the twin did not make.

Walls are line segments (``(k, 2, 2)`` world coordinates); a thick wall is the four sides
of a rectangle. :func:`cast` returns a :class:`twin.observation.Scan` with the twin's
conventions (REP 117 ``inf`` / ``nan``, beam ``i`` at ``(i − (n−1)/2)·fov/(n−1)``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wheelchair_twin.twin.observation import Scan

HEADING = np.pi / 4  # ±45° off the door


def beam_angles(n: int = 181, fov: float = np.pi) -> np.ndarray:
    """Beam angles of an ``n``-beam fan over ``fov`` (the twin's convention)."""
    return (np.arange(n) - (n - 1) / 2) * fov / (n - 1)


def box(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    """The four sides of the axis-aligned rectangle [x0, x1] × [y0, y1] as segments."""
    c = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    return np.stack((c, np.roll(c, -1, axis=0)), axis=1)


def true_ranges(walls: np.ndarray, origin: np.ndarray, dirs: np.ndarray, max_range: float):
    """Exact range of each ray (unit ``dirs`` (n, 2)) to the nearest wall; inf beyond range."""
    p = walls[:, 0]  # (k, 2)
    e = walls[:, 1] - walls[:, 0]
    w = p - origin  # (k, 2)
    # origin + t d = p + s e  ->  t d - s e = w
    den = dirs[:, None, 0] * (-e[None, :, 1]) - dirs[:, None, 1] * (-e[None, :, 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[None, :, 0] * (-e[None, :, 1]) - w[None, :, 1] * (-e[None, :, 0])) / den
        s = (dirs[:, None, 0] * w[None, :, 1] - dirs[:, None, 1] * w[None, :, 0]) / den
    hit = (np.abs(den) > 1e-12) & (t > 1e-9) & (s >= 0.0) & (s <= 1.0)
    t = np.where(hit, t, np.inf)
    which = t.argmin(axis=1)
    r = t[np.arange(t.shape[0]), which]
    r[r >= max_range] = np.inf
    which[~np.isfinite(r)] = -1
    true_ranges.last_hit = which  # wall index hit by each ray (-1: none), for tests
    return r


def cast(
    walls: np.ndarray,
    pose: np.ndarray,
    mount: tuple[float, float] = (0.0, 0.0),
    n: int = 181,
    max_range: float = 10.0,
    sigma: float = 0.01,
    dropout: float = 0.0,
    rng: np.random.Generator | None = None,
    t: float = 0.0,
) -> Scan:
    """Scan from the chair at ``pose`` (x, y, ψ of the axle centre) among ``walls``.

    Gaussian range noise ``sigma``; each beam is a dropout (``nan``) with prob. ``dropout``.
    """
    rng = np.random.default_rng(0) if rng is None else rng
    x, y, psi = pose
    c, s = np.cos(psi), np.sin(psi)
    origin = np.array([x + c * mount[0] - s * mount[1], y + s * mount[0] + c * mount[1]])
    ang = beam_angles(n)
    dirs = np.column_stack((np.cos(ang + psi), np.sin(ang + psi)))
    r = true_ranges(np.asarray(walls, float), origin, dirs, max_range)
    r = r + sigma * rng.standard_normal(n)
    if dropout > 0:
        r[rng.random(n) < dropout] = np.nan
    cast.last_hit = true_ranges.last_hit
    return Scan(t=t, ranges=r, angles=ang, max_range=max_range, mount=tuple(mount))


@dataclass
class Room:
    """A synthetic room with an optional doorway in its front wall (x = ``depth``)."""

    walls: np.ndarray
    jambs: np.ndarray | None  # (2, 2) room-side jamb edges, right (y small) first
    disposition: str | None
    width: float

    @property
    def midpoint(self) -> np.ndarray:
        return self.jambs.mean(axis=0)


def room(
    rng: np.random.Generator,
    door_width: float | None = 0.9,
    disposition: str = "middle",
    thickness: float = 0.1,
) -> Room:
    """A rectangular room [0, depth] × [−half, half] with a door in the front wall.

    Mimics the twin's generator: ``disposition`` places the door near the right end of
    the front wall, in its middle, or near its left end ("right", "middle", "left"). A
    second room lies beyond the door. ``door_width=None`` gives a closed room.
    """
    depth = rng.uniform(5.0, 8.0)
    half = rng.uniform(2.0, 3.5)
    th = thickness
    walls = [box(-th, -half - th, 0.0, half + th)]  # back wall
    walls.append(box(-th, -half - th, depth + th, -half))  # right wall
    walls.append(box(-th, half, depth + th, half + th))  # left wall
    if door_width is None:
        walls.append(box(depth, -half - th, depth + th, half + th))
        return Room(np.concatenate(walls), None, None, 0.0)
    w = door_width
    if disposition == "right":
        y0 = -half + rng.uniform(0.1, 0.4)
    elif disposition == "left":
        y0 = half - w - rng.uniform(0.1, 0.4)
    else:
        y0 = rng.uniform(-0.5, 0.5) - w / 2
    y1 = y0 + w
    walls.append(box(depth, -half - th, depth + th, y0))
    walls.append(box(depth, y1, depth + th, half + th))
    # the next room beyond the door
    far = depth + th + rng.uniform(2.0, 4.0)
    walls.append(box(depth + th, -half - 1.0, far, -half - 1.0 + 0.01))
    walls.append(box(far, -half - 1.0, far + th, half + 1.0))
    walls.append(box(depth + th, half + 1.0, far, half + 1.0 + 0.01))
    jambs = np.array([[depth, y0], [depth, y1]])
    return Room(np.concatenate(walls), jambs, disposition, w)


def start_pose(rng: np.random.Generator, rm: Room, dist=(2.0, 6.0), heading=HEADING):
    """A start pose 2–6 m from the door (inside the room), heading ±45° off the door."""
    mid = rm.midpoint if rm.jambs is not None else np.array([6.0, 0.0])
    for _ in range(1000):
        d = rng.uniform(*dist)
        b = rng.uniform(-np.radians(60), np.radians(60))
        p = mid - d * np.array([np.cos(b), np.sin(b)])
        ymax = np.max(np.abs(rm.walls[:, :, 1])) - 0.6
        if p[0] > 0.6 and abs(p[1]) < ymax - 0.2:
            to_door = np.arctan2(mid[1] - p[1], mid[0] - p[0])
            psi = to_door + rng.uniform(-heading, heading)
            return np.array([p[0], p[1], psi])
    raise RuntimeError("no start pose found")
