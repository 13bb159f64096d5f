"""Sequential EKF SLAM with lines, corners and the doorway (paper §II-D, eq. 2–5).

State (eq. 3), all in the global frame attached to the chair at the moment the door is
first detected (§II-D):

    x = [x_v, y_v, ψ_v | x_door, y_door | f_1, f_2, …]

* **Pose** = the wheel-axle centre of the chair (DESIGN.md's chair frame origin) and its
  heading. Features come from :func:`pipeline.perception.features.extract` already in the
  chair frame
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
encoders' (u, ω). The commands pass first through the dynamic model of the chair
(:meth:`Slam.command_velocity`, the servo's first-order lag in θ1…θ6) unless
``command_theta`` is ``None``. Process noise Φ enters through the velocities,
``Q = diag(σ_u², σ_ω²)`` with ``σ_u = σ_u0 + k_u |u|`` and ``σ_ω = σ_ω0 + k_ω |ω| + k_uω |u|``
(defaults per velocity source in :class:`SlamParams`), mapped by the Jacobian G.

**Update**, one measurement at a time (sequential EKF [8]):

* line (eq. 5): ``ρ̂ = r − x cos α − y sin α``, ``α̂ = α − ψ`` (if ``ρ̂ < 0`` the chair sees
  the line from its other side: ``(−ρ̂, α̂ + π)``);
* corner and door (eq. 4, with its typo fixed: ``atan2(y_c − y, x_c − x) − ψ``):
  range and bearing, the extracted Cartesian covariance converted by its Jacobian.

Data association is nearest neighbour on the Mahalanobis distance ``d² = νᵀ S⁻¹ ν``,
gated by the χ² quantile (scipy.stats.chi2, 2 dof), for the whole scan against the map as
it is before the scan's updates (per kind: lines with lines, corners with corners). A
measurement that gates with no feature and is far from all (``d²`` above the ``new_gate``
quantile) becomes a new feature, initialised with its Jacobians ``G_v``, ``G_z``:
``P_nn = G_v P_vv G_vᵀ + G_z R G_zᵀ``, ``P_n· = G_v P_v·`` (full cross-covariances). Each
matched measurement is then relinearised at the current estimate and gated again. The
covariance update is the Joseph form written for a sparse H (only pose and one feature
columns): with ``M = P Hᵀ`` and gain K, ``P ← P − K Mᵀ − M Kᵀ + K S Kᵀ`` — O(n²) per
measurement instead of O(n³), and it keeps P symmetric positive semi-definite for any K.

**Secondary map** (§II-D, ref. [18]): for each line, the intervals of the tangent
coordinate ``s`` (along ``(−sin α, cos α)``) covered by its observed segments, merged when
they overlap; endpoints are recomputed from the corrected (r, α), so the finite walls move
with the line corrections.

**Kernels.** A scan is ~20 measurements on a state of a few dozen to a few hundred
entries: in numpy each measurement was a dozen small-array calls (≈25 µs of call
overhead for a few hundred flops). The numeric hot path is therefore in numba kernels
(:func:`pipeline.kernels.kernel`: cached, IEEE arithmetic, deterministic) in this module:
:func:`_predict` (eq. 2 and ``F P Fᵀ + G Q Gᵀ``) and :func:`_scan`, one call per scan:
the measurements (:func:`_measurements`), the doorway update, the association
(:func:`_associate`), the sequential updates (:func:`_kalman`, with the models
:func:`_h_line` / :func:`_h_point`), feature initialisation (:func:`_add`) and the
symmetrisation (only the upper triangle of P is updated during a scan, then mirrored:
half the O(n²) work per measurement). They work in place on the state buffers;
:class:`Slam` keeps the bookkeeping (feature kinds, buffer growth) and the secondary
map, whose intervals :func:`_scan` computes and Python merges. The settings reach the
kernels as two records built once by :class:`Slam` (:class:`_Noise` for the prediction,
:class:`_Gates` for the correction), a scan's features as one (:class:`_Observed`), and
the H blocks and scratch rows of the updates as one (:class:`_Work`).

The dense textbook form of the same filter (``K = P Hᵀ S⁻¹`` and the Joseph update on
the full matrices) is ``tests/support/dense_ekf.py``, against which the tests check these
kernels on random states.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.stats import chi2

from wheelchair_twin.pipeline.geometry import distance, wrap_angle
from wheelchair_twin.pipeline.kernels import as_f64, kernel
from wheelchair_twin.pipeline.perception.doorway import Doorway
from wheelchair_twin.pipeline.perception.features import Features
from wheelchair_twin.twin.dynamics import THETA_55KG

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
        command_theta: with ``odometry="command"``, the θ1…θ6 of the dynamic model
            (paper §II-E 1) through which the commands become the chair's velocities
            in the prediction (:meth:`Slam.command_velocity`); the default is the
            controller's prior, the 55 kg chair of Martins et al. ``None``: the
            commands are taken as the velocities themselves (the paper's SLAM).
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
    command_theta: tuple[float, ...] | None = tuple(float(v) for v in THETA_55KG)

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


# ====================================================================== kernel records


class _Noise(NamedTuple):
    """Process noise of :func:`_predict` (module docstring, "Predict")."""

    sigma_u0: float  # σ_u = σ_u0 + k_u |u| (m/s)
    k_u: float
    sigma_w0: float  # σ_ω = σ_ω0 + k_ω |ω| + k_uω |u| (rad/s)
    k_w: float
    k_uw: float
    floor_x2: float  # pose floor variances per 0.1 s (m², m², rad²)
    floor_y2: float
    floor_psi2: float


class _Gates(NamedTuple):
    """Settings of :func:`_scan`: the measurement floors (variances) and the χ² gates."""

    min_line_length: float  # shortest segment used as a line measurement (m)
    line_rho2: float  # floors added to a line's (ρ, α) variances
    line_alpha2: float
    corner2: float  # floor added to a corner's x and y variances
    door2: float  # floor added to the doorway's x and y variances
    gate: float  # d² of the association gate
    new_gate: float  # d² beyond which an unmatched measurement is a new feature


class _Observed(NamedTuple):
    """One scan's features (:class:`Features`) as the kernels read them."""

    rho: np.ndarray  # (m,) lines ρ
    alpha: np.ndarray  # (m,) lines α
    line_cov: np.ndarray  # (m, 2, 2)
    ends: np.ndarray  # (m, 2, 2) segment end points
    corners: np.ndarray  # (c, 2)
    corner_cov: np.ndarray  # (c, 2, 2)
    corner_lines: np.ndarray  # (c, 2) the lines meeting at each corner


