"""Switching adaptive trajectory-tracking controller (paper §II-E 2–5).

After De La Cruz, Carelli & Bastos (2008), "Switching adaptive control of mobile robots",
ISIE08 (the paper's [23]), and Martins et al. (2008), Control Eng. Practice 16. Equation
numbers "(E1)…(E9)" below are those of this docstring; "§II-E k" is the paper's section.

Model (paper §II-E 1, ``twin.dynamics``). The control point h = (x, y) sits ``a`` ahead
of the axle; with ν = [u, ω]ᵀ::

    ḣ = J(ψ) ν,       J(ψ) = [[cos ψ, −a sin ψ], [sin ψ, a cos ψ]]                (E1)
    D ν̇ + (−θ3 ω² + θ4 u, θ5 u ω + θ6 ω)ᵀ = v_ref,   D = diag(θ1, θ2)              (E2)

i.e. ``v_ref = D ν̇ + T_a(ν) θ`` with T_a the paper's 2×6 matrix (θ1, θ2 columns zero).

Kinematics of the acceleration. Differentiating (E1): ḧ = J ν̇ + J̇ ν and
J̇ ν = ω [[−sin ψ, −a cos ψ], [cos ψ, −a sin ψ]] ν = N, the paper's N. With
M = J⁻¹ = [[cos ψ, sin ψ], [−sin ψ / a, cos ψ / a]] (det J = a)::

    ν̇ = M (ḧ − N)                                                                 (E3)

Control law (paper §II-E 2, typo corrected). Put e = h̃ = h_d − h and ė = ḣ_d − ḣ
(the paper prints ``K1 ḣ``; the error derivative is what the derivation needs)::

    v = ḧ_d + K1 ė + K2 e,        v_ref = D̂ M (v − N) + T_a θ̂                       (E4)

Closed-loop error. Insert (E3) into (E2): v_ref = D M(ḧ − N) + T_a θ. Define the 2×6
regressor T = [diag(M(ḧ − N)) | T_a(:, 2:6)], so that T θ = D M(ḧ − N) + T_a θ for any θ
(T11, T22 = M(ḧ − N) = ν̇, the paper's §II-E 3). Equating with (E4) and writing
θ̃ = θ̂ − θ::

    D̂ M (v − N) + T_a θ̂ = T θ = T θ̂ − T θ̃ = D̂ M (ḧ − N) + T_a θ̂ − T θ̃
    ⇒ D̂ M (v − ḧ) = −T θ̃  ⇒  ḧ = v + M⁻¹ D̂⁻¹ T θ̃
    ⇒ ë = ḧ_d − ḧ = −K1 ė − K2 e − M⁻¹ D̂⁻¹ T θ̃                                     (E5)

The last term is the model-mismatch term; with θ̂ = θ the error obeys the linear,
Hurwitz ë + K1 ė + K2 e = 0 (K1, K2 diagonal positive). In state form with
e_T = [e; ė] and Y = [0; M⁻¹ D̂⁻¹ T] (4×6)::

    ė_T = A_K e_T − Y θ̃,      A_K = [[0, I], [−K2, −K1]]                            (E6)

Lyapunov function and adaptive law (paper §II-E 3). P = Pᵀ > 0 solves
A_Kᵀ P + P A_K = −Q, Q = Qᵀ > 0 (``scipy.linalg.solve_continuous_lyapunov``). With θ
constant and K_A = K_Aᵀ > 0::

    V = e_Tᵀ P e_T + θ̃ᵀ K_A θ̃
    V̇ = e_Tᵀ (A_Kᵀ P + P A_K) e_T − 2 e_Tᵀ P Y θ̃ + 2 θ̃ᵀ K_A θ̂'
      = −e_Tᵀ Q e_T + 2 θ̃ᵀ (K_A θ̂' − Yᵀ P e_T)                                     (E7)

so the law θ̂' = K_A⁻¹ Yᵀ P e_T                                                     (E8)
gives V̇ = −e_Tᵀ Q e_T ≤ 0.

What is proved, and under which assumptions. (E7)–(E8) hold in continuous time, for the
model (E2) with θ constant, with no clip active (saturation breaks (E5)), no projection
reset, T built from the actual ν̇, and one K_A held fixed. Then V is non-increasing,
e_T and θ̃ stay bounded and (Barbalat, ė_T bounded) e_T → 0; θ̃ need not → 0 (that needs
persistent excitation). Nothing more is claimed for the scheme as it runs:

* Con = 3 freezes θ̂: V̇ = −e_Tᵀ Q e_T − 2 e_Tᵀ P Y θ̃ has no fixed sign while θ̃ ≠ 0,
  and V can grow. The dead zone gives what dead zones give in adaptive control: θ̂ does
  not drift on noise, and e_T leaves the set V_eT ≤ C_V3 only to re-enter Con = 2, where
  V decreases again — a bound near the dead zone's size, not e_T → 0. Only with θ̃ = 0
  is V_eT = e_Tᵀ P e_T alone a Lyapunov function in Con = 3 (V̇_eT = −e_Tᵀ Q e_T).
* Switching K_A makes V jump: by θ̃ᵀ (K_A2 − K_A1) θ̃ < 0 at Con 1 → 2 (K_A1⁻¹ < K_A2⁻¹
  means K_A1 > K_A2), and back up when a new trajectory sets Con := 1, which also makes
  e_T jump (a new h_d). Between switches V decreases in Con = 1 and 2; a common
  Lyapunov function across the switches is not shown.
* The loop runs at 0.1 s with held commands and an explicit Euler step of (E8): V
  decreases up to a residue of the sampling that shrinks with the period; with a clip
  active adaptation pauses (θ̂ frozen, as in Con = 3).

``tests/pipeline/test_control_lyapunov.py`` checks these along closed-loop runs of the θ
model: the full V (with the θ̃ term) non-increasing in Con = 2 up to a sampling residue
that shrinks with the period, V growing in Con = 3 with θ̃ ≠ 0, the jump at 1 → 2, and a
start with a large error where Con = 1 acts. ``tests/pipeline/test_control.py`` checks
V_eT with θ̃ = 0 in Con = 3.

ν̇ in discrete time. T needs the chair's actual acceleration ν̇ = M(ḧ − N). The loop runs
at 0.1 s with commands held, so ν̇ is not measured. Two choices (``Gains.accel_source``):

* ``"command"`` (the default): ν̇ ≈ ν̇_c = M(v − N), the acceleration the law (E4) asks
  for. By (E5) ν̇ − ν̇_c = D̂⁻¹ T θ̃, so T (hence Y θ̃ in (E6)) is exact to first order in
  θ̃ and the error is O(|θ̃|²); it has no delay and no differentiated encoder noise.
* ``"difference"``: a first-order low-pass (time constant ``accel_tau``) of the backward
  difference (ν_k − ν_{k−1}) / Δt of the measured speeds: what the chair did under the
  held command, so adaptation also absorbs the sampled-data mismatch, but half a period
  late and noisier. With the default gains it tracks the figure-eight worse than
  ``"command"`` (``tests/pipeline/test_control.py`` compares them).

Projection (paper §II-E 4). D̂⁻¹ in (E4)/(E8) needs θ̂1, θ̂2 away from 0. The paper resets
θ̂_i to its least plausible value l_i^paper when it falls to l_i^paper − ζ_i. Here
``Gains.l`` is the floor that must never be crossed (l = l^paper − ζ): after each update,
θ̂_i ≤ l_i ⇒ θ̂_i := l_i + ζ_i. If l_i + ζ_i ≤ θ_i (true), the reset moves θ̂_i towards θ_i,
so |θ̃_i| and V in (E7) decrease: stability is kept.

Switching (paper §II-E 5)::

    θ̂' = K_A1⁻¹ Yᵀ P e_T  (Con = 1),  K_A2⁻¹ Yᵀ P e_T  (Con = 2),  0  (Con = 3)         (E9)

Con := 1 when a new desired trajectory starts (``new_trajectory``); 1 → 2 the first time
e_T ∈ S_A = {‖e_T‖ ≤ s_A}; 2 → 3 when V_eT = e_Tᵀ P e_T ≤ C_V3; 3 → 2 when V_eT > C_V3.
K_A1⁻¹ < K_A2⁻¹: slow adaptation while the error is large keeps the accelerations low at
the start of a trajectory; Con = 3 is a dead zone that stops drift from noise. Con = 1 and
2 are (E8) with a positive K_A, so V decreases in each under the assumptions above; in
Con = 3 it need not, and V jumps at the switches (above, "What is proved").

Saturation. Commands are clipped to |u_ref| ≤ u_max, |ω_ref| ≤ w_max, and the commanded
accelerations ν̇_c to |u̇| ≤ du_max, |ω̇| ≤ dw_max before (E4). While any clip is active
(E5) does not hold, so adaptation is paused (no wind-up of θ̂).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import solve_continuous_lyapunov

from wheelchair_twin.twin.dynamics import THETA_55KG


def _diag(*values: float) -> np.ndarray:
    return np.diag(np.asarray(values, float))


def _adaptation_scale() -> np.ndarray:
    """Per-parameter shape of K_A⁻¹: diag(θ1², θ2², θ1²/10, θ1², θ2², θ2²) of the 55 kg θ.

    Y = [0; M⁻¹ D̂⁻¹ T] divides the u-row regressor by θ̂1 and the ω-row one by θ̂2, so the
    parameters of row r move at a rate ∝ 1/θ̂_r²; scaling their gains by θ_r² equalises
    the relative adaptation speed θ̂'_i / θ_i. θ3 (regressor ω², barely excited on
    ordinary paths) gets a tenth of that, so that noise does not make it drift.
    """
    t1, t2 = THETA_55KG[0] ** 2, THETA_55KG[1] ** 2
    return np.diag([t1, t2, t1 / 10, t1, t2, t2])


@dataclass
class Gains:
    """Controller gains and limits (SI units).

    Attributes:
        K1: 2×2 diagonal, velocity-error gain (1/s). Default 6·I with K2 = 9·I: the error
            (E5) is critically damped with ω_n = 3 rad/s, about a tenth of the 10 Hz
            loop's 31 rad/s Nyquist rate (a slower ω_n lets the sampled-data and model
            errors pile up along a path).
        K2: 2×2 diagonal, position-error gain (1/s²).
        Q: 4×4 positive definite, of the Lyapunov equation A_Kᵀ P + P A_K = −Q.
        KA1_inv: 6×6 diagonal adaptation gain K_A1⁻¹ of Con = 1 (slow, large errors):
            20 · ``_adaptation_scale()``.
        KA2_inv: 6×6 diagonal K_A2⁻¹ of Con = 2 (small errors), ten times KA1_inv:
            θ̂ converges within a lap of the figure-eight of
            ``tests/pipeline/test_control.py``; the explicit Euler step of (E8) at the
            0.1 s period bounds it (much larger gains make the stiff ω-row unstable).
        S_A: radius s_A of the set S_A = {‖e_T‖ ≤ s_A} (m, m/s mixed norm).
        C_V3: threshold on V_eT = e_Tᵀ P e_T of the dead zone Con = 3.
        l: (6,) floor of θ̂ (only θ̂1, θ̂2 are projected; others ignored).
        zeta: (6,) reset offset: θ̂_i ≤ l_i ⇒ θ̂_i := l_i + ζ_i.
        theta0: (6,) initial θ̂ (default: the 55 kg chair of Martins et al. 2008).
        u_max: |u_ref| limit (m/s); 1.2 m/s, a little above powered-wheelchair top speeds
            in indoor use (EN 12184 class A/B chairs: ≤ 6 km/h ≈ 1.67 m/s).
        w_max: |ω_ref| limit (rad/s).
        du_max, dw_max: limits of the commanded accelerations (m/s², rad/s²); safety clips
            above the comfort targets of ``pipeline.planning.trajectory.Limits``.
        switching: update Con by the switching logic (False: Con stays as set).
        accel_source: how ν̇ in T is obtained, "command" (default) or "difference"
            (module doc).
        accel_tau: low-pass time constant of the "difference" estimate (s).
    """

    K1: np.ndarray = field(default_factory=lambda: _diag(6.0, 6.0))
    K2: np.ndarray = field(default_factory=lambda: _diag(9.0, 9.0))
    Q: np.ndarray = field(default_factory=lambda: np.eye(4))
    KA1_inv: np.ndarray = field(default_factory=lambda: 20.0 * _adaptation_scale())
    KA2_inv: np.ndarray = field(default_factory=lambda: 200.0 * _adaptation_scale())
    S_A: float = 0.15
    C_V3: float = 2e-4
    l: np.ndarray = field(default_factory=lambda: np.array([0.1, 0.005, 0, 0, 0, 0], float))
    zeta: np.ndarray = field(
        default_factory=lambda: np.array([0.05, 0.005, 0, 0, 0, 0], float)
    )
    theta0: np.ndarray = field(default_factory=lambda: THETA_55KG.copy())
    u_max: float = 1.2
    w_max: float = 1.5
    du_max: float = 2.0
    dw_max: float = 4.0
    switching: bool = True
    accel_source: str = "command"
    accel_tau: float = 0.2

    def A_K(self) -> np.ndarray:
        """A_K = [[0, I], [−K2, −K1]] of the error dynamics (E6)."""
        return np.block([[np.zeros((2, 2)), np.eye(2)], [-self.K2, -self.K1]])

    def P(self) -> np.ndarray:
        """P = Pᵀ > 0 with A_Kᵀ P + P A_K = −Q (paper §II-E 3)."""
        # scipy solves A X + X Aᴴ = B; with A = A_Kᵀ this is A_Kᵀ X + X A_K = −Q.
        p = solve_continuous_lyapunov(self.A_K().T, -self.Q)
        return 0.5 * (p + p.T)


@dataclass(frozen=True)
class Reference:
    """Desired state of h at one time: h_d (m), ḣ_d (m/s), ḧ_d (m/s²), global frame."""

    h_d: np.ndarray
    dh_d: np.ndarray
    ddh_d: np.ndarray


def J_matrix(psi: float, a: float) -> np.ndarray:
    """J(ψ) with ḣ = J ν (E1)."""
    c, s = np.cos(psi), np.sin(psi)
    return np.array([[c, -a * s], [s, a * c]])


def M_matrix(psi: float, a: float) -> np.ndarray:
    """M = J(ψ)⁻¹ (paper §II-E 2)."""
    c, s = np.cos(psi), np.sin(psi)
    return np.array([[c, s], [-s / a, c / a]])


def N_vector(psi: float, u: float, w: float, a: float) -> np.ndarray:
    """N = J̇ ν (paper §II-E 2; derived in the module doc)."""
    c, s = np.cos(psi), np.sin(psi)
    return np.array([-u * w * s - a * w * w * c, u * w * c - a * w * w * s])


def Ta_matrix(u: float, w: float) -> np.ndarray:
    """T_a(ν), 2×6, with T_a θ = (−θ3 ω² + θ4 u, θ5 u ω + θ6 ω) (paper §II-E 2)."""
    return np.array([[0.0, 0.0, -w * w, u, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, u * w, w]])


@dataclass(frozen=True)
class _Law:
    """The constants of (E4), (E8) as plain floats (the law runs every 0.1 s on a few
    scalars, where numpy's per-call overhead would be most of its cost)."""

    K1: tuple[float, float, float, float]  # row-major 2×2
    K2: tuple[float, float, float, float]
    P: tuple[tuple[float, ...], ...]  # 4×4
    KA1_inv: tuple  # 6×6 as rows, or its diagonal (6 floats) when it is diagonal
    KA2_inv: tuple  # the same for Con = 2
    floor: tuple[float, float]  # l_1, l_2 of the projection
    reset: tuple[float, float]  # l_i + ζ_i
    S_A: float
    C_V3: float
    u_max: float
    w_max: float
    du_max: float
    dw_max: float
    accel_tau: float
    from_command: bool

    @classmethod
    def of(cls, g: Gains, P: np.ndarray) -> _Law:
        def flat(m) -> tuple[float, float, float, float]:
            m = np.asarray(m, float).reshape(2, 2)
            return (float(m[0, 0]), float(m[0, 1]), float(m[1, 0]), float(m[1, 1]))

        def gain(m) -> tuple:
            m = np.asarray(m, float)
            if np.array_equal(m, np.diag(np.diag(m))):
                return tuple(np.diag(m).tolist())
            return tuple(tuple(row) for row in m.tolist())

        l, zeta = np.asarray(g.l, float), np.asarray(g.zeta, float)
        return cls(flat(g.K1), flat(g.K2), tuple(tuple(row) for row in P.tolist()),
                   gain(g.KA1_inv), gain(g.KA2_inv), (float(l[0]), float(l[1])),
                   (float(l[0] + zeta[0]), float(l[1] + zeta[1])),
                   float(g.S_A), float(g.C_V3), float(g.u_max), float(g.w_max),
                   float(g.du_max), float(g.dw_max), float(g.accel_tau),
                   g.accel_source == "command")


def _clip(v: float, lim: float) -> float:
    return -lim if v < -lim else (lim if v > lim else v)


def _floats(v) -> list[float]:
    return v.tolist() if isinstance(v, np.ndarray) else [float(x) for x in v]


def _times(gain: tuple, v: list[float]) -> list[float]:
    """``gain @ v`` of a 6×6 gain kept as rows, or as its diagonal."""
    if not isinstance(gain[0], tuple):
        return [g * x for g, x in zip(gain, v, strict=True)]
    return [sum(g * x for g, x in zip(row, v, strict=True)) for row in gain]


class AdaptiveController:
    """The switching adaptive tracking controller (E4), (E8), (E9), with projection.

    Call ``command`` once per control period with the measured pose of h and speeds.

    Args:
        gains: ``Gains``, only read (assign a new one to ``controller.gains`` to retune:
            P and the law's constants are derived again).
        a: distance of the control point h ahead of the axle (m); paper §III: 0.7 m.
    """

    def __init__(self, gains: Gains | None = None, a: float = 0.7) -> None:
        self.gains = gains if gains is not None else Gains()
        self.a = float(a)
        self.adapt = True
        self._theta = np.asarray(self.gains.theta0, float).copy()
        self._mode = 1
        self._nu_prev: tuple[float, float] | None = None
        self._accel = (0.0, 0.0)
        self.last_V: float = float("nan")
        self.last_e_T: np.ndarray = np.zeros(4)
        self.saturated = False

    @property
    def gains(self) -> Gains:
        """The gains (E4), (E8), (E9) and limits in use."""
        return self._gains

    @gains.setter
    def gains(self, value: Gains) -> None:
        self._gains = value
        self._P = value.P()
        self._law = _Law.of(value, self._P)

    # ---- state -------------------------------------------------------------------------
    @property
    def theta_hat(self) -> np.ndarray:
        """Current θ̂ (6,), a copy."""
        return self._theta.copy()

    @theta_hat.setter
    def theta_hat(self, value: np.ndarray) -> None:
        self._theta = np.asarray(value, float).copy()

    @property
    def mode(self) -> int:
        """Con ∈ {1, 2, 3} of the switching scheme (E9)."""
        return self._mode

    @mode.setter
    def mode(self, value: int) -> None:
        if value not in (1, 2, 3):
            raise ValueError(f"Con must be 1, 2 or 3, got {value!r}")
        self._mode = int(value)

    @property
    def P(self) -> np.ndarray:
        """The Lyapunov matrix P (4×4)."""
        return self._P.copy()

    def new_trajectory(self) -> None:
        """A new desired trajectory starts: Con := 1 (paper §II-E 5)."""
        self._mode = 1

    def reset(self) -> None:
        """Back to θ̂0, Con = 1, no velocity history."""
        self._theta = np.asarray(self.gains.theta0, float).copy()
        self._mode = 1
        self._nu_prev = None
        self._accel = (0.0, 0.0)

    # ---- the law -----------------------------------------------------------------------
    def lyapunov(self, e_T: np.ndarray) -> float:
        """V_eT = e_Tᵀ P e_T."""
        return float(e_T @ self._P @ e_T)

    def command(
        self,
        t: float,
        pose_h: np.ndarray,
        u: float,
        w: float,
        ref: Reference,
        dt: float,
    ) -> tuple[float, float]:
        """(u_ref, ω_ref) for the next period ``dt`` (m/s, rad/s).

        The law of the module doc written out on scalars: J, M, N and T_a as in
        :func:`J_matrix`, :func:`M_matrix`, :func:`N_vector`, :func:`Ta_matrix`.

        Args:
            t: time (s); unused by the law, kept for logging symmetry.
            pose_h: (x, y, ψ) of the control point h in the global frame (m, m, rad).
            u, w: measured forward speed (m/s) and yaw rate (rad/s), e.g. encoders.
            ref: desired h_d, ḣ_d, ḧ_d at ``t`` (global frame).
            dt: control period (s), the step of the adaptive-law integration.
        """
        law = self._law
        x, y, psi = _floats(pose_h)
        u, w = float(u), float(w)
        a = self.a
        c, s = math.cos(psi), math.sin(psi)
        hd_x, hd_y = _floats(ref.h_d)
        dhd_x, dhd_y = _floats(ref.dh_d)
        ddhd_x, ddhd_y = _floats(ref.ddh_d)
        # ḣ from the measured ν (E1); e = h_d − h, ė = ḣ_d − ḣ; e_T = [e; ė]
        e_T = (hd_x - x, hd_y - y, dhd_x - (c * u - a * s * w), dhd_y - (s * u + a * c * w))
        Pe = [sum(pij * ej for pij, ej in zip(row, e_T, strict=True)) for row in law.P]
        V = sum(ei * pei for ei, pei in zip(e_T, Pe, strict=True))
        self.last_e_T, self.last_V = np.array(e_T), V

        # switching logic (E9)
        if self.gains.switching:
            if self._mode == 1 and math.sqrt(sum(v * v for v in e_T)) <= law.S_A:
                self._mode = 2
            if self._mode == 2 and V <= law.C_V3:
                self._mode = 3
            elif self._mode == 3 and V > law.C_V3:
                self._mode = 2

        # v = ḧ_d + K1 ė + K2 e and ν̇_c = M (v − N) (E4), clipped
        e0, e1, de0, de1 = e_T
        k1, k2 = law.K1, law.K2
        v0 = ddhd_x + (k1[0] * de0 + k1[1] * de1) + (k2[0] * e0 + k2[1] * e1)
        v1 = ddhd_y + (k1[2] * de0 + k1[3] * de1) + (k2[2] * e0 + k2[3] * e1)
        n0, n1 = -u * w * s - a * w * w * c, u * w * c - a * w * w * s  # N = J̇ ν
        r0, r1 = v0 - n0, v1 - n1
        ud_c, wd_c = c * r0 + s * r1, (-s * r0 + c * r1) / a
        clipped = abs(ud_c) > law.du_max or abs(wd_c) > law.dw_max
        ud_c, wd_c = _clip(ud_c, law.du_max), _clip(wd_c, law.dw_max)
        th = self._theta.tolist()
        # v_ref = D̂ ν̇_c + T_a θ̂ (E4), clipped
        u_ref = th[0] * ud_c + (-w * w * th[2] + u * th[3])
        w_ref = th[1] * wd_c + (u * w * th[4] + w * th[5])
        clipped = clipped or abs(u_ref) > law.u_max or abs(w_ref) > law.w_max
        u_ref, w_ref = _clip(u_ref, law.u_max), _clip(w_ref, law.w_max)
        self.saturated = clipped

        # ν̇ for the regressor T (module doc)
        if self._nu_prev is not None and dt > 0:
            alpha = dt / (law.accel_tau + dt)
            (pu, pw), (au, aw) = self._nu_prev, self._accel
            self._accel = (au + alpha * ((u - pu) / dt - au), aw + alpha * ((w - pw) / dt - aw))
        self._nu_prev = (u, w)
        ud, wd = (ud_c, wd_c) if law.from_command else self._accel

        if self.adapt and self._mode != 3 and not clipped and dt > 0:
            # θ̂' = K_A⁻¹ Yᵀ P e_T with Y = [0; M⁻¹ D̂⁻¹ T] (E8): Yᵀ P e_T = Y_lowᵀ q,
            # q the lower half of P e_T; the columns of Y_low are J (T_j / θ̂_{1,2})
            q0, q1 = Pe[2], Pe[3]
            T0 = (ud, 0.0, -w * w, u, 0.0, 0.0)  # T = [diag(ν̇) | T_a(:, 2:6)]
            T1 = (0.0, wd, 0.0, 0.0, u * w, w)
            grad = []
            for t0j, t1j in zip(T0, T1, strict=True):
                y0, y1 = t0j / th[0], t1j / th[1]
                grad.append((c * y0 - a * s * y1) * q0 + (s * y0 + a * c * y1) * q1)
            rate = _times(law.KA1_inv if self._mode == 1 else law.KA2_inv, grad)
            th = [ti + dt * ri for ti, ri in zip(th, rate, strict=True)]  # explicit Euler
            self._theta = np.array(self._project(th))
        return u_ref, w_ref

    def _project(self, th: list[float]) -> list[float]:
        """Projection of θ̂1, θ̂2 (paper §II-E 4, module doc)."""
        for i in (0, 1):
            if th[i] <= self._law.floor[i]:
                th[i] = self._law.reset[i]
        return th
