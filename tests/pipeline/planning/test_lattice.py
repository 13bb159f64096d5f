"""The search over the chair's own motions (pipeline/planning/lattice.py), on hand-placed
doorways and people (not the twin's rooms): it finds a slanted way in where the straight
crossing meets a person, keeps every margin along the poses it returns, its h nodes give
a trajectory that the swept-footprint test passes, and it finds nothing where there is no
way."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wheelchair_twin.pipeline.planning.footprint import (
    Body,
    Clearance,
    Obstacles,
    first_conflict,
    trajectory_poses,
)
from wheelchair_twin.pipeline.planning.lattice import h_nodes, search
from wheelchair_twin.pipeline.planning.trajectory import build_trajectory

BODY = Body(rear=0.25, front=0.75, half=0.31, a=0.7)
DOOR, NORMAL = np.array([0.0, 3.0]), np.array([0.0, 1.0])


def _room(width: float = 0.9) -> np.ndarray:
    """Points of a wall along y = 3 (0.12 m thick) with a doorway of ``width`` at x = 0,
    and side walls at x = ±2.5 from y = −1 to 5."""
    half = 0.5 * width
    xs = np.concatenate([np.arange(-2.5, -half + 1e-9, 0.03), np.arange(half, 2.5, 0.03)])
    wall = np.vstack([np.column_stack((xs, np.full_like(xs, 3.0))),
                      np.column_stack((xs, np.full_like(xs, 3.12)))])
    ys = np.arange(-1.0, 5.0, 0.03)
    sides = np.vstack([np.column_stack((np.full_like(ys, -2.5), ys)),
                       np.column_stack((np.full_like(ys, 2.5), ys))])
    return np.vstack([wall, sides])


def _obstacles(people: list[tuple[float, float]]) -> Obstacles:
    pts = _room()
    cl = Clearance()
    obs = Obstacles(pts, people=np.array([[x, y, 0.0, 0.0, 0.25, 0.05] for x, y in people])
                    .reshape(-1, 6), person_margin=cl.person)
    obs.static_margins(DOOR, cl, 0.7, NORMAL, (1.0, 1.0))
    return obs


def _straight_crossing(obs: Obstacles, start: np.ndarray) -> bool:
    h0 = start[:2] + BODY.a * np.array([math.cos(start[2]), math.sin(start[2])])
    pts = np.vstack([h0, [0.0, 1.4], [0.0, 2.2], DOOR, [0.0, 4.4]])
    traj = build_trajectory(pts, heading=float(start[2]))
    poses, ts = trajectory_poses(traj, 0.0, traj.duration, float(start[2]), BODY)
    return first_conflict(poses, ts, BODY, obs, spare=0.05).clear


def test_a_slanted_way_in_past_a_person_on_the_doorways_axis():
    start = np.array([0.0, 0.0, math.pi / 2])
    obs = _obstacles([(0.45, 1.6)])  # near the axis, 1.4 m before the door line
    assert _straight_crossing(_obstacles([]), start)  # without them: the straight way
    assert not _straight_crossing(obs, start)
    poses = search(start, DOOR, NORMAL, BODY, obs, 0.0, spare=0.05)
    assert poses is not None
    # every pose keeps every margin (+ spare) and the last one is through the doorway
    assert first_conflict(poses, np.zeros(len(poses)), BODY, obs, spare=0.05).clear
    c, s = math.cos(poses[-1, 2]), math.sin(poses[-1, 2])
    rear = poses[-1, :2] - BODY.rear * np.array([c, s])
    assert rear[1] - BODY.half * abs(c) > 3.0 + 0.4
    # the nodes of h along it make a trajectory that passes the test the loop makes
    nodes = h_nodes(poses, BODY.a, 0.2)
    h0 = start[:2] + BODY.a * np.array([0.0, 1.0])
    assert np.all(np.hypot(*np.diff(np.vstack([h0, nodes]), axis=0).T) <= 0.2 + 1e-9)
    traj = build_trajectory(np.vstack([h0, nodes]), heading=start[2],
                            slow_points=DOOR[None, :])
    tp, ts = trajectory_poses(traj, 0.0, traj.duration, float(start[2]), BODY)
    assert first_conflict(tp, ts, BODY, obs).clear


def test_no_way_when_a_person_stands_in_the_doorway_or_it_is_too_narrow():
    start = np.array([0.0, 0.0, math.pi / 2])
    assert search(start, DOOR, NORMAL, BODY, _obstacles([(0.0, 3.05)]), 0.0,
                  spare=0.05) is None
    narrow = Obstacles(_room(0.6))
    narrow.static_margins(DOOR, Clearance(), 0.7, NORMAL, (1.0, 1.0))
    assert search(start, DOOR, NORMAL, BODY, narrow, 0.0) is None


def test_a_turn_aside_just_beyond_the_door():
    """A person standing 1.6 m beyond the door line, 0.4 m off its axis: the chair must
    turn out of the doorway's axis as soon as it is through."""
    start = np.array([0.0, 0.5, math.pi / 2])
    obs = _obstacles([(0.4, 4.6)])
    assert not _straight_crossing(obs, start)
    poses = search(start, DOOR, NORMAL, BODY, obs, 0.0, spare=0.05)
    assert poses is not None
    assert first_conflict(poses, np.zeros(len(poses)), BODY, obs, spare=0.05).clear
    beyond = poses[poses[:, 1] > 3.6]
    assert beyond[:, 0].min() < -0.1  # turned away from the person's side


