"""Switching adaptive controller (pipeline/control.py) on the ideal model."""

from __future__ import annotations

import numpy as np
import pytest
from ideal_model import IdealChair, figure_eight

from wheelchair_twin.pipeline.control import (
    AdaptiveController,
    Gains,
    M_matrix,
    N_vector,
    Reference,
    Ta_matrix,
)
from wheelchair_twin.twin.dynamics import THETA_125KG, velocity_derivatives

DT = 0.1


def _track(ctrl, chair, ref_fn, steps, t0=0.0):
    """Run the loop; error measured at each command time (before the step)."""
    err, peaks, V = [], [], []
    for k in range(steps):
        t = t0 + k * DT
        r = ref_fn(t)
        s = chair.state
        ur, wr = ctrl.command(t, s[:3], s[3], s[4], r, DT)
        assert abs(ur) <= ctrl.gains.u_max + 1e-12 and abs(wr) <= ctrl.gains.w_max + 1e-12
        err.append(np.hypot(*(r.h_d - s[:2])))
        V.append(ctrl.last_V)
        chair.step(ur, wr, DT)
        peaks.append(chair.peak_du)
    return np.array(err), np.array(peaks), np.array(V)


def test_P_solves_the_lyapunov_equation():
    g = Gains()
    P, A = g.P(), g.A_K()
    np.testing.assert_allclose(A.T @ P + P @ A, -g.Q, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(P) > 0)


def test_closed_loop_error_equation_E5():
    """ḧ of the model under the law equals v + M⁻¹ D̂⁻¹ T θ̃ (module doc, E5)."""
    rng = np.random.default_rng(3)
    a = 0.7
    for _ in range(20):
        psi, u, w = rng.uniform(-3, 3), rng.uniform(-1, 1), rng.uniform(-1, 1)
        th_hat = THETA_125KG * rng.uniform(0.5, 1.5, 6)
        v = rng.normal(size=2)
        M, N = M_matrix(psi, a), N_vector(psi, u, w, a)
        v_ref = th_hat[:2] * (M @ (v - N)) + Ta_matrix(u, w) @ th_hat
        nu_dot = np.array(velocity_derivatives(THETA_125KG, u, w, *v_ref))
        hdd = np.linalg.inv(M) @ nu_dot + N
        T = Ta_matrix(u, w)
        T[0, 0], T[1, 1] = nu_dot
        pred = v + np.linalg.inv(M) @ ((T @ (th_hat - THETA_125KG)) / th_hat[:2])
        np.testing.assert_allclose(hdd, pred, atol=1e-9)


def _fig8_run(adapt: bool, period=50.0, laps=2):
    g = Gains(theta0=THETA_125KG / 1.5)
    c = AdaptiveController(g)
    c.adapt = adapt
    h0, dh0, _ = figure_eight(0.0, period)
    chair = IdealChair(THETA_125KG, state=[*h0, np.arctan2(dh0[1], dh0[0]), 0, 0])
    n = int(round(period / DT))
    thetas = []

    def ref(t):
        return Reference(*figure_eight(t, period))

    err = []
    for lap in range(laps):
        e, _, _ = _track(c, chair, ref, n, t0=lap * period)
        err.append(e)
        thetas.append(c.theta_hat)
    return err, np.array(thetas), c


def test_adaptive_beats_fixed_on_figure_eight():
    err_a, th_a, ctrl = _fig8_run(True)
    err_f, th_f, _ = _fig8_run(False)
    rms_a = np.sqrt(np.mean(err_a[1] ** 2))
    rms_f = np.sqrt(np.mean(err_f[1] ** 2))
    assert rms_a <= 0.7 * rms_f, (rms_a, rms_f)
    # θ̂ bounded, projection respected, fixed stays fixed
    assert np.all(np.isfinite(th_a)) and np.all(np.abs(th_a) < 50 * np.abs(THETA_125KG).max())
    assert np.all(th_a[:, :2] >= ctrl.gains.l[:2])
    np.testing.assert_array_equal(th_f[-1], THETA_125KG / 1.5)


def test_accel_from_the_command_tracks_better_than_from_differences():
    """The default ``accel_source="command"`` (module doc, "ν̇ in discrete time"): with
    the default gains it tracks the figure-eight's second lap more closely than ν̇ from
    the low-passed differences of the measured speeds."""

    def lap2_rms(source: str) -> float:
        g = Gains(theta0=THETA_125KG / 1.5, accel_source=source)
        c = AdaptiveController(g)
        h0, dh0, _ = figure_eight(0.0, 50.0)
        chair = IdealChair(THETA_125KG, state=[*h0, np.arctan2(dh0[1], dh0[0]), 0, 0])
        e, _, _ = _track(c, chair, lambda t: Reference(*figure_eight(t, 50.0)), 1000)
        return float(np.sqrt(np.mean(e[500:] ** 2)))

    assert Gains().accel_source == "command"
    command, difference = lap2_rms("command"), lap2_rms("difference")
    assert command < 0.8 * difference, (command, difference)


def _two_trajectories(g: Gains, steps=600):
    c = AdaptiveController(g)
    chair = IdealChair(THETA_125KG, state=[0, 0, 0, 0, 0])
    peaks, finals = [], []
    t0 = 0.0
    # Starting errors of 0.15 m: with the default K2 = 9 a 0.4 m error asks for more than
    # du_max, the command is clipped, adaptation pauses (Gains doc) and both schemes show
    # the same clipped peak; below the clip the peak is where the adaptation gain shows.
    for p0, vel in ((np.array([0.0, 0.15]), np.array([0.3, 0.0])),
                    (None, np.array([0.0, 0.3]))):
        c.new_trajectory()
        assert c.mode == 1
        start = chair.state[:2] + np.array([0.15, 0.0]) if p0 is None else p0

        def ref(t, start=start, vel=vel, t0=t0):
            return Reference(start + vel * (t - t0), vel.copy(), np.zeros(2))

        e, pk, _ = _track(c, chair, ref, steps, t0=t0)
        peaks.append(pk[:100].max())
        finals.append(np.sqrt(np.mean(e[-50:] ** 2)))
        t0 += steps * DT
    return np.array(peaks), np.array(finals), c


