"""The swept planner's rules for every candidate (pipeline/planning/around.py), on
hand-placed paths and people: a plan that drives the chair backwards is refused (the
laser sees only ahead), and trajectories keep to the slow speed near tracked people."""

from __future__ import annotations

import math

import numpy as np

from wheelchair_twin.pipeline.planning.around import (
    REVERSE_LIMIT,
    SweptPlanner,
    kinked,
    reverse_travel,
    slow_points,
)
from wheelchair_twin.pipeline.planning.footprint import Body, Clearance, Obstacles, trajectory_poses
from wheelchair_twin.pipeline.planning.frontier import Path, PlannerParams
from wheelchair_twin.pipeline.planning.trajectory import DesiredState, Limits, build_trajectory

BODY = Body(rear=0.25, front=0.75, half=0.31, a=0.7)
LIMITS = Limits()
DOOR, NORMAL = np.array([0.0, 3.0]), np.array([0.0, 1.0])


def _path(points: np.ndarray, heading: float, **kw) -> Path:
    traj = build_trajectory(points, heading=heading, **kw)
    return Path(points[1:], len(points) - 2, DOOR.copy(), NORMAL, trajectory=traj)


def test_a_plan_that_drives_the_chair_backwards_is_refused():
    """A detour whose lane starts behind the chair (held-out run 40198 drove 1 m back,
    blind, on one): h's first node 1 m behind it, the chair facing the door. The same
    nodes ahead of it pass."""
    planner = SweptPlanner(PlannerParams(), Limits(), BODY, Clearance())
    h0 = np.array([0.0, 1.0])
    back = _path(np.array([h0, [0.0, 0.0], [0.0, -0.4]]), math.pi / 2)
    poses, _ = trajectory_poses(back.trajectory, 0.0, back.trajectory.duration, math.pi / 2,
                                BODY)
    assert reverse_travel(poses) > 0.5
    conflict = planner.test(back, 0.0, math.pi / 2, Obstacles())
    assert not conflict.clear and conflict.index == 0
    ahead = _path(np.array([h0, [0.0, 2.0], [0.0, 2.4]]), math.pi / 2)
    poses, _ = trajectory_poses(ahead.trajectory, 0.0, ahead.trajectory.duration,
                                math.pi / 2, BODY)
    assert reverse_travel(poses) < 1e-3
    assert planner.test(ahead, 0.0, math.pi / 2, Obstacles()).clear


def test_reverse_travel_counts_only_backward_steps():
    # forward 1 m, then back 0.2 m along the same heading, then a turn in place
    poses = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.8, 0.0, 0.0], [0.8, 0.0, 1.0]])
    assert abs(reverse_travel(poses) - 0.2) < 1e-12
    assert reverse_travel(poses[:2]) == 0.0 and REVERSE_LIMIT < 0.2


def test_the_chair_passes_a_person_at_the_slow_speed():
    """A straight run of 5 m past a person standing 0.8 m beside it: within 1 m of the
    person h keeps to v_slow; without the person it cruises there."""
    lim = Limits()
    person = np.array([[0.8, 2.5, 0.0, 0.0, 0.25, 0.0]])
    pts = np.array([[0.0, 0.0], [0.0, 5.0]])
    far = np.array([[30.0, 30.0]])  # a slow point that slows nothing
    with_person = build_trajectory(pts, lim, heading=math.pi / 2,
                                   slow_points=slow_points(far[0], person))
    alone = build_trajectory(pts, lim, heading=math.pi / 2, slow_points=far)
    for traj, near_speed in ((with_person, lim.v_slow), (alone, lim.v_max)):
        ts = np.arange(0.0, traj.duration, 0.05)
        h = traj.positions(ts)
        v = np.array([np.hypot(*traj.state(float(t)).dh) for t in ts])
        close = np.hypot(*(h - person[0, :2]).T) <= lim.slow_radius
        assert close.any()
        assert v[close].max() <= near_speed + 1e-6
        assert v[close].max() > near_speed - 0.1  # it does go that fast there


def test_a_replan_onto_a_sharp_turn_is_refused():
    """The replan of seed 70173 (held-out people sweep, t = 16.0 s), entered by hand: the
    chair moves at 0.39 m/s up and to the right, the planner's next nodes turn 63° down
    within 0.4 m, then round. Its h would accelerate by 1.9 m/s² (the controller drew
    6.7 m/s³ of jerk from it): more than the comfort limit, so the plan is refused; the
    rule's earlier 2 m/s² took it."""
    start = DesiredState(16.0, np.array([2.7, 0.05]), np.array([0.36, 0.14]),
                         np.array([0.34, 0.25]))
    nodes = np.array([[2.86, -0.09], [3.0, -0.22], [3.12, -0.39], [3.31, -0.34],
                      [3.47, -0.23], [3.58, -0.07], [3.64, 0.12], [3.66, 0.32], [3.67, 0.5],
                      [3.87, 0.52], [4.05, 0.59], [4.21, 0.7], [4.38, 0.81], [4.55, 0.92]])
    traj = build_trajectory(np.vstack([start.h, nodes]), t0=16.0, start=start)
    ts = np.arange(16.0, 19.0, 0.05)
    peak = max(float(np.hypot(*traj.state(float(t)).ddh)) for t in ts)
    assert LIMITS.kink_accel < peak < 2.0
    assert kinked(traj, 16.0, LIMITS)
    # the same nodes, taken from rest along the first leg: a gentle plan, not refused
    calm = build_trajectory(np.vstack([start.h, nodes]), t0=16.0,
                            heading=math.atan2(-0.27, 0.3))
    assert not kinked(calm, 16.0, LIMITS)


