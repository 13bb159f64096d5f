"""The swept-footprint test (pipeline/planning/footprint.py)."""

from __future__ import annotations

import math

import numpy as np

from wheelchair_twin.pipeline.planning.footprint import (
    Body,
    Obstacles,
    first_conflict,
    first_conflict_until,
    headings,
    motion_poses,
    static_reach,
    stopping_distance,
    trajectory_poses,
)
from wheelchair_twin.pipeline.planning.trajectory import build_trajectory

BODY = Body(rear=0.25, front=0.75, half=0.31, a=0.7)


def test_the_axle_trails_h_like_a_trailer():
    """Straight ahead the heading stays; after a 90° corner of h's path it turns by 90°
    (asymptotically, as a tractrix), never ahead of h's own direction."""
    s = np.linspace(0, 3, 61)
    straight = np.column_stack((s, np.zeros_like(s)))
    np.testing.assert_allclose(headings(straight, 0.0, 0.7), 0.0, atol=1e-12)
    corner = np.vstack([straight, np.column_stack((np.full(80, 3.0), np.linspace(0.05, 4, 80)))])
    psi = headings(corner, 0.0, 0.7)
    assert 0.0 <= psi.min() and psi.max() <= math.pi / 2 + 1e-9
    assert psi[-1] > math.pi / 2 - 0.01


def test_a_wall_beside_the_path_breaks_the_margin_only_when_too_near():
    poses = motion_poses(np.array([0.0, 0.0, 0.0]), np.full(10, 0.5), np.zeros(10), 0.1)
    ts = 0.1 * np.arange(11)
    for gap, clear in ((0.06, True), (0.04, False)):
        wall = np.column_stack((np.linspace(-1, 3, 200), np.full(200, 0.31 + gap)))
        obs = Obstacles(wall, np.full(200, 0.05))
        assert first_conflict(poses, ts, BODY, obs, relax=False).clear is clear


def test_a_person_walking_across_is_met_only_when_the_chair_gets_there():
    """h goes straight along x from rest; a person crossing its way at x = 2.5 m at
    0.5 m/s conflicts when timed to be there as the chair's front arrives, not when they
    walk the other way, away from the path."""
    traj = build_trajectory(np.array([[0.7, 0.0], [4.0, 0.0]]), heading=0.0)
    poses, ts = trajectory_poses(traj, 0.0, traj.duration, 0.0, BODY)
    arrive = float(ts[np.argmax(poses[:, 0] + BODY.front > 2.5 - 0.22)])
    for vy, clear in ((0.5, False), (-0.5, True)):
        person = np.array([[2.5, -0.5 * arrive, 0.0, vy, 0.22, 0.0]])
        obs = Obstacles(people=person, t=0.0, person_margin=0.2, horizon=60.0, growth=0.0)
        c = first_conflict(poses, ts, BODY, obs)
        assert c.clear is clear, c
        if not c.clear:
            assert c.person and 0.3 * arrive < c.t <= arrive + 0.5


def test_relaxed_margins_let_the_chair_leave_but_not_approach():
    """A person 0.1 m from the chair (inside the 0.2 m margin): moving away passes the
    relaxed test, moving towards them does not."""
    person = np.array([[1.0 + 0.22, 0.0, 0.0, 0.0, 0.22, 0.0]])  # 0.25 m ahead of front
    person[0, 0] = 0.75 + 0.1 + 0.22
    obs = Obstacles(people=person, person_margin=0.2, growth=0.0)
    away = motion_poses(np.zeros(3), np.full(5, -0.1), np.zeros(5), 0.1)
    towards = motion_poses(np.zeros(3), np.full(5, 0.1), np.zeros(5), 0.1)
    ts = 0.1 * np.arange(6)
    assert not first_conflict(away, ts, BODY, obs, relax=False).clear
    assert first_conflict(away, ts, BODY, obs).clear
    assert not first_conflict(towards, ts, BODY, obs).clear


def _abutting_doorway(width: float = 0.81) -> np.ndarray:
    """Points of a doorway of ``width`` at the origin (normal +y, wall 0.12 m thick)
    abutting a side wall at x = −width/2 that runs 4 m back along the approach."""
    half = 0.5 * width
    xs = np.arange(half, 2.0, 0.02)
    wall = np.vstack([np.column_stack((xs, np.zeros_like(xs))),
                      np.column_stack((xs, np.full_like(xs, 0.12)))])
    ys = np.arange(-4.0, 0.12, 0.02)
    side = np.column_stack((np.full_like(ys, -half), ys))
    return np.vstack([wall, side])