class _Measurements(NamedTuple):
    """The measurements used (:func:`_measurements`), lines first."""

    kind: np.ndarray  # (m,) LINE or CORNER
    z: np.ndarray  # (m, 2) (ρ, α) or (R, β)
    R: np.ndarray  # (m, 2, 2) their covariances
    seg: np.ndarray  # (m, 2, 2) a line's segment end points (zeros for a corner)


class _Work(NamedTuple):
    """The H blocks of the measurement at hand and scratch rows of the update."""

    Hv: np.ndarray  # (2, 3) ∂h/∂pose
    Hf: np.ndarray  # (2, 2) ∂h/∂feature
    M: np.ndarray  # (2, ≥ n) P Hᵀ (stored transposed), then the gain K
    A: np.ndarray  # (2, ≥ n) S Kᵀ/2 − Mᵀ


# ====================================================================== kernels


@kernel
def _predict(x: np.ndarray, P: np.ndarray, n: int, u: float, w: float, dt: float,
             noise: tuple) -> None:
    """Eq. 2 on the pose and ``P ← F P Fᵀ + G Q Gᵀ + Q_floor`` on the first n entries
    (``noise`` the fields of :class:`_Noise`).

    F is the identity but for ``F[0, 2]``, ``F[1, 2]``, so ``F P Fᵀ`` is two row and two
    column axpys (O(n)); the map is static.
    """
    q = _Noise(*noise)
    px, py, psi = x[0], x[1], x[2]
    pm = psi + 0.5 * w * dt
    c, s = math.cos(pm), math.sin(pm)
    x[0] = px + u * dt * c
    x[1] = py + u * dt * s
    x[2] = wrap_angle(psi + w * dt)
    f02, f12 = -u * dt * s, u * dt * c
    for j in range(n):  # F P
        P[0, j] += f02 * P[2, j]
        P[1, j] += f12 * P[2, j]
    for i in range(n):  # (F P) Fᵀ
        P[i, 0] += f02 * P[i, 2]
        P[i, 1] += f12 * P[i, 2]
    Gt = _mat((dt * c, dt * s, 0.0), (-0.5 * u * dt * dt * s, 0.5 * u * dt * dt * c, dt))
    su = q.sigma_u0 + q.k_u * abs(u)
    sw = q.sigma_w0 + q.k_w * abs(w) + q.k_uw * abs(u)
    qu, qw = su * su, sw * sw
    floor2 = (q.floor_x2, q.floor_y2, q.floor_psi2)
    for a in range(3):
        for b in range(3):
            P[a, b] += Gt[0, a] * qu * Gt[0, b] + Gt[1, a] * qw * Gt[1, b]
        P[a, a] += floor2[a] * (dt / 0.1)
    for a in range(3):
        for b in range(a + 1, 3):
            v = 0.5 * (P[a, b] + P[b, a])
            P[a, b] = v
            P[b, a] = v


