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
gives V̇ = −e_Tᵀ Q e_T ≤ 0: e_T, θ̃ bounded, and (Barbalat, ė_T bounded) e_T → 0.
With θ̂ exact (θ̃ = 0) and no adaptation, V_eT = e_Tᵀ P e_T alone is a Lyapunov function
with V̇_eT = −e_Tᵀ Q e_T; ``tests/pipeline/test_control.py`` checks it in the ideal model.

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
the start of a trajectory; Con = 3 is a dead zone that stops drift from noise. Each mode is
(E8) with a positive K_A, or θ̂ frozen, so V is non-increasing in each.

Saturation. Commands are clipped to |u_ref| ≤ u_max, |ω_ref| ≤ w_max, and the commanded
accelerations ν̇_c to |u̇| ≤ du_max, |ω̇| ≤ dw_max before (E4). While any clip is active
(E5) does not hold, so adaptation is paused (no wind-up of θ̂).
"""

from __future__ import annotations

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


class AdaptiveController:
    """The switching adaptive tracking controller (E4), (E8), (E9), with projection.

    Call ``command`` once per control period with the measured pose of h and speeds.

    Args:
        gains: ``Gains`` (copied; change ``controller.gains`` to retune).
        a: distance of the control point h ahead of the axle (m); paper §III: 0.7 m.
    """

    def __init__(self, gains: Gains | None = None, a: float = 0.7) -> None:
        self.gains = gains if gains is not None else Gains()
        self.a = float(a)
        self.adapt = True
        self._P = self.gains.P()
        self._theta = np.asarray(self.gains.theta0, float).copy()
        self._mode = 1
        self._nu_prev: np.ndarray | None = None
        self._accel = np.zeros(2)
        self.last_V: float = float("nan")
        self.last_e_T: np.ndarray = np.zeros(4)
        self.saturated = False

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
        self._accel = np.zeros(2)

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

        Args:
            t: time (s); unused by the law, kept for logging symmetry.
            pose_h: (x, y, ψ) of the control point h in the global frame (m, m, rad).
            u, w: measured forward speed (m/s) and yaw rate (rad/s), e.g. encoders.
            ref: desired h_d, ḣ_d, ḧ_d at ``t`` (global frame).
            dt: control period (s), the step of the adaptive-law integration.
        """
        g = self.gains
        x, y, psi = (float(v) for v in pose_h)
        a = self.a
        nu = np.array([u, w], float)
        h = np.array([x, y])
        dh = J_matrix(psi, a) @ nu  # ḣ from measured ν (E1)
        e = np.asarray(ref.h_d, float) - h
        de = np.asarray(ref.dh_d, float) - dh
        e_T = np.concatenate([e, de])
        V = self.lyapunov(e_T)
        self.last_e_T, self.last_V = e_T, V

        # switching logic (E9)
        if g.switching:
            if self._mode == 1 and np.linalg.norm(e_T) <= g.S_A:
                self._mode = 2
            if self._mode == 2 and V <= g.C_V3:
                self._mode = 3
            elif self._mode == 3 and V > g.C_V3:
                self._mode = 2

        M = M_matrix(psi, a)
        N = N_vector(psi, u, w, a)
        v = np.asarray(ref.ddh_d, float) + g.K1 @ de + g.K2 @ e  # (E4)
        nu_dot_c = M @ (v - N)
        lim = np.array([g.du_max, g.dw_max])
        clipped = bool(np.any(np.abs(nu_dot_c) > lim))
        nu_dot_c = np.clip(nu_dot_c, -lim, lim)
        th = self._theta
        v_ref = np.array([th[0], th[1]]) * nu_dot_c + Ta_matrix(u, w) @ th  # (E4)
        vlim = np.array([g.u_max, g.w_max])
        clipped |= bool(np.any(np.abs(v_ref) > vlim))
        v_ref = np.clip(v_ref, -vlim, vlim)
        self.saturated = clipped

        # ν̇ for the regressor T (module doc)
        if self._nu_prev is not None and dt > 0:
            diff = (nu - self._nu_prev) / dt
            alpha = dt / (g.accel_tau + dt)
            self._accel = self._accel + alpha * (diff - self._accel)
        self._nu_prev = nu
        nu_dot = nu_dot_c if g.accel_source == "command" else self._accel

        if self.adapt and self._mode != 3 and not clipped and dt > 0:
            gain = g.KA1_inv if self._mode == 1 else g.KA2_inv
            T = Ta_matrix(u, w)
            T[0, 0], T[1, 1] = nu_dot
            Y_low = np.linalg.inv(M) @ (T / np.array([[th[0]], [th[1]]]))  # M⁻¹ D̂⁻¹ T
            PY = self._P[:, 2:] @ Y_low  # P Y with Y = [0; Y_low]
            self._theta = th + dt * (gain @ (PY.T @ e_T))  # (E8), explicit Euler
            self._project()
        return float(v_ref[0]), float(v_ref[1])

    def _project(self) -> None:
        """Projection of θ̂1, θ̂2 (paper §II-E 4, module doc)."""
        g = self.gains
        for i in (0, 1):
            if self._theta[i] <= g.l[i]:
                self._theta[i] = g.l[i] + g.zeta[i]
