"""The casadi simulation of the θ model over a grid (identification.model): the same
numbers as a plain RK4 loop written here from the model's equations, across the
simulation's chunk, block and segment boundaries, and sensitivities that are the
derivatives of that simulation (central differences, the delay's column included)."""

from __future__ import annotations

import numpy as np
import pytest

from wheelchair_twin.identification import model
from wheelchair_twin.identification.grid import build_grid
from wheelchair_twin.identification.logs import Segment
from wheelchair_twin.identification.model import predict, predict_jacobian, shoot
from wheelchair_twin.identification.simulate import simulated_async_log, simulated_log
from wheelchair_twin.twin.dynamics import THETA_125KG

TH = THETA_125KG


def _f(x, r, th):
    u, w = x
    return np.array([(th[2] * w * w - th[3] * u + r[0]) / th[0],
                     (-th[4] * u * w - th[5] * w + r[1]) / th[1]])


def _oracle(grid, th, x0, h):
    """Node states and interval integrals of ∫x dt by classical RK4, interval by interval
    (n = ⌈τ/h⌉ steps of τ/n), each segment from its x0."""
    X = np.zeros((grid.n_nodes, 2))
    q = np.zeros((grid.n_intervals, 2))
    for s in range(grid.n_segments):
        a, b = grid.node_seg[s], grid.node_seg[s + 1]
        if b <= a:
            continue
        x = np.array(x0[s], float)
        X[a] = x
        for node in range(a, b - 1):
            j = node - s
            n = int(np.clip(np.ceil(grid.tau[j] / h - 1e-9), 1, model.MAX_STEPS))
            dt = grid.tau[j] / n
            r = grid.ref[j]
            for _ in range(n):
                k1 = _f(x, r, th)
                x2 = x + dt / 2 * k1
                k2 = _f(x2, r, th)
                x3 = x + dt / 2 * k2
                k3 = _f(x3, r, th)
                x4 = x + dt * k3
                k4 = _f(x4, r, th)
                q[j] += dt / 6 * (x + 2 * x2 + 2 * x3 + x4)
                x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            X[node + 1] = x
    return X, q


def _segments():
    """Three segments of one log, of lengths such that the first ends inside a chunk, the
    second crosses a block boundary and the third starts on one and crosses two more: the
    state is handed on and reset across every kind of boundary (checked below)."""
    seg, _ = simulated_log(TH, duration=300.0, seed=3)
    return [seg.slice(slice(a, b)) for a, b in ((0, 37), (100, 249), (900, 1500))]


@pytest.mark.parametrize("window", [0.0, 0.02])
def test_simulation_is_rk4_across_chunks_blocks_and_segments(window):
    segs = _segments()
    grid = build_grid(segs, window, 0.031, moving_switches=True)
    layout = model._layout(grid, 0.01)
    block = model.CHUNK * model.BLOCK
    assert (np.flatnonzero(layout.z) * model.CHUNK).tolist() == [0, 416, block]
    assert layout.n_steps == 5 * block
    x0 = np.array([[0.3, -0.2], [0.0, 0.5], [-0.4, 0.1]])
    shot = shoot(TH, grid, x0, h=0.01, derivs=True)
    X, q = _oracle(grid, TH, x0, 0.01)
    np.testing.assert_allclose(shot.X, X, rtol=0, atol=1e-12)
    if window > 0:
        np.testing.assert_allclose(shot.q, q, rtol=0, atol=1e-14)
    # the residual-only simulation gives the same states
    np.testing.assert_array_equal(shoot(TH, grid, x0, h=0.01).X, shot.X)


@pytest.mark.parametrize("window, encoder_step", [(0.0, 0.0), (0.02, 0.002)])
def test_sensitivities_are_the_derivatives_of_the_simulation(window, encoder_step):
    """∂ŷ/∂(θ, d, x₀) from casadi's AD against central differences of the simulated
    measurements; for d the grid is rebuilt at d ± ε (its switch nodes move)."""
    a = simulated_async_log(TH, 400, delay=0.05, seed=4)
    b = simulated_async_log(TH, 300, delay=0.05, seed=5)
    b = Segment(b.t + 30.0, b.u_ref, b.w_ref, b.u, b.w, b.source, 1,
                (b.cmd[0] + 30.0, b.cmd[1], b.cmd[2]))
    segs = [a, b]
    d, h = 0.0531, 0.01

    def y(th, d, x0):
        g = build_grid(segs, window, d, moving_switches=True, encoder_step=encoder_step)
        return predict(g, shoot(th, g, x0, h=h))

    grid = build_grid(segs, window, d, moving_switches=True, encoder_step=encoder_step)
    assert grid.n_segments == 2 and np.any(grid.dtau_dd != 0)
    x0 = np.array([[0.1, -0.05], [0.2, 0.3]])
    J = predict_jacobian(grid, shoot(TH, grid, x0, h=h, derivs=True))
    for c in range(6):
        e = np.zeros(6)
        e[c] = 1e-6 * abs(TH[c])
        fd = (y(TH + e, d, x0) - y(TH - e, d, x0)) / (2 * e[c])
        np.testing.assert_allclose(J[..., c], fd, rtol=0, atol=1e-6 * np.abs(fd).max(),
                                   err_msg=f"θ{c + 1}")
    eps = 1e-6
    fd = (y(TH, d + eps, x0) - y(TH, d - eps, x0)) / (2 * eps)
    assert np.abs(fd).max() > 1.0  # the delay moves the prediction
    np.testing.assert_allclose(J[..., model.D_COL], fd, rtol=0, atol=1e-7 * np.abs(fd).max())
    for c, col in enumerate(model.X0_COLS):
        e = np.zeros_like(x0)
        e[:, c] = 1e-6
        fd = (y(TH, d, x0 + e) - y(TH, d, x0 - e)) / 2e-6
        np.testing.assert_allclose(J[..., col], fd, rtol=0, atol=1e-7)
    # without the delay's column the others are the same, and it is zero
    J0 = predict_jacobian(grid, shoot(TH, grid, x0, h=h, derivs=True, wrt_delay=False))
    np.testing.assert_array_equal(J0[..., model.D_COL], 0.0)
    cols = [c for c in range(model.N_PARAMS) if c != model.D_COL]
    np.testing.assert_allclose(J0[..., cols], J[..., cols], rtol=1e-13, atol=1e-15)