@kernel
def _mat(r0: tuple, r1: tuple) -> np.ndarray:
    """A 2×m matrix from its rows (``np.array`` of nested lists compiles slowly)."""
    m = len(r0)
    G = np.empty((2, m))
    for j in range(m):
        G[0, j] = r0[j]
        G[1, j] = r1[j]
    return G


@kernel
def _up(P: np.ndarray, i: int, j: int) -> float:
    """``P[i, j]`` read from the upper triangle (the one :func:`_scan` keeps current)."""
    return P[i, j] if i <= j else P[j, i]


@kernel
def _h_line(x: np.ndarray, k: int, Hv: np.ndarray, Hf: np.ndarray) -> tuple[float, float]:
    """Predicted (ρ, α) of line slot k (eq. 5); fills the H blocks Hv (2×3), Hf (2×2)."""
    r, a = x[k], x[k + 1]
    ca, sa = math.cos(a), math.sin(a)
    rho = r - x[0] * ca - x[1] * sa
    al = a - x[2]
    sg = 1.0
    if rho < 0:
        rho, al, sg = -rho, al + math.pi, -1.0
    Hv[0, 0], Hv[0, 1], Hv[0, 2] = -ca * sg, -sa * sg, 0.0
    Hv[1, 0], Hv[1, 1], Hv[1, 2] = 0.0, 0.0, -1.0
    Hf[0, 0], Hf[0, 1] = sg, sg * (x[0] * sa - x[1] * ca)
    Hf[1, 0], Hf[1, 1] = 0.0, 1.0
    return rho, wrap_angle(al)


@kernel
def _h_point(x: np.ndarray, k: int, Hv: np.ndarray, Hf: np.ndarray) -> tuple[float, float]:
    """Predicted (R, β) of the point in slot k (corner or door, eq. 4); fills Hv, Hf."""
    dx = x[k] - x[0]
    dy = x[k + 1] - x[1]
    q = dx * dx + dy * dy
    R = math.sqrt(q)
    Hf[0, 0], Hf[0, 1] = dx / R, dy / R
    Hf[1, 0], Hf[1, 1] = -dy / q, dx / q
    Hv[0, 0], Hv[0, 1], Hv[0, 2] = -dx / R, -dy / R, 0.0
    Hv[1, 0], Hv[1, 1], Hv[1, 2] = dy / q, -dx / q, -1.0
    return R, wrap_angle(math.atan2(dy, dx) - x[2])


@kernel
def _h(kind: int, x: np.ndarray, k: int, ws: _Work) -> tuple[float, float]:
    """The measurement model of a feature kind (line: eq. 5, corner: eq. 4), its H blocks
    into ``ws``."""
    if kind == LINE:
        return _h_line(x, k, ws.Hv, ws.Hf)
    return _h_point(x, k, ws.Hv, ws.Hf)


@kernel
def _polar(cx: float, cy: float, C: np.ndarray, z: np.ndarray, R: np.ndarray) -> None:
    """Cartesian point (chair frame) and covariance C → (R, β) in z and its covariance R."""
    q = cx * cx + cy * cy
    r = math.sqrt(q)
    J = _mat((cx / r, cy / r), (-cy / q, cx / q))
    z[0], z[1] = r, math.atan2(cy, cx)
    for a in range(2):
        ja0 = J[a, 0] * C[0, 0] + J[a, 1] * C[1, 0]
        ja1 = J[a, 0] * C[0, 1] + J[a, 1] * C[1, 1]
        for b in range(2):
            R[a, b] = ja0 * J[b, 0] + ja1 * J[b, 1]


@kernel
def _hph(P: np.ndarray, k: int, Hv: np.ndarray, Hf: np.ndarray, S: np.ndarray) -> None:
    """``S = H P Hᵀ`` for the sparse H = [Hv | 0 | Hf at slot k] (2×2, into S), from the
    upper triangle of P."""
    for a in range(2):
        for b in range(2):
            vv = 0.0
            vf = 0.0
            ff = 0.0
            for i in range(3):
                for j in range(3):
                    vv += Hv[a, i] * _up(P, i, j) * Hv[b, j]
                for j in range(2):
                    vf += Hv[a, i] * P[i, k + j] * Hf[b, j]
            for i in range(2):
                for j in range(2):
                    ff += Hf[a, i] * _up(P, k + i, k + j) * Hf[b, j]
            S[a, b] = vv + ff + vf
    for a in range(2):  # + the cross term's transpose (Hf Pfv Hvᵀ)
        for b in range(2):
            fv = 0.0
            for i in range(2):
                for j in range(3):
                    fv += Hf[a, i] * P[j, k + i] * Hv[b, j]
            S[a, b] += fv


