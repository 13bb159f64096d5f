"""The ideal model of ``twin.dynamics`` as a stepping simulator, for controller tests.

State s = (x, y, ψ, u, ω) of the control point h (paper §II-E 1). Commands are held for
one control period (zero-order hold) and the period is integrated with classical RK4 in
``substeps`` steps: the fastest mode is ω's, time constant θ2/θ6 ≈ 0.03 s, so a 5 ms step
(λh ≈ 0.17) is well inside RK4's stability region and accurate to ~1e-7 per period.
"""

from __future__ import annotations

import numpy as np

from wheelchair_twin.twin.dynamics import kinematics, velocity_derivatives


class IdealChair:
    """Integrates the 5-state model with commands held over each ``step``."""

    def __init__(self, theta: np.ndarray, a: float = 0.7, state=None, substep: float = 0.005):
        self.theta = np.asarray(theta, float)
        self.a = float(a)
        self.state = np.zeros(5) if state is None else np.asarray(state, float).copy()
        self.substep = substep
        self.last_accel = np.zeros(2)  # (u̇, ω̇) at the end of the last step

    def _f(self, s: np.ndarray, ur: float, wr: float) -> np.ndarray:
        du, dw = velocity_derivatives(self.theta, s[3], s[4], ur, wr)
        dx = kinematics(s[:3], s[3], s[4], self.a)
        return np.array([dx[0], dx[1], dx[2], du, dw])

    def step(self, u_ref: float, w_ref: float, dt: float) -> np.ndarray:
        n = max(1, int(np.ceil(dt / self.substep - 1e-9)))
        h = dt / n
        s = self.state
        peak = 0.0
        for _ in range(n):
            k1 = self._f(s, u_ref, w_ref)
            k2 = self._f(s + 0.5 * h * k1, u_ref, w_ref)
            k3 = self._f(s + 0.5 * h * k2, u_ref, w_ref)
            k4 = self._f(s + h * k3, u_ref, w_ref)
            peak = max(peak, abs(k1[3]))
            s = s + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        self.state = s
        self.last_accel = self._f(s, u_ref, w_ref)[3:]
        self.peak_du = max(peak, abs(self.last_accel[0]))
        return s

    @property
    def pose(self) -> np.ndarray:
        return self.state[:3].copy()


def figure_eight(t: float, period: float = 50.0, ax: float = 2.0, ay: float = 1.0):
    """x = ax sin(2πt/T), y = ay sin(4πt/T) and its first two derivatives."""
    w = 2 * np.pi / period
    h = np.array([ax * np.sin(w * t), ay * np.sin(2 * w * t)])
    dh = np.array([ax * w * np.cos(w * t), 2 * ay * w * np.cos(2 * w * t)])
    ddh = np.array([-ax * w * w * np.sin(w * t), -4 * ay * w * w * np.sin(2 * w * t)])
    return h, dh, ddh
