"""The θ model discretised for identification: one sample interval as a casadi function.

Velocity dynamics (paper §II-E 1, DESIGN.md "Model"; De La Cruz & Carelli 2008, Martins
et al. 2008):

    u̇ = (θ3 ω² − θ4 u + u_ref) / θ1,     ω̇ = (−θ5 u ω − θ6 ω + ω_ref) / θ2

with the command held constant over each sample interval (zero-order hold). One interval
of length T is integrated with ``substeps`` classical Runge–Kutta 4 steps. The angular
time constant θ2/θ6 ≈ 20–30 ms is shorter than the 0.1 s sample, so a single step per
sample would be neither accurate nor stable; 10 substeps (h = 10 ms, h·θ6/θ2 ≈ 0.35–0.5)
keep the RK4 error well below 1e-3 of a step's size.

Measurement model: instantaneous (y_k = (u, ω)(t_k)) when ``window == 0``, else the mean of
(u, ω) over ``[t_k − window, t_k]``, which is what encoders that difference ticks over the
last ``window`` seconds report (:class:`twin.observation.Encoders`). The mean is the
RK4 quadrature of the state over the last part of the interval, integrated separately.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

#: Substeps per sample interval by default.
SUBSTEPS = 10


def _f(x, ur, wr, th):
    u, w = x[0], x[1]
    du = (th[2] * w * w - th[3] * u + ur) / th[0]
    dw = (-th[4] * u * w - th[5] * w + wr) / th[1]
    return ca.vertcat(du, dw)


def _rk4(x, q, ur, wr, th, h, n):
    """``n`` RK4 steps of length ``h``; ``q`` accumulates ∫x dt."""
    for _ in range(n):
        k1 = _f(x, ur, wr, th)
        k2 = _f(x + h / 2 * k1, ur, wr, th)
        k3 = _f(x + h / 2 * k2, ur, wr, th)
        k4 = _f(x + h * k3, ur, wr, th)
        # The quadrature of x uses the same stages (Simpson-like RK4 weights on x).
        q = q + h / 6 * (x + 2 * (x + h / 2 * k1) + 2 * (x + h / 2 * k2) + (x + h * k3))
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x, q


@lru_cache(maxsize=16)
def interval_function(substeps: int = SUBSTEPS, window: float = 0.0) -> ca.Function:
    """``F(x, ref, θ, T) -> (x_next, y_next)`` over one sample interval of length T.

    ``x`` = (u, ω) at t_k, ``ref`` = (u_ref, ω_ref) held on [t_k, t_k + T), ``y_next`` the
    measurement predicted at t_k + T (``x_next`` itself when ``window == 0``).
    """
    x = ca.SX.sym("x", 2)
    ref = ca.SX.sym("ref", 2)
    th = ca.SX.sym("theta", 6)
    T = ca.SX.sym("T")
    zero = ca.SX.zeros(2)
    if window <= 0.0:
        xn, _ = _rk4(x, zero, ref[0], ref[1], th, T / substeps, substeps)
        y = xn
    else:
        n2 = max(2, int(np.ceil(substeps * 0.25)))
        n1 = substeps
        xm, _ = _rk4(x, zero, ref[0], ref[1], th, (T - window) / n1, n1)
        xn, q = _rk4(xm, zero, ref[0], ref[1], th, window / n2, n2)
        y = q / window
    return ca.Function("F", [x, ref, th, T], [xn, y], ["x", "ref", "theta", "T"],
                       ["x_next", "y_next"])


@lru_cache(maxsize=16)
def interval_jacobians(substeps: int = SUBSTEPS, window: float = 0.0) -> ca.Function:
    """``J(x, ref, θ, T) -> (∂x_next/∂x, ∂x_next/∂θ, ∂y_next/∂x, ∂y_next/∂θ)``."""
    F = interval_function(substeps, window)
    x = ca.SX.sym("x", 2)
    ref = ca.SX.sym("ref", 2)
    th = ca.SX.sym("theta", 6)
    T = ca.SX.sym("T")
    xn, y = F(x, ref, th, T)
    return ca.Function("J", [x, ref, th, T],
                       [ca.jacobian(xn, x), ca.jacobian(xn, th), ca.jacobian(y, x),
                        ca.jacobian(y, th)])


def simulate(theta: np.ndarray, t: np.ndarray, u_ref: np.ndarray, w_ref: np.ndarray,
             x0: tuple[float, float], *, substeps: int = SUBSTEPS,
             window: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Simulate a segment from ``x0`` at ``t[0]``; commands held between samples.

    Returns ``(x, y)``: (n, 2) states at ``t`` and (n, 2) predicted measurements (the first
    measurement is taken as the state, its window lying before the segment).
    """
    t = np.asarray(t, float)
    n = t.size
    x = np.empty((n, 2))
    y = np.empty((n, 2))
    x[0] = y[0] = x0
    if n < 2:
        return x, y
    acc = _accumulated_cached(substeps, float(window), n - 1)
    ref = np.vstack((u_ref[:-1], w_ref[:-1]))
    xs, ys = acc(np.asarray(x0, float), ref, np.asarray(theta, float), np.diff(t)[None, :])
    x[1:] = np.asarray(xs).T
    y[1:] = np.asarray(ys).T
    return x, y


@lru_cache(maxsize=64)
def _accumulated_cached(substeps: int, window: float, n: int) -> ca.Function:
    return _accumulated(interval_function(substeps, window), n)


def _accumulated(F: ca.Function, n: int) -> ca.Function:
    """``F`` chained over ``n`` intervals: (x0, ref 2×n, θ, T 1×n) -> (X 2×n, Y 2×n)."""
    return F.mapaccum("acc", n, [0], [0])


def percentage_fit(y: np.ndarray, y_hat: np.ndarray) -> float:
    """Percentage fit 100·(1 − ‖y − ŷ‖ / ‖y − mean(y)‖) (1 − NRMSE; MATLAB ``compare``)."""
    y = np.asarray(y, float)
    den = np.linalg.norm(y - y.mean())
    if den == 0.0:
        return float("nan")
    return float(100.0 * (1.0 - np.linalg.norm(y - np.asarray(y_hat, float)) / den))