@kernel
def _associate(x: np.ndarray, P: np.ndarray, kinds: np.ndarray, nf: int, kind: int,
               zs: _Measurements, ws: _Work, best: np.ndarray, d2: np.ndarray) -> None:
    """Nearest neighbour (Mahalanobis d², first minimum) of each measurement of a kind
    among the map features of that kind, all predicted at the same state: the feature's
    slot into ``best``, its d² into ``d2`` (left at −1, ∞ when the map has none)."""
    mk, Z, Rm = zs.kind, zs.z, zs.R
    nk = 0
    for i in range(nf):
        nk += kinds[i] == kind
    if nk == 0:
        return
    slots = np.empty(nk, np.int64)
    h = np.empty((nk, 2))
    S = np.empty((nk, 2, 2))
    j = 0
    for i in range(nf):
        if kinds[i] == kind:
            k = 5 + 2 * i
            slots[j] = k
            h[j, 0], h[j, 1] = _h(kind, x, k, ws)
            _hph(P, k, ws.Hv, ws.Hf, S[j])
            j += 1
    for m in range(mk.size):
        if mk[m] != kind:
            continue
        for j in range(nk):
            n0 = Z[m, 0] - h[j, 0]
            n1 = wrap_angle(Z[m, 1] - h[j, 1])
            s00 = S[j, 0, 0] + Rm[m, 0, 0]
            s01 = S[j, 0, 1] + Rm[m, 0, 1]
            s10 = S[j, 1, 0] + Rm[m, 1, 0]
            s11 = S[j, 1, 1] + Rm[m, 1, 1]
            det = s00 * s11 - s01 * s10  # > 0: R is positive definite
            d = (s11 * n0 * n0 - 2 * s01 * n0 * n1 + s00 * n1 * n1) / det
            if math.isnan(d):  # as numpy's argmin: the first nan wins
                best[m], d2[m] = slots[j], d
                break
            if d < d2[m]:
                best[m], d2[m] = slots[j], d


@kernel
def _kalman(x: np.ndarray, P: np.ndarray, n: int, k: int, z: np.ndarray, R: np.ndarray,
            h: tuple[float, float], ws: _Work, gate: float) -> bool:
    """One sequential EKF update with the measurement z (covariance R) of slot k, the
    model's prediction h and H blocks (``ws.Hv``, ``ws.Hf``); gated on its d². Joseph form
    for the sparse H: ``P + K S Kᵀ − K Mᵀ − M Kᵀ = P + T + Tᵀ`` with ``M = P Hᵀ``,
    ``T = K (S Kᵀ/2 − Mᵀ)``, so P stays symmetric positive semi-definite for any K.
    O(n²/2): P is read and updated on its upper triangle only (:func:`_scan` mirrors it);
    ``ws.M``, ``ws.A`` are (2, ≥n) scratch."""
    Hv, Hf, M, A = ws.Hv, ws.Hf, ws.M, ws.A
    nu0 = z[0] - h[0]
    nu1 = wrap_angle(z[1] - h[1])
    for i in range(n):  # M = P Hᵀ, pose and feature columns only (stored as Mᵀ)
        p0, p1, p2 = _up(P, i, 0), _up(P, i, 1), _up(P, i, 2)
        pk0, pk1 = _up(P, i, k), _up(P, i, k + 1)
        M[0, i] = p0 * Hv[0, 0] + p1 * Hv[0, 1] + p2 * Hv[0, 2] + pk0 * Hf[0, 0] + pk1 * Hf[0, 1]
        M[1, i] = p0 * Hv[1, 0] + p1 * Hv[1, 1] + p2 * Hv[1, 2] + pk0 * Hf[1, 0] + pk1 * Hf[1, 1]
    S = np.empty((2, 2))
    for a in range(2):
        for b in range(2):
            S[a, b] = (Hv[a, 0] * M[b, 0] + Hv[a, 1] * M[b, 1] + Hv[a, 2] * M[b, 2]
                       + Hf[a, 0] * M[b, k] + Hf[a, 1] * M[b, k + 1] + R[a, b])
    s01 = 0.5 * (S[0, 1] + S[1, 0])
    S[0, 1] = S[1, 0] = s01
    det = S[0, 0] * S[1, 1] - s01 * s01
    i00, i01, i11 = S[1, 1] / det, -s01 / det, S[0, 0] / det
    d2 = nu0 * (i00 * nu0 + i01 * nu1) + nu1 * (i01 * nu0 + i11 * nu1)
    if d2 > gate:
        return False
    for i in range(n):  # K = M S⁻¹ (into M's place), x += K ν, A = S Kᵀ/2 − Mᵀ
        m0, m1 = M[0, i], M[1, i]
        k0 = m0 * i00 + m1 * i01
        k1 = m0 * i01 + m1 * i11
        x[i] += k0 * nu0 + k1 * nu1
        A[0, i] = 0.5 * (S[0, 0] * k0 + S[0, 1] * k1) - m0
        A[1, i] = 0.5 * (S[1, 0] * k0 + S[1, 1] * k1) - m1
        M[0, i], M[1, i] = k0, k1
    x[2] = wrap_angle(x[2])
    for i in range(n):  # P += T + Tᵀ, T[i, j] = K[i] · A[j], on the upper triangle
        ki0, ki1, ai0, ai1 = M[0, i], M[1, i], A[0, i], A[1, i]
        # views from the diagonal on, indexed from 0: LLVM drops the negative-index
        # wraparound and vectorises the loop (4× faster than j in range(i, n))
        row, K0, K1, A0, A1 = P[i, i:n], M[0, i:n], M[1, i:n], A[0, i:n], A[1, i:n]
        for j in range(n - i):
            row[j] += (ki0 * A0[j] + ki1 * A1[j]) + (K0[j] * ai0 + K1[j] * ai1)
    return True


