"""Sequential EKF SLAM (paper §II-D, eq. 2–5) on synthetic motion and in the twin."""

from __future__ import annotations

import numpy as np
import pytest

from wheelchair_twin.pipeline.bench.raycast2d import box, cast
from wheelchair_twin.pipeline.evaluation.consistency import fraction_inside, nees, pose_error
from wheelchair_twin.pipeline.geometry import wrap
from wheelchair_twin.pipeline.perception.doorway import detect
from wheelchair_twin.pipeline.perception.features import extract
from wheelchair_twin.pipeline.slam.ekf import Slam, SlamParams

MOUNT = (0.62, 0.0)


def room():
    t = 0.12
    return np.concatenate([box(-t, -t, 4 + t, 0.0), box(-t, 0.0, 0.0, 8.5), box(4, 0, 4 + t, 8.5),
                           box(0.0, 5.0, 1.5, 5.0 + t), box(2.4, 5.0, 4.0, 5.0 + t),
                           box(-t, 8.5, 4 + t, 8.6), box(2.8, 2.0, 3.4, 2.6)])


def simulate(seed: int, steps: int = 40, odometry: str = "encoders"):
    """Drive straight-ish towards the door with noisy velocity readings."""
    rng = np.random.default_rng(seed)
    walls = room()
    pose = np.array([2.0, 1.0, np.pi / 2 + 0.2])
    # the process noise the simulation really has (velocity noise σ = 3 mm/s, 3 mrad/s),
    # and the measurement floors this ray caster's extraction errors need (its walls are
    # ideal thin lines, cast without beam divergence; the twin needs much smaller floors,
    # the defaults, tuned on its 50-run NEES below)
    slam = Slam(SlamParams(odometry=odometry, sigma_u0=0.003, k_u=0.0, sigma_w0=0.003,
                           k_w=0.0, k_uw=0.0, pose_floor=(1e-5, 1e-5, 1e-6),
                           line_floor=(0.005, np.radians(0.3)), corner_floor=0.01))
    sc = cast(walls, pose, mount=MOUNT, rng=rng)
    f = extract(sc)
    d = detect(sc, f)
    assert d is not None
    slam.start(f, d)
    T0 = pose.copy()
    errs, nes = [], []
    dt = 0.1
    for k in range(steps):
        u, w = 0.3, 0.1 * np.sin(0.2 * k) - 0.05
        c = np.cos(pose[2] + 0.5 * w * dt)
        s = np.sin(pose[2] + 0.5 * w * dt)
        pose = pose + np.array([u * dt * c, u * dt * s, w * dt])
        um = u + 0.003 * rng.standard_normal()
        wm = w + 0.003 * rng.standard_normal()
        slam.predict(um, wm, dt)
        sc = cast(walls, pose, mount=MOUNT, rng=rng, dropout=0.02)
        f = extract(sc)
        slam.update(f, detect(sc, f))
        e = pose_error(T0, pose, slam.pose)
        errs.append(e)
        nes.append(nees(e, slam.pose_cov))
        P = slam.P
        assert np.allclose(P, P.T)
        assert np.linalg.eigvalsh(P).min() > -1e-12
    return np.array(errs), np.array(nes), slam, T0


def test_synthetic_drive_pose_error_and_map():
    errs, nes, slam, T0 = simulate(1)
    assert np.max(np.hypot(errs[:, 0], errs[:, 1])) < 0.05
    assert np.degrees(np.max(np.abs(errs[:, 2]))) < 2.0
    # the door, in the world, is where it is (gap 1.5..2.4 at y = 5)
    c, s = np.cos(T0[2]), np.sin(T0[2])
    dw = T0[:2] + np.array([[c, -s], [s, c]]) @ slam.door
    assert np.linalg.norm(dw - [1.95, 5.0]) < 0.05
    assert slam.lines.shape[0] >= 4 and slam.corners.shape[0] >= 1
    segs = slam.segments
    assert len(segs) == slam.lines.shape[0] and all(s.shape[1:] == (2, 2) for s in segs)


def test_synthetic_nees_monte_carlo():
    runs = [simulate(seed)[1] for seed in range(10)]
    avg = np.mean(runs, axis=0)
    assert fraction_inside(avg, 3, 10) >= 0.9, avg


def test_new_feature_has_cross_covariance_and_no_update_before_start():
    slam = Slam()
    slam.predict(0.3, 0.0, 0.1)  # ignored before the door is seen
    assert not slam.started
    sc = cast(room(), np.array([2.0, 1.0, np.pi / 2]), mount=MOUNT)
    f = extract(sc)
    slam.start(f, detect(sc, f))
    assert np.all(slam.pose == 0) and np.all(slam.pose_cov == 0)
    slam.predict(0.3, 0.1, 0.1)
    slam.update(f)
    n0 = slam.n
    sc2 = cast(np.concatenate((room(), box(1.0, 3.0, 1.8, 3.4))),
               np.array([2.03, 1.0, np.pi / 2 + 0.01]), mount=MOUNT)
    slam.predict(0.3, 0.1, 0.1)
    slam.update(extract(sc2))
    assert slam.n > n0  # the new box's faces became features
    assert np.any(np.abs(slam.P[n0:, :3]) > 0)


def test_grows_past_capacity():
    slam = Slam(SlamParams(capacity=2))
    sc = cast(room(), np.array([2.0, 1.0, np.pi / 2]), mount=MOUNT)
    f = extract(sc)
    slam.start(f, detect(sc, f))
    assert slam.n > 5 + 2 * 2


