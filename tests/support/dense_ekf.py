"""EKF SLAM written the textbook way, with dense matrices: the oracle of the SLAM tests.

The same filter as :mod:`wheelchair_twin.pipeline.slam.ekf` (paper §II-D, eq. 2–5), in the
readable form of PythonRobotics' ``ekf_slam.py`` rather than the sparse, in-place,
upper-triangle kernels: every step builds the full Jacobians and multiplies full matrices.

State (eq. 3): ``x = [x_v, y_v, ψ | x_door, y_door | f_1, f_2, …]``, lines ``(r, α)`` and
corners ``(x, y)`` two entries each, in the order they were added.

* predict (eq. 2, heading at mid-step):
  ``x_v ← f(x_v, u, ω)``, ``P ← F P Fᵀ + G Q Gᵀ + Q_floor`` with ``F = ∂f/∂x``,
  ``G = ∂f/∂(u, ω)``, ``Q = diag(σ_u², σ_ω²)``;
* update, one measurement at a time: ``ν = z − h(x)`` (bearing wrapped),
  ``S = H P Hᵀ + R``, ``K = P Hᵀ S⁻¹``, ``x ← x + K ν``, and the Joseph form
  ``P ← (I − K H) P (I − K H)ᵀ + K R Kᵀ``;
* measurement models: a line (eq. 5) ``ρ̂ = r − x cos α − y sin α``, ``α̂ = α − ψ`` (seen
  from its other side when ``ρ̂ < 0``: ``(−ρ̂, α̂ + π)``); a corner or the doorway (eq. 4,
  with ``atan2``) range ``√(Δx² + Δy²)`` and bearing ``atan2(Δy, Δx) − ψ``;
* a new feature ``f = g(x_v, z)`` appends ``f`` to x and
  ``[[P, P G_xᵀ], [G_x P, G_x P G_xᵀ + G_z R G_zᵀ]]`` to P (``G_x = [G_v 0]``);
* a scan: the doorway first, then every measurement associated with its nearest map
  feature of the same kind (Mahalanobis d², all at the same state), then in turn updated
  (relinearised, gated again), added (d² beyond the new-feature gate) or dropped.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import chi2

LINE, CORNER = 0, 1
POSE, DOOR = slice(0, 3), 3  # the pose entries; the doorway's slot


def wrap(a: float) -> float:
    """Angle wrapped to (−π, π]."""
    return float(np.pi - (np.pi - a) % (2.0 * np.pi))


# ------------------------------------------------------------------ motion (eq. 2)


def motion_model(xv: np.ndarray, u: float, w: float, dt: float) -> np.ndarray:
    """The pose after ``dt`` at (u, ω), heading taken at mid-step."""
    psi_m = xv[2] + 0.5 * w * dt
    return np.array([xv[0] + u * dt * np.cos(psi_m), xv[1] + u * dt * np.sin(psi_m),
                     wrap(xv[2] + w * dt)])


def jacob_motion(xv: np.ndarray, u: float, w: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``F = ∂f/∂x_v`` (3×3) and ``G = ∂f/∂(u, ω)`` (3×2) of :func:`motion_model`."""
    psi_m = xv[2] + 0.5 * w * dt
    c, s = np.cos(psi_m), np.sin(psi_m)
    F = np.array([[1.0, 0.0, -u * dt * s], [0.0, 1.0, u * dt * c], [0.0, 0.0, 1.0]])
    G = np.array([[dt * c, -0.5 * u * dt * dt * s], [dt * s, 0.5 * u * dt * dt * c],
                  [0.0, dt]])
    return F, G


# ------------------------------------------------------------------ measurements (eq. 4, 5)


