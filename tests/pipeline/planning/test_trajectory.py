"""C² spline and comfort-limited time law (pipeline/planning/trajectory.py)."""

from __future__ import annotations

import numpy as np

from wheelchair_twin.pipeline.planning.trajectory import Limits, build_trajectory

DT = 0.005


def _paths(seed=1, count=5):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        k = rng.integers(4, 9)
        steps = np.column_stack((np.full(k, 0.4), rng.normal(0, 0.15, k)))
        yield np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)])


def _kinematics(traj):
    t, h, dh, ddh = traj.sample(DT)
    v = np.hypot(*dh.T)
    tan = dh / np.maximum(v, 1e-12)[:, None]
    at = np.sum(ddh * tan, axis=1)
    alat = np.abs(ddh[:, 0] * tan[:, 1] - ddh[:, 1] * tan[:, 0])
    return t, h, dh, ddh, v, at, alat


def test_spline_is_C2_at_knots():
    for pts in _paths():
        tr = build_trajectory(pts, heading=0.0)
        knots = tr.spline.x[1:-1]
        eps = 1e-7
        for d in (0, 1, 2):
            left, right = tr.spline(knots - eps, d), tr.spline(knots + eps, d)
            scale = 1.0 + np.abs(tr.spline(knots, d)).max()
            assert np.abs(left - right).max() < 1e-4 * scale
        # the third derivative does jump (it is a cubic): the check above is not vacuous
        assert np.abs(tr.spline(knots - eps, 3) - tr.spline(knots + eps, 3)).max() > 1e-3


def test_limits_respected_and_ends_at_rest():
    lim = Limits()
    for pts in _paths(seed=2):
        tr = build_trajectory(pts, lim, heading=0.0, slow_points=pts[-2:-1])
        t, h, dh, ddh, v, at, alat = _kinematics(tr)
        assert v.max() <= lim.v_max + 1e-6
        assert np.abs(at).max() <= lim.a_max + 1e-6
        assert alat.max() <= lim.a_lat + 1e-6
        jerk = np.diff(at) / DT
        assert np.abs(jerk).max() <= lim.j_max
        np.testing.assert_allclose(h[-1], pts[-1], atol=1e-6)
        assert v[-1] < 1e-6 and v[0] < 1e-6
        near = np.hypot(*(h - pts[-2]).T) <= lim.slow_radius
        assert v[near].max() <= lim.v_slow + 1e-6


def test_derivatives_are_consistent():
    tr = build_trajectory(next(_paths(seed=3)), heading=0.0)
    t, h, dh, ddh = tr.sample(DT)
    np.testing.assert_allclose(np.diff(h, axis=0) / DT, 0.5 * (dh[1:] + dh[:-1]), atol=1e-3)
    np.testing.assert_allclose(np.diff(dh, axis=0) / DT, 0.5 * (ddh[1:] + ddh[:-1]), atol=2e-2)


def test_replanning_is_continuous_in_position_and_velocity():
    lim = Limits()
    pts = next(_paths(seed=4))
    tr = build_trajectory(pts, lim, heading=0.0)
    for tc in (1.0, 2.5, 4.0):
        st = tr.state(tc)
        shifted = pts[2:] + np.array([0.0, 0.15])  # the new nodes moved (a person, say)
        tr2 = build_trajectory(np.vstack([st.h, shifted]), lim, t0=tc, start=st)
        s2 = tr2.state(tc)
        np.testing.assert_allclose(s2.h, st.h, atol=1e-9)
        np.testing.assert_allclose(s2.dh, st.dh, atol=1e-9)
        # the whole acceleration is matched, the normal part v²κ too: the spline of a
        # moving replan starts on the old curvature (a cubic's did not, and the normal
        # acceleration jumped to what the new first curve asked for)
        np.testing.assert_allclose(s2.ddh, st.ddh, atol=1e-6)
        # just after the switch the desired state moves on smoothly
        s3 = tr2.state(tc + 0.01)
        assert np.hypot(*(s3.h - st.h)) <= 0.01 * lim.v_max + 1e-6
        _, h2, _, _, v2, at2, _ = _kinematics(tr2)
        assert v2.max() <= lim.v_max + 1e-6 and np.abs(at2).max() <= lim.a_max + 1e-6
        np.testing.assert_allclose(h2[-1], shifted[-1], atol=1e-6)


