"""What the derivation of pipeline/control.py proves (module doc, "What is proved"),
checked along simulated closed-loop runs of the θ model (tests/support/ideal_model.py)."""

from __future__ import annotations

import numpy as np
from ideal_model import IdealChair, figure_eight

from wheelchair_twin.pipeline.control import AdaptiveController, Gains, Reference
from wheelchair_twin.twin.dynamics import THETA_125KG

PERIOD = 50.0


def _full_V(ctrl: AdaptiveController, theta: np.ndarray, K_A: np.ndarray) -> float:
    """V = e_Tᵀ P e_T + θ̃ᵀ K_A θ̃ of the latest command (E7)."""
    tt = ctrl.theta_hat - theta
    return ctrl.last_V + float(tt @ K_A @ tt)


def _run(mode: int, dt: float, seconds: float = 20.0, offset=(0.05, -0.04)):
    """The figure-eight from a small offset (no clip is ever active), θ̂0 = θ/1.3, Con held
    at ``mode``; ν̇ of the regressor from the speeds differenced over ``dt`` (the
    derivation's T uses the actual ν̇). Returns V (E7) at each command and the saturation
    flags."""
    g = Gains(theta0=THETA_125KG / 1.3, switching=False, accel_source="difference",
              accel_tau=1e-9, du_max=10.0, dw_max=20.0)
    c = AdaptiveController(g)
    c.mode = mode
    K_A = np.linalg.inv(g.KA1_inv if mode == 1 else g.KA2_inv)
    h0, dh0, _ = figure_eight(0.0, PERIOD)
    chair = IdealChair(THETA_125KG, state=[h0[0] + offset[0], h0[1] + offset[1],
                                           np.arctan2(dh0[1], dh0[0]),
                                           float(np.hypot(*dh0)), 0.0],
                       substep=min(0.005, dt))
    V, sat = [], []
    for k in range(int(round(seconds / dt))):
        t = k * dt
        s = chair.state
        ur, wr = c.command(t, s[:3], s[3], s[4], Reference(*figure_eight(t, PERIOD)), dt)
        V.append(_full_V(c, THETA_125KG, K_A))
        sat.append(c.saturated)
        chair.step(ur, wr, dt)
    return np.array(V), np.array(sat)


def test_full_lyapunov_function_does_not_grow_with_adaptation_on():
    """Con = 2 held, θ̃ ≠ 0, no clip: V = e_Tᵀ P e_T + θ̃ᵀ K_A2 θ̃ is non-increasing in
    continuous time (E7, E8). Sampled, held commands add a residue that must be small and
    shrink with the period; over the run V falls."""
    rises = {}
    for dt in (0.02, 0.005):
        V, sat = _run(2, dt)
        assert not sat[1:].any()
        rises[dt] = float(np.max(np.diff(V[1:])))
        assert V[-1] < 0.9 * V[1], (V[1], V[-1])
    assert rises[0.005] <= 1e-3 * V[1], rises
    assert rises[0.005] < rises[0.02] / 2 or rises[0.005] <= 0.0, rises


def test_frozen_theta_lets_the_lyapunov_function_grow():
    """Con = 3 with θ̃ ≠ 0: V̇ = −e_Tᵀ Q e_T − 2 e_Tᵀ P Y θ̃ has no fixed sign, and along
    the same run V rises, by far more than the sampling residue of Con = 2 — the
    docstring's former claim "V is non-increasing in each mode" is false for Con = 3."""
    V3, _ = _run(3, 0.005)
    V2, _ = _run(2, 0.005)
    rise3 = float(np.max(V3[1:]) - V3[1])
    rise2 = float(np.max(np.diff(V2[1:])))
    assert rise3 > 0.05 * V3[1], (rise3, V3[1])
    assert rise3 > 100 * max(rise2, 1e-12), (rise3, rise2)


def test_V_jumps_when_K_A_switches():
    """V's θ̃ term changes with K_A: at Con 1 → 2 it drops (K_A2 < K_A1, since
    K_A1⁻¹ < K_A2⁻¹), at a new trajectory (2 → 1) it jumps up by the same amount."""
    g = Gains(theta0=THETA_125KG / 1.3)
    tt = g.theta0 - THETA_125KG
    KA1, KA2 = np.linalg.inv(g.KA1_inv), np.linalg.inv(g.KA2_inv)
    jump = float(tt @ (KA2 - KA1) @ tt)
    assert jump < 0.0
    assert -jump > 0.5 * float(tt @ KA1 @ tt)


def _large_error_start(g: Gains, steps: int = 80):
    """The chair at rest 0.3 m behind and 0.2 m beside the start of a straight reference
    at 0.4 m/s: the large initial error the paper's switching is for (§II-E 5)."""
    c = AdaptiveController(g)
    chair = IdealChair(THETA_125KG, state=[-0.3, 0.2, 0.0, 0.0, 0.0])
    vel = np.array([0.4, 0.0])
    modes, thetas, sat, peak = [], [], [], []
    for k in range(steps):
        t = 0.1 * k
        s = chair.state
        ref = Reference(vel * t, vel.copy(), np.zeros(2))
        ur, wr = c.command(t, s[:3], s[3], s[4], ref, 0.1)
        modes.append(c.mode)
        thetas.append(c.theta_hat)
        sat.append(c.saturated)
        chair.step(ur, wr, 0.1)
        peak.append(chair.peak_du)
    return np.array(modes), np.array(thetas), np.array(sat), np.array(peak)


def test_con1_acts_on_a_start_with_a_large_error():
    """Con = 1 lasts while ‖e_T‖ > S_A and adapts θ̂ slowly meanwhile (unclipped
    periods); the same start adapting at the Con = 2 gain from the first period pushes
    the chair harder. In the presets Con = 1 never lasts (a replan starts from the
    previous desired state, so e_T is small); here it does."""
    g = Gains(theta0=THETA_125KG / 1.3, du_max=10.0, dw_max=20.0, u_max=2.0, w_max=3.0)
    modes, thetas, sat, peak = _large_error_start(g)
    ones = np.flatnonzero(modes == 1)
    assert ones.size >= 8 and ones[0] == 0  # Con = 1 for the first 0.8 s or more
    adapting = [k for k in ones[1:] if not sat[k]]
    assert len(adapting) >= 5
    assert np.abs(thetas[ones[-1]] - thetas[0]).max() > 1e-4  # θ̂ moved in Con = 1
    assert set(modes[ones[-1] + 1:].tolist()) <= {2, 3}  # 1 → 2, never back to 1
    hi = Gains(theta0=THETA_125KG / 1.3, du_max=10.0, dw_max=20.0, u_max=2.0, w_max=3.0)
    hi.KA1_inv = hi.KA2_inv.copy()
    _, thetas_hi, _, peak_hi = _large_error_start(hi)
    k = ones[-1]
    moved = np.abs(thetas[k] - thetas[0]).sum()
    moved_hi = np.abs(thetas_hi[k] - thetas_hi[0]).sum()
    assert moved < 0.5 * moved_hi, (moved, moved_hi)
    assert peak[: k + 1].max() <= peak_hi[: k + 1].max() + 1e-9
