"""The obstacle memory and people tracks (pipeline/perception/obstacles.py) on ray-cast
scans of a corridor with a pole and a walking person."""

from __future__ import annotations

import math

import numpy as np

from wheelchair_twin.pipeline.perception.obstacles import ObstacleMemory
from wheelchair_twin.twin.observation import Scan

ANGLES = np.radians(np.arange(-90, 91))


def _cast(pose, segments=(), discs=()):
    """Ranges of a 181-beam fan from the laser at ``pose`` (mount 0) to segments and
    discs (exact, no noise)."""
    x, y, psi = pose
    r = np.full(ANGLES.size, np.inf)
    d = np.column_stack((np.cos(ANGLES + psi), np.sin(ANGLES + psi)))
    for (ax, ay), (bx, by) in segments:
        e = np.array([bx - ax, by - ay])
        for i, v in enumerate(d):
            m = np.array([[v[0], -e[0]], [v[1], -e[1]]])
            if abs(np.linalg.det(m)) < 1e-12:
                continue
            t, s = np.linalg.solve(m, [ax - x, ay - y])
            if t > 0 and 0 <= s <= 1:
                r[i] = min(r[i], t)
    for cx, cy, rad in discs:
        f = np.array([x - cx, y - cy])
        b = d @ f
        disc = b * b - (f @ f - rad * rad)
        ok = disc >= 0
        t = -b - np.sqrt(np.where(ok, disc, 0))
        r = np.where(ok & (t > 0), np.minimum(r, t), r)
    return r


WALLS = [((-1.0, 1.0), (8.0, 1.0)), ((-1.0, -1.0), (8.0, -1.0))]


def test_walls_passed_stay_in_memory_and_a_person_is_tracked_with_their_velocity():
    mem = ObstacleMemory()
    for k in range(30):
        t = 0.1 * k
        pose = (0.1 * k, 0.0, 0.0)  # the chair drives along the corridor at 1 m/s
        person = (4.0, -0.7 + 0.4 * t, 0.22)  # walks across at 0.4 m/s
        mem.update(Scan(t, _cast(pose, WALLS, [person]), ANGLES), np.array(pose))
    pts = mem.points()
    # the wall beside and behind the laser (x < 2.9 − 0) is remembered though unseen now
    behind = pts[(pts[:, 0] < 1.5) & (np.abs(np.abs(pts[:, 1]) - 1.0) < 0.03)]
    assert len(behind) > 20
    people = mem.people()
    assert len(people) == 1
    x, y, vx, vy, radius, _ = people[0]
    assert math.hypot(x - 4.0, y - (-0.7 + 0.4 * 2.9)) < 0.15  # the filter lags
    assert abs(vy - 0.4) < 0.15 and abs(vx) < 0.15
    # a walking person leaves no trail in the static memory
    trail = pts[(np.abs(pts[:, 0] - 3.8) < 0.3) & (np.abs(pts[:, 1]) < 0.9)]
    assert len(trail) < 5


def test_a_cell_the_laser_sees_through_is_cleared_and_a_track_fades():
    mem = ObstacleMemory()
    pose = np.array([0.0, 0.0, 0.0])
    for k in range(10):  # a pole stands 2 m ahead
        mem.update(Scan(0.1 * k, _cast(pose, WALLS, [(2.0, 0.0, 0.15)]), ANGLES), pose)
    assert len(mem.people()) == 1
    assert (np.hypot(*(mem.points() - [1.9, 0.0]).T) < 0.2).any()
    for k in range(10, 14):  # then it is gone: the beams pass where it was
        mem.update(Scan(0.1 * k, _cast(pose, WALLS), ANGLES), pose)
    assert len(mem.people()) == 0
    assert not (np.hypot(*(mem.points() - [1.9, 0.0]).T) < 0.2).any()
