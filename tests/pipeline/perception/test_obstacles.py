"""The obstacle memory and people tracks (pipeline/perception/obstacles.py) on ray-cast
scans of a corridor with a pole and a walking person."""

from __future__ import annotations

import math

import numpy as np

from wheelchair_twin.pipeline.perception.obstacles import MemoryParams, ObstacleMemory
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


def test_the_memory_carried_into_another_frame_is_the_same_world():
    """``moved`` (dead reckoning before the doorway is found, then the SLAM frame): the
    cells and the tracks, moved by the rigid motion that takes the chair's pose in one
    frame to its pose in the other, are what the scans give in the new frame."""
    mem = ObstacleMemory()
    for k in range(20):
        t = 0.1 * k
        pose = (0.1 * k, 0.0, 0.0)
        mem.update(Scan(t, _cast(pose, WALLS, [(4.0, -0.7 + 0.4 * t, 0.22)]), ANGLES),
                   np.array(pose))
    before_pts, before_people = mem.points().copy(), mem.people().copy()
    here, there = np.array([1.9, 0.0, 0.0]), np.array([0.0, 0.0, 0.0])
    turn = np.array([-1.0, 2.0, 0.7])  # and a general motion, with a turn
    mem.moved(here, turn)
    c, s = math.cos(0.7), math.sin(0.7)
    R = np.array([[c, -s], [s, c]])
    expect = (before_pts - here[:2]) @ R.T + turn[:2]
    got = mem.points()
    # cells re-keyed in the new frame: two that fall into one are merged (their mean),
    # so the moved memory and the old one, moved, are within a cell of each other
    gap = np.hypot(*(got[:, None, :] - expect[None, :, :]).transpose(2, 0, 1))
    assert gap.min(axis=1).max() < mem.params.cell
    assert gap.min(axis=0).max() < mem.params.cell
    p = mem.people()
    assert np.allclose(p[:, :2], (before_people[:, :2] - here[:2]) @ R.T + turn[:2])
    assert np.allclose(p[:, 2:4], before_people[:, 2:4] @ R.T)
    mem.moved(turn, there)  # and back to a frame where the chair is at the origin
    assert np.allclose(mem.people()[:, :2], before_people[:, :2] - here[:2])


def test_a_wall_with_dropouts_is_no_person():
    """A dropout (nan) between two returns of one wall does not cut it into blobs that
    the tracker would keep as people (they blocked the doorway of door-middle under 10 %
    dropouts)."""
    rng = np.random.default_rng(3)
    mem = ObstacleMemory()
    pose = np.array([0.0, 0.0, 0.0])
    for k in range(20):
        r = _cast(pose, WALLS + [((3.0, -1.0), (3.0, 1.0))])
        r[rng.random(r.size) < 0.1] = np.nan
        mem.update(Scan(0.1 * k, r, ANGLES), pose)
    assert len(mem.people()) == 0


def test_a_hidden_person_is_forgotten_a_hidden_wall_is_not():
    """A person stands 3 m ahead beside a box, then a second person steps in front of
    both and stays (the chair at rest sees neither the first person's place nor the box
    again). After ``person_cell_fade`` s the first person's cells are gone — they may
    have walked off behind the one in front — and the box's are kept: the memory holds
    walls it cannot see, not people."""
    mem = ObstacleMemory()
    pose = np.array([0.0, 0.0, 0.0])
    box = [((3.0, 0.35), (3.0, 0.75))]  # a flat face, 0.55 m to the left of the person
    first = (3.0, -0.05, 0.22)
    for k in range(20):
        mem.update(Scan(0.1 * k, _cast(pose, WALLS + box, [first]), ANGLES), pose)
    assert len(mem.people()) == 1

    def near(p, r=0.25):
        pts = mem.points()
        return int((np.hypot(*(pts - p).T) < r).sum())

    assert near((2.8, -0.05)) > 0 and near((3.0, 0.55)) > 0
    blocker = [((1.5, -0.5), (1.5, 0.9))]  # a board carried in front of both, and held
    fade = mem.params.person_cell_fade
    for k in range(20, 20 + int(10 * (fade + 1.0))):
        mem.update(Scan(0.1 * k, _cast(pose, WALLS + box + blocker, [first]), ANGLES), pose)
    assert near((2.8, -0.05)) == 0  # the hidden person: forgotten
    assert near((3.0, 0.55)) > 0  # the hidden box: kept