@kernel
def _add(x: np.ndarray, P: np.ndarray, n: int, kind: int, z: np.ndarray,
         R: np.ndarray) -> None:
    """Append a feature at slot n initialised from its measurement z (covariance R) with
    its Jacobians: ``P_nn = G_v P_vv G_vᵀ + G_z R G_zᵀ``, ``P_n· = G_v P_v·`` (on the upper
    triangle of P)."""
    px, py, psi = x[0], x[1], x[2]
    a = psi + z[1]
    ca, sa = math.cos(a), math.sin(a)
    if kind == LINE:
        r = z[0] + px * ca + py * sa
        Gv = _mat((ca, sa, -px * sa + py * ca), (0.0, 0.0, 1.0))
        Gz = _mat((1.0, -px * sa + py * ca), (0.0, 1.0))
        if r < 0:
            r, a = -r, a + math.pi
            for j in range(3):
                Gv[0, j] = -Gv[0, j]
            for j in range(2):
                Gz[0, j] = -Gz[0, j]
        x[n], x[n + 1] = r, wrap_angle(a)
    else:
        rr = z[0]
        x[n], x[n + 1] = px + rr * ca, py + rr * sa
        Gv = _mat((1.0, 0.0, -rr * sa), (0.0, 1.0, rr * ca))
        Gz = _mat((ca, -rr * sa), (sa, rr * ca))
    for j in range(n):  # the upper triangle: column n + e
        for e in range(2):
            P[j, n + e] = (Gv[e, 0] * _up(P, 0, j) + Gv[e, 1] * _up(P, 1, j)
                           + Gv[e, 2] * _up(P, 2, j))
    for e in range(2):
        for b in range(e, 2):
            vv = 0.0
            for i in range(3):
                vv += (Gv[e, 0] * _up(P, 0, i) + Gv[e, 1] * _up(P, 1, i)
                       + Gv[e, 2] * _up(P, 2, i)) * Gv[b, i]
            zz = 0.0
            for i in range(2):
                zz += (Gz[e, 0] * R[0, i] + Gz[e, 1] * R[1, i]) * Gz[b, i]
            P[n + e, n + b] = vv + zz


@kernel
def _tangent_interval(x: np.ndarray, k: int, seg: np.ndarray) -> tuple[float, float]:
    """Tangent coordinates (sorted) of a measured segment (chair frame) on line slot k."""
    c, s = math.cos(x[2]), math.sin(x[2])
    tx, ty = -math.sin(x[k + 1]), math.cos(x[k + 1])
    u0 = (x[0] + c * seg[0, 0] - s * seg[0, 1]) * tx + (x[1] + s * seg[0, 0] + c * seg[0, 1]) * ty
    u1 = (x[0] + c * seg[1, 0] - s * seg[1, 1]) * tx + (x[1] + s * seg[1, 0] + c * seg[1, 1]) * ty
    return (u0, u1) if u0 <= u1 else (u1, u0)


@kernel
def _mirror(P: np.ndarray, n: int) -> None:
    """The lower triangle of the first n entries from the upper: P exactly symmetric."""
    for i in range(n):
        for j in range(i + 1, n):
            P[j, i] = P[i, j]