def test_a_lined_up_crossing_beside_an_abutting_side_wall_passes_with_the_spare():
    """A 0.81 m doorway abutting the side wall leaves a 0.62 m chair 9.5 cm each side.
    h on the doorway's axis from the start of the loop's straight approach (1.6 m) to
    its end beyond the door (1.4 m): the side wall is as near as the jambs the whole
    way, and with the jamb margin over the passage (passage_depth) the new plan passes
    with the spare. With the passage cut at 1.2 m of the door line the wall margin
    (+ spare, 10 cm) met the lined-up chair on the abutting wall and no plan passed;
    3 cm off the axis towards the wall it still fails."""
    from wheelchair_twin.pipeline.planning.footprint import Clearance, passage_depth

    cl = Clearance()
    approach, beyond = 1.6, 1.4
    pts = _abutting_doorway()
    door, normal = np.zeros(2), np.array([0.0, 1.0])
    radius = max(cl.jamb_radius, 0.5 * 0.81 + 0.25)
    depth = passage_depth(BODY, approach, beyond, cl)
    assert depth[0] >= approach + BODY.a + BODY.rear + cl.wall + cl.spare - 1e-12
    assert depth[1] >= beyond + BODY.front - BODY.a + cl.wall + cl.spare - 1e-12

    def test(x: float, d) -> bool:
        ys = np.arange(-approach, beyond + 1e-9, 0.2)
        traj = build_trajectory(np.column_stack((np.full_like(ys, x), ys)),
                                heading=math.pi / 2)
        poses, ts = trajectory_poses(traj, 0.0, traj.duration, math.pi / 2, BODY)
        obs = Obstacles(pts)
        obs.static_margins(door, cl, radius, normal, d)
        return first_conflict(poses, ts, BODY, obs, spare=cl.spare).clear

    assert test(0.0, depth)
    assert not test(0.0, 1.2)
    assert not test(-0.03, depth)


def test_static_points_count_only_until_the_next_replan_but_people_always():
    """A plan that starts 4 m from the door is replanned while h is farther than 1.2 m:
    the static points count up to there and on for the chair's stopping distance at its
    planned speed there (room to stop if the replan finds no way: v·0.1 s + v²/2 m/s²);
    a wall point beyond that does not block it (a later plan, made nearer, tests it), one
    within the stopping room does; a plan starting within 1.2 + 0.3 m is tested on all
    its poses, and a person beyond the stretch blocks either way."""
    door = np.array([4.7, 0.0])
    traj = build_trajectory(np.array([[0.7, 0.0], [5.5, 0.0]]), heading=0.0)
    poses, ts = trajectory_poses(traj, 0.0, traj.duration, 0.0, BODY)
    k = static_reach(poses, BODY, door, 1.2, 0.3, ts)
    h = poses[:, 0] + BODY.a
    t_replan = float(ts[np.flatnonzero(h >= 3.5)[0]])
    v = float(np.hypot(*traj.state(t_replan).dh))
    room = v * 0.1 + v * v / 2.0
    assert 0.6 < v < 0.85 and abs(room - stopping_distance(v)) < 1e-12
    assert 0 < k < len(poses) and abs(h[k - 1] - (3.5 + room)) < 0.1
    # the same plan braking from a crawl needs less room
    assert stopping_distance(0.2) < 0.05 < room
    wall = Obstacles(np.array([[5.3, 0.0]]), np.array([0.05]))
    assert not first_conflict(poses, ts, BODY, wall).clear
    assert first_conflict_until(poses, ts, BODY, wall, k).clear
    # 0.05 m ahead of the front when h is 0.1 m short of the end of the stopping room
    in_stop = Obstacles(np.array([[3.5 + room - 0.1 - BODY.a + BODY.front + 0.09, 0.0]]),
                        np.array([0.05]))
    assert not first_conflict_until(poses, ts, BODY, in_stop, k).clear
    assert first_conflict_until(poses, ts, BODY, in_stop,
                                static_reach(poses, BODY, door, 1.2, 0.3, stop_room=0.0)).clear
    near = poses[h > 3.4]
    assert static_reach(near, BODY, door, 1.2, 0.3, ts[h > 3.4]) == len(near)
    person = Obstacles(people=np.array([[5.2, 0.0, 0.0, 0.0, 0.22, 0.0]]), t=0.0)
    c = first_conflict_until(poses, ts, BODY, person, k)
    assert not c.clear and c.person
