"""Sequential EKF SLAM with lines, corners and the doorway (paper §II-D, eq. 2–5).

State (eq. 3), all in the global frame attached to the chair at the moment the door is
first detected (§II-D):

    x = [x_v, y_v, ψ_v | x_door, y_door | f_1, f_2, …]

* **Pose** = the wheel-axle centre of the chair (DESIGN.md's chair frame origin) and its
  heading. Features come from :func:`pipeline.features.extract` already in the chair frame
  (the laser mount ``Scan.mount`` is applied there), so the measurement models below hold
  for the axle centre. The control point h of the controller is ``pose + a (cos ψ, sin ψ)``.
* **Doorway** middle point (Cartesian), a special feature: it stays in the state while a
  person hides it, so the target is never lost (§III-A).
* **Map**: lines in polar form (r, α) and corners in Cartesian (x, y), in order of
  detection, 2 state entries each.

Before :meth:`Slam.start` nothing is estimated: SLAM starts at the first door detection
with pose 0 and zero pose covariance (the frame *is* that pose).

**Predict** (eq. 2, with the heading at mid-step, a second-order form of the same model):
``x += u Δt cos(ψ + ωΔt/2)``, ``y += u Δt sin(ψ + ωΔt/2)``, ``ψ += ωΔt`` from the
commanded (u, ω) — the paper uses no odometry — or, with ``odometry="encoders"``, the
encoders' (u, ω). Process noise Φ enters through the velocities,
``Q = diag(σ_u², σ_ω²)`` with ``σ_u = σ_u0 + k_u |u|`` and ``σ_ω = σ_ω0 + k_ω |ω| + k_uω |u|``
(defaults per velocity source in :class:`SlamParams`), mapped by the Jacobian G.

**Update**, one measurement at a time (sequential EKF [8]):

* line (eq. 5): ``ρ̂ = r − x cos α − y sin α``, ``α̂ = α − ψ`` (if ``ρ̂ < 0`` the chair sees
  the line from its other side: ``(−ρ̂, α̂ + π)``);
* corner and door (eq. 4, with its typo fixed: ``atan2(y_c − y, x_c − x) − ψ``):
  range and bearing, the extracted Cartesian covariance converted by its Jacobian.

Data association is nearest neighbour on the Mahalanobis distance ``d² = νᵀ S⁻¹ ν``,
gated by the χ² quantile (scipy.stats.chi2, 2 dof). A measurement that gates with no
feature and is far from all (``d²`` above the ``new_gate`` quantile) becomes a new
feature, initialised with its Jacobians ``G_v``, ``G_z``: ``P_nn = G_v P_vv G_vᵀ + G_z R
G_zᵀ``, ``P_n· = G_v P_v·`` (full cross-covariances). The covariance update is the Joseph
form written for a sparse H (only pose and one feature columns): with ``M = P Hᵀ`` and
gain K, ``P ← P − K Mᵀ − M Kᵀ + K S Kᵀ`` — O(n²) per measurement instead of O(n³), and it
keeps P symmetric positive semi-definite for any K.

**Secondary map** (§II-D, ref. [18]): for each line, the intervals of the tangent
coordinate ``s`` (along ``(−sin α, cos α)``) covered by its observed segments, merged when
they overlap; endpoints are recomputed from the corrected (r, α), so the finite walls move
with the line corrections.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2

from pipeline.doorway import Doorway
from pipeline.features import Features

LINE, CORNER = 0, 1


@dataclass(frozen=True)
class SlamParams:
    """Settings of :class:`Slam` (SI units, radians).

    Attributes:
        odometry: ``"command"`` (the paper: predict with the commanded velocities) or
            ``"encoders"`` (predict with the wheel encoders' velocities).
        sigma_u0, k_u, sigma_w0, k_w, k_uw: process noise (see module docstring); ``None``
            picks the default for the odometry source: commands lag the chair's response
            (the servo's time constant is ~0.4 s), so their noise is much larger.
        gate: χ² probability of the association gate.
        new_gate: χ² probability beyond which an unmatched measurement is a new feature.
        min_line_length: shortest segment used as a line measurement (m); longer than a
            person, so people do not become walls.
        line_floor: (σ_ρ, σ_α) added in quadrature to each line's covariance (model
            errors the range noise does not explain: beam quantisation, mixed pixels).
            The defaults of the floors and of the encoder process noise were tuned on
            the twin: 50 seeded drives to the door, average NEES inside the 95 % χ²
            bounds on 94 % of the steps (tests/test_slam.py::test_twin_nees_monte_carlo_50;
            encoder speeds averaged over the 0.1 s period from the ticks).
        corner_floor: σ (m) added to each corner's covariance.
        door_floor: σ (m) added to the doorway's covariance.
        pose_floor: (σ_x, σ_y, σ_ψ) added per 0.1 s whatever the velocities (wheel slip,
            the lateral and standstill errors the unicycle model cannot express).
        capacity: initial number of feature slots (the buffers grow by doubling).
    """

    odometry: str = "command"
    sigma_u0: float | None = None
    k_u: float | None = None
    sigma_w0: float | None = None
    k_w: float | None = None
    k_uw: float | None = None
    gate: float = 0.999
    new_gate: float = 0.99999
    min_line_length: float = 0.5
    line_floor: tuple[float, float] = (0.00025, math.radians(0.015))
    corner_floor: float = 0.0005
    door_floor: float = 0.02
    pose_floor: tuple[float, float, float] = (0.0015, 0.0015, math.radians(0.08))
    capacity: int = 32

    def noise(self) -> tuple[float, float, float, float, float]:
        """(σ_u0, k_u, σ_ω0, k_ω, k_uω) with the defaults of the odometry source."""
        if self.odometry == "encoders":
            d = (0.009, 0.06, 0.008, 0.04, 0.01)
        elif self.odometry == "command":
            d = (0.05, 0.3, 0.05, 0.3, 0.1)
        else:
            raise ValueError(f"odometry must be 'command' or 'encoders', not {self.odometry!r}")
        given = (self.sigma_u0, self.k_u, self.sigma_w0, self.k_w, self.k_uw)
        return tuple(d[i] if given[i] is None else float(given[i]) for i in range(5))


def _wrap(a: float) -> float:
    return math.pi - (math.pi - a) % (2.0 * math.pi)


class Slam:
    """Sequential EKF SLAM of pose, doorway, lines and corners (paper §II-D)."""

    def __init__(self, params: SlamParams | None = None) -> None:
        self.p = params or SlamParams()
        self._noise = self.p.noise()
        self._g = float(chi2.ppf(self.p.gate, 2))
        self._gnew = float(chi2.ppf(self.p.new_gate, 2))
        cap = 5 + 2 * self.p.capacity
        self._x = np.zeros(cap)
        self._P = np.zeros((cap, cap))
        self._n = 0
        self._types: list[int] = []
        self._intervals: list[list[list[float]]] = []  # per feature (lines only used)
        self.started = False

    # ------------------------------------------------------------------ properties
    @property
    def n(self) -> int:
        """Size of the state vector."""
        return self._n

    @property
    def x(self) -> np.ndarray:
        return self._x[: self._n]

    @property
    def P(self) -> np.ndarray:
        return self._P[: self._n, : self._n]

    @property
    def pose(self) -> np.ndarray:
        """(x, y, ψ) of the axle centre in the SLAM frame."""
        return self._x[:3].copy()

    @property
    def pose_cov(self) -> np.ndarray:
        return self._P[:3, :3].copy()

    @property
    def door(self) -> np.ndarray:
        """(x, y) of the doorway's middle point in the SLAM frame."""
        return self._x[3:5].copy()

    @property
    def door_cov(self) -> np.ndarray:
        return self._P[3:5, 3:5].copy()

    @property
    def lines(self) -> np.ndarray:
        """(k, 2) lines (r, α) of the map, in order of detection."""
        idx = [5 + 2 * i for i, t in enumerate(self._types) if t == LINE]
        return np.array([self._x[i : i + 2] for i in idx]).reshape(-1, 2)

    @property
    def corners(self) -> np.ndarray:
        """(k, 2) corners (x, y) of the map, in order of detection."""
        idx = [5 + 2 * i for i, t in enumerate(self._types) if t == CORNER]
        return np.array([self._x[i : i + 2] for i in idx]).reshape(-1, 2)

    @property
    def segments(self) -> list[np.ndarray]:
        """Secondary map: for each line (same order as :attr:`lines`) its finite wall
        pieces, an array (k, 2, 2) of endpoints in the SLAM frame."""
        out = []
        for i, t in enumerate(self._types):
            if t != LINE:
                continue
            r, a = self._x[5 + 2 * i : 7 + 2 * i]
            nrm = np.array([math.cos(a), math.sin(a)])
            tan = np.array([-nrm[1], nrm[0]])
            iv = np.array(self._intervals[i]).reshape(-1, 2)
            out.append(r * nrm + iv[..., None] * tan)
        return out

    # ------------------------------------------------------------------ buffers
    def _grow(self, extra: int) -> None:
        need = self._n + extra
        cap = self._x.size
        if need <= cap:
            return
        new = max(need, 2 * cap)
        x = np.zeros(new)
        P = np.zeros((new, new))
        x[: self._n] = self.x
        P[: self._n, : self._n] = self.P
        self._x, self._P = x, P

    # ------------------------------------------------------------------ start
    def start(self, features: Features, doorway: Doorway) -> None:
        """Start SLAM at the first door detection: pose 0, zero pose covariance, the door
        and the scan's features initialised in that frame (§II-D)."""
        self._n = 5
        self._x[:] = 0.0
        self._P[:] = 0.0
        self._types = []
        self._intervals = []
        self._x[3:5] = doorway.midpoint
        self._P[3:5, 3:5] = doorway.covariance + self.p.door_floor**2 * np.eye(2)
        self.started = True
        self._update_features(features, init_only=True)

    # ------------------------------------------------------------------ predict
    def predict(self, u: float, w: float, dt: float) -> None:
        """Propagate the pose with eq. 2 from (u, ω) over ``dt`` (commands or encoders,
        per ``SlamParams.odometry``); the map is static."""
        if not self.started:
            return
        x, y, psi = self._x[:3]
        pm = psi + 0.5 * w * dt
        c, s = math.cos(pm), math.sin(pm)
        self._x[0] = x + u * dt * c
        self._x[1] = y + u * dt * s
        self._x[2] = _wrap(psi + w * dt)
        F = np.array([[1.0, 0.0, -u * dt * s], [0.0, 1.0, u * dt * c], [0.0, 0.0, 1.0]])
        G = np.array([[dt * c, -0.5 * u * dt * dt * s], [dt * s, 0.5 * u * dt * dt * c],
                      [0.0, dt]])
        su0, ku, sw0, kw, kuw = self._noise
        su = su0 + ku * abs(u)
        sw = sw0 + kw * abs(w) + kuw * abs(u)
        n = self._n
        P = self._P
        P[:3, :n] = F @ P[:3, :n]
        P[:n, :3] = P[:n, :3] @ F.T
        P[:3, :3] += (G * np.array([su * su, sw * sw])) @ G.T
        P[:3, :3] += np.diag(np.square(self.p.pose_floor)) * (dt / 0.1)
        P[:3, :3] = 0.5 * (P[:3, :3] + P[:3, :3].T)

    # ------------------------------------------------------------------ models
    def _h_line(self, k: int):
        """Predicted (ρ, α) of line slot k, H blocks (pose 2×3, feature 2×2)."""
        x, y, psi = self._x[:3]
        r, a = self._x[k : k + 2]
        ca, sa = math.cos(a), math.sin(a)
        rho = r - x * ca - y * sa
        Hv = np.array([[-ca, -sa, 0.0], [0.0, 0.0, -1.0]])
        Hf = np.array([[1.0, x * sa - y * ca], [0.0, 1.0]])
        al = a - psi
        if rho < 0:
            rho, al = -rho, al + math.pi
            Hv[0] *= -1
            Hf[0] *= -1
        return np.array([rho, _wrap(al)]), Hv, Hf

    def _h_point(self, k: int):
        """Predicted (R, β) of the point in slot k (corner or door, eq. 4), H blocks."""
        x, y, psi = self._x[:3]
        dx = self._x[k] - x
        dy = self._x[k + 1] - y
        q = dx * dx + dy * dy
        R = math.sqrt(q)
        Hf = np.array([[dx / R, dy / R], [-dy / q, dx / q]])
        Hv = np.array([[-dx / R, -dy / R, 0.0], [dy / q, -dx / q, -1.0]])
        return np.array([R, _wrap(math.atan2(dy, dx) - psi)]), Hv, Hf

    @staticmethod
    def _polar(c: np.ndarray, C: np.ndarray):
        """Cartesian point (chair frame) and covariance → (R, β) and its covariance."""
        q = float(c @ c)
        R = math.sqrt(q)
        J = np.array([[c[0] / R, c[1] / R], [-c[1] / q, c[0] / q]])
        return np.array([R, math.atan2(c[1], c[0])]), J @ C @ J.T

    # ------------------------------------------------------------------ update
    def _kalman(self, k: int, z: np.ndarray, R: np.ndarray, h, Hv, Hf, gate: float) -> bool:
        """One sequential EKF update with the measurement of slot k; Joseph form."""
        n = self._n
        P = self._P
        nu = z - h
        nu[1] = _wrap(nu[1])
        # M = P Hᵀ using only the pose and feature columns
        M = P[:n, :3] @ Hv.T + P[:n, k : k + 2] @ Hf.T
        S = Hv @ M[:3] + Hf @ M[k : k + 2] + R
        s01 = 0.5 * (S[0, 1] + S[1, 0])
        S[0, 1] = S[1, 0] = s01
        det = S[0, 0] * S[1, 1] - s01 * s01  # closed-form 2×2 inverse: no LAPACK call
        Si = np.array([[S[1, 1], -s01], [-s01, S[0, 0]]]) / det
        d2 = float(nu @ Si @ nu)
        if d2 > gate:
            return False
        K = M @ Si
        self._x[:n] += K @ nu
        self._x[2] = _wrap(self._x[2])
        # Joseph form for sparse H: P + K S Kᵀ − K Mᵀ − M Kᵀ = P + T + Tᵀ, T = K (S Kᵀ/2 − Mᵀ)
        T = K @ (0.5 * (S @ K.T) - M.T)
        Pn = P[:n, :n]
        Pn += T
        Pn += T.T
        return True

    def _predict_all(self, kind: int):
        """Predicted measurements h (m, 2) and H P Hᵀ (m, 2, 2) of every map feature of a
        kind, vectorised (used for the association of a whole scan at once)."""
        ks = np.array([5 + 2 * i for i, t in enumerate(self._types) if t == kind], int)
        m = ks.size
        x, y, psi = self._x[:3]
        P = self._P
        Hv = np.zeros((m, 2, 3))
        Hf = np.zeros((m, 2, 2))
        f0, f1 = self._x[ks], self._x[ks + 1]
        if kind == LINE:
            ca, sa = np.cos(f1), np.sin(f1)
            rho = f0 - x * ca - y * sa
            al = f1 - psi
            sg = np.where(rho < 0, -1.0, 1.0)
            h = np.column_stack((sg * rho, al + np.where(sg < 0, np.pi, 0.0)))
            Hv[:, 0, 0], Hv[:, 0, 1], Hv[:, 1, 2] = -ca * sg, -sa * sg, -1.0
            Hf[:, 0, 0], Hf[:, 0, 1], Hf[:, 1, 1] = sg, sg * (x * sa - y * ca), 1.0
        else:
            dx, dy = f0 - x, f1 - y
            q = dx * dx + dy * dy
            R = np.sqrt(q)
            h = np.column_stack((R, np.arctan2(dy, dx) - psi))
            Hf[:, 0, 0], Hf[:, 0, 1], Hf[:, 1, 0], Hf[:, 1, 1] = dx / R, dy / R, -dy / q, dx / q
            Hv[:, 0, 0], Hv[:, 0, 1] = -dx / R, -dy / R
            Hv[:, 1, 0], Hv[:, 1, 1], Hv[:, 1, 2] = dy / q, -dx / q, -1.0
        Pvf = np.stack((P[:3, ks], P[:3, ks + 1]), axis=-1).transpose(1, 0, 2)  # (m, 3, 2)
        Pff = np.empty((m, 2, 2))
        Pff[:, 0, 0], Pff[:, 0, 1] = P[ks, ks], P[ks, ks + 1]
        Pff[:, 1, 0], Pff[:, 1, 1] = P[ks + 1, ks], P[ks + 1, ks + 1]
        HvT = Hv.transpose(0, 2, 1)
        HfT = Hf.transpose(0, 2, 1)
        cross = Hv @ Pvf @ HfT
        S = Hv @ P[:3, :3] @ HvT + cross + cross.transpose(0, 2, 1) + Hf @ Pff @ HfT
        return h, S, ks.tolist()

    def _associate(self, kind: int, Z: np.ndarray, Rs: np.ndarray):
        """Nearest neighbour of each measurement (rows of Z) among the map features of a
        kind: (index into slots or −1, its d², slots)."""
        h, HPH, slots = self._predict_all(kind)
        nu = Z[:, None, :] - h[None, :, :]
        nu[..., 1] = np.pi - np.mod(np.pi - nu[..., 1], 2.0 * np.pi)
        S = HPH[None] + Rs[:, None]
        det = S[..., 0, 0] * S[..., 1, 1] - S[..., 0, 1] * S[..., 1, 0]
        d2 = (S[..., 1, 1] * nu[..., 0] ** 2 - 2 * S[..., 0, 1] * nu[..., 0] * nu[..., 1]
              + S[..., 0, 0] * nu[..., 1] ** 2) / det
        j = np.argmin(d2, axis=1)
        return j, d2[np.arange(Z.shape[0]), j], slots

    def _add(self, kind: int, z: np.ndarray, R: np.ndarray, seg: np.ndarray | None) -> None:
        """Append a feature initialised from its measurement with full cross-covariances."""
        self._grow(2)
        n = self._n
        x, y, psi = self._x[:3]
        if kind == LINE:
            rho, al = z
            a = psi + al
            ca, sa = math.cos(a), math.sin(a)
            r = rho + x * ca + y * sa
            Gv = np.array([[ca, sa, -x * sa + y * ca], [0.0, 0.0, 1.0]])
            Gz = np.array([[1.0, -x * sa + y * ca], [0.0, 1.0]])
            if r < 0:
                r, a = -r, a + math.pi
                Gv[0] *= -1
                Gz[0] *= -1
            f = np.array([r, _wrap(a)])
        else:
            Rr, b = z
            a = psi + b
            ca, sa = math.cos(a), math.sin(a)
            f = np.array([x + Rr * ca, y + Rr * sa])
            Gv = np.array([[1.0, 0.0, -Rr * sa], [0.0, 1.0, Rr * ca]])
            Gz = np.array([[ca, -Rr * sa], [sa, Rr * ca]])
        P = self._P
        self._x[n : n + 2] = f
        P[n : n + 2, :n] = Gv @ P[:3, :n]
        P[:n, n : n + 2] = P[n : n + 2, :n].T
        P[n : n + 2, n : n + 2] = Gv @ P[:3, :3] @ Gv.T + Gz @ R @ Gz.T
        self._n = n + 2
        self._types.append(kind)
        self._intervals.append([])
        if kind == LINE and seg is not None:
            self._extend(n, seg)

    def _extend(self, k: int, seg: np.ndarray) -> None:
        """Add a measured segment (chair frame) to the secondary map of line slot k."""
        x, y, psi = (float(v) for v in self._x[:3])
        c, s = math.cos(psi), math.sin(psi)
        a = float(self._x[k + 1])
        tx, ty = -math.sin(a), math.cos(a)
        (p0x, p0y), (p1x, p1y) = seg.tolist()
        # tangent coordinate of each endpoint, in the global frame
        u0 = (x + c * p0x - s * p0y) * tx + (y + s * p0x + c * p0y) * ty
        u1 = (x + c * p1x - s * p1y) * tx + (y + s * p1x + c * p1y) * ty
        s0, s1 = (u0, u1) if u0 <= u1 else (u1, u0)
        iv = self._intervals[(k - 5) // 2]
        iv.append([s0, s1])
        iv.sort()
        merged = [iv[0]]
        for lo, hi in iv[1:]:
            if lo <= merged[-1][1] + 0.05:
                merged[-1][1] = max(merged[-1][1], hi)
            else:
                merged.append([lo, hi])
        iv[:] = merged

    def _measurements(self, f: Features):
        """(kind, z, R, segment) of the features worth using."""
        out = []
        lengths = f.lengths()
        fr, fa = self.p.line_floor
        Rl = np.diag([fr * fr, fa * fa])
        for i in range(f.n_lines):
            if lengths[i] >= self.p.min_line_length:
                z = np.array([f.rho[i], f.alpha[i]])
                out.append((LINE, z, f.line_cov[i] + Rl, f.endpoints[i]))
        cf = self.p.corner_floor**2 * np.eye(2)
        for c in range(f.n_corners):
            i, j = f.corner_lines[c]
            if min(lengths[i], lengths[j]) < self.p.min_line_length:
                continue
            z, R = self._polar(f.corners[c], f.corner_cov[c] + cf)
            out.append((CORNER, z, R, None))
        return out

    def _update_features(self, f: Features, init_only: bool = False) -> None:
        meas = self._measurements(f)
        plan = []
        for kind in (LINE, CORNER):
            items = [m for m in meas if m[0] == kind]
            if not items:
                continue
            if init_only or not any(t == kind for t in self._types):
                plan += [(m, -1, np.inf) for m in items]
                continue
            Z = np.array([m[1] for m in items])
            Rs = np.array([m[2] for m in items])
            j, d2, slots = self._associate(kind, Z, Rs)
            plan += [(m, slots[jj], dd) for m, jj, dd in zip(items, j.tolist(), d2.tolist(),
                                                             strict=True)]
        for (kind, z, R, seg), k, d2 in plan:
            if d2 <= self._g:
                h, Hv, Hf = self._h_line(k) if kind == LINE else self._h_point(k)
                if self._kalman(k, z, R, h, Hv, Hf, self._g) and kind == LINE:
                    self._extend(k, seg)
            elif d2 > self._gnew:
                self._add(kind, z, R, seg)

    def update(self, features: Features, doorway: Doorway | None = None) -> None:
        """Correct with one scan's features (and the doorway when it is seen), one
        measurement at a time; unmatched features are added to the map."""
        if not self.started:
            return
        if doorway is not None:
            z, R = self._polar(doorway.midpoint,
                               doorway.covariance + self.p.door_floor**2 * np.eye(2))
            h, Hv, Hf = self._h_point(3)
            self._kalman(3, z, R, h, Hv, Hf, self._g)
        self._update_features(features)
        P = self._P[: self._n, : self._n]
        P[:] = 0.5 * (P + P.T)