@kernel
def _measurements(f: _Observed, g: _Gates) -> _Measurements:
    """The features worth using, lines first: lines at least ``min_line_length`` long (R
    with the line floor), corners of two such lines in polar form (R with the corner
    floor, converted by its Jacobian)."""
    rho, alpha, line_cov, ends = f.rho, f.alpha, f.line_cov, f.ends
    corners, corner_cov, corner_lines = f.corners, f.corner_cov, f.corner_lines
    nl, ncor = rho.size, corners.shape[0]
    lengths = np.empty(nl)
    for i in range(nl):
        lengths[i] = distance(ends[i, 1, 0] - ends[i, 0, 0], ends[i, 1, 1] - ends[i, 0, 1])
    mk = np.empty(nl + ncor, np.int64)
    Z = np.empty((nl + ncor, 2))
    Rm = np.empty((nl + ncor, 2, 2))
    seg = np.zeros((nl + ncor, 2, 2))
    m = 0
    for i in range(nl):
        if lengths[i] >= g.min_line_length:
            mk[m], Z[m, 0], Z[m, 1] = LINE, rho[i], alpha[i]
            for a in range(2):  # element loops: array setitem compiles slowly
                for b in range(2):
                    Rm[m, a, b] = line_cov[i, a, b]
                    seg[m, a, b] = ends[i, a, b]
            Rm[m, 0, 0] += g.line_rho2
            Rm[m, 1, 1] += g.line_alpha2
            m += 1
    C = np.empty((2, 2))
    for i in range(ncor):
        if min(lengths[corner_lines[i, 0]], lengths[corner_lines[i, 1]]) < g.min_line_length:
            continue
        for a in range(2):
            for b in range(2):
                C[a, b] = corner_cov[i, a, b]
        C[0, 0] += g.corner2
        C[1, 1] += g.corner2
        mk[m] = CORNER
        _polar(corners[i, 0], corners[i, 1], C, Z[m], Rm[m])
        m += 1
    return _Measurements(mk[:m], Z[:m], Rm[:m], seg[:m])