def test_a_person_beside_the_chair_is_kept_out_of_the_fan():
    """The chair drives past a person standing 0.8 m to its side: once they are behind
    the fan their cells stay in the memory, however long ago they were seen."""
    mem = ObstacleMemory()
    person = (1.5, -0.6, 0.22)
    for k in range(25):
        pose = np.array([0.1 * k, 0.0, 0.0])
        mem.update(Scan(0.1 * k, _cast(pose, WALLS, [person]), ANGLES), pose)
    pose = np.array([2.4, 0.0, 0.0])
    for k in range(25, 25 + int(10 * (mem.params.person_cell_fade + 2.0))):
        mem.update(Scan(0.1 * k, _cast(pose, WALLS, [person]), ANGLES), pose)
    pts = mem.points()
    assert (np.hypot(*(pts - [1.5, -0.45]).T) < 0.25).any()


def _walker_from_behind(mem: ObstacleMemory) -> np.ndarray:
    """The chair stands still; a person walks out from beside it, behind the fan's edge,
    across its front at 1 m/s and on (y = 0.5, x from −1 to 4 m). Returns the memory's
    points near where they came into the fan."""
    pose = np.array([0.0, 0.0, 0.0])
    for k in range(50):
        t = 0.1 * k
        mem.update(Scan(t, _cast(pose, WALLS, [(-1.0 + t, 0.5, 0.22)]), ANGLES), pose)
    pts = mem.points()
    return pts[(np.abs(pts[:, 0]) < 0.5) & (np.abs(pts[:, 1] - 0.5) < 0.3)]


def test_a_walker_met_at_the_edge_of_the_fan_leaves_no_ghost():
    """Where the person enters the fan their blob is cut by its edge: it starts no track
    and marks cells like a wall, on the fan's edge, where no beam clears them. The track
    started a scan later claims those cells, and they go once it is seen elsewhere: a
    ghost there blocked a searching chair's turn (people sweep seed 20157)."""
    ghost = _walker_from_behind(ObstacleMemory())
    assert len(ghost) == 0
    assert len(_walker_from_behind(ObstacleMemory(MemoryParams(claim_window=0.0)))) > 0


def test_a_person_who_stands_keeps_their_cells():
    """The same rule leaves a standing person's cells alone: the track that made them is
    where they are."""
    mem = ObstacleMemory()
    pose = np.array([0.0, 0.0, 0.0])
    for k in range(30):
        mem.update(Scan(0.1 * k, _cast(pose, WALLS, [(1.5, 0.3, 0.22)]), ANGLES), pose)
    pts = mem.points()
    assert (np.hypot(*(pts - [1.35, 0.3]).T) < 0.15).sum() >= 3


def _walker_past_a_pole(mem: ObstacleMemory) -> ObstacleMemory:
    """The chair stands still. A pole stands on the left edge of the fan (only beams
    84°–90° meet it), since the start; a person walks across the front at 1 m/s (y = 1.3,
    x from 3 to −2) and out of the fan beside the pole, and keeps walking."""
    pose = np.array([0.0, 0.0, 0.0])
    pole = (0.05, 1.6, 0.15)
    for k in range(150):
        t = 0.1 * k
        mem.update(Scan(t, _cast(pose, WALLS[:0], [pole, (3.0 - t, 1.3, 0.22)]), ANGLES),
                   pose)
        if k == 25:  # the walker is in full view: tracked
            assert any(math.hypot(p[0] - 0.5, p[1] - 1.3) < 0.3 for p in mem.people())
    return mem


def test_a_track_that_leaves_the_fan_does_not_take_a_pole_for_its_person():
    """A blob cut by the fan's edge starts no track, but it may update one: a person half
    in view. The pole's blob lies on cells the memory has held, no blob's, for more than
    ``static_age``: it is the static world, and updates no track. Without the rule the
    walker's coasting track took the pole's blob and stood there for good — a person
    nobody could see through, behind the door wall's end in people sweep seed 20035,
    which closed its doorway for 30 s."""
    mem = _walker_past_a_pole(ObstacleMemory())
    assert not any(math.hypot(p[0] - 0.05, p[1] - 1.6) < 0.5 for p in mem.people())
    pts = mem.points()  # the pole itself stays in the static memory
    assert (np.hypot(*(pts - [0.05, 1.6]).T) < 0.2).sum() >= 2
    old = _walker_past_a_pole(ObstacleMemory(MemoryParams(static_age=math.inf)))
    assert any(math.hypot(p[0] - 0.05, p[1] - 1.6) < 0.5 for p in old.people())
