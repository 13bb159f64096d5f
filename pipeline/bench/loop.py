"""Closed-loop throughput next to the bare physics of the same scene, in one run.

``loop_rtf``: the whole pipeline (scan, features, doorway, SLAM, planner, controller)
against the twin on ``door-middle``; ``physics_rtf``: ``mj_step`` alone on the same
compiled model for the same simulated time. Both on one core, in paired blocks.
"""

from __future__ import annotations

import statistics
import time

from wheelchair_twin.pipeline.loop import DT, DoorCrossing, LoopConfig
from wheelchair_twin.twin.scenario import load
from wheelchair_twin.twin.sim import Twin
from wheelchair_twin.twin.timing import bare_physics_seconds


def run(repeats: int = 3) -> dict:
    from wheelchair_twin.pipeline.warmup import warm_up

    warm_up()  # compile or load the kernels outside the timed blocks
    sc = load("door-middle")
    loop, phys, ratio = [], [], []
    for _ in range(repeats):
        tw = Twin(sc, seed=0)
        pipe = DoorCrossing(tw.chair, LoopConfig())
        obs = tw.reset()
        t0 = time.perf_counter()
        while pipe.phase != "done" and tw.time < sc.time_limit:
            obs = tw.step(*pipe.step(obs))
        wall = time.perf_counter() - t0
        sim = tw.time
        tw.reset()
        pwall = bare_physics_seconds(tw, int(round(sim / DT)), (0.3, 0.0))
        loop.append(sim / wall)
        phys.append(sim / pwall)
        ratio.append(pwall / wall)
    # ``physics_rtf`` is the twin bench's key (same scene); this block's own paired
    # baseline is reported as ``loop_physics_rtf``
    return {"loop_rtf": statistics.median(loop), "loop_physics_rtf": statistics.median(phys),
            "loop_over_physics": statistics.median(ratio)}
