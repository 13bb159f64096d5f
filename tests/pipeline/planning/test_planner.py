"""Frontier-point planner (pipeline/planner.py) on analytic scans of rooms with a door."""

from __future__ import annotations

import numpy as np
import pytest
from synthetic_scan import room, scan_from

from wheelchair_twin.pipeline.planning.frontier import FrontierPlanner, PlannerParams, window_size


def _laser_origin(pose, a=0.7, mount=0.62):
    x, y, psi = pose
    return np.array([x, y]) + (mount - a) * np.array([np.cos(psi), np.sin(psi)])


def _scan_points(scan, pose):
    ok = np.isfinite(scan.ranges)
    x, y, psi = pose
    pts = np.column_stack((scan.ranges[ok] * np.cos(scan.angles[ok] + psi),
                           scan.ranges[ok] * np.sin(scan.angles[ok] + psi)))
    return pts + _laser_origin(pose)


def _min_dist(q, pts):
    return np.sqrt(((q[:, None, :] - pts[None, :, :]) ** 2).sum(-1)).min(axis=1)


@pytest.mark.parametrize("door", ["left", "middle", "right"])
def test_path_to_each_door_disposition(door):
    segs, D, normal = room(door)
    pose = np.array([1.2, 0.3, 0.2])
    scan = scan_from(pose, segs)
    params = PlannerParams()
    path = FrontierPlanner(params).plan(scan, pose, D)
    assert not path.blocked, path.reason
    nodes = path.nodes
    # generation starts at the door midpoint; spacing ~Δd along the path
    np.testing.assert_allclose(nodes[path.door_index], D, atol=1e-9)
    gaps = np.hypot(*np.diff(nodes, axis=0).T)
    assert np.all(gaps <= 1.5 * params.delta_d) and np.median(gaps) == pytest.approx(0.2, abs=0.02)
    # the node nearest the chair is about r_min from the laser
    d_first = np.hypot(*(nodes[0] - _laser_origin(pose)))
    assert params.r_min - 1e-9 <= d_first <= params.r_min + params.delta_d
    # clearance ≥ half the chair width from every scan point, nodes and the spline
    pts = _scan_points(scan, pose)
    assert _min_dist(nodes, pts).min() >= params.half_width
    traj = path.trajectory
    ss = np.linspace(0, traj.spline.x[-1], 400)
    assert _min_dist(traj.spline(ss), pts).min() >= params.half_width
    # normal fitted from the scan, and the path goes ≥ 1.1 m past the door line
    np.testing.assert_allclose(path.normal, normal, atol=0.05)
    end = traj.state(traj.t0 + traj.duration + 1.0)
    assert (end.h - D) @ normal >= 1.1
    assert np.hypot(*end.dh) == 0.0
    # the straight approach lines the chair up with the door normal before the door line
    assert np.all(np.abs((nodes[path.door_index - 2:] - D) @ np.array([-normal[1], normal[0]]))
                  < 1e-9)


def test_person_in_doorway_blocks():
    segs, D, _ = room("middle")
    pose = np.array([1.2, 0.3, 0.2])
    planner = FrontierPlanner()
    for dy in (-0.2, 0.0, 0.2):
        scan = scan_from(pose, segs, circles=[((D[0] + 0.05, D[1] + dy), 0.25)])
        path = planner.plan(scan, pose, D)
        assert path.blocked and path.trajectory is None and path.reason
    # and the same scene without the person is free
    assert not planner.plan(scan_from(pose, segs), pose, D).blocked


def test_person_beside_the_path_is_avoided():
    segs, D, _ = room("middle", half=2.5)
    pose = np.array([0.8, 0.0, 0.0])
    person, rad = np.array([2.6, 0.15]), 0.25
    scan = scan_from(pose, segs, circles=[(tuple(person), rad)])
    params = PlannerParams()
    path = FrontierPlanner(params).plan(scan, pose, D)
    assert not path.blocked, path.reason
    ss = np.linspace(0, path.trajectory.spline.x[-1], 600)
    curve = path.trajectory.spline(ss)
    assert np.hypot(*(curve - person).T).min() - rad >= params.half_width
    # straight through would have hit the person: the path really goes around
    straight = np.linspace([pose[0], pose[1]], D, 200)
    assert np.hypot(*(straight - person).T).min() - rad < params.half_width


