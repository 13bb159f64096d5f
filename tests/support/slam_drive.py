"""Drive the twin towards its door with a scripted command while running perception and
SLAM; returns the SLAM pose errors and NEES per step (test helper, needs the twin)."""

from __future__ import annotations

import numpy as np

from wheelchair_twin.pipeline.evaluation.consistency import nees, pose_error
from wheelchair_twin.pipeline.perception.doorway import detect
from wheelchair_twin.pipeline.perception.features import extract
from wheelchair_twin.pipeline.slam.ekf import Slam, SlamParams


def drive(seed: int, odometry: str = "encoders", steps: int = 120, stop: float = 1.0, **kw):
    from wheelchair_twin.twin.scenario import random_scenario
    from wheelchair_twin.twin.sim import Twin

    sc = random_scenario(seed, **kw)
    tw = Twin(sc, seed=seed)
    obs = tw.reset()
    slam = Slam(SlamParams(odometry=odometry))
    T0 = None
    errs, nes = [], []
    u_cmd = w_cmd = 0.0
    dt = 0.1
    ticks = None
    for _ in range(steps):
        prev_ticks, ticks = ticks, obs.encoders.ticks.copy()
        f = extract(obs.scan)
        d = detect(obs.scan, f)
        if not slam.started:
            if d is None:
                obs = tw.step(0.0, 0.3)
                continue
            slam.start(f, d)
            T0 = tw.truth().axle.copy()
        else:
            if odometry == "encoders":
                # average over the period from the change of ticks, as the closed loop
                # does (the encoders' own u, ω cover only their last 20 ms)
                dphi = (ticks - prev_ticks) * (2 * np.pi / obs.encoders.ticks_per_rev)
                r, track = tw.chair.wheel_radius, tw.chair.track
                slam.predict(r * (dphi[0] + dphi[1]) / (2 * dt),
                             r * (dphi[0] - dphi[1]) / (track * dt), dt)
            else:
                slam.predict(u_cmd, w_cmd, dt)
            slam.update(f, d)
            e = pose_error(T0, tw.truth().axle, slam.pose)
            errs.append(e)
            nes.append(nees(e, slam.pose_cov))
        # steer the axle towards the door's estimated position
        p = slam.pose
        g = slam.door - p[:2]
        dist = float(np.hypot(*g))
        if dist < stop:
            break
        bearing = float(np.arctan2(g[1], g[0]) - p[2])
        bearing = float(np.arctan2(np.sin(bearing), np.cos(bearing)))
        w_cmd = float(np.clip(1.2 * bearing, -0.6, 0.6))
        u_cmd = float(np.clip(0.4 * dist, 0.0, 0.4) * max(0.0, np.cos(bearing)))
        obs = tw.step(u_cmd, w_cmd)
    return np.array(errs).reshape(-1, 3), np.array(nes), slam