def test_positions_are_the_states_positions_exactly():
    """``Trajectory.positions`` (all times at once) is ``state(t).h`` of each time, to the
    bit, before the start, along the way and after the end."""
    from wheelchair_twin.pipeline.planning.trajectory import DesiredState

    rng = np.random.default_rng(1)
    for k in range(10):
        pts = np.cumsum(rng.normal(0.5, 0.4, (5, 2)), axis=0)
        start = None if k % 2 else DesiredState(0.0, pts[0], np.array([0.3, 0.1]),
                                                 np.array([0.05, 0.0]))
        tr = build_trajectory(pts, t0=2.0 + k, start=start, heading=0.3)
        ts = np.concatenate([[tr.t0 - 1.0], np.arange(tr.t0, tr.t0 + tr.duration + 1.0, 0.07)])
        expected = np.array([tr.state(t).h for t in ts])
        np.testing.assert_array_equal(tr.positions(ts), expected)


def test_a_fast_replan_skips_a_node_it_cannot_turn_to():
    """A replan at 0.7 m/s whose first node lies 0.35 m ahead and 0.1–0.2 m to the side
    (the frontier planner's nodes are Δd = 0.2 m apart; seed 20034 of the people sweep
    replanned so): the nodes the chair would reach within ``lead`` s are skipped, so the
    lateral acceleration stays within ``a_lat``. Keeping the node, the start faster than
    the curvature's cap drove 1.4–2.4 m/s² sideways (measured before the rule)."""
    from wheelchair_twin.pipeline.planning.trajectory import DesiredState

    lim = Limits()
    assert lim.lead * 0.7 > 0.4  # the node at 0.35–0.40 m is within the lead
    for off in (0.1, 0.15, 0.2):
        start = DesiredState(0.0, np.zeros(2), np.array([0.7, 0.0]), np.zeros(2))
        pts = np.array([[0, 0], [0.35, -off], [0.9, -off - 0.05], [1.6, -off - 0.05],
                        [2.4, -off - 0.05]])
        tr = build_trajectory(pts, lim, start=start)
        *_, alat = _kinematics(tr)
        assert alat.max() <= lim.a_lat
        np.testing.assert_allclose(tr.state(tr.t0 + tr.duration).h, pts[-1], atol=1e-6)


def _curvature_jerk(traj):
    """v³·|dκ/dσ| = v²·|dκ/dt| along ``traj``, κ from the sampled ḣ_d and ḧ_d (where h
    moves at 2 cm/s or more: κ is undefined at rest)."""
    _, _, dh, ddh, v, _, _ = _kinematics(traj)
    kappa = (dh[:, 0] * ddh[:, 1] - dh[:, 1] * ddh[:, 0]) / np.maximum(v, 1e-9) ** 3
    term = v**2 * np.abs(np.gradient(kappa, DT))
    return term[v > 0.02]


def test_the_jerk_of_changing_curvature_is_capped():
    """Where the spline goes from straight into a curve, the normal acceleration v²κ
    grows at v³·dκ/dσ; the cap ∛(j_lat/|dκ/dσ|) keeps that within ``j_lat`` (module
    doc). Random node paths of seeds 100–129 (the check's bound was looked at on seeds
    1–29); without the cap the same paths reach well over it (2.5 m/s³ on seeds 1–29),
    so the assertion is not vacuous."""
    lim, free = Limits(), Limits(j_lat=1e9)
    worst = worst_free = 0.0
    for seed in range(100, 130):
        for pts in _paths(seed=seed):
            worst = max(worst, _curvature_jerk(build_trajectory(
                pts, lim, heading=0.0, slow_points=pts[-2:-1])).max())
            worst_free = max(worst_free, _curvature_jerk(build_trajectory(
                pts, free, heading=0.0, slow_points=pts[-2:-1])).max())
    assert worst <= lim.j_lat
    assert worst_free > 1.3 * lim.j_lat