def h_line(x: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 5 for the line in slot k: the predicted (ρ, α) and its Jacobian H (2×n)."""
    r, a = x[k], x[k + 1]
    c, s = np.cos(a), np.sin(a)
    rho = r - x[0] * c - x[1] * s
    al = a - x[2]
    H = np.zeros((2, x.size))
    H[0, [0, 1, k, k + 1]] = [-c, -s, 1.0, x[0] * s - x[1] * c]
    H[1, [2, k + 1]] = [-1.0, 1.0]
    if rho < 0:  # the chair sees the line from its other side
        rho, al = -rho, al + np.pi
        H[0] = -H[0]
    return np.array([rho, wrap(al)]), H


def h_point(x: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 4 for the corner (or doorway) in slot k: predicted (R, β) and H (2×n)."""
    dx, dy = x[k] - x[0], x[k + 1] - x[1]
    q = dx * dx + dy * dy
    R = np.sqrt(q)
    H = np.zeros((2, x.size))
    H[0, [0, 1, k, k + 1]] = [-dx / R, -dy / R, dx / R, dy / R]
    H[1, [0, 1, 2, k, k + 1]] = [dy / q, -dx / q, -1.0, -dy / q, dx / q]
    return np.array([R, wrap(np.arctan2(dy, dx) - x[2])]), H


def h(kind: int, x: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    return h_line(x, k) if kind == LINE else h_point(x, k)


def polar(p: np.ndarray, C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A Cartesian point (chair frame) with covariance C as range and bearing, with the
    covariance ``J C Jᵀ`` (J the Jacobian of the conversion)."""
    q = p @ p
    r = np.sqrt(q)
    J = np.array([[p[0] / r, p[1] / r], [-p[1] / q, p[0] / q]])
    return np.array([r, np.arctan2(p[1], p[0])]), J @ C @ J.T


# ------------------------------------------------------------------ new features


def init_feature(kind: int, xv: np.ndarray, z: np.ndarray):
    """``f = g(x_v, z)`` in the global frame and its Jacobians ``G_v`` (2×3), ``G_z`` (2×2)."""
    a = xv[2] + z[1]
    c, s = np.cos(a), np.sin(a)
    if kind == LINE:
        r = z[0] + xv[0] * c + xv[1] * s
        dr_da = -xv[0] * s + xv[1] * c
        Gv = np.array([[c, s, dr_da], [0.0, 0.0, 1.0]])
        Gz = np.array([[1.0, dr_da], [0.0, 1.0]])
        if r < 0:  # the normal form keeps r ≥ 0
            r, a = -r, a + np.pi
            Gv[0], Gz[0] = -Gv[0], -Gz[0]
        return np.array([r, wrap(a)]), Gv, Gz
    f = np.array([xv[0] + z[0] * c, xv[1] + z[0] * s])
    Gv = np.array([[1.0, 0.0, -z[0] * s], [0.0, 1.0, z[0] * c]])
    Gz = np.array([[c, -z[0] * s], [s, z[0] * c]])
    return f, Gv, Gz


# ------------------------------------------------------------------ the filter


class DenseEkf:
    """Dense EKF SLAM with the settings of a ``SlamParams`` (its ``odometry`` source is
    not used: :meth:`predict` takes the velocities as they are)."""

    def __init__(self, params) -> None:
        self.p = params
        self.noise = params.noise()
        self.floor2 = np.square(np.asarray(params.pose_floor, float))
        self.gate = chi2.ppf(params.gate, 2)
        self.new_gate = chi2.ppf(params.new_gate, 2)
        self.x = np.zeros(5)
        self.P = np.zeros((5, 5))
        self.kinds: list[int] = []

    # -------------------------------------------------------------- predict
    def predict(self, u: float, w: float, dt: float) -> None:
        n = self.x.size
        F3, G3 = jacob_motion(self.x[POSE], u, w, dt)
        F = np.eye(n)
        F[POSE, POSE] = F3
        G = np.zeros((n, 2))
        G[POSE] = G3
        s0u, ku, s0w, kw, kuw = self.noise
        Q = np.diag([(s0u + ku * abs(u)) ** 2, (s0w + kw * abs(w) + kuw * abs(u)) ** 2])
        self.x[POSE] = motion_model(self.x[POSE], u, w, dt)
        self.P = F @ self.P @ F.T + G @ Q @ G.T
        self.P[POSE, POSE] += np.diag(self.floor2 * (dt / 0.1))

    # -------------------------------------------------------------- update
    def innovation(self, kind: int, k: int, z: np.ndarray, R: np.ndarray):
        """``(ν, S, H)`` of the measurement z (covariance R) of the feature in slot k."""
        zp, H = h(kind, self.x, k)
        nu = z - zp
        nu[1] = wrap(nu[1])
        return nu, H @ self.P @ H.T + R, H

    def update(self, kind: int, k: int, z: np.ndarray, R: np.ndarray) -> bool:
        """One EKF update, gated on d² = νᵀ S⁻¹ ν; Joseph form."""
        nu, S, H = self.innovation(kind, k, z, R)
        if nu @ np.linalg.solve(S, nu) > self.gate:
            return False
        K = self.P @ H.T @ np.linalg.inv(S)
        self.x = self.x + K @ nu
        self.x[2] = wrap(self.x[2])
        I_KH = np.eye(self.x.size) - K @ H
        self.P = I_KH @ self.P @ I_KH.T + K @ R @ K.T
        return True

    def add(self, kind: int, z: np.ndarray, R: np.ndarray) -> None:
        """Append the feature measured as z (covariance R)."""
        f, Gv, Gz = init_feature(kind, self.x[POSE], z)
        Gx = np.zeros((2, self.x.size))
        Gx[:, POSE] = Gv
        cross = Gx @ self.P
        self.P = np.block([[self.P, cross.T], [cross, Gx @ self.P @ Gx.T + Gz @ R @ Gz.T]])
        self.x = np.concatenate((self.x, f))
        self.kinds.append(kind)

    # -------------------------------------------------------------- scans
    def measurements(self, f) -> list[tuple[int, np.ndarray, np.ndarray]]:
        """``(kind, z, R)`` of the features used: lines at least ``min_line_length`` long
        with the line floor, then corners of two such lines in polar form."""
        length = np.hypot(*(f.endpoints[:, 1] - f.endpoints[:, 0]).T)
        long = length >= self.p.min_line_length
        out = []
        for i in np.flatnonzero(long):
            R = f.line_cov[i] + np.diag(np.square(self.p.line_floor))
            out.append((LINE, np.array([f.rho[i], f.alpha[i]]), R))
        for c, C, (i, j) in zip(f.corners, f.corner_cov, f.corner_lines, strict=True):
            if long[i] and long[j]:
                out.append((CORNER, *polar(c, C + self.p.corner_floor**2 * np.eye(2))))
        return out

    def start(self, f, door) -> None:
        """Pose 0 with zero covariance, the doorway and every feature of the scan added."""
        self.x = np.concatenate((np.zeros(3), door.midpoint))
        self.P = np.zeros((5, 5))
        self.P[3:, 3:] = door.covariance + self.p.door_floor**2 * np.eye(2)
        self.kinds = []
        for kind, z, R in self.measurements(f):
            self.add(kind, z, R)

    def associate(self, kind: int, z: np.ndarray, R: np.ndarray) -> tuple[int, float]:
        """Nearest map feature of the kind (slot, d²); (−1, ∞) when there is none."""
        best, d2 = -1, np.inf
        for i, kd in enumerate(self.kinds):
            if kd == kind:
                nu, S, _ = self.innovation(kind, 5 + 2 * i, z, R)
                d = nu @ np.linalg.solve(S, nu)
                if d < d2:
                    best, d2 = 5 + 2 * i, d
        return best, d2

    def scan(self, f, door=None) -> list[tuple[int, int]]:
        """One scan's correction; returns (action, slot) per measurement: 1 updated,
        2 added, 0 neither."""
        if door is not None:
            C = door.covariance + self.p.door_floor**2 * np.eye(2)
            self.update(CORNER, DOOR, *polar(door.midpoint, C))
        zs = self.measurements(f)
        matches = [self.associate(kind, z, R) for kind, z, R in zs]  # all at one state
        done = []
        for (kind, z, R), (k, d2) in zip(zs, matches, strict=True):
            if d2 <= self.gate:
                done.append((1, k) if self.update(kind, k, z, R) else (0, 0))
            elif d2 > self.new_gate:
                done.append((2, self.x.size))
                self.add(kind, z, R)
            else:
                done.append((0, 0))
        return done