@pytest.mark.parametrize("door_y", [0.5, 1.0])
def test_it_drives_only_into_what_the_laser_sees(door_y):
    """A doorway to the chair's left in a wall 3 m away, and a person standing just left
    of the chair, behind the laser's line since the start: in no memory. Searching with
    everything counted as seen, the chair swings left through where they stand or within
    5 cm of them; with the scan's view its front edge stays in the fan: it drives forward
    first and keeps its distance, or (the doorway right beside it) finds no way yet."""
    from wheelchair_twin.pipeline.planning.footprint import gaps
    from wheelchair_twin.pipeline.planning.lattice import View

    ys = np.concatenate([np.arange(-3.0, door_y - 0.45, 0.03),
                         np.arange(door_y + 0.45, 5.0, 0.03)])
    wall = np.column_stack((np.full_like(ys, -3.0), ys))
    obs = Obstacles(wall)
    obs.static_margins(np.array([-3.0, door_y]), Clearance(), 0.7, np.array([-1.0, 0.0]))
    start = np.array([0.0, 0.0, math.pi / 2])
    person = np.array([-0.75, -0.1])  # 0.44 m left of the chair's side, beside its axle
    angles = np.radians(np.arange(-90, 91))
    laser = start[:2] + 0.62 * np.array([0.0, 1.0])
    # what the fan sees: the door wall (x = −3) on the left half but through the
    # doorway, open elsewhere
    cos, sin = np.cos(angles + math.pi / 2), np.sin(angles + math.pi / 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(cos < -1e-9, -3.0 / cos, np.inf)
        y_hit = laser[1] + t * sin
    ranges = np.where(np.abs(y_hit - door_y) < 0.45, np.inf, t)
    view = View(float(laser[0]), float(laser[1]), math.pi / 2, float(angles[0]),
                float(angles[1] - angles[0]), ranges)

    def least_gap(poses):
        return min(float(gaps(p, person[None, :], BODY)[0]) for p in poses) - 0.22

    blind = search(start, np.array([-3.0, door_y]), np.array([-1.0, 0.0]), BODY, obs, 0.0)
    assert blind is not None and least_gap(blind) < 0.05
    seeing = search(start, np.array([-3.0, door_y]), np.array([-1.0, 0.0]), BODY, obs, 0.0,
                    view=view)
    if door_y >= 1.0:
        assert seeing is not None
    assert seeing is None or least_gap(seeing) > 0.2


def _spins(poses: np.ndarray) -> int:
    """Steps of ``poses`` that turn in place (the axle still, the heading changing)."""
    step = np.hypot(*np.diff(poses[:, :2], axis=0).T)
    return int(np.sum((step < 1e-6) & (np.abs(np.diff(poses[:, 2])) > 1e-6)))


def test_a_moving_chair_does_not_start_with_a_turn_in_place():
    """Facing the side wall 0.25 m from it: from rest the search turns in place towards
    the doorway first; for a chair already moving (``turn_first`` False) there is no way
    (every arc meets the wall's margin), and with room to curve it gets arcs only (a
    turn in place from a moving start made h swing sideways and the controller answer
    with a reverse command: held-out run 40105, 5.4 m/s³)."""
    obs = _obstacles([])
    start = np.array([-1.5, 1.0, math.pi])
    rest = search(start, DOOR, NORMAL, BODY, obs, 0.0, spare=0.05)
    assert rest is not None and _spins(rest) > 0
    assert first_conflict(rest, np.zeros(len(rest)), BODY, obs, spare=0.05).clear
    assert search(start, DOOR, NORMAL, BODY, obs, 0.0, spare=0.05, turn_first=False) is None
    along = np.array([-2.0, 0.8, 0.0])  # along the wall, 2 m before the doorway's axis
    moving = search(along, DOOR, NORMAL, BODY, obs, 0.0, spare=0.05, turn_first=False)
    assert moving is not None and _spins(moving) == 0
    assert first_conflict(moving, np.zeros(len(moving)), BODY, obs, spare=0.05).clear


def test_only_the_first_metres_must_lie_in_what_the_laser_sees():
    """The person of :func:`test_a_turn_aside_just_beyond_the_door` (1.6 m beyond the
    door line, 0.4 m off its axis), now with the scan's view: from 2.5 m before the door
    the laser sees the room beyond only through the doorway, so the turn aside, behind
    the door wall, runs where it cannot see yet. Requiring the whole way to lie in view
    (``commit`` inf) the search finds none; with the default ``commit`` only the first
    metres must — the rest is seen as the chair drives on, and the loop tests the
    trajectory against each new scan's memory — and it finds the way, every margin
    kept, its front edge in the fan over the first metres driven."""
    import dataclasses

    from wheelchair_twin.pipeline.planning.lattice import LatticeParams, View, _leads_into_view

    start = np.array([0.0, 0.5, math.pi / 2])
    person = (0.4, 4.6)
    obs = _obstacles([person])
    laser = start[:2] + np.array([0.0, 0.62])
    angles = np.radians(np.arange(-90, 91))
    d = np.column_stack((np.cos(angles + math.pi / 2), np.sin(angles + math.pi / 2)))
    with np.errstate(divide="ignore", invalid="ignore"):
        t_wall = np.where(d[:, 1] > 1e-9, (3.0 - laser[1]) / d[:, 1], np.inf)
        t_side = np.where(np.abs(d[:, 0]) > 1e-9, 2.5 / np.abs(d[:, 0]), np.inf)
    x_hit = laser[0] + t_wall * d[:, 0]
    ranges = np.where(np.abs(x_hit) < 0.45, np.inf, t_wall)  # through the doorway: open
    ranges = np.minimum(ranges, t_side)
    f = laser - np.array(person)
    b = d @ f
    disc = b * b - (f @ f - 0.25 ** 2)
    hit = -b - np.sqrt(np.maximum(disc, 0.0))
    ranges = np.where((disc >= 0) & (hit > 0), np.minimum(ranges, hit), ranges)
    view = View(float(laser[0]), float(laser[1]), math.pi / 2, float(angles[0]),
                float(angles[1] - angles[0]), ranges)
    whole = dataclasses.replace(LatticeParams(), commit=math.inf)
    assert search(start, DOOR, NORMAL, BODY, obs, 0.0, spare=0.05, params=whole,
                  view=view) is None
    poses = search(start, DOOR, NORMAL, BODY, obs, 0.0, spare=0.05, view=view)
    assert poses is not None
    assert first_conflict(poses, np.zeros(len(poses)), BODY, obs, spare=0.05).clear
    assert poses[-1, 1] > 3.6 and poses[poses[:, 1] > 3.6][:, 0].min() < -0.1  # turned aside
    travel = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(poses[:, :2], axis=0).T))))
    first = poses[(travel > 1e-6) & (travel <= 1.0)]  # driven (turns in place: memory only)
    assert len(first) > 10
    rel = np.zeros((1, 3))
    assert all(_leads_into_view(x, y, p, rel, BODY.rear, BODY.front, BODY.half, *start,
                                view.x, view.y, view.psi, view.first, view.step, view.ranges)
               for x, y, p in first)
