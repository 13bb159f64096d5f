"""The wheelchair's dynamic model in θ1…θ6 (paper §II-E 1; De La Cruz & Carelli 2008).

State (x, y, ψ, u, ω) of the control point h at distance ``a`` ahead of the axle centre:

    ẋ = u cos ψ − a ω sin ψ
    ẏ = u sin ψ + a ω cos ψ
    ψ̇ = ω
    u̇ = θ3/θ1 ω² − θ4/θ1 u + u_ref/θ1
    ω̇ = −θ5/θ2 u ω − θ6/θ2 ω + ω_ref/θ2

It is linear in θ (the regression form used by identification and adaptation):

    u_ref = θ1 u̇ − θ3 ω² + θ4 u
    ω_ref = θ2 ω̇ + θ5 u ω + θ6 ω

Only numpy and scipy here; this module is shared by the twin, identification and the
controller.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

#: Martins et al. (2008), robotic wheelchair identified with a 55 kg occupant.
THETA_55KG = np.array([0.3759, 0.0188, 0.0128, 1.0027, -0.0015, 0.9808])
#: Martins et al. (2008), the same chair with a 125 kg occupant.
THETA_125KG = np.array([0.4263, 0.0289, 0.0058, 0.9883, 0.0134, 0.9931])


def velocity_derivatives(
    theta: np.ndarray, u: float, w: float, u_ref: float, w_ref: float
) -> tuple[float, float]:
    """(u̇, ω̇) of the dynamic model (paper §II-E 1, last two rows)."""
    t1, t2, t3, t4, t5, t6 = theta
    du = (t3 * w * w - t4 * u + u_ref) / t1
    dw = (-t5 * u * w - t6 * w + w_ref) / t2
    return du, dw


def regressor(u: np.ndarray, w: np.ndarray, du: np.ndarray, dw: np.ndarray) -> np.ndarray:
    """Stacked regressor Φ with ``[u_ref; ω_ref] = Φ θ`` (2N × 6)."""
    u, w, du, dw = (np.asarray(x, float) for x in (u, w, du, dw))
    n = u.size
    phi = np.zeros((2 * n, 6))
    phi[:n, 0] = du
    phi[:n, 2] = -(w**2)
    phi[:n, 3] = u
    phi[n:, 1] = dw
    phi[n:, 4] = u * w
    phi[n:, 5] = w
    return phi


def simulate_velocities(
    theta: np.ndarray,
    t: np.ndarray,
    u_ref: np.ndarray,
    w_ref: np.ndarray,
    u0: float = 0.0,
    w0: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Simulate (u, ω) at the times ``t`` with the commands held between samples.

    Command ``k`` is applied on ``[t[k], t[k+1])`` (zero-order hold, as the chair applies
    them). Integrated with an adaptive Runge–Kutta (scipy ``solve_ivp``, RK45) per
    interval, which resolves the ~20 ms angular time constant exactly enough.
    """
    t = np.asarray(t, float)
    u = np.empty_like(t)
    w = np.empty_like(t)
    u[0], w[0] = u0, w0
    y = np.array([u0, w0])
    for k in range(t.size - 1):
        ur, wr = float(u_ref[k]), float(w_ref[k])

        def f(_t, s, ur=ur, wr=wr):
            return velocity_derivatives(theta, s[0], s[1], ur, wr)

        sol = solve_ivp(f, (t[k], t[k + 1]), y, method="RK45", rtol=1e-8, atol=1e-10)
        y = sol.y[:, -1]
        u[k + 1], w[k + 1] = y
    return u, w


def kinematics(pose: np.ndarray, u: float, w: float, a: float) -> np.ndarray:
    """(ẋ, ẏ, ψ̇) of the point h at distance ``a`` ahead of the axle (paper eq. 1)."""
    psi = pose[2]
    c, s = np.cos(psi), np.sin(psi)
    return np.array([u * c - a * w * s, u * s + a * w * c, w])
