"""Least-squares baseline on the linear regression form (the literature's method).

The model is linear in θ (paper §II-E 1; Martins et al. 2008; De La Cruz & Carelli 2008):

    u_ref = θ1 u̇ − θ3 ω² + θ4 u,      ω_ref = θ2 ω̇ + θ5 u ω + θ6 ω,

i.e. ``[u_ref; ω_ref] = Φ(u, ω, u̇, ω̇) θ`` with Φ from :func:`twin.dynamics.regressor`.

Commands: the command in force at t_k − d (the input delay d; commands in continuous
time, :mod:`identification.grid`), sampled at the measurement times.

Derivatives: a Savitzky–Golay filter (cubic, 9 samples = 0.8 s window at 10 Hz) smooths u
and ω and gives u̇, ω̇ as the derivative of the same local polynomial. The *same* filter
smooths the commands u_ref, ω_ref, so that both sides of the (linear part of the)
equation see the same filter. The products ω², uω are then formed from the filtered
signals inside :func:`~twin.dynamics.regressor` (a small approximation). Each segment is
filtered on its own (no filtering across a gap), the rows are stacked and solved by least
squares. Because the two equations share no parameter, they are two independent
regressions; the covariance of each is ``s² (Φ_bᵀ Φ_b)⁻¹`` with its own residual variance
``s²`` and the 95 % interval uses Student's t.

Known weakness, reported rather than hidden: with a 0.1 s sample the angular mode
(θ2/θ6 ≈ 25 ms) is not resolved, so ω̇ from filtered samples is badly biased and θ2 comes
out wrong; the errors-in-variables (noise in Φ) bias the other parameters a little, and the
residuals are coloured, so these intervals are not honest. The output-error estimator
(:mod:`identification.output_error`) does not have these problems.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import savgol_filter
from scipy.stats import t as student_t

from wheelchair_twin.identification.logs import Segment
from wheelchair_twin.twin.dynamics import regressor

SG_WINDOW = 9
SG_ORDER = 3


@dataclass
class LeastSquaresResult:
    """θ, its covariance and 95 % intervals from the regression form."""

    theta: np.ndarray
    cov: np.ndarray
    ci95: np.ndarray
    n_rows: int


def filtered(seg: Segment, window: int = SG_WINDOW, order: int = SG_ORDER, *,
             delay: float = 0.0) -> dict:
    """Savitzky–Golay filtered signals and derivatives of one segment (the commands in
    force ``delay`` seconds before each measurement)."""
    from wheelchair_twin.identification.grid import command_at

    n = len(seg)
    win = min(window, n if n % 2 else n - 1)
    ordr = min(order, win - 1)
    dt = float(np.median(np.diff(seg.t)))
    t_cmd, u_cmd, w_cmd = seg.commands()
    ur, wr, ok = command_at(t_cmd, u_cmd, w_cmd, np.asarray(seg.t, float) - delay)
    ur = np.where(ok, ur, seg.u_ref)
    wr = np.where(ok, wr, seg.w_ref)

    def sg(x, deriv=0):
        return savgol_filter(np.asarray(x, float), win, ordr, deriv=deriv, delta=dt)

    return {"u": sg(seg.u), "w": sg(seg.w), "du": sg(seg.u, 1), "dw": sg(seg.w, 1),
            "u_ref": sg(ur), "w_ref": sg(wr)}


def estimate(segments: list[Segment], window: int = SG_WINDOW,
             order: int = SG_ORDER, *, delay: float = 0.0) -> LeastSquaresResult:
    """Least-squares θ from the stacked filtered regression of all segments (nan where
    the regression cannot be solved)."""
    phis_u, phis_w, ys_u, ys_w = [], [], [], []
    for seg in segments:
        if len(seg) < order + 2:
            continue
        f = filtered(seg, window, order, delay=delay)
        phi = regressor(f["u"], f["w"], f["du"], f["dw"])
        n = len(seg)
        phis_u.append(phi[:n])
        phis_w.append(phi[n:])
        ys_u.append(f["u_ref"])
        ys_w.append(f["w_ref"])
    theta = np.zeros(6)
    cov = np.zeros((6, 6))
    ci = np.zeros((6, 2))
    n_rows = 0
    for cols, phis, ys in (([0, 2, 3], phis_u, ys_u), ([1, 4, 5], phis_w, ys_w)):
        A = np.vstack(phis)[:, cols]
        y = np.concatenate(ys)
        try:
            sol, *_ = np.linalg.lstsq(A, y, rcond=None)
        except np.linalg.LinAlgError:  # e.g. SVD did not converge on absurd values
            theta[cols] = np.nan
            ci[cols] = np.nan
            continue
        r = y - A @ sol
        dof = max(1, y.size - len(cols))
        s2 = float(r @ r) / dof
        c = s2 * np.linalg.pinv(A.T @ A)
        half = student_t.ppf(0.975, dof) * np.sqrt(np.diag(c))
        theta[cols] = sol
        cov[np.ix_(cols, cols)] = c
        ci[cols, 0] = sol - half
        ci[cols, 1] = sol + half
        n_rows += y.size
    return LeastSquaresResult(theta, cov, ci, n_rows)
