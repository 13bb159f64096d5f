"""Bare-physics timing of a twin's model: the baseline the benches measure against.

Only ``twin/`` imports MuJoCo, so the benches time the bare ``mj_step`` through here.
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

from wheelchair_twin.twin.sim import Twin


def bare_physics_seconds(tw: Twin, periods: int, ctrl: tuple[float, float]) -> float:
    """Wall seconds of ``periods`` control periods of ``mj_step`` alone on the twin's
    model, ``ctrl`` held: the baseline the twin and the closed loop are measured against."""
    m, d, steps = tw.model, tw.data, tw._steps_per_period
    t0 = time.perf_counter()
    for _k in range(periods):
        d.ctrl[:] = ctrl
        mujoco.mj_step(m, d, steps)
    return time.perf_counter() - t0


def save_state(tw: Twin) -> tuple[np.ndarray, np.ndarray, float]:
    """The physics state (qpos, qvel, time), to run two things from the same instant."""
    return tw.data.qpos.copy(), tw.data.qvel.copy(), float(tw.data.time)


def restore_state(tw: Twin, saved: tuple[np.ndarray, np.ndarray, float]) -> None:
    """Back to a state from :func:`save_state` (derived quantities recomputed)."""
    tw.data.qpos[:], tw.data.qvel[:], tw.data.time = saved
    mujoco.mj_forward(tw.model, tw.data)
