"""Throughput of gain sweeps: ``run() -> {"sweep_speedup_2_workers", …}`` (issue 7).

The same runs (default gains, ``N_RUNS`` seeded random rooms without a person) go
through a warm one-worker pool and a warm two-worker pool, in paired blocks
1, 2, 2, 1, 1, 2, 2, 1 so that load from other work on the machine hits both alike (on
the shared 2-core machine a single 1, 2, 2, 1 round read anywhere from 1.8 to 2.4). Keys:

* ``sweep_runs_per_minute_1_worker``, ``sweep_runs_per_minute_2_workers``: runs finished
  per minute of wall-clock time, pool start-up excluded (workers are reused);
* ``sweep_speedup_2_workers``: the ratio of the two (target ≥ 1.8 on two cores);
* ``sweep_identical``: every block gave the same rows (runs are pure functions);
* ``sweep_cpu_s_per_run_1_worker``, ``…_2_workers``: worker CPU seconds per run (equal
  when the pool adds no per-run cost);
* ``sweep_core_share_2_workers``: worker CPU time / (wall time × 2), the share of two
  cores the two workers actually got — well below 1 means other work on the machine
  held a core and the speedup above says more about that than about the sweep;
* ``sweep_load_avg``: the 1-minute load average after the bench.
"""

from __future__ import annotations

import os
import time

from wheelchair_twin.pipeline.loop import LoopConfig
from wheelchair_twin.pipeline.sweeps.gains import GainSet, ScenarioDistribution
from wheelchair_twin.pipeline.sweeps.runner import make_tasks, run_sweep, warm_pool

N_RUNS = 20
ORDER = (1, 2, 2, 1) * 2  # pool sizes of the timed blocks


def run(n_runs: int = N_RUNS) -> dict:
    tasks = make_tasks([GainSet("default", LoopConfig())],
                       ScenarioDistribution(person_probability=0.0), n_runs)
    from wheelchair_twin.pipeline.warmup import warm_up

    warm_up()  # the cache exists before the workers load it
    pools = {1: warm_pool(1), 2: warm_pool(2)}
    wall = {1: 0.0, 2: 0.0}
    cpu = {1: 0.0, 2: 0.0}
    rows = []
    try:
        for w in ORDER:
            c0 = _pool_cpu(pools[w])
            t0 = time.perf_counter()
            res = run_sweep(tasks, workers=w, pool=pools[w], chunk=1)
            wall[w] += time.perf_counter() - t0
            cpu[w] += _pool_cpu(pools[w]) - c0
            rows.append(res.rows)
    finally:
        for p in pools.values():
            p.shutdown(wait=True)
    per_pool = ORDER.count(1) * n_runs  # runs timed on each pool
    rpm = {w: 60.0 * per_pool / wall[w] for w in wall}
    return {
        "sweep_runs_per_minute_1_worker": rpm[1],
        "sweep_runs_per_minute_2_workers": rpm[2],
        "sweep_speedup_2_workers": wall[1] / wall[2],
        "sweep_identical": all(r == rows[0] for r in rows),
        "sweep_cpu_s_per_run_1_worker": cpu[1] / per_pool,
        "sweep_cpu_s_per_run_2_workers": cpu[2] / per_pool,
        "sweep_core_share_2_workers": cpu[2] / (2 * wall[2]),
        "sweep_load_avg": os.getloadavg()[0],
        "sweep_bench_runs": n_runs,
    }


def _pool_cpu(pool) -> float:
    """CPU seconds (user + system) used so far by the pool's worker processes."""
    import psutil

    total = 0.0
    for p in (getattr(pool, "_processes", None) or {}).values():
        try:
            t = psutil.Process(p.pid).cpu_times()
            total += t.user + t.system
        except psutil.Error:
            pass
    return total
