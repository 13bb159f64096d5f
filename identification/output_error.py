"""Output-error estimator: θ (and the input delay) by Gauss–Newton on the simulated log.

Problem (issue 3 item 3b, issue 12 item 1; the model of paper §II-E 1). For the segments s
with their command signals on the shooting grid (:mod:`identification.grid`: commands in
continuous time, switching at their own stamps shifted by the delay d), the parameters are
p = (θ1…θ6, d, x_{1,0}, …, x_{S,0}) — the delay only when it is estimated, x_{s,0} the
state at each segment's first node — and the estimate minimises

    ½ Σ_k Σ_c ( y_{k,c} − ŷ_{k,c}(p) )² / w_c²
    s.t. θ1, θ2, θ4, θ6 ≥ ε > 0,   d_min ≤ d ≤ d_max,

where ŷ is the model simulated over the grid by casadi (RK4,
:func:`identification.model.shoot`), measured at the node (or as the mean over the encoder
window) and w_c a per-channel noise scale (u, ω). The θ model is contractive for θ > 0
(both velocity modes decay), so the simulation from the segment's initial state is well
conditioned over any length and a single-shooting Gauss–Newton converges from the
least-squares start; its Jacobian is casadi's exact forward sensitivity of the RK4
simulation, including ∂ŷ/∂d (the switch nodes move with d). Steps are Levenberg–Marquardt
(Marquardt scaling, Nielsen's damping update) on the normal equations, kept inside the
bounds by a fraction-to-the-boundary rule; when d moves, the grid is rebuilt for the new
switch times before the step is judged. Stop: the relative change of every parameter below
``REL_STEP`` or of the cost below ``REL_GAIN`` (*converged*), or the iteration limit, the
time limit (*not converged*); a signal noted by :mod:`twin.interrupts` stops it at the next
iteration.

The noise scales start from the residuals of the starting point and are re-estimated
from the converged residuals; when they moved by more than a factor 1.5 the problem is
solved again from there. The last simulation is kept, so a new scale or the residuals after
a Jacobian cost nothing: a solve runs one sensitivity simulation per accepted step, plus
the start's and the final curvature's (``OutputErrorResult.simulations``).

Why this loop and not casadi's ``nlpsol``: the same problem (the bench's 3000-sample log, d
known, the weights of the least-squares start; :func:`pipeline.bench.identification.
solver_comparison`, one core of the shared development machine, 2026-12-15) solved with
the Gauss–Newton Hessian JᵀJ and the gradient Jᵀr from the same casadi sensitivity
Functions: this loop 5 iterations, 6 sensitivity and 5 residual simulations, 0.27–0.44 s;
IPOPT 11 iterations, 24 sensitivity simulations (its gradient and Hessian callbacks each
simulate) and 24 residual ones, 1.0–1.2 s; ``sqpmethod`` (qrqp) 7 iterations, 15 and 10,
0.68–0.70 s, ending in ``Search_Direction_Becomes_Too_Small``; IPOPT with casadi's own AD
of the simulation graph 3.0–3.1 s — all at the same θ (error 7.09e-4). Besides being the
fastest, the loop rebuilds the grid when d moves a switch node past a measurement, which a
fixed NLP cannot express. casadi remains the engine: the model, the simulation and every
derivative are its Functions and its algorithmic differentiation; the loop only solves the
small normal equations (θ, d and two states a segment, by a Schur complement).

Intervals from the curvature (Gauss–Newton, e.g. Ljung 1999 §9.3): with J the Jacobian of
the weighted predictions the covariance of p is the sandwich

    Cov(p) = (JᵀJ)⁻¹ B (JᵀJ)⁻¹ · N/(N − p),

B the heteroskedasticity-and-autocorrelation-consistent (HAC) estimate of the scores'
covariance (Newey & West 1987, :func:`covariance`): for white residuals with w_c = σ̂_c it
is the familiar σ̂² (JᵀJ)⁻¹, and when model error colours them (a twin, a real chair) the
intervals widen as they should instead of claiming a precision the model does not have.
θ̂ ± t_{0.975, N−p} · sd. A normal matrix whose smallest scaled
eigenvalue is below ``RANK_TOL`` of the largest has no honest interval: the result says
so (``degenerate``) and names the parameters of that direction.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.stats import t as student_t

from wheelchair_twin.identification.grid import Grid, build_grid
from wheelchair_twin.identification.logs import Segment
from wheelchair_twin.identification.model import (
    D_COL,
    Shot,
    predict,
    predict_jacobian,
    shoot,
    step_length,
)
from wheelchair_twin.twin import interrupts

#: Lower bound on θ1, θ2, θ4, θ6 (the physical bounds θ > 0).
EPS = 1e-4
#: Default range of the input delay (s): a clock offset of −50 ms to a half-second dead
#: time (real chairs: 0.05–0.3 s).
DELAY_BOUNDS = (-0.05, 0.5)
#: Convergence: every parameter's relative step, or the cost's relative decrease, below.
REL_STEP = 1e-10
REL_GAIN = 1e-15
#: Scaled normal matrices with λ_min/λ_max below this are rank deficient.
RANK_TOL = 1e-10
#: Shortest Bartlett bandwidth of the HAC covariance (s): the chair's slow time constant
#: θ1/θ4 is about 0.4 s, model error colours the residuals over about that long.
HAC_SECONDS = 1.0
NAMES = ("θ1", "θ2", "θ3", "θ4", "θ5", "θ6", "delay")
POSITIVE = np.array([True, True, False, True, False, True])


class SolveStopped(Exception):
    """The time limit ran out (the caller decides what to report)."""


@dataclass
class OutputErrorResult:
    """θ, the delay, their covariance and intervals, and what the solver did.

    ``cov`` is 7×7 over (θ1…θ6, d); the d row and column are zero when d was given.
    ``status``: ``"converged"``, ``"iteration limit"`` or ``"time limit"``.
    ``simulations``: how many simulations of the grid the solve ran, residuals only and
    with the sensitivities.
    """

    theta: np.ndarray
    cov: np.ndarray
    ci95: np.ndarray
    delay: float
    delay_ci95: tuple[float, float] | None
    x0: list[np.ndarray]
    sigma: np.ndarray
    n_samples: int
    dof: int
    step: float
    status: str
    iterations: int
    grid: Grid
    shot: Shot
    degenerate: list[str] = field(default_factory=list)
    simulations: dict[str, int] = field(default_factory=dict)

    @property
    def converged(self) -> bool:
        return self.status == "converged"

    # the name the results have always had
    @property
    def solver_status(self) -> str:
        return self.status


class _Problem:
    """Residuals and Jacobian of the weighted output error for a parameter vector."""

    def __init__(self, segments: list[Segment], window: float, delay: float,
                 estimate_delay: bool, h_max: float, encoder_step: float = 0.0) -> None:
        self.segments = segments
        self.window = window
        self.est = estimate_delay
        self.h_max = h_max
        self.encoder_step = encoder_step
        self.grid = build_grid(segments, window, delay, moving_switches=estimate_delay,
                               encoder_step=encoder_step)
        self.n_seg = self.grid.n_segments
        self.nd = 1 if estimate_delay else 0
        self.delay = delay
        self._last: tuple | None = None
        #: simulations run: residuals only, and with the sensitivities (the costly kind)
        self.simulations = {"residuals": 0, "jacobians": 0}

    @property
    def n_params(self) -> int:
        return 6 + self.nd + 2 * self.n_seg

    def unpack(self, p: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
        th = p[:6]
        d = float(p[6]) if self.est else self.delay
        x0 = p[6 + self.nd:].reshape(-1, 2)
        return th, d, x0

    def grid_for(self, d: float) -> Grid:
        if self.est and d != self.grid.delay:
            self.grid = build_grid(self.segments, self.window, d, moving_switches=True,
                                   encoder_step=self.encoder_step)
        return self.grid

    def evaluate(self, p: np.ndarray, scale: np.ndarray, derivs: bool):
        """(weighted residuals (K, 2), :class:`Jacobian` or None, shot, grid).

        The last simulation is kept: the same p again (the residuals after the Jacobian,
        another noise scale) simulates nothing.
        """
        key = p.tobytes()
        last = self._last
        if last is None or last[0] != key or (derivs and last[2] is None):
            th, d, x0 = self.unpack(p)
            grid = self.grid_for(d)
            shot = shoot(th, grid, x0, derivs=derivs, h=step_length(th, self.h_max),
                         wrt_delay=self.est)
            self.simulations["jacobians" if derivs else "residuals"] += 1
            Jy = predict_jacobian(grid, shot) if derivs else None
            last = self._last = (key, grid.Y - predict(grid, shot), Jy, shot, grid)
        _, e, Jy, shot, grid = last
        r = e / scale
        if not derivs:
            return r, None, shot, grid
        Jy = Jy / scale[None, :, None]  # (K, 2, 9)
        cols = list(range(6)) + ([D_COL] if self.est else [])
        seg = np.repeat(np.arange(grid.n_segments), np.diff(grid.meas_seg))
        return r, Jacobian(-Jy[:, :, cols], -Jy[:, :, 7:9], seg, grid.n_segments), shot, grid


@dataclass
class Jacobian:
    """∂r/∂p in blocks: ``glob`` (K, 2, q) for θ (and d), ``local`` (K, 2, 2) for the
    initial state of the measurement's segment ``seg`` (K,). The normal equations have an
    arrow structure (a dense q×q block, one 2×2 block a segment) and are solved by the
    Schur complement on θ, so many segments cost no more than one."""

    glob: np.ndarray
    local: np.ndarray
    seg: np.ndarray
    n_seg: int

    def normal(self, r: np.ndarray):
        """(A_θθ, A_θx (S, q, 2), A_xx (S, 2, 2), g_θ, g_x (S, 2)) of JᵀJ and Jᵀr."""
        q = self.glob.shape[2]
        Att = np.einsum("kci,kcj->ij", self.glob, self.glob)
        gt = np.einsum("kci,kc->i", self.glob, r)
        Atx = self._per_segment(np.einsum("kci,kcj->kij", self.glob, self.local))
        Axx = self._per_segment(np.einsum("kci,kcj->kij", self.local, self.local))
        gx = self._per_segment(np.einsum("kci,kc->ki", self.local, r))
        return Att, Atx.reshape(-1, q, 2), Axx, gt, gx

    def _per_segment(self, x: np.ndarray) -> np.ndarray:
        """Sums of the rows of ``x`` over each segment (rows sorted by segment)."""
        out = np.zeros((self.n_seg, *x.shape[1:]))
        if x.shape[0] == 0:
            return out
        counts = np.bincount(self.seg, minlength=self.n_seg)
        starts = np.r_[0, np.cumsum(counts)[:-1]]
        full = counts > 0
        out[full] = np.add.reduceat(x, starts[full], axis=0)
        return out


def _solve(Att, Atx, Axx, gt, gx, mu: float):
    """(Δθ, Δx (S, 2)) of (A + μ diag A) Δ = −g by the Schur complement on θ; raises
    LinAlgError when singular."""
    dt = np.diag(Att).copy()
    dx = np.diagonal(Axx, axis1=1, axis2=2).copy()
    big = max(float(np.max(dt)) if dt.size else 0.0, float(np.max(dx)) if dx.size else 0.0)
    floor = 1e-12 * max(big, 1e-300)
    Att = Att + mu * np.diag(np.maximum(dt, floor))
    Axx = Axx + mu * np.einsum("si,ij->sij", np.maximum(dx, floor), np.eye(2))
    Axx_inv = np.linalg.inv(Axx)
    M = np.einsum("sqa,sab->sqb", Atx, Axx_inv)  # A_θx A_xx⁻¹
    S = Att - np.einsum("sqb,spb->qp", M, Atx)
    rhs = gt - np.einsum("sqb,sb->q", M, gx)
    d_th = np.linalg.solve(S, -rhs)
    d_x = -np.einsum("sab,sb->sa", Axx_inv, gx + np.einsum("sqa,q->sa", Atx, d_th))
    return d_th, d_x


def _quad(Att, Atx, Axx, d_th, d_x) -> float:
    """Δᵀ A Δ in blocks."""
    return float(d_th @ Att @ d_th + 2 * np.einsum("q,sqa,sa->", d_th, Atx, d_x)
                 + np.einsum("sa,sab,sb->", d_x, Axx, d_x))


def _bounds(problem: _Problem, delay_bounds: tuple[float, float]):
    P = problem.n_params
    lb = np.full(P, -np.inf)
    ub = np.full(P, np.inf)
    lb[:6] = np.where(POSITIVE, EPS, -np.inf)
    if problem.est:
        lb[6], ub[6] = delay_bounds
    return lb, ub


def _fraction_to_boundary(p: np.ndarray, dp: np.ndarray, lb: np.ndarray,
                          ub: np.ndarray) -> float:
    """Largest α ≤ 1 that keeps p + α dp at least 10 % of the way from each bound."""
    alpha = 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        lo = np.where(dp < 0, 0.9 * (lb - p) / dp, np.inf)
        hi = np.where(dp > 0, 0.9 * (ub - p) / dp, np.inf)
    alpha = min(alpha, float(np.nanmin(lo)), float(np.nanmin(hi)))
    return max(alpha, 0.0)


def _levenberg_marquardt(problem: _Problem, p: np.ndarray, scale: np.ndarray,
                         lb: np.ndarray, ub: np.ndarray, *, max_iter: int,
                         deadline: float | None,
                         progress: Callable[[int, float], None] | None):
    """Minimise ½‖r(p)‖² within the bounds; (p, status, iterations)."""
    r, J, _, _ = problem.evaluate(p, scale, True)
    cost = 0.5 * float(np.sum(r * r))
    mu = 1e-3
    nu = 2.0
    q = 6 + problem.nd
    status = "iteration limit"
    it = 0
    for it in range(1, max_iter + 1):
        interrupts.raise_if_pending()  # a Ctrl-C that a library swallowed stops here
        if deadline is not None and time.monotonic() > deadline:
            status = "time limit"
            break
        Att, Atx, Axx, gt, gx = J.normal(r)
        accepted = False
        for _ in range(30):
            try:
                d_th, d_x = _solve(Att, Atx, Axx, gt, gx, mu)
            except np.linalg.LinAlgError:
                mu *= nu
                nu *= 2.0
                continue
            dp = np.concatenate((d_th, d_x.ravel()))
            alpha = _fraction_to_boundary(p, dp, lb, ub)
            dp = alpha * dp
            pred = -(float(gt @ dp[:q] + gx.ravel() @ dp[q:])
                     + 0.5 * _quad(Att, Atx, Axx, dp[:q], dp[q:].reshape(-1, 2)))
            p_new = p + dp
            r_new, _, _, _ = problem.evaluate(p_new, scale, False)
            cost_new = 0.5 * float(np.sum(r_new * r_new))
            rho = (cost - cost_new) / pred if pred > 0 else -1.0
            if np.isfinite(cost_new) and cost_new < cost and rho > 0:
                mu *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
                nu = 2.0
                accepted = True
                break
            mu *= nu
            nu *= 2.0
        if not accepted:
            status = "converged"  # no step decreases the cost: a (local) minimum
            break
        rel = np.abs(dp) / np.maximum(np.abs(p), 1e-3)
        gain = (cost - cost_new) / max(cost, 1e-300)
        p = p_new
        cost = cost_new
        r, J, _, _ = problem.evaluate(p, scale, True)
        if progress is not None:
            progress(it, cost)
        if float(np.max(rel)) < REL_STEP or gain < REL_GAIN:
            status = "converged"
            break
    return p, status, it


def _polish(problem: _Problem, p: np.ndarray, scale: np.ndarray, lb: np.ndarray,
            ub: np.ndarray, steps: int = 3) -> np.ndarray:
    """Undamped Gauss–Newton steps at the minimum, taken while tiny (relative < 1e-6):
    there the cost no longer resolves the parameters (its change is below its rounding),
    but the linearised normal equations still do, so the estimate is the stationary point
    itself and not wherever the cost test happened to stop. The Jacobian is the one at
    the minimum (over steps this small it does not change to the digits that matter), the
    residuals are re-simulated after each step."""
    r, J, _, _ = problem.evaluate(p, scale, True)
    for _ in range(steps):
        try:
            d_th, d_x = _solve(*J.normal(r), 0.0)
        except np.linalg.LinAlgError:
            break
        dp = np.concatenate((d_th, d_x.ravel()))
        rel = float(np.max(np.abs(dp) / np.maximum(np.abs(p), 1e-3)))
        if not rel < 1e-6 or _fraction_to_boundary(p, dp, lb, ub) < 1.0:
            break
        p = p + dp
        r, _, _, _ = problem.evaluate(p, scale, False)
        if rel < 1e-13:
            break
    return p


def _initial_state(grid: Grid) -> np.ndarray:
    """The first measurement of each segment as its initial state."""
    out = np.zeros((grid.n_segments, 2))
    for s in range(grid.n_segments):
        a, b = grid.meas_seg[s], grid.meas_seg[s + 1]
        if b > a:
            out[s] = grid.Y[a]
    return out


def _scales(problem: _Problem, p: np.ndarray) -> np.ndarray:
    r, _, _, _ = problem.evaluate(p, np.ones(2), False)
    return np.maximum(np.sqrt(np.mean(r**2, axis=0)), 1e-6)


def hac_lags(grid: Grid) -> int:
    """Bartlett bandwidth (samples) of the HAC covariance: the Newey–West rule
    ⌊4 (n/100)^(2/9)⌋ or ``HAC_SECONDS`` of samples, whichever is longer."""
    n = max(grid.n_meas, 1)
    dt = float(np.median(np.diff(grid.times[grid.meas_node]))) if n > 1 else 0.1
    nw = int(4 * (n / 100.0) ** (2.0 / 9.0))
    return max(1, nw, int(np.ceil(HAC_SECONDS / max(dt, 1e-6))))


def covariance(J: Jacobian, r: np.ndarray, meas_seg: np.ndarray, lags: int
               ) -> tuple[np.ndarray, np.ndarray]:
    """HAC sandwich covariance of θ (and d) and the scaled Schur complement's eigenvalues.

    ``J`` and ``r`` (K, 2) are the weighted Jacobian and residuals. The segments' initial
    states are nuisance parameters: with S = A_θθ − Σ_s A_θx A_xx⁻¹ A_xθ (the normal matrix
    of θ with them eliminated) the score of measurement k is g_k = J_θkᵀ r_k −
    A_θx A_xx⁻¹ J_xkᵀ r_k, and the middle of the sandwich is Newey & West's (1987)
    B = Σ_{|l| ≤ L} w_l Γ_l, Γ_l = Σ_k g_k g_{k+l}ᵀ within each segment, Bartlett weights
    w_l = 1 − |l|/(L+1): honest intervals when model error colours the residuals, the usual
    σ̂² S⁻¹ (up to sampling noise) when they are white. Cov = S⁻¹ B S⁻¹ · N/(N − p).
    """
    Att, Atx, Axx, _, _ = J.normal(r)
    finite = bool(np.all(np.isfinite(Att)) and np.all(np.isfinite(Axx)))
    q = Att.shape[0]
    if not finite:
        return np.full((q, q), np.nan), np.full(q, np.nan)
    try:
        M = np.einsum("sqa,sab->sqb", Atx, np.linalg.inv(Axx))
    except np.linalg.LinAlgError:
        return np.full((q, q), np.nan), np.zeros(q)
    S = Att - np.einsum("sqb,spb->qp", M, Atx)
    g = np.einsum("kci,kc->ki", J.glob, r) - np.einsum(
        "kqa,ka->kq", M[J.seg], np.einsum("kca,kc->ka", J.local, r))
    B = np.zeros_like(S)
    for s in range(meas_seg.size - 1):
        gs = g[meas_seg[s]: meas_seg[s + 1]]
        B += gs.T @ gs
        for lag in range(1, min(lags, gs.shape[0] - 1) + 1):
            G = gs[:-lag].T @ gs[lag:]
            B += (1.0 - lag / (lags + 1.0)) * (G + G.T)
    d = np.sqrt(np.maximum(np.diag(S), 1e-300))
    eig = np.linalg.eigvalsh(S / np.outer(d, d))
    n = r.size
    dof = max(1, n - q - 2 * J.n_seg)
    Sinv = np.linalg.pinv(S)
    return Sinv @ B @ Sinv * (n / dof), eig


def _weak_directions(J: Jacobian, r: np.ndarray, n_named: int) -> list[str]:
    """Names of the parameters in the Schur complement's near-null directions."""
    Att, Atx, Axx, _, _ = J.normal(r)
    try:
        S = Att - np.einsum("sqb,spb->qp", np.einsum("sqa,sab->sqb", Atx,
                                                     np.linalg.pinv(Axx)), Atx)
    except np.linalg.LinAlgError:
        return list(NAMES[:n_named])
    d = np.sqrt(np.maximum(np.diag(S), 0.0))
    out = [NAMES[i] for i in np.flatnonzero(d[:n_named] <= 0)]
    ok = d > 0
    if ok.sum() >= 1:
        C = S[np.ix_(ok, ok)] / np.outer(d[ok], d[ok])
        w, V = np.linalg.eigh(C)
        idx = np.flatnonzero(ok)
        for k in np.flatnonzero(w < RANK_TOL * max(float(w[-1]), 1e-300)):
            for i in idx[np.abs(V[:, k]) > 0.3]:
                if i < n_named and NAMES[i] not in out:
                    out.append(NAMES[i])
    return out