@pytest.mark.parametrize("odometry", ["encoders", "command"])
def test_twin_drive_pose_error_at_the_door(odometry):
    pytest.importorskip("wheelchair_twin.twin.sim")
    from slam_drive import drive

    for seed in range(4):
        errs, _, slam = drive(seed, odometry)
        assert len(errs) > 10
        assert np.hypot(*errs[-1, :2]) <= 0.05
        assert np.degrees(abs(errs[-1, 2])) <= 2.0


@pytest.mark.slow
def test_twin_nees_monte_carlo_50():
    pytest.importorskip("wheelchair_twin.twin.sim")
    from slam_drive import drive

    runs = [drive(seed, "encoders")[1] for seed in range(50)]
    L = min(len(r) for r in runs)
    avg = np.mean([r[:L] for r in runs], axis=0)
    assert fraction_inside(avg, 3, 50) >= 0.9


def test_kalman_kernel_is_the_dense_joseph_form():
    """The sparse O(n²) kernel update equals (I − KH) P (I − KH)ᵀ + K R Kᵀ with the dense H."""
    from wheelchair_twin.pipeline.slam.ekf import _h_line, _kalman, _mirror, _Work

    rng = np.random.default_rng(3)
    n, k = 11, 7
    L = rng.standard_normal((n, n))
    P0 = L @ L.T * 1e-3 + 1e-4 * np.eye(n)
    x0 = rng.standard_normal(n)
    x0[k] = 3.0 + abs(x0[k])
    Hv, Hf = np.zeros((2, 3)), np.zeros((2, 2))
    h0, h1 = _h_line(x0, k, Hv, Hf)
    z, R = np.array([h0 + 0.01, h1 - 0.002]), np.diag([1e-4, 1e-5])
    x, P = x0.copy(), P0.copy()
    ws = _Work(Hv, Hf, np.zeros((2, n)), np.zeros((2, n)))
    assert _kalman(x, P, n, k, z, R, (h0, h1), ws, np.inf)
    _mirror(P, n)
    H = np.zeros((2, n))
    H[:, :3], H[:, k:k + 2] = Hv, Hf
    S = H @ P0 @ H.T + R
    K = P0 @ H.T @ np.linalg.inv(S)
    ImKH = np.eye(n) - K @ H
    nu = z - np.array([h0, h1])
    xe = x0 + K @ nu
    xe[2] = wrap(xe[2])
    assert np.allclose(x, xe, atol=1e-12, rtol=0)
    assert np.allclose(P, ImKH @ P0 @ ImKH.T + K @ R @ K.T, atol=1e-14, rtol=0)
    assert np.array_equal(P, P.T) and np.linalg.eigvalsh(P).min() > 0


def test_command_velocity_follows_the_dynamic_model():
    """The prediction's commands → velocities (θ model, first-order lags solved exactly)
    against the model integrated by scipy: the mean (u, ω) of each 0.1 s period."""
    from scipy.integrate import solve_ivp

    from wheelchair_twin.twin.dynamics import THETA_55KG, velocity_derivatives

    slam = Slam(SlamParams(odometry="command"))
    slam._nu = (0.0, 0.0)  # at rest
    cmds = [(0.5, 0.3)] * 8 + [(0.0, -0.2)] * 8  # a start, then a hard stop while turning
    nu = np.zeros(2)
    us = []
    for u_ref, w_ref in cmds:
        def rhs(t, y, u_ref=u_ref, w_ref=w_ref):
            return [*velocity_derivatives(THETA_55KG, y[0], y[1], u_ref, w_ref), y[0], y[1]]

        sol = solve_ivp(rhs, (0.0, 0.1), [*nu, 0.0, 0.0], rtol=1e-10, atol=1e-12)
        nu = sol.y[:2, -1]
        mean = sol.y[2:, -1] / 0.1
        got = slam.command_velocity(u_ref, w_ref, 0.1)
        assert np.allclose(got, mean, atol=2e-3), (got, mean)
        assert np.allclose(slam._nu, nu, atol=2e-3)
        us.append(slam._nu[0])
    assert us[8] > 0.3 and 0.0 < us[-1] < 0.1  # it coasts to a stop, not at once


def test_in_the_loop_with_a_person_the_filter_stays_consistent():
    """door-person: the chair brakes hard for the person in the doorway. From the bare
    commands the prediction missed the ~10 cm it coasts on and the average NEES was
    13–16; through the dynamic model it is near the 3 of a consistent 3-dof filter."""
    from wheelchair_twin.pipeline.evaluation.run import run_scenario
    from wheelchair_twin.twin.scenario import load

    for seed in (0, 1):
        m = run_scenario(load("door-person"), seed=seed).metrics
        assert m.crossed and m.nees_mean < 5.0, (seed, m.nees_mean)


def test_map_views_follow_the_feature_kinds():
    """lines, corners, corner_covs and segments read the state slots of their kind."""
    from wheelchair_twin.pipeline.slam.ekf import CORNER, LINE

    slam = Slam()
    sc = cast(room(), np.array([2.0, 1.0, np.pi / 2]), mount=MOUNT)
    f = extract(sc)
    slam.start(f, detect(sc, f))
    kinds = slam.kinds
    assert kinds.size == (slam.n - 5) // 2 and set(kinds.tolist()) == {LINE, CORNER}
    slots = 5 + 2 * np.arange(kinds.size)
    assert np.array_equal(slam.lines, slam.x[np.stack((slots, slots + 1), 1)[kinds == LINE]])
    assert np.array_equal(slam.corners, slam.x[np.stack((slots, slots + 1), 1)[kinds == CORNER]])
    covs = slam.corner_covs
    assert len(covs) == len(slam.corners) == int(np.sum(kinds == CORNER))
    for k, c in zip(slots[kinds == CORNER], covs, strict=True):
        assert np.array_equal(c, slam.P[k:k + 2, k:k + 2])
    assert len(slam.segments) == len(slam.lines)
