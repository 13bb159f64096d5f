"""Simulated identification logs from the θ model: excitation, noise, writing.

Used by the tests and the bench (issue 3, "Must show"): logs of the θ model of a chair
with a 125 kg occupant, 10 Hz, σ = 0.01 noise on u and ω, rich excitation.

Excitation (seeded): per channel, random steps of random level held for a random time
(log-uniform between ``hold`` bounds) plus a multi-sine of random phases (0.02–1.5 Hz),
clipped to the safe limits |u_ref| ≤ 1.2 m/s, |ω_ref| ≤ 1 rad/s. Steps excite the fast
angular mode (θ2/θ6), long holds the steady states (θ4, θ6) and independent u and ω the
cross terms θ3 ω² and θ5 u ω.

The noise-free response is integrated with RK4 at 50 substeps per sample, a finer grid than
the estimator's (``identification.model.SUBSTEPS``), so tests do not fit a model on its
own discretisation.
"""

from __future__ import annotations

import os

import numpy as np

from wheelchair_twin.identification.logs import Segment
from wheelchair_twin.identification.model import simulate

U_MAX = 1.2
W_MAX = 1.0
TRUTH_SUBSTEPS = 50


def _steps(rng: np.random.Generator, n: int, dt: float, level: float,
           hold: tuple[float, float]) -> np.ndarray:
    out = np.empty(n)
    k = 0
    while k < n:
        m = max(1, int(round(np.exp(rng.uniform(np.log(hold[0]), np.log(hold[1]))) / dt)))
        out[k:k + m] = rng.uniform(-level, level)
        k += m
    return out


def _multisine(rng: np.random.Generator, t: np.ndarray, amp: float, n_sines: int = 6
               ) -> np.ndarray:
    f = np.exp(rng.uniform(np.log(0.02), np.log(1.5), n_sines))
    ph = rng.uniform(0, 2 * np.pi, n_sines)
    s = np.sin(2 * np.pi * f[None, :] * t[:, None] + ph[None, :]).sum(axis=1)
    return amp * s / np.sqrt(n_sines / 2)


def excitation(n: int, dt: float = 0.1, seed: int = 0, u_max: float = U_MAX,
               w_max: float = W_MAX) -> tuple[np.ndarray, np.ndarray]:
    """Seeded command sequences ``(u_ref, ω_ref)`` of ``n`` samples within the limits."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    u = _steps(rng, n, dt, 0.8 * u_max, (0.3, 4.0)) + _multisine(rng, t, 0.3 * u_max)
    w = _steps(rng, n, dt, 0.8 * w_max, (0.1, 2.0)) + _multisine(rng, t, 0.3 * w_max)
    return np.clip(u, -u_max, u_max), np.clip(w, -w_max, w_max)


def simulated_log(theta: np.ndarray, duration: float = 300.0, dt: float = 0.1,
                  sigma: float = 0.01, seed: int = 0, window: float = 0.0,
                  source: str = "<simulated>") -> tuple[Segment, Segment]:
    """A noisy log of the θ model and its noise-free truth, as two segments.

    Args:
        theta: θ1…θ6.
        duration: seconds; ``round(duration / dt)`` samples.
        dt: sample period (s).
        sigma: standard deviation of the white Gaussian noise on u and ω.
        seed: seeds the excitation (``seed``) and the noise (``seed + 1``) generators.
        window: encoder averaging window (s); 0 measures instantaneously.
    """
    n = int(round(duration / dt))
    t = np.arange(n) * dt
    u_ref, w_ref = excitation(n, dt, seed)
    _, y = simulate(np.asarray(theta, float), t, u_ref, w_ref, (0.0, 0.0),
                    substeps=TRUTH_SUBSTEPS, window=window)
    rng = np.random.default_rng(seed + 1)
    noisy = y + sigma * rng.standard_normal(y.shape)
    truth = Segment(t, u_ref, w_ref, y[:, 0], y[:, 1], source)
    return Segment(t, u_ref, w_ref, noisy[:, 0], noisy[:, 1], source), truth


def simulated_async_log(theta: np.ndarray, n_samples: int = 3000, odom_hz: float = 50.0,
                        cmd_hz: float = 20.0, delay: float = 0.05, sigma: float = 0.01,
                        seed: int = 0, jitter: float = 0.001,
                        source: str = "<simulated async>") -> Segment:
    """A log as a real chair's bag has it: ``n_samples`` odometry stamps at ``odom_hz``
    and commands at ``cmd_hz``, each with its own phase and ``jitter`` (s), the commands
    acting ``delay`` s after their stamps, white noise ``sigma`` on u and ω (seeded).

    The truth is the θ model on the grid of those stamps with 1 ms RK4 steps.
    """
    from wheelchair_twin.identification.grid import build_grid
    from wheelchair_twin.identification.model import shoot

    rng = np.random.default_rng(seed)
    t_odom = 0.3 + np.arange(n_samples) / odom_hz + rng.uniform(-jitter, jitter, n_samples)
    t_odom = np.sort(t_odom)
    n_cmd = int(np.ceil((t_odom[-1] + 1.0) * cmd_hz))
    t_cmd = np.sort(0.013 + np.arange(n_cmd) / cmd_hz + rng.uniform(-jitter, jitter, n_cmd))
    u_cmd, w_cmd = excitation(n_cmd, 1.0 / cmd_hz, seed)
    cmd = (t_cmd, u_cmd, w_cmd)
    z = np.zeros(n_samples)
    seg = Segment(t_odom, z, z, z, z, source, 0, cmd)
    grid = build_grid([seg], 0.0, delay)
    shot = shoot(np.asarray(theta, float), grid, np.zeros(2), h=1e-3)
    y = shot.X[grid.meas_node]
    k0 = grid.kept[0]
    t = t_odom[k0:]
    noisy = y + sigma * rng.standard_normal(y.shape)
    idx = np.searchsorted(t_cmd, t, side="right") - 1
    return Segment(t, u_cmd[idx], w_cmd[idx], noisy[:, 0], noisy[:, 1], source, 0, cmd)


def write_log(path: str | os.PathLike[str], seg: Segment, window: float = 0.0) -> None:
    """Write a segment as a CSV or MCAP log with :class:`twin.logs.LogWriter`; the log
    records ``window`` as its encoder window (0: the instantaneous measurements that
    :func:`simulated_log` makes by default)."""
    from wheelchair_twin.twin.logs import LogWriter
    from wheelchair_twin.twin.observation import Encoders

    ticks = np.zeros(2, np.int64)
    with LogWriter(path) as log:
        for k in range(len(seg)):
            enc = Encoders(float(seg.t[k]), ticks, 0, float(seg.u[k]), float(seg.w[k]),
                           window)
            log.write(seg.t[k], seg.u_ref[k], seg.w_ref[k], enc)
