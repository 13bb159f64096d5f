"""Twin throughput: full twin stepping (servo + 10 Hz scan) vs bare physics, side by side.

Both run the same compiled ``door-middle`` scene in one process on one core, driving a
0.8 m circle in the middle of the room (walls within reach of the contact check, no
collisions). They alternate in short paired blocks, so that load from other processes
hits both alike; the real-time factor (RTF) is simulated seconds per wall second, and the
medians over the blocks are reported.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from wheelchair_twin.twin.scenario import load
from wheelchair_twin.twin.sim import CONTROL_PERIOD, Twin
from wheelchair_twin.twin.timing import bare_physics_seconds, restore_state, save_state

CIRCLE = (0.24, -0.3)  # u_ref, ω_ref: a 0.8 m circle


def run(block_seconds: float = 5.0, blocks: int = 12) -> dict:
    """``twin_rtf``, ``physics_rtf`` and ``twin_over_physics`` (medians of paired blocks)."""
    sc = load("door-middle")
    tw = Twin(sc.with_(start=np.array([2.0, 2.5, np.pi / 2])), seed=0)
    periods = int(round(block_seconds / CONTROL_PERIOD))
    twin_rtf, phys_rtf, ratio = [], [], []
    tw.reset(0)
    for _ in range(blocks):
        saved = save_state(tw)
        phys = bare_physics_seconds(tw, periods, CIRCLE)  # same model, same commands
        restore_state(tw, saved)
        t0 = time.perf_counter()
        for _k in range(periods):
            tw.step(*CIRCLE)
        full = time.perf_counter() - t0
        twin_rtf.append(block_seconds / full)
        phys_rtf.append(block_seconds / phys)
        ratio.append(phys / full)
    return {"twin_rtf": statistics.median(twin_rtf), "physics_rtf": statistics.median(phys_rtf),
            "twin_over_physics": statistics.median(ratio)}