def estimate(segments: list[Segment], theta0: np.ndarray, *, window: float = 0.0,
             delay: float = 0.0, estimate_delay: bool = False,
             delay_bounds: tuple[float, float] = DELAY_BOUNDS, max_iter: int = 200,
             h_max: float | None = None, deadline: float | None = None,
             progress: Callable[[int, float], None] | None = None,
             encoder_step: float = 0.0) -> OutputErrorResult:
    """Output-error θ (and d) from the segments, started at ``theta0`` (e.g. the LS
    estimate) and ``delay``; ``deadline`` is a ``time.monotonic()`` instant."""
    from wheelchair_twin.identification.model import H_MAX

    h_max = H_MAX if h_max is None else h_max
    lo, hi = delay_bounds
    d0 = float(np.clip(delay, lo, hi)) if estimate_delay else float(delay)
    problem = _Problem(segments, window, d0, estimate_delay, h_max, encoder_step)
    theta0 = np.asarray(theta0, float).copy()
    theta0[POSITIVE] = np.maximum(theta0[POSITIVE], 10 * EPS)
    p = np.concatenate((theta0, [d0] if estimate_delay else [],
                        _initial_state(problem.grid).ravel()))
    lb, ub = _bounds(problem, delay_bounds)
    scale = _scales(problem, p)
    iters = 0
    status = "iteration limit"
    for rnd in range(3):
        p, status, n = _levenberg_marquardt(problem, p, scale, lb, ub, max_iter=max_iter,
                                            deadline=deadline, progress=progress)
        iters += n
        new = _scales(problem, p)
        ratio = (new / scale) / np.exp(np.mean(np.log(new / scale)))
        settled = bool(np.all(np.abs(np.log(ratio)) < np.log(1.5)))
        if status == "converged" and (settled or rnd == 2):
            p = _polish(problem, p, scale, lb, ub)
            new = _scales(problem, p)
        scale = new
        if status != "converged" or settled:
            break
    r, J, shot, grid = problem.evaluate(p, scale, True)
    r_raw = r * scale
    P = problem.n_params
    dof = max(1, r.size - P)
    sigma = np.sqrt(np.sum(r_raw**2, axis=0) / max(dof / 2, 1))
    cov_q, eig = covariance(J, r, grid.meas_seg, hac_lags(grid))
    nd = problem.nd
    cov = np.zeros((7, 7))
    cov[:6 + nd, :6 + nd] = cov_q
    th, d, x0 = problem.unpack(p)
    half = student_t.ppf(0.975, dof) * np.sqrt(np.maximum(np.diag(cov), 0.0))
    ci = np.column_stack((th - half[:6], th + half[:6]))
    degenerate = []
    if not np.all(np.isfinite(cov_q)) or not (np.isfinite(eig).all() and
                                              eig[0] >= RANK_TOL * max(eig[-1], 1e-300)):
        degenerate = _weak_directions(J, r, 6 + nd) or ["θ"]
    return OutputErrorResult(
        theta=th.copy(), cov=cov, ci95=ci, delay=d,
        delay_ci95=(d - half[6], d + half[6]) if estimate_delay else None,
        x0=[x.copy() for x in x0], sigma=sigma, n_samples=grid.n_meas, dof=dof,
        step=step_length(th, h_max), status=status, iterations=iters, grid=grid, shot=shot,
        degenerate=degenerate, simulations=dict(problem.simulations))