def test_switching_lowers_start_acceleration_without_losing_accuracy():
    g_sw = Gains(theta0=THETA_125KG / 1.5)
    g_hi = Gains(theta0=THETA_125KG / 1.5)
    g_hi.KA1_inv = g_hi.KA2_inv.copy()
    g_hi.switching = False
    p_sw, f_sw, c = _two_trajectories(g_sw)
    p_hi, f_hi, _ = _two_trajectories(g_hi)
    assert np.all(p_sw < p_hi), (p_sw, p_hi)
    # "equal": inside the dead zone Con = 3 (V_eT ≤ C_V3, i.e. ‖e‖ ≤ √(C_V3/λmin P))
    # adaptation is off by design, so errors below that bound are equal for the scheme.
    e_dz = np.sqrt(g_sw.C_V3 / np.linalg.eigvalsh(c.P)[0])
    assert np.all(f_sw <= np.maximum(f_hi, e_dz)), (f_sw, f_hi, e_dz)


def _lyapunov_increase(dt: float) -> tuple[float, float]:
    g = Gains(theta0=THETA_125KG.copy(), switching=False)
    c = AdaptiveController(g)
    c.mode = 3
    period = 50.0
    h0, dh0, _ = figure_eight(0.0, period)
    chair = IdealChair(THETA_125KG, state=[h0[0] - 0.3, h0[1] + 0.2, 0.5, 0, 0])
    V = []
    for k in range(int(round(30.0 / dt))):
        t = k * dt
        s = chair.state
        ur, wr = c.command(t, s[:3], s[3], s[4], Reference(*figure_eight(t, period)), dt)
        V.append(c.last_V)
        chair.step(ur, wr, dt)
    assert c.mode == 3
    np.testing.assert_array_equal(c.theta_hat, THETA_125KG)
    V = np.array(V)
    return float(np.max(np.diff(V))), float(V[0])


def test_lyapunov_V_eT_does_not_grow_with_con3_and_exact_theta():
    """V̇_eT = −e_Tᵀ Q e_T in continuous time (E7 with θ̃ = 0).

    Sampled at 0.1 s with held commands, V_eT may rise by a discretisation residue only:
    we require any rise to be < 1 % of V_eT(0) and to shrink at least 3× when the period
    is quartered (a zero-order hold error is O(Δt) or better)."""
    inc_01, V0 = _lyapunov_increase(0.1)
    inc_0025, _ = _lyapunov_increase(0.025)
    assert inc_01 <= 0.01 * V0, (inc_01, V0)
    assert inc_0025 <= max(inc_01 / 3.0, 1e-12), (inc_01, inc_0025)


def test_projection_keeps_theta1_theta2_above_floor():
    # soft K so that these random references do not clip the command (which would pause
    # the adaptation), and ν̇ from differences of the random speeds, which drive θ̂ hard
    # enough to reach the floor: the projection must hold whatever drives it
    g = Gains(theta0=THETA_125KG.copy(), K1=np.diag([2.0, 2.0]), K2=np.eye(2),
              accel_source="difference")
    g.KA1_inv = g.KA2_inv = np.diag([50.0, 5.0, 0, 0, 0, 0])
    g.switching = False
    c = AdaptiveController(g)
    c.mode = 2
    rng = np.random.default_rng(0)
    hit = 0
    for k in range(300):
        pose = np.array([0.0, 0.0, rng.uniform(-np.pi, np.pi)])
        u, w = rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5)
        ref = Reference(rng.normal(0, 0.05, 2), rng.normal(0, 0.2, 2), rng.normal(0, 0.2, 2))
        c.command(k * DT, pose, u, w, ref, DT)
        th = c.theta_hat
        assert th[0] >= g.l[0] and th[1] >= g.l[1]
        hit += int(np.isclose(th[0], g.l[0] + g.zeta[0]) or np.isclose(th[1], g.l[1] + g.zeta[1]))
    assert hit > 0, "the projection was never exercised"


def test_switching_logic_transitions():
    g = Gains(theta0=THETA_125KG.copy())
    c = AdaptiveController(g)
    pose = np.array([0.0, 0.0, 0.0])
    far = Reference(np.array([1.0, 0.0]), np.zeros(2), np.zeros(2))
    near = Reference(np.array([0.01, 0.0]), np.zeros(2), np.zeros(2))
    exact = Reference(np.zeros(2), np.zeros(2), np.zeros(2))
    c.command(0, pose, 0, 0, far, DT)
    assert c.mode == 1  # ‖e_T‖ > S_A
    c.command(0, pose, 0, 0, exact, DT)
    assert c.mode == 3  # 1 → 2 (e_T ∈ S_A) and V_eT ≤ C_V3 → 3 in the same step
    c.command(0, pose, 0, 0, far, DT)
    assert c.mode == 2  # V_eT > C_V3 → back to 2, never to 1
    c.command(0, pose, 0, 0, near, DT)
    assert c.mode in (2, 3)
    c.new_trajectory()
    assert c.mode == 1


@pytest.mark.slow
def test_adaptive_bounded_over_six_laps():
    err, th, _ = _fig8_run(True, period=40.0, laps=6)
    assert np.all(np.isfinite(th))
    assert np.sqrt(np.mean(err[-1] ** 2)) < 0.05