def test_dropouts_are_tolerated():
    segs, D, _ = room("middle")
    pose = np.array([1.2, 0.3, 0.2])
    scan = scan_from(pose, segs, seed=7, drop=0.1)
    assert np.isnan(scan.ranges).sum() > 5
    path = FrontierPlanner().plan(scan, pose, D)
    assert not path.blocked, path.reason
    clean = scan_from(pose, segs)
    assert _min_dist(path.nodes, _scan_points(clean, pose)).min() >= PlannerParams().half_width


def test_window_is_linear_in_range_and_covers_the_chair():
    width, da = 0.72, np.deg2rad(1.0)
    rho = np.linspace(0.5, 4.0, 50)
    w = window_size(rho, 0.5, 4.0, width, da)
    assert np.all((w - 1) * da >= 2 * np.arctan(width / (2 * rho)) - 1e-12)
    raw = window_size(np.array([0.5, 4.0]), 0.5, 4.0, width, da)
    line = raw[0] + (raw[1] - raw[0]) * (rho - 0.5) / 3.5
    assert np.all(np.abs(w - line) <= 1.0)  # the ceiling of a straight line
    assert w[0] > w[-1]  # smaller range, more beams (Fig. 4.c)


def test_replan_continues_from_the_desired_state():
    segs, D, _ = room("middle")
    pose = np.array([1.2, 0.3, 0.2])
    planner = FrontierPlanner()
    path = planner.plan(scan_from(pose, segs), pose, D)
    st = path.trajectory.state(2.0)
    pose2 = np.array([st.h[0], st.h[1], np.arctan2(st.dh[1], st.dh[0])])
    path2 = planner.plan(scan_from(pose2, segs), pose2, D, start=st, t0=2.0)
    assert not path2.blocked, path2.reason
    s2 = path2.trajectory.state(2.0)
    np.testing.assert_allclose(s2.h, st.h, atol=1e-9)
    np.testing.assert_allclose(s2.dh, st.dh, atol=1e-9)


@pytest.mark.parametrize("aside", [-0.15, 0.15])
def test_a_person_just_beyond_the_doorway_is_left_aside(aside):
    """A person standing 1.3 m beyond the door line, 0.15 m off its axis: the straight
    extension (1.15 m on, half the chair width + margin from every scan point) is blocked,
    but the doorway is not. The path keeps its straight part through the door, then turns
    away from the person's side, deep enough that the chair's rear turned by the exit's
    angle is as far past the door line as the straight crossing puts it; every node keeps
    the clearance. A person in the doorway itself still blocks (test above)."""
    segs, D, normal = room("middle", width=1.0)
    pose = np.array([1.5, 0.0, 0.0])
    person = (D[0] + 1.3, D[1] + aside)
    params = PlannerParams()
    planner = FrontierPlanner(params)
    alone = planner.plan(scan_from(pose, segs), pose, D)
    assert not alone.blocked
    straight = alone.nodes[alone.door_index + 1:]
    assert np.abs(straight[:, 1] - D[1]).max() < 1e-9  # without the person: straight on
    scan = scan_from(pose, segs, circles=[(person, 0.25)])
    pts = _scan_points(scan, pose)
    assert _min_dist(straight, pts).min() < params.half_width + 0.5 * params.margin
    path = planner.plan(scan, pose, D)
    assert not path.blocked, path.reason
    exit_ = path.nodes[path.door_index + 1:]
    assert _min_dist(exit_, pts).min() >= params.half_width + 0.5 * params.margin
    assert np.abs(exit_[0, 1] - D[1]) < 1e-9  # it leaves the doorway straight
    lateral = exit_[-1, 1] - D[1]
    assert np.sign(lateral) == -np.sign(aside) and abs(lateral) > 0.2
    last = exit_[-1] - exit_[-2]
    beta = np.arctan2(abs(last[1]), last[0])
    tail = params.a + params.rear
    depth = exit_[-1, 0] - D[0]
    need = params.beyond - tail + tail * np.cos(beta) + params.half_width * np.sin(beta)
    assert depth >= need - 1e-9
