"""The θ model over the shooting grid: RK4 shooting with its exact sensitivities.

Velocity dynamics (paper §II-E 1, DESIGN.md "Model"; De La Cruz & Carelli 2008, Martins
et al. 2008):

    u̇ = (θ3 ω² − θ4 u + u_ref) / θ1,     ω̇ = (−θ5 u ω − θ6 ω + ω_ref) / θ2

with the command constant over each interval of the grid (:mod:`identification.grid`:
commands switch at their own time stamps, shifted by the input delay d). Each interval of
length τ is integrated with n = ⌈τ / h⌉ classical Runge–Kutta 4 steps, h at most
``H_MAX`` and at most ``MAX_STIFFNESS`` · θ2/θ6 (the angular time constant, 15–30 ms, is
shorter than a 0.1 s sample; h θ6/θ2 ≤ 0.5 keeps the RK4 error per step below 1e-3 of
it).

:func:`shoot` integrates every segment from its initial state through all its intervals
in one loop compiled by numba (cached on disk: a few seconds once after an install), and
with ``derivs`` the forward sensitivities S = ∂x/∂p, p = (θ1…θ6, d, u₀, ω₀), through the
same RK4 stages (Ṡ = f_x S + f_p), with the model's Jacobian written out:

    ∂f_u/∂(u, ω) = (−θ4/θ1, 2θ3ω/θ1),   ∂f_ω/∂(u, ω) = (−θ5ω/θ2, −(θ5u + θ6)/θ2),
    ∂f_u/∂(θ1, θ3, θ4) = (−f_u, ω², −u)/θ1,   ∂f_ω/∂(θ2, θ5, θ6) = (−f_ω, −uω, −ω)/θ2.

The delay moves the switch nodes: an interval ending at a switch node grows by δ when d
grows by δ, the next one shrinks (``Grid.dtau_dd``), so at the end of interval j the
d-column of S gains f(x_{j+1}) · ∂τ_j/∂d (the flow's derivative with its length).
Alongside the state each interval integrates its quadrature q = ∫ x dt and Q = ∫ S dt
(plus x_{j+1} · ∂τ_j/∂d for d): encoders that average over a window W report
ŷ = Σ q / W over the window's intervals.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from wheelchair_twin.identification.grid import Grid

#: Longest RK4 step (s).
H_MAX = 0.01
#: Largest h θ6/θ2 (and h θ4/θ1) accepted for RK4 accuracy.
MAX_STIFFNESS = 0.5
#: At most this many RK4 steps per interval.
MAX_STEPS = 400
#: Back-compatible name: RK4 steps per 0.1 s sample at h = H_MAX.
SUBSTEPS = 10


def step_length(theta: np.ndarray, h_max: float = H_MAX) -> float:
    """RK4 step for θ: at most ``h_max`` and ``MAX_STIFFNESS`` × the fastest time constant."""
    t1, t2, _, t4, _, t6 = (abs(float(v)) for v in theta)
    fast = min(t2 / max(t6, 1e-12), t1 / max(t4, 1e-12))
    return float(min(h_max, MAX_STIFFNESS * max(fast, 1e-9)))


def steps_per_interval(tau: np.ndarray, h: float) -> np.ndarray:
    """RK4 steps of each interval (at least one; zero-length intervals take one)."""
    return np.clip(np.ceil(np.asarray(tau) / h - 1e-9), 1, MAX_STEPS).astype(int)


#: Columns of the sensitivities: θ1…θ6, the delay, the segment's initial (u, ω).
N_PARAMS = 9
D_COL = 6
X0_COLS = (7, 8)


@numba.njit(cache=True, nogil=True)
def _shoot_kernel(x0, node_seg, ref, tau, dtau, steps, th, derivs):  # pragma: no cover - jit
    """Integrate each segment s from ``x0[s]`` through its intervals.

    Returns node states X (N, 2), interval quadratures q (M, 2) and, with ``derivs``,
    S (N, 2, 9) = ∂X/∂p and Q (M, 2, 9) = ∂q/∂p (else empty). Segment s has nodes
    node_seg[s] … node_seg[s+1] − 1 and intervals node − s.
    """
    t1, t2, t3, t4, t5, t6 = th[0], th[1], th[2], th[3], th[4], th[5]
    P = 9
    nseg = node_seg.size - 1
    N = node_seg[-1]
    M = tau.size
    X = np.empty((N, 2))
    q = np.zeros((M, 2))
    S = np.zeros((N if derivs else 0, 2, P))
    Q = np.zeros((M if derivs else 0, 2, P))
    cs = (0.0, 0.5, 0.5, 1.0)
    wts = (1.0, 2.0, 2.0, 1.0)
    su = np.zeros(P)
    sw = np.zeros(P)
    ksu = np.zeros(P)
    ksw = np.zeros(P)
    sus = np.zeros(P)
    sws = np.zeros(P)
    dsu = np.zeros(P)
    dsw = np.zeros(P)
    qsu = np.zeros(P)
    qsw = np.zeros(P)
    for sg in range(nseg):
        a0 = node_seg[sg]
        a1 = node_seg[sg + 1]
        if a1 <= a0:
            continue
        u = x0[sg, 0]
        w = x0[sg, 1]
        X[a0, 0] = u
        X[a0, 1] = w
        if derivs:
            for c in range(P):
                su[c] = 0.0
                sw[c] = 0.0
            su[7] = 1.0
            sw[8] = 1.0
            for c in range(P):
                S[a0, 0, c] = su[c]
                S[a0, 1, c] = sw[c]
        for node in range(a0, a1 - 1):
            j = node - sg
            n = steps[j]
            h = tau[j] / n
            ur = ref[j, 0]
            wr = ref[j, 1]
            qu = 0.0
            qw = 0.0
            if derivs:
                for c in range(P):
                    qsu[c] = 0.0
                    qsw[c] = 0.0
            for _ in range(n):
                ku = 0.0
                kw = 0.0
                du = 0.0
                dw = 0.0
                iu = 0.0
                iw = 0.0
                if derivs:
                    for c in range(P):
                        dsu[c] = 0.0
                        dsw[c] = 0.0
                        ksu[c] = 0.0
                        ksw[c] = 0.0
                for st in range(4):
                    a = cs[st] * h
                    us = u + a * ku
                    ws = w + a * kw
                    ku = (t3 * ws * ws - t4 * us + ur) / t1
                    kw = (-t5 * us * ws - t6 * ws + wr) / t2
                    du += wts[st] * ku
                    dw += wts[st] * kw
                    iu += wts[st] * us
                    iw += wts[st] * ws
                    if derivs:
                        a12 = 2.0 * t3 * ws / t1
                        a21 = -t5 * ws / t2
                        a22 = -(t5 * us + t6) / t2
                        for c in range(P):
                            sus[c] = su[c] + a * ksu[c]
                            sws[c] = sw[c] + a * ksw[c]
                        for c in range(P):
                            ksu[c] = -t4 / t1 * sus[c] + a12 * sws[c]
                            ksw[c] = a21 * sus[c] + a22 * sws[c]
                        ksu[0] -= ku / t1
                        ksu[2] += ws * ws / t1
                        ksu[3] -= us / t1
                        ksw[1] -= kw / t2
                        ksw[4] -= us * ws / t2
                        ksw[5] -= ws / t2
                        for c in range(P):
                            dsu[c] += wts[st] * ksu[c]
                            dsw[c] += wts[st] * ksw[c]
                            qsu[c] += h / 6.0 * wts[st] * sus[c]
                            qsw[c] += h / 6.0 * wts[st] * sws[c]
                qu += h / 6.0 * iu
                qw += h / 6.0 * iw
                u += h / 6.0 * du
                w += h / 6.0 * dw
                if derivs:
                    for c in range(P):
                        su[c] += h / 6.0 * dsu[c]
                        sw[c] += h / 6.0 * dsw[c]
            X[node + 1, 0] = u
            X[node + 1, 1] = w
            q[j, 0] = qu
            q[j, 1] = qw
            if derivs:
                g = dtau[j]
                if g != 0.0:  # the interval's length moves with the delay
                    su[6] += g * (t3 * w * w - t4 * u + ur) / t1
                    sw[6] += g * (-t5 * u * w - t6 * w + wr) / t2
                    qsu[6] += g * u
                    qsw[6] += g * w
                for c in range(P):
                    S[node + 1, 0, c] = su[c]
                    S[node + 1, 1, c] = sw[c]
                    Q[j, 0, c] = qsu[c]
                    Q[j, 1, c] = qsw[c]
    return X, q, S, Q


@dataclass
class Shot:
    """A simulation over a grid: node states, interval quadratures, sensitivities."""

    X: np.ndarray  # (N, 2)
    q: np.ndarray  # (M, 2)
    S: np.ndarray | None = None  # (N, 2, 9)
    Q: np.ndarray | None = None  # (M, 2, 9)
    h: float = H_MAX


def shoot(theta: np.ndarray, grid: Grid, x0: np.ndarray, *, derivs: bool = False,
          h: float | None = None) -> Shot:
    """Simulate every segment of ``grid`` from ``x0`` (S, 2) with θ (and sensitivities)."""
    th = np.ascontiguousarray(theta, np.float64)
    h = step_length(th) if h is None else float(h)
    steps = steps_per_interval(grid.tau, h)
    X, q, S, Q = _shoot_kernel(np.ascontiguousarray(np.reshape(x0, (-1, 2)), np.float64),
                               np.ascontiguousarray(grid.node_seg, np.int64),
                               np.ascontiguousarray(grid.ref, np.float64),
                               np.ascontiguousarray(grid.tau, np.float64),
                               np.ascontiguousarray(grid.dtau_dd, np.float64),
                               steps, th, derivs)
    return Shot(X, q, S if derivs else None, Q if derivs else None, h)


def predict(grid: Grid, shot: Shot) -> np.ndarray:
    """Predicted measurements (K, 2).

    W = 0: the node state. W > 0: the encoders' mean over the window, Σ q / W over its
    intervals; for a chair that moves in steps of h (``grid.encoder_step``: a simulation
    whose wheel angles advance by h·v_{i+1} each step, so that its velocity is the
    staircase of the sampled model's states at the step ends) the mean of that staircase
    is the right Riemann sum of the state, = ∫x/W + h/(2W)·(x(t_k) − x(t_k − W)) up to
    O(h²) (Euler–Maclaurin; commands do not switch inside the window).
    """
    if grid.window <= 0.0:
        return shot.X[grid.meas_node]
    y = grid.window_matrix() @ shot.q
    if grid.encoder_step > 0.0:
        c = grid.encoder_step / (2.0 * grid.window)
        y = y + c * (shot.X[grid.meas_node] - shot.X[grid.win_node])
    return y


def predict_jacobian(grid: Grid, shot: Shot) -> np.ndarray:
    """∂ŷ/∂p (K, 2, 9) from the sensitivities."""
    if grid.window <= 0.0:
        return shot.S[grid.meas_node]
    M = grid.n_intervals
    J = (grid.window_matrix() @ shot.Q.reshape(M, -1)).reshape(-1, 2, N_PARAMS)
    if grid.encoder_step > 0.0:
        c = grid.encoder_step / (2.0 * grid.window)
        J = J + c * (shot.S[grid.meas_node] - shot.S[grid.win_node])
    return J


def sample_grid(t: np.ndarray, u_ref: np.ndarray, w_ref: np.ndarray,
                window: float = 0.0, encoder_step: float = 0.0) -> Grid:
    """The grid of one sampled log whose command k holds on [t[k], t[k+1]), started at
    t[0] (a node at t_k − W inside each interval when W > 0; the first measurement is the
    initial state)."""
    t = np.asarray(t, float)
    n = t.size
    ref = np.column_stack((u_ref, w_ref))[:-1]
    if window > 0.0:
        tau = np.diff(t)
        w = np.minimum(window, tau)
        times = np.empty(2 * n - 1)
        times[0::2] = t
        times[1::2] = t[1:] - w
        taus = np.empty(2 * (n - 1))
        taus[0::2] = tau - w
        taus[1::2] = w
        refs = np.repeat(ref, 2, axis=0)
        meas = np.r_[0, np.arange(2, 2 * n - 1, 2)]
        win = np.r_[0, np.arange(1, 2 * n - 2, 2)]
    else:
        times, taus, refs = t, np.diff(t), ref
        meas = win = np.arange(n)
    N = times.size
    return Grid(times=times, node_seg=np.array([0, N]), frm=np.arange(N - 1), tau=taus,
                ref=refs, dtau_dd=np.zeros(N - 1), meas_node=meas, win_node=win,
                Y=np.zeros((n, 2)), meas_seg=np.array([0, n]), window=float(window),
                delay=0.0, kept=[0], switch=np.zeros(N, bool),
                encoder_step=float(encoder_step) if window > 0.0 else 0.0)


def simulate(theta: np.ndarray, t: np.ndarray, u_ref: np.ndarray, w_ref: np.ndarray,
             x0: tuple[float, float], *, substeps: int = SUBSTEPS,
             window: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Simulate samples ``t`` from ``x0`` at ``t[0]`` with command k held on
    [t[k], t[k+1]) and ``substeps`` RK4 steps per sample interval; (x, y) at ``t``, y the
    measurement (the mean over [t_k − W, t_k]; the first one is taken as x0)."""
    t = np.asarray(t, float)
    n = t.size
    x = np.empty((n, 2))
    y = np.empty((n, 2))
    x[0] = y[0] = x0
    if n < 2:
        return x, y
    grid = sample_grid(t, u_ref, w_ref, window)
    h = float(np.max(np.diff(t))) / substeps
    shot = shoot(theta, grid, np.asarray(x0, float), h=h)
    x[:] = shot.X[grid.meas_node]
    y[:] = predict(grid, shot) if window > 0.0 else x
    y[0] = x0
    return x, y


def percentage_fit(y: np.ndarray, y_hat: np.ndarray) -> float:
    """Percentage fit 100·(1 − ‖y − ŷ‖ / ‖y − mean(y)‖) (1 − NRMSE; MATLAB ``compare``)."""
    y = np.asarray(y, float)
    den = np.linalg.norm(y - y.mean())
    if den == 0.0:
        return float("nan")
    return float(100.0 * (1.0 - np.linalg.norm(y - np.asarray(y_hat, float)) / den))
