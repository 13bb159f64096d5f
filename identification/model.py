"""The θ model over the shooting grid in casadi: RK4 simulation and its exact Jacobians.

Velocity dynamics (paper §II-E 1, the dynamic model's velocity rows; DESIGN.md "Model"; De
La Cruz & Carelli 2008, Martins et al. 2008):

    u̇ = (θ3 ω² − θ4 u + u_ref) / θ1,     ω̇ = (−θ5 u ω − θ6 ω + ω_ref) / θ2

with the command constant over each interval of the grid (:mod:`identification.grid`:
commands switch at their own time stamps, shifted by the input delay d). Each interval of
length τ is integrated with n = ⌈τ / h⌉ classical Runge–Kutta 4 steps of length τ/n, h at
most ``H_MAX`` and at most ``MAX_STIFFNESS`` · θ2/θ6 (the angular time constant, 15–30 ms,
is shorter than a 0.1 s sample; h θ6/θ2 ≤ 0.5 keeps the RK4 error per step below 1e-3 of
it).

In casadi (:func:`rk4_step`): the step Φ(x, u, θ, h) → (x⁺, q) of the model above, q = ∫ x
over the step by the same stages (h/6 Σ wᵢ xᵢ, for encoders that average over a window).
The simulation of a whole grid is Φ accumulated over its steps: ``CHUNK`` steps inlined in
one SX function (a chunk, its own step lengths and commands per step), and ``BLOCK`` chunks
accumulated by ``Function.mapaccum`` into one block function. Neither depends on the
length of the log, so the graph is built once per process (a few tens of ms) and a log of
any length is a loop over blocks whose state is handed on from one to the next. Segments
start at a chunk boundary: a chunk whose flag z is 1 starts from the given x₀ instead of
the state handed on, which is how one call simulates every segment of a grid.

The Jacobian (``derivs``) is the forward-mode sensitivity S = ∂x/∂p, p = (θ1…θ6, d, u₀,
ω₀), carried through the same steps: per step S⁺ = Φ_x S + Φ_θ E_θ + Φ_h ∂h/∂d e_d, with
Φ_x, Φ_θ, Φ_h casadi's algorithmic derivatives (``jacobian``, one reverse sweep per state)
of the SX step. This is the chain rule that ``Function.forward`` applies to a mapaccum, with
the seeds (θ: identity; d: the steps' ∂h/∂d; x₀: identity at the segment's start) built
into the step so that no zero seed is propagated — ``forward(9)`` of a 30 000-step
mapaccum took 0.6 s to build and 0.45 s to evaluate, this 30 ms. The delay moves the
switch nodes: an interval that ends at a switch node grows by δ when d grows by δ, the next
one shrinks (``Grid.dtau_dd``), i.e. each of its n steps by δ/n; so S is the exact
derivative of the simulated RK4 map, ∂ŷ/∂d included, to rounding. The quadratures carry
theirs alike (Q = ∂q/∂p). The delay's column is left out (``wrt_delay=False``, a tenth of
the work) when d is given.

Evaluation goes through casadi's ``FunctionBuffer`` straight on numpy arrays (no
conversions).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import casadi as ca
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
#: RK4 steps inlined in one chunk (SX), and chunks accumulated in one block (mapaccum).
CHUNK = 32
BLOCK = 64

#: Columns of the sensitivities: θ1…θ6, the delay, the segment's initial (u, ω).
N_PARAMS = 9
D_COL = 6
X0_COLS = (7, 8)


def step_length(theta: np.ndarray, h_max: float = H_MAX) -> float:
    """RK4 step for θ: at most ``h_max`` and ``MAX_STIFFNESS`` × the fastest time constant."""
    t1, t2, _, t4, _, t6 = (abs(float(v)) for v in theta)
    fast = min(t2 / max(t6, 1e-12), t1 / max(t4, 1e-12))
    return float(min(h_max, MAX_STIFFNESS * max(fast, 1e-9)))


def steps_per_interval(tau: np.ndarray, h: float) -> np.ndarray:
    """RK4 steps of each interval (at least one; zero-length intervals take one)."""
    return np.clip(np.ceil(np.asarray(tau) / h - 1e-9), 1, MAX_STEPS).astype(int)


def dynamics(x, u, theta):
    """ẋ of the θ model (paper §II-E 1) for symbolic or numeric x = (u, ω), u = (u_ref,
    ω_ref)."""
    t1, t2, t3, t4, t5, t6 = (theta[i] for i in range(6))
    v, w = x[0], x[1]
    return ca.vertcat((t3 * w * w - t4 * v + u[0]) / t1, (-t5 * v * w - t6 * w + u[1]) / t2)


@cache
def rk4_step() -> ca.Function:
    """Φ: (x, u, θ, h) → (x⁺, q), one classical RK4 step of :func:`dynamics` and the
    quadrature q = h/6 (x₁ + 2x₂ + 2x₃ + x₄) of x over it (xᵢ the stage states)."""
    x = ca.SX.sym("x", 2)
    u = ca.SX.sym("u", 2)
    th = ca.SX.sym("theta", 6)
    h = ca.SX.sym("h")
    k1 = dynamics(x, u, th)
    x2 = x + h / 2 * k1
    k2 = dynamics(x2, u, th)
    x3 = x + h / 2 * k2
    k3 = dynamics(x3, u, th)
    x4 = x + h * k3
    k4 = dynamics(x4, u, th)
    x_next = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    q = h / 6 * (x + 2 * x2 + 2 * x3 + x4)
    return ca.Function("rk4", [x, u, th, h], [x_next, q], ["x", "u", "theta", "h"],
                       ["x_next", "q"])


@cache
def rk4_jacobian(quad: bool) -> ca.Function:
    """(x, u, θ, h) → (x⁺, q, ∂y/∂(x, θ, h)), casadi's AD of :func:`rk4_step` (2 or 4 × 9),
    y = x⁺, or (x⁺, q) with ``quad``."""
    phi = rk4_step()
    x, u, th, h = (ca.SX.sym(n, phi.sparsity_in(i)) for i, n in enumerate(phi.name_in()))
    x_next, q = phi(x, u, th, h)
    y = ca.vertcat(x_next, q) if quad else x_next
    return ca.Function("rk4_jac", [x, u, th, h],
                       [x_next, q, ca.jacobian(y, ca.vertcat(x, th, h))])


#: The sensitivity columns carried by the simulation: with the delay (θ1…θ6, d, u₀, ω₀)
#: or without it (θ1…θ6, u₀, ω₀) — the delay's column costs a tenth of the work and is
#: only needed when d is estimated.
SENS_COLS = {True: tuple(range(N_PARAMS)), False: (0, 1, 2, 3, 4, 5, *X0_COLS)}


@cache
def _chunk(derivs: bool, quad: bool, wrt_delay: bool) -> ca.Function:
    """``CHUNK`` RK4 steps, inlined (SX).

    Inputs: x (2), [S (2×P)], θ (6), U (2×B), H (1×B), [G (1×B): ∂h/∂d, with
    ``wrt_delay``], z (flag: start from x₀), x₀ (2). Outputs: X (2×B) the state after each
    step, [S (2×PB)], [Q (2×B) the steps' quadratures, [SQ (2×PB)]] — X and S first: their
    last columns are the state handed on.
    """
    B = CHUNK
    cols = SENS_COLS[wrt_delay]
    P = len(cols)
    x = ca.SX.sym("x", 2)
    S = ca.SX.sym("S", 2, P)
    th = ca.SX.sym("theta", 6)
    U = ca.SX.sym("U", 2, B)
    H = ca.SX.sym("H", 1, B)
    G = ca.SX.sym("G", 1, B)
    z = ca.SX.sym("z")
    x0 = ca.SX.sym("x0", 2)
    start = ca.SX(2, P)  # ∂x₀/∂p
    start[0, cols.index(X0_COLS[0])] = 1
    start[1, cols.index(X0_COLS[1])] = 1
    xc = x + z * (x0 - x)
    Sc = S + z * (start - S)
    Xs, Ss, Qs, SQs = [], [], [], []
    phi = rk4_step()
    jac = rk4_jacobian(quad)
    for b in range(B):
        if derivs:
            xn, q, J = jac(xc, U[:, b], th, H[b])  # J: ∂(x⁺[, q])/∂(x, θ, h)
            seed = [J[:, 2:8]] + ([J[:, 8] * G[b]] if wrt_delay else []) + [ca.SX(J.size1(), 2)]
            Sy = ca.mtimes(J[:, :2], Sc) + ca.horzcat(*seed)
            Sc = Sy[:2, :]
            Ss.append(Sc)
            if quad:
                SQs.append(Sy[2:, :])
        else:
            xn, q = phi(xc, U[:, b], th, H[b])
        xc = xn
        Xs.append(xn)
        Qs.append(q)
    ins = [x] + ([S] if derivs else []) + [th, U, H] + ([G] if derivs and wrt_delay else []) \
        + [z, x0]
    outs = [ca.horzcat(*Xs)] + ([ca.horzcat(*Ss)] if derivs else [])
    if quad:
        outs += [ca.horzcat(*Qs)] + ([ca.horzcat(*SQs)] if derivs else [])
    name = "rk4_chunk" + ("_jac" if derivs else "") + ("_d" if derivs and wrt_delay else "") \
        + ("_q" if quad else "")
    return ca.Function(name, ins, [ca.densify(o) for o in outs])


@cache
def _block(derivs: bool, quad: bool, wrt_delay: bool) -> ca.Function:
    """``BLOCK`` chunks accumulated (``mapaccum``) with θ broadcast: the inputs of
    :func:`_chunk`, the per-step and per-chunk ones side by side."""
    chunk = _chunk(derivs, quad, wrt_delay)
    n_acc = 2 if derivs else 1
    acc = chunk.mapaccum(chunk.name() + "_block", BLOCK, n_acc, {})
    ins = [ca.MX.sym(chunk.name_in(i), acc.sparsity_in(i)) for i in range(acc.n_in())]
    ins[n_acc] = ca.MX.sym("theta", 6)
    args = list(ins)
    args[n_acc] = ca.repmat(ins[n_acc], 1, BLOCK)
    return ca.Function(acc.name(), ins, acc.call(args))


@dataclass
class _Layout:
    """Where each RK4 step of a grid sits: segments start at a chunk boundary, steps of an
    interval are consecutive; padding steps have h = 0 (the identity)."""

    n_steps: int  # padded to whole blocks
    U: np.ndarray  # (n_steps, 2)
    H: np.ndarray  # (n_steps,)
    G: np.ndarray  # (n_steps,) ∂h/∂d
    z: np.ndarray  # (n_chunks,) 1 where a segment starts
    start_seg: np.ndarray  # (n_chunks,) the segment starting there (−1: none)
    steps: np.ndarray  # (M,) steps of each interval
    real: np.ndarray  # (Σ steps,) the step index of each real step, interval by interval
    last: np.ndarray  # (M,) the step index of each interval's last step
    first_node: np.ndarray  # (S',) the first node of each segment with steps
    seg_with_steps: np.ndarray  # (S',) those segments


def _layout(grid: Grid, h: float) -> _Layout:
    cache = grid.__dict__.setdefault("_layouts", {})
    if h in cache:
        return cache[h]
    if len(cache) >= 4:  # h follows θ when the angular mode is fast: keep the latest few
        cache.pop(next(iter(cache)))
    n = steps_per_interval(grid.tau, h)
    per_seg_nodes = np.diff(grid.node_seg)
    n_int = np.maximum(per_seg_nodes - 1, 0)
    seg_of_int = np.repeat(np.arange(grid.n_segments), n_int)
    seg_steps = np.bincount(seg_of_int, weights=n, minlength=grid.n_segments).astype(int)
    padded = -(-seg_steps // CHUNK) * CHUNK
    seg_off = np.r_[0, np.cumsum(padded)]
    cum = np.cumsum(n) - n  # steps before each interval, over all segments
    int_first = np.r_[0, np.cumsum(n_int)][:-1]  # first interval of each segment
    seg_cum0 = np.zeros(grid.n_segments, int)
    seg_cum0[n_int > 0] = cum[int_first[n_int > 0]]
    first = seg_off[seg_of_int] + cum - seg_cum0[seg_of_int]
    total = int(seg_off[-1])
    per_block = CHUNK * BLOCK
    n_steps = max(per_block, -(-total // per_block) * per_block)
    real = np.repeat(first, n) + (np.arange(int(n.sum())) - np.repeat(cum, n))
    U = np.zeros((n_steps, 2))
    H = np.zeros(n_steps)
    G = np.zeros(n_steps)
    U[real] = np.repeat(grid.ref, n, axis=0)
    H[real] = np.repeat(grid.tau / n, n)
    G[real] = np.repeat(grid.dtau_dd / n, n)
    n_chunks = n_steps // CHUNK
    z = np.zeros(n_chunks)
    start_seg = np.full(n_chunks, -1)
    has = np.flatnonzero(seg_steps > 0)
    z[seg_off[has] // CHUNK] = 1.0
    start_seg[seg_off[has] // CHUNK] = has
    out = _Layout(n_steps, U, H, G, z, start_seg, n, real, first + n - 1,
                  grid.node_seg[has], has)
    cache[h] = out
    return out


class _Runner:
    """A block function evaluated block after block on numpy arrays (casadi's
    ``FunctionBuffer``: no conversions), the state handed on from one block to the next."""

    def __init__(self, derivs: bool, quad: bool, wrt_delay: bool) -> None:
        self.derivs, self.quad, self.wrt_delay = derivs, quad, wrt_delay
        self.P = len(SENS_COLS[wrt_delay])
        self.f = _block(derivs, quad, wrt_delay)

    def run(self, lay: _Layout, theta: np.ndarray, x0: np.ndarray):
        """(X (n_steps, 2), S (n_steps, 2, P) | None, Q (n_steps, 2) | None, SQ | None)."""
        derivs, quad, P = self.derivs, self.quad, self.P
        n = lay.n_steps
        X = np.zeros((n, 2))
        S = np.zeros((n, P, 2)) if derivs else None
        Q = np.zeros((n, 2)) if quad else None
        SQ = np.zeros((n, P, 2)) if derivs and quad else None
        X0 = np.zeros((lay.z.size, 2))
        ok = lay.start_seg >= 0
        X0[ok] = x0[lay.start_seg[ok]]
        th = np.ascontiguousarray(theta, float)
        x_in = np.zeros(2)
        S_in = np.zeros((P, 2))
        per_step = [lay.U, lay.H] + ([lay.G] if derivs and self.wrt_delay else [])
        outs = [a for a in (X, S, Q, SQ) if a is not None]
        fb, call = self.f.buffer()
        steps, chunks = CHUNK * BLOCK, BLOCK
        for k in range(n // steps):
            s, e = k * steps, (k + 1) * steps
            c, f = k * chunks, (k + 1) * chunks
            ins = [x_in] + ([S_in] if derivs else []) + [th] + [a[s:e] for a in per_step] \
                + [lay.z[c:f], X0[c:f]]
            # the buffer keeps raw pointers: hold the (contiguous) arrays until the call
            flat = [np.ascontiguousarray(a).reshape(-1) for a in ins]
            views = [a[s:e].reshape(-1) for a in outs]  # row blocks: views, written in place
            for i, a in enumerate(flat):
                fb.set_arg(i, memoryview(a))
            for i, a in enumerate(views):
                fb.set_res(i, memoryview(a))
            call()
            if fb.ret() != 0:
                raise RuntimeError(f"casadi could not evaluate {self.f.name()}")
            x_in = X[e - 1].copy()
            if derivs:
                S_in = S[e - 1].copy()
        if derivs:
            S = S.transpose(0, 2, 1)
            SQ = SQ.transpose(0, 2, 1) if quad else None
        return X, S, Q, SQ


@cache
def _runner(derivs: bool, quad: bool, wrt_delay: bool) -> _Runner:
    return _Runner(derivs, quad, wrt_delay)


def build() -> None:
    """Build every casadi Function of the simulation now (each is built once per process,
    on first use otherwise; a few tens of ms in all)."""
    for derivs in (False, True):
        for quad in (False, True):
            for wrt_delay in ((False, True) if derivs else (False,)):
                _runner(derivs, quad, wrt_delay)


@dataclass
class Shot:
    """A simulation over a grid: node states, interval quadratures, sensitivities."""

    X: np.ndarray  # (N, 2)
    q: np.ndarray  # (M, 2)
    S: np.ndarray | None = None  # (N, 2, 9)
    Q: np.ndarray | None = None  # (M, 2, 9)
    h: float = H_MAX


def shoot(theta: np.ndarray, grid: Grid, x0: np.ndarray, *, derivs: bool = False,
          h: float | None = None, wrt_delay: bool = True) -> Shot:
    """Simulate every segment of ``grid`` from ``x0`` (S, 2) with θ; with ``derivs`` the
    sensitivities of the node states and quadratures to (θ, d, x₀) — the d column zero
    unless ``wrt_delay``."""
    th = np.asarray(theta, np.float64)
    h = step_length(th) if h is None else float(h)
    x0 = np.reshape(np.asarray(x0, np.float64), (-1, 2))
    lay = _layout(grid, h)
    quad = grid.window > 0.0
    X, S, Q, SQ = _runner(derivs, quad, wrt_delay and derivs).run(lay, th, x0)
    N, M = grid.n_nodes, grid.n_intervals
    Xn = np.zeros((N, 2))
    Xn[lay.first_node] = x0[lay.seg_with_steps]
    ends = grid.frm + 1
    Xn[ends] = X[lay.last]
    Sn = Qn = None
    q = np.zeros((M, 2))
    starts = np.cumsum(lay.steps) - lay.steps
    if quad and M:
        q = np.add.reduceat(Q[lay.real], starts, axis=0)
    if derivs:
        cols = list(SENS_COLS[wrt_delay])
        Sn = np.zeros((N, 2, N_PARAMS))
        Sn[lay.first_node, 0, X0_COLS[0]] = 1.0
        Sn[lay.first_node, 1, X0_COLS[1]] = 1.0
        Sn[np.ix_(ends, [0, 1], cols)] = S[lay.last]
        Qn = np.zeros((M, 2, N_PARAMS))
        if quad and M:
            Qn[:, :, cols] = np.add.reduceat(SQ[lay.real], starts, axis=0)
    return Shot(Xn, q, Sn, Qn, h)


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