@kernel
def _scan(x: np.ndarray, P: np.ndarray, n: int, kinds: np.ndarray, observed: tuple,
          door_z: np.ndarray, door_cov: np.ndarray, has_door: bool, gates: tuple,
          init_only: bool):
    """One scan's correction (§II-D), in place on x, P (capacity for every measurement to
    become a feature) and kinds: the doorway update (``door_z``, ``door_cov`` when
    ``has_door``), the association of the whole scan's features (``observed``, the fields
    of :class:`_Observed`), then the measurements one at a time — matched ones
    relinearised and gated again, far ones added (``gates``: the fields of
    :class:`_Gates`). P must be symmetric on entry; during the scan only its upper
    triangle is read and updated, and it is mirrored at the end (the symmetrisation: P
    exactly symmetric). With ``init_only`` (SLAM's start) every measurement is a new
    feature.

    Returns (n, kind, action, slot, interval) per used measurement: action 1 updated
    slot, 2 added at slot, 0 neither; interval the tangent coordinates of a line's
    segment after its update (for the secondary map).
    """
    f, g = _Observed(*observed), _Gates(*gates)
    ws = _Work(np.empty((2, 3)), np.empty((2, 2)), np.empty((2, x.size)),
               np.empty((2, x.size)))
    if has_door:
        z = np.empty(2)
        R = np.empty((2, 2))
        C = np.empty((2, 2))
        C[0, 0], C[0, 1] = door_cov[0, 0] + g.door2, door_cov[0, 1]
        C[1, 0], C[1, 1] = door_cov[1, 0], door_cov[1, 1] + g.door2
        _polar(door_z[0], door_z[1], C, z, R)
        _kalman(x, P, n, 3, z, R, _h_point(x, 3, ws.Hv, ws.Hf), ws, g.gate)
    zs = _measurements(f, g)
    m = zs.kind.size
    nf = (n - 5) // 2
    best = np.empty(m, np.int64)
    d2 = np.empty(m)
    for i in range(m):
        best[i], d2[i] = -1, np.inf
    if not init_only:
        _associate(x, P, kinds, nf, LINE, zs, ws, best, d2)
        _associate(x, P, kinds, nf, CORNER, zs, ws, best, d2)
    act = np.zeros(m, np.int64)
    slot = np.zeros(m, np.int64)
    iv = np.zeros((m, 2))
    for i in range(m):
        kind = zs.kind[i]
        if d2[i] <= g.gate:
            k = best[i]
            if _kalman(x, P, n, k, zs.z[i], zs.R[i], _h(kind, x, k, ws), ws, g.gate):
                act[i], slot[i] = 1, k
        elif d2[i] > g.new_gate:
            _add(x, P, n, kind, zs.z[i], zs.R[i])
            kinds[(n - 5) // 2] = kind
            act[i], slot[i] = 2, n
            n += 2
        if act[i] and kind == LINE:
            iv[i, 0], iv[i, 1] = _tangent_interval(x, slot[i], zs.seg[i])
    _mirror(P, n)
    return n, zs.kind, act, slot, iv


# ====================================================================== the filter

class Slam:
    """Sequential EKF SLAM of pose, doorway, lines and corners (paper §II-D)."""

    def __init__(self, params: SlamParams | None = None) -> None:
        self.p = params or SlamParams()
        fx, fy, fpsi = (float(v) for v in self.p.pose_floor)
        # the kernels' records, as the plain tuples they take (pipeline.kernels)
        self._noise = tuple(_Noise(*(float(v) for v in self.p.noise()), fx * fx, fy * fy,
                                   fpsi * fpsi))
        fr, fa = (float(v) for v in self.p.line_floor)
        self._gates = tuple(_Gates(float(self.p.min_line_length), fr * fr, fa * fa,
                                   float(self.p.corner_floor) ** 2,
                                   float(self.p.door_floor) ** 2,
                                   float(chi2.ppf(self.p.gate, 2)),
                                   float(chi2.ppf(self.p.new_gate, 2))))
        cap = 5 + 2 * self.p.capacity
        self._x = np.zeros(cap)
        self._P = np.zeros((cap, cap))
        self._kinds = np.zeros(self.p.capacity, np.int64)
        self._n = 0
        self._intervals: list[list[list[float]]] = []  # per feature (lines only used)
        self._no_door = (np.zeros(2), np.zeros((2, 2)))
        self._nu: tuple[float, float] | None = None  # the command model's (u, ω)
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
    def kinds(self) -> np.ndarray:
        """(m,) kind (``LINE`` or ``CORNER``) of each map feature, in order of detection."""
        return self._kinds[: (self._n - 5) // 2].copy()

    def _slots(self, kind: int) -> np.ndarray:
        return 5 + 2 * np.flatnonzero(self.kinds == kind)

    @property
    def lines(self) -> np.ndarray:
        """(k, 2) lines (r, α) of the map, in order of detection."""
        k = self._slots(LINE)
        return np.column_stack((self._x[k], self._x[k + 1])).reshape(-1, 2)

    @property
    def corners(self) -> np.ndarray:
        """(k, 2) corners (x, y) of the map, in order of detection."""
        k = self._slots(CORNER)
        return np.column_stack((self._x[k], self._x[k + 1])).reshape(-1, 2)

    @property
    def corner_covs(self) -> list[np.ndarray]:
        """The 2×2 covariance of each corner of :attr:`corners`."""
        return [self._P[k : k + 2, k : k + 2].copy() for k in self._slots(CORNER).tolist()]

    @property
    def segments(self) -> list[np.ndarray]:
        """Secondary map: for each line (same order as :attr:`lines`) its finite wall
        pieces, an array (k, 2, 2) of endpoints in the SLAM frame."""
        out = []
        for k in self._slots(LINE).tolist():
            r, a = self._x[k : k + 2]
            nrm = np.array([math.cos(a), math.sin(a)])
            tan = np.array([-nrm[1], nrm[0]])
            iv = np.array(self._intervals[(k - 5) // 2]).reshape(-1, 2)
            out.append(r * nrm + iv[..., None] * tan)
        return out

    # ------------------------------------------------------------------ buffers
    def _grow(self, extra: int) -> None:
        """Room for ``extra`` more state entries (doubling the buffers when needed)."""
        need = self._n + extra
        cap = self._x.size
        if need <= cap:
            return
        new = max(need, 2 * cap)
        x = np.zeros(new)
        P = np.zeros((new, new))
        kinds = np.zeros((new - 5 + 1) // 2, np.int64)
        x[: self._n] = self.x
        P[: self._n, : self._n] = self.P
        kinds[: self._kinds.size] = self._kinds
        self._x, self._P, self._kinds = x, P, kinds

    # ------------------------------------------------------------------ start
    def start(self, features: Features, doorway: Doorway) -> None:
        """Start SLAM at the first door detection: pose 0, zero pose covariance, the door
        and the scan's features initialised in that frame (§II-D)."""
        self._n = 5
        self._x[:] = 0.0
        self._P[:] = 0.0
        self._nu = None
        self._intervals = []
        self._x[3:5] = doorway.midpoint
        self._P[3:5, 3:5] = doorway.covariance + self.p.door_floor**2 * np.eye(2)
        self.started = True
        self._correct(features, None, init_only=True)

    # ------------------------------------------------------------------ predict
    def predict(self, u: float, w: float, dt: float) -> None:
        """Propagate the pose with eq. 2 from (u, ω) over ``dt`` (commands or encoders,
        per ``SlamParams.odometry``; commands through :meth:`command_velocity`); the map
        is static."""
        if not self.started:
            return
        if self.p.odometry == "command" and self.p.command_theta is not None:
            u, w = self.command_velocity(u, w, dt)
        _predict(self._x, self._P, self._n, float(u), float(w), float(dt), self._noise)

    def command_velocity(self, u_ref: float, w_ref: float, dt: float) -> tuple[float, float]:
        """The mean (u, ω) over the next ``dt`` of a chair driven by the commands
        (u_ref, ω_ref), by the dynamic model of ``SlamParams.command_theta``:

            θ1 u̇ = u_ref + θ3 ω² − θ4 u,    θ2 ω̇ = ω_ref − θ5 u ω − θ6 ω

        with the quadratic terms frozen at the period's start, each a first-order lag
        solved exactly: ``v(τ) = v∞ + (v0 − v∞) e^(−τ/T)``, mean over the period
        ``v∞ + (v0 − v∞) T/dt (1 − e^(−dt/T))``, ``T = θ1/θ4`` (≈ 0.37 s) and ``θ2/θ6``.
        The model's own (u, ω) are kept for the next period (no odometry is read). A
        command is not a velocity: the chair's speed lags it by ~0.4 s, by ~0.3 m/s when
        the chair accelerates at 0.8 m/s², and a chair that brakes hard coasts on for
        ~10 cm, which the prediction from the bare commands (the paper) misses.
        """
        t1, t2, t3, t4, t5, t6 = self.p.command_theta
        u0, w0 = self._nu if self._nu is not None else (
            u_ref / t4, w_ref / t6)  # at the start: at rest or in the commands' steady state
        u_inf = (u_ref + t3 * w0 * w0) / t4
        w_inf = (w_ref - t5 * u0 * w0) / t6
        out = []
        for v0, v_inf, T in ((u0, u_inf, t1 / t4), (w0, w_inf, t2 / t6)):
            e = math.exp(-dt / T)
            out.append((v_inf + (v0 - v_inf) * e, v_inf + (v0 - v_inf) * T / dt * (1.0 - e)))
        (u1, u_mean), (w1, w_mean) = out
        self._nu = (u1, w1)
        return u_mean, w_mean

    # ------------------------------------------------------------------ update
    def update(self, features: Features, doorway: Doorway | None = None) -> None:
        """Correct with one scan's features (and the doorway when it is seen), one
        measurement at a time; unmatched features are added to the map."""
        if not self.started:
            return
        self._correct(features, doorway, init_only=False)

    def _correct(self, f: Features, doorway: Doorway | None, init_only: bool) -> None:
        """Run :func:`_scan` on the buffers, then the bookkeeping of new features and the
        secondary map."""
        self._grow(2 * (f.rho.size + f.corners.shape[0]))
        dz, dc = self._no_door if doorway is None else (as_f64(doorway.midpoint),
                                                        as_f64(doorway.covariance))
        obs = _Observed(as_f64(f.rho), as_f64(f.alpha), as_f64(f.line_cov),
                        as_f64(f.endpoints), as_f64(f.corners), as_f64(f.corner_cov),
                        np.ascontiguousarray(f.corner_lines, np.int64))
        n, mk, act, slot, iv = _scan(self._x, self._P, self._n, self._kinds, tuple(obs), dz,
                                     dc, doorway is not None, self._gates, init_only)
        self._n = n
        for kind, a, k, (s0, s1) in zip(mk.tolist(), act.tolist(), slot.tolist(),
                                        iv.tolist(), strict=True):
            if a == 2:
                self._intervals.append([])
            if a and kind == LINE:
                self._extend(k, s0, s1)

    def _extend(self, k: int, s0: float, s1: float) -> None:
        """Add the tangent interval [s0, s1] of a measured segment to the secondary map of
        line slot k, merging overlapping (within 5 cm) intervals."""
        iv = self._intervals[(k - 5) // 2]
        iv.append([s0, s1])
        if len(iv) == 1:
            return
        iv.sort()
        merged = [iv[0]]
        for lo, hi in iv[1:]:
            if lo <= merged[-1][1] + 0.05:
                merged[-1][1] = max(merged[-1][1], hi)
            else:
                merged.append([lo, hi])
        iv[:] = merged
