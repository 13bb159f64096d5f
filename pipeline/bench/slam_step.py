"""Timing of one SLAM step with a given number of features in the state (bench helper).

A synthetic map of ``n`` features (lines and corners on a ring), and a scan's worth of
``observed`` measurements of ``observed`` of them, built directly as
:class:`pipeline.perception.features.Features`; the time is that of ``predict`` + ``update``.
"""

from __future__ import annotations

import time

import numpy as np

from wheelchair_twin.pipeline.perception.doorway import Doorway
from wheelchair_twin.pipeline.perception.features import Features
from wheelchair_twin.pipeline.slam.ekf import Slam, SlamParams


def _features(n_lines: int, rng: np.random.Generator) -> Features:
    alpha = np.linspace(-np.pi, np.pi, n_lines, endpoint=False) + 0.01
    rho = 2.0 + 6.0 * rng.random(n_lines)
    t = np.column_stack((-np.sin(alpha), np.cos(alpha)))
    nrm = np.column_stack((np.cos(alpha), np.sin(alpha)))
    ends = np.stack((rho[:, None] * nrm - 0.5 * t, rho[:, None] * nrm + 0.5 * t), axis=1)
    cov = np.tile(np.diag([1e-4, 1e-5]), (n_lines, 1, 1))
    return Features(
        t=0.0, rho=rho, alpha=alpha, line_cov=cov, endpoints=ends,
        beams=np.zeros((n_lines, 2), int), npoints=np.full(n_lines, 20),
        corners=np.zeros((0, 2)), corner_cov=np.zeros((0, 2, 2)), convex=np.zeros(0, bool),
        corner_lines=np.zeros((0, 2), int), xy=np.zeros((0, 2)), valid=np.zeros(0, bool),
        cluster=np.zeros(0, int),
    )


def slam_step_ms(n: int, observed: int, repeat: int = 50) -> float:
    """Median time (ms) of predict + update with ``observed`` line measurements and ``n``
    features in the state."""
    rng = np.random.default_rng(0)
    full = _features(n, rng)
    door = Doorway(np.array([3.0, 0.0]), 0.9, 1e-4 * np.eye(2), "middle",
                   np.array([[3.0, 0.45], [3.0, -0.45]]), np.array([1.0, 0.0]))
    slam = Slam(SlamParams(capacity=n + 4))
    slam.start(full, door)
    pick = np.sort(rng.choice(n, observed, replace=False))
    obs = Features(
        t=0.0, rho=full.rho[pick], alpha=full.alpha[pick], line_cov=full.line_cov[pick],
        endpoints=full.endpoints[pick], beams=full.beams[pick], npoints=full.npoints[pick],
        corners=full.corners, corner_cov=full.corner_cov, convex=full.convex,
        corner_lines=full.corner_lines, xy=full.xy, valid=full.valid, cluster=full.cluster,
    )
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        slam.predict(0.0, 0.0, 0.1)
        slam.update(obs, door)
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e3)