def test_a_replan_onto_a_close_zigzag_is_refused():
    """The replan of seed 130128 (people sweep, seeds never run before the kink rules,
    t = 17.4 s), entered by hand: the chair moves at 0.43 m/s down and to the right, the
    planner's next nodes step left then right within 0.5 m. The new spline starts on the
    old acceleration but bends at once, and h's acceleration swings by 0.5 m/s² in
    0.05 s (the controller drew 5.2–6 m/s³ of jerk from it) though it never exceeds
    the 1.5 m/s² of the acceleration rule: the jerk rule refuses it. The same nodes from
    rest are not refused."""
    start = DesiredState(17.4, np.array([0.96, -0.46]), np.array([0.15, -0.40]),
                         np.array([0.20, 0.25]))
    nodes = np.array([[0.96, -0.61], [0.91, -0.8], [1.0, -0.97], [1.1, -1.14], [1.21, -1.31],
                      [1.32, -1.48], [1.42, -1.65], [1.53, -1.81], [1.64, -1.98],
                      [1.75, -2.15], [1.86, -2.31], [2.05, -2.37], [2.22, -2.46],
                      [2.37, -2.6], [2.51, -2.74], [2.66, -2.88], [2.8, -3.01]])
    traj = build_trajectory(np.vstack([start.h, nodes]), t0=17.4, start=start)
    ts = np.arange(17.4, 20.4, 0.05)
    ddh = np.array([traj.state(float(t)).ddh for t in ts])
    assert np.hypot(*ddh.T).max() < LIMITS.kink_accel  # not the acceleration rule's case
    assert np.hypot(*np.diff(ddh, axis=0).T).max() / 0.05 > LIMITS.kink_jerk
    assert kinked(traj, 17.4, LIMITS)
    calm = build_trajectory(np.vstack([start.h, nodes]), t0=17.4,
                            heading=math.atan2(-0.40, 0.15))
    assert not kinked(calm, 17.4, LIMITS)


def test_a_chair_that_has_waited_takes_a_way_that_keeps_the_margins_but_not_the_spare():
    """Candidate 5 at rest, a person standing 1.4 m before the doorway and 0.2 m off its
    axis (the lattice tests' room, walls from an analytic scan): a slanted way in keeps
    every margin but not the 5 cm of hysteresis ``Clearance.spare`` adds. Before the chair
    has waited ``PATIENCE`` s candidate 5 finds nothing; after, it plans that way, every
    pose of its trajectory keeps the margins, and it ends beyond the doorway. Not
    searched more often than every ``PATIENT_EVERY`` s."""
    from synthetic_scan import scan_from

    from wheelchair_twin.pipeline.planning.around import PATIENCE, PATIENT_EVERY
    from wheelchair_twin.pipeline.planning.footprint import first_conflict
    from wheelchair_twin.pipeline.planning.lattice import search

    half = 0.45
    segs = [((-2.5, 3.0), (-half, 3.0)), ((half, 3.0), (2.5, 3.0)),
            ((-half, 3.0), (-half, 3.12)), ((half, 3.0), (half, 3.12)),
            ((-2.5, -1.0), (-2.5, 5.0)), ((2.5, -1.0), (2.5, 5.0))]
    xs = np.concatenate([np.arange(-2.5, -half + 1e-9, 0.03), np.arange(half, 2.5, 0.03)])
    ys = np.arange(-1.0, 5.0, 0.03)
    pts = np.vstack([np.column_stack((xs, np.full_like(xs, y))) for y in (3.0, 3.12)]
                    + [np.column_stack((np.full_like(ys, x), ys)) for x in (-2.5, 2.5)])
    person = (0.2, 1.6)
    cl = Clearance()
    obs = Obstacles(pts, people=np.array([[*person, 0.0, 0.0, 0.25, 0.05]]),
                    person_margin=cl.person)
    obs.static_margins(DOOR, cl, 0.7, NORMAL, (1.0, 1.0))
    start = np.array([0.0, 0.0, math.pi / 2])
    pose_h = np.array([0.0, BODY.a, math.pi / 2])
    scan = scan_from(pose_h, segs, [(person, 0.25)], a=BODY.a)
    # the way exists with the margins alone, not with the spare on top
    assert search(start, DOOR, NORMAL, BODY, obs, 0.0, spare=cl.spare) is None
    assert search(start, DOOR, NORMAL, BODY, obs, 0.0, spare=0.0) is not None

    planner = SweptPlanner(PlannerParams(), Limits(), BODY, cl)
    assert planner.motions(scan, pose_h, DOOR, NORMAL, None, 0.0, obs,
                           waited=PATIENCE - 0.5) is None
    assert planner.motions(scan, pose_h, DOOR, NORMAL, None, 1.5, obs,
                           waited=PATIENCE + 1.0) is None  # searched 1.5 s ago
    path = planner.motions(scan, pose_h, DOOR, NORMAL, None, PATIENT_EVERY, obs,
                           waited=PATIENCE + 1.0)
    assert path is not None and planner.attempts[-1].name == "own motions, patient"
    assert path.patient  # the loop's blockage clock runs on while the chair follows it
    traj = path.trajectory
    poses, ts = trajectory_poses(traj, traj.t0, traj.t0 + traj.duration, math.pi / 2, BODY)
    assert first_conflict(poses, ts, BODY, obs).clear
    assert not first_conflict(poses, ts, BODY, obs, spare=cl.spare).clear
    c, s = math.cos(poses[-1, 2]), math.sin(poses[-1, 2])
    rear = poses[-1, :2] - BODY.rear * np.array([c, s])
    assert rear[1] - BODY.half * abs(c) > 3.0 + 0.2
