"""Output-error estimator in casadi: multiple shooting, IPOPT, Gauss–Newton intervals.

Problem (issue 3 item 3b). For every segment s with samples k = 0…n_s−1, decision
variables are θ and the shooting-node states x_{s,k} = (u, ω)(t_k):

    min  ½ Σ_s Σ_k Σ_c ( y_{s,k,c} − ŷ_{s,k,c} )² / w_c²
    s.t. x_{s,k+1} = F(x_{s,k}, ref_{s,k}, θ, t_{k+1} − t_k)      (continuity)
         θ1, θ2, θ4, θ6 ≥ ε > 0                                   (physical bounds)

where F integrates the θ model over one sample with the command held (RK4 substeps,
:mod:`identification.model`), ŷ is the predicted measurement (the node state, or its mean
over the encoder window) and w_c is a per-channel noise scale (u, ω), estimated from the
residuals of the initial guess. The initial guess is the least-squares baseline (clipped
to the bounds) and the measurements themselves as node states. Solved with IPOPT through
``casadi.nlpsol`` with the exact Hessian of the Lagrangian.

Once converged the continuity constraints hold, so the solution is the single-shooting
output-error estimate with free initial states x_{s,0}. The 95 % intervals come from its
curvature (Gauss–Newton, e.g. Ljung 1999 §9.3): with J the Jacobian of the weighted
predictions with respect to p = (θ, x_{1,0}, …, x_{S,0}) — the shooting nodes eliminated
by the chain rule through the simulation — the covariance is the sandwich

    Cov(p) = (JᵀJ)⁻¹ Jᵀ Σ J (JᵀJ)⁻¹,   Σ = diag(σ̂_c² / w_c²),

with σ̂_c² the residual variance of channel c (dof-corrected); with w_c = σ̂_c this is the
familiar σ̂² (JᵀJ)⁻¹. The θ block gives θ̂ ± t_{0.975, N−p} · sd.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.stats import t as student_t
from wheelchair_twin.identification.logs import Segment
from wheelchair_twin.identification.model import (
    SUBSTEPS,
    interval_function,
    interval_jacobians,
    simulate,
)

#: Lower bound on θ1, θ2, θ4, θ6 (the physical bounds θ > 0).
EPS = 1e-4
#: Largest h·θ6/θ2 accepted for RK4 accuracy; more substeps are used above it.
MAX_STIFFNESS = 0.5
#: At most this many substeps per sample.
MAX_SUBSTEPS = 100
#: The NLP keeps h·θ6/θ2 ≤ this (RK4 is stable below 2.78), a linear constraint on θ.
STABILITY = 2.0


@dataclass
class OutputErrorResult:
    """θ, its covariance and intervals, and what the solver did."""

    theta: np.ndarray
    cov: np.ndarray
    ci95: np.ndarray
    x0: list[np.ndarray]
    sigma: np.ndarray
    n_samples: int
    dof: int
    substeps: int
    solver_status: str
    iterations: int


def _bounds() -> tuple[np.ndarray, np.ndarray]:
    lb = np.array([EPS, EPS, -np.inf, EPS, -np.inf, EPS])
    ub = np.full(6, np.inf)
    return lb, ub


def _layout(segments: list[Segment]):
    """Node indices of the intervals (from, to) and of the first nodes of the segments."""
    start = np.cumsum([0] + [len(s) for s in segments])
    frm = np.concatenate([np.arange(a, b - 1) for a, b in zip(start[:-1], start[1:],
                                                              strict=True)])
    return start, frm, frm + 1


def _stack(segments: list[Segment]):
    Y = np.vstack([np.column_stack((s.u, s.w)) for s in segments])
    ref = np.vstack([np.column_stack((s.u_ref[:-1], s.w_ref[:-1])) for s in segments])
    T = np.concatenate([np.diff(s.t) for s in segments])
    return Y, ref, T


def _substeps_for(theta: np.ndarray, T: np.ndarray, minimum: int) -> int:
    stiff = float(np.max(T)) * abs(theta[5]) / max(theta[1], EPS)
    return int(min(MAX_SUBSTEPS, max(minimum, np.ceil(stiff / MAX_STIFFNESS))))


def _residual_scale(theta, segments, substeps, window) -> np.ndarray:
    res = []
    for s in segments:
        _, y = simulate(theta, s.t, s.u_ref, s.w_ref, (s.u[0], s.w[0]), substeps=substeps,
                        window=window)
        res.append(np.column_stack((s.u, s.w)) - y)
    r = np.vstack(res)
    scale = np.sqrt(np.mean(r**2, axis=0))
    return np.maximum(scale, 1e-6)


def _gauss_newton_hessian(z: ca.MX, p: ca.MX, r: ca.MX, ng: int) -> ca.Function:
    """Constrained Gauss–Newton Hessian of the Lagrangian, ``σ_f · triu(J_rᵀ J_r)``.

    The curvature of the continuity constraints is left out (Bock's generalised
    Gauss–Newton for multiple shooting): it vanishes at a zero-residual solution and is small
    for small residuals, and dropping it saves the exact Hessian of 3000 RK4 intervals,
    which costs more than everything else together. The reduced Hessian on the
    constraints' null space is then the single-shooting Gauss–Newton matrix, positive
    definite when θ is identifiable.
    """
    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", ng)
    jr = ca.jacobian(r, z)
    hess = lam_f * ca.triu(ca.mtimes(jr.T, jr))
    return ca.Function("gn_hess", [z, p, lam_f, lam_g], [hess],
                       ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])


class _MultipleShooting:
    """The multiple-shooting NLP of a set of segments, built once, solved warm."""

    def __init__(self, segments: list[Segment], substeps: int, window: float,
                 max_iter: int) -> None:
        start, frm, to = _layout(segments)
        Y, ref, T = _stack(segments)
        self.n_nodes = n_nodes = Y.shape[0]
        self.substeps = substeps
        F = interval_function(substeps, window)
        Fm = F.map(len(frm), "serial")
        th = ca.MX.sym("theta", 6)
        Xv = ca.MX.sym("X", 2 * n_nodes)
        W = ca.MX.sym("inv_scale", 2)  # 1 / noise scale of (u, ω)
        X = ca.reshape(Xv, 2, n_nodes)
        xn, yn = Fm(X[:, frm.tolist()], ca.DM(ref.T), th, ca.DM(T[None, :]))
        # continuity, then θ2 − c θ6 ≥ 0 so that RK4 stays stable (h θ6/θ2 ≤ STABILITY)
        self.c_stab = float(np.max(T)) / substeps / STABILITY
        g = ca.vertcat(ca.vec(X[:, to.tolist()] - xn), th[1] - self.c_stab * th[5])
        first = start[:-1].tolist()
        if window > 0.0:
            # measurement = mean over the window, a function of the previous node and θ
            r_to = (ca.DM(Y[to].T) - yn) * ca.repmat(W, 1, len(to))
            r_first = (ca.DM(Y[first].T) - X[:, first]) * ca.repmat(W, 1, len(first))
            r = ca.vertcat(ca.vec(r_to), ca.vec(r_first))
        else:
            # measurement = node state: residuals linear in the nodes, constant GN Hessian
            r = ca.vec((ca.DM(Y.T) - X) * ca.repmat(W, 1, n_nodes))
        z = ca.vertcat(th, Xv)
        nlp = {"x": z, "p": W, "f": 0.5 * ca.sumsqr(r), "g": g}
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                "ipopt.max_iter": max_iter, "ipopt.tol": 1e-10,
                "ipopt.acceptable_tol": 1e-8,
                "hess_lag": _gauss_newton_hessian(z, W, r, g.numel())}
        self.solver = ca.nlpsol("oe", "ipopt", nlp, opts)
        lb, ub = _bounds()
        self.lbx = np.concatenate((lb, np.full(2 * n_nodes, -np.inf)))
        self.ubx = np.concatenate((ub, np.full(2 * n_nodes, np.inf)))
        self.lbg = np.zeros(g.numel())
        self.ubg = np.r_[np.zeros(g.numel() - 1), np.inf]

    def solve(self, theta0: np.ndarray, X0: np.ndarray, scale: np.ndarray):
        """(θ, node states (n, 2), IPOPT stats) from the start (θ0, X0)."""
        sol = self.solver(x0=np.concatenate((theta0, X0.ravel())), p=1.0 / scale,
                          lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg)
        w = np.asarray(sol["x"]).ravel()
        return w[:6], w[6:].reshape(self.n_nodes, 2), self.solver.stats()


def covariance(theta: np.ndarray, segments: list[Segment], X: np.ndarray, scale: np.ndarray,
               substeps: int, window: float) -> tuple[np.ndarray, np.ndarray, int]:
    """Sandwich Gauss–Newton covariance of (θ, x0 per segment); θ block, σ̂, dof.

    The Jacobian of the predictions with respect to (θ, x_{s,0}) is propagated by the
    chain rule through the intervals at the converged node states ``X`` (which satisfy the
    continuity constraints): S_{k+1} = ∂F/∂x S_k + [∂F/∂θ, 0].
    """
    Jf = interval_jacobians(substeps, window)
    start, frm, to = _layout(segments)
    Y, ref, T = _stack(segments)
    n_seg = len(segments)
    p = 6 + 2 * n_seg
    Jm = Jf.map(len(frm), "serial")
    fx, fth, gx, gth = (np.asarray(a) for a in Jm(X[frm].T, ref.T, theta, T[None, :]))
    # casadi maps stack the (2×2) / (2×6) blocks horizontally
    fx = fx.reshape(2, len(frm), 2).transpose(1, 0, 2)
    fth = fth.reshape(2, len(frm), 6).transpose(1, 0, 2)
    gx = gx.reshape(2, len(frm), 2).transpose(1, 0, 2)
    gth = gth.reshape(2, len(frm), 6).transpose(1, 0, 2)
    n = Y.shape[0]
    Jac = np.zeros((n, 2, p))
    residual = np.zeros((n, 2))
    j = 0
    for s, seg in enumerate(segments):
        a = start[s]
        S = np.zeros((2, p))
        S[:, 6 + 2 * s: 8 + 2 * s] = np.eye(2)
        Jac[a] = S
        residual[a] = Y[a] - X[a]
        for k in range(a, a + len(seg) - 1):
            Sth = np.zeros((2, p))
            Sth[:, :6] = fth[j]
            Gth = np.zeros((2, p))
            Gth[:, :6] = gth[j]
            Jac[k + 1] = gx[j] @ S + Gth
            S = fx[j] @ S + Sth
            j += 1
    # predicted measurements for the residuals
    for s, seg in enumerate(segments):
        a = start[s]
        _, yhat = simulate(theta, seg.t, seg.u_ref, seg.w_ref, X[a], substeps=substeps,
                           window=window)
        residual[a:a + len(seg)] = Y[a:a + len(seg)] - yhat
    dof = 2 * n - p
    sigma2 = np.sum(residual**2, axis=0) / (dof / 2)
    Jw = Jac / scale[None, :, None]
    A = np.einsum("nci,ncj->ij", Jw, Jw)
    B = np.einsum("nci,c,ncj->ij", Jw, sigma2 / scale**2, Jw)
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
        return np.full((6, 6), np.nan), np.sqrt(sigma2), dof
    Ainv = np.linalg.pinv(A)
    cov = Ainv @ B @ Ainv
    return cov[:6, :6], np.sqrt(sigma2), dof


def estimate(segments: list[Segment], theta0: np.ndarray, *, substeps: int = SUBSTEPS,
             window: float = 0.0, max_iter: int = 200) -> OutputErrorResult:
    """Output-error θ from the segments, started at ``theta0`` (e.g. the LS baseline)."""
    lb, _ = _bounds()
    theta0 = np.maximum(np.asarray(theta0, float), np.where(np.isfinite(lb), 10 * EPS, -np.inf))
    Y, _, T = _stack(segments)
    steps = _substeps_for(theta0, T, substeps)
    # start inside the RK4 stability constraint of the NLP
    theta0[1] = max(theta0[1], 2.0 * float(np.max(T)) / steps / STABILITY * abs(theta0[5]))
    scale = _residual_scale(theta0, segments, steps, window)
    nlp = _MultipleShooting(segments, steps, window, max_iter)
    theta, X, stats = nlp.solve(theta0, Y.copy(), scale)
    iters = int(stats.get("iter_count", 0))
    # Re-solve if θ moved to where the integrator needs more substeps, or if the noise
    # scales of the initial guess were far from the final residuals.
    for _ in range(2):
        need = _substeps_for(theta, T, substeps)
        new_scale = _residual_scale(theta, segments, max(steps, need), window)
        ratio = (new_scale / scale) / (new_scale / scale).mean()
        if need <= steps and np.all(np.abs(np.log(ratio)) < np.log(1.5)):
            break
        if need > steps:
            steps = need
            nlp = _MultipleShooting(segments, steps, window, max_iter)
        scale = new_scale
        theta, X, stats = nlp.solve(theta, X, scale)
        iters += int(stats.get("iter_count", 0))
    cov, sigma, dof = covariance(theta, segments, X, scale, steps, window)
    half = student_t.ppf(0.975, dof) * np.sqrt(np.maximum(np.diag(cov), 0.0))
    ci = np.column_stack((theta - half, theta + half))
    start, _, _ = _layout(segments)
    x0 = [X[a].copy() for a in start[:-1]]
    return OutputErrorResult(theta, cov, ci, x0, sigma, int(Y.shape[0]), dof, steps,
                             str(stats.get("return_status", "")), iters)
