"""Timings of the controller and the planner: ``run() -> {"control_us", "plan_ms"}``.

``control_us``: one ``AdaptiveController.command`` (median of 2000 calls, adapting).
``plan_ms``: one ``FrontierPlanner.plan`` on a 181-beam scan of a room with a door in the
middle of the far wall, trajectory included (median of 50 calls). The scan is an analytic
ray cast built here so that the bench needs no simulator.
"""

from __future__ import annotations

import time

import numpy as np

from wheelchair_twin.pipeline.control import AdaptiveController, Reference
from wheelchair_twin.pipeline.planning.frontier import FrontierPlanner
from wheelchair_twin.twin.observation import Scan


def _room_scan(origin: np.ndarray, n: int = 181) -> Scan:
    """Laser at ``origin`` facing +x in a 5 × 4 m room, 0.9 m door at x = 5, y = 0."""
    segs = [((5, -2), (5, -0.45)), ((5, 0.45), (5, 2)), ((0, -2), (5, -2)), ((0, 2), (5, 2)),
            ((5, -3), (8, -3)), ((5, 3), (8, 3)), ((8, -3), (8, 3))]
    ang = np.deg2rad(np.arange(n) - (n - 1) / 2) * 180.0 / (n - 1)
    d = np.column_stack((np.cos(ang), np.sin(ang)))
    r = np.full(n, np.inf)
    for a, b in segs:
        a, e = np.asarray(a, float), np.subtract(b, a).astype(float)
        den = -d[:, 0] * e[1] + d[:, 1] * e[0]
        w = a - origin
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (-w[0] * e[1] + w[1] * e[0]) / den
            u = (d[:, 0] * w[1] - d[:, 1] * w[0]) / den
        hit = (np.abs(den) > 1e-12) & (t > 0) & (u >= 0) & (u <= 1)
        r = np.where(hit, np.minimum(r, t), r)
    r[r > 10.0] = np.inf
    return Scan(t=0.0, ranges=r, angles=ang, mount=(0.62, 0.0))


def _median_time(fn, n: int) -> float:
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def run() -> dict:
    ctrl = AdaptiveController()
    ctrl.mode = 2
    ref = Reference(np.array([0.3, 0.1]), np.array([0.4, 0.05]), np.array([0.1, 0.0]))
    pose = np.array([0.25, 0.08, 0.1])
    control_s = _median_time(lambda: ctrl.command(0.0, pose, 0.4, 0.05, ref, 0.1), 2000)

    pose_h = np.array([1.2, 0.0, 0.0])
    scan = _room_scan(pose_h[:2] + np.array([-0.08, 0.0]))
    planner = FrontierPlanner()
    door = np.array([5.0, 0.0])
    assert not planner.plan(scan, pose_h, door).blocked
    plan_s = _median_time(lambda: planner.plan(scan, pose_h, door), 50)
    return {"control_us": control_s * 1e6, "plan_ms": plan_s * 1e3}


if __name__ == "__main__":
    print(run())
