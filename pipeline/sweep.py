"""Monte Carlo gain sweeps: many seeded closed-loop runs, on a local process pool or a
Dask cluster (issue 7).

Each run is a pure function of (gain set, scenario seed): :func:`run_one` draws the room
with :meth:`pipeline.gains.ScenarioDistribution.scenario` (``random_scenario(seed, …)``),
runs :func:`pipeline.loop.run_scenario` with the same seed for the twin's noise, and
returns a plain dict (a *row*). Nothing in a row depends on the machine, the process or
the order of the runs, so the same sweep gives the same rows on one core, on a process
pool and on a cluster.

Failures are rows too: an exception inside a run becomes a row with ``error`` set (type,
message, the last traceback line); a worker process that dies (segfault, OOM kill) is found
by re-running the chunks that were in flight one run at a time in a fresh one-worker pool,
and the run that kills it again gets an ``error`` row saying so. Ctrl-C stops the sweep,
keeps the rows finished so far and marks the result ``interrupted``.

Backends:

* local (default): ``concurrent.futures.ProcessPoolExecutor`` with the ``forkserver``
  context (``spawn`` where there is none); the fork server preloads MuJoCo and the
  pipeline, so workers start warm, and runs travel in chunks to keep the per-run
  overhead small;
* ``scheduler="tcp://host:8786"`` (or a ``distributed.Client``): the same chunks go to a
  ``dask.distributed`` cluster (``pip install 'wheelchair-twin[cluster]'``).
"""

from __future__ import annotations

import math
import multiprocessing as mp
import os
import signal
import sys
import time
import traceback
from collections import deque
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field

from pipeline.gains import GainSet, ScenarioDistribution
from pipeline.loop import LoopConfig
from twin.errors import InputError

#: modules the fork server (and each worker) imports once, before the first run
PRELOAD = ("twin.sim", "pipeline.loop", "pipeline.slam", "pipeline.sweep")

#: numeric metrics of a row (pipeline.metrics.Metrics), for quantiles and plots
METRIC_KEYS = ("min_clearance_m", "time_s", "rms_tracking_m", "peak_accel_mps2",
               "peak_jerk_mps3", "peak_yaw_accel_radps2", "peak_speed_near_door_mps",
               "slam_error_at_door_m", "slam_heading_error_at_door_deg", "nees_mean")


@dataclass(frozen=True)
class RunTask:
    """One run of a sweep: everything a worker needs, nothing it must look up.

    ``fault`` is a test hook: ``"raise"`` makes the run raise, ``"crash"`` kills the
    worker process (``os._exit``), as a segfault in MuJoCo would.
    """

    index: int  # position in the sweep: rows are returned in this order
    gain_set: str
    config: LoopConfig
    distribution: ScenarioDistribution
    seed: int
    fault: str | None = None


@dataclass
class SweepResult:
    """Rows of the runs that finished (in task order), and how the sweep went."""

    rows: list[dict]
    total: int  # runs asked for
    interrupted: bool = False
    backend: str = "local"
    workers: int = 1
    wall_s: float = 0.0
    crashes: int = 0  # worker processes that died (local pool)
    notes: list[str] = field(default_factory=list)


def make_tasks(sets: Sequence[GainSet], distribution: ScenarioDistribution, runs: int, *,
               seed_offset: int = 0, faults: dict[int, str] | None = None) -> list[RunTask]:
    """The runs of a sweep: every gain set on the seeds ``seed_offset … seed_offset+runs−1``
    (the same rooms for every set, so that sets are compared on equal terms)."""
    faults = faults or {}
    tasks = []
    for s in sets:
        for i in range(runs):
            seed = seed_offset + i
            tasks.append(RunTask(len(tasks), s.name, s.config, distribution, seed,
                                 faults.get(seed)))
    return tasks


# --------------------------------------------------------------------------- one run

def _base_row(task: RunTask) -> dict:
    return {"gain_set": task.gain_set, "seed": task.seed, "door_width_m": None,
            "disposition": None, "person": None, "occupant_mass_kg": None,
            "start_distance_m": None, "error": None}


def error_row(task: RunTask, message: str) -> dict:
    """The row of a run that produced no metrics."""
    row = _base_row(task)
    row["error"] = message
    row["success"] = False
    return row


def run_one(task: RunTask) -> dict:
    """Run one task and return its row; never raises (an exception becomes ``error``)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import numpy as np

    from pipeline.loop import run_scenario

    row = _base_row(task)
    try:
        sc = task.distribution.scenario(task.seed)
        row.update(door_width_m=sc.door.width if sc.door else None,
                   disposition=sc.door.disposition if sc.door else None,
                   person=sc.person is not None, occupant_mass_kg=float(sc.occupant_mass),
                   start_distance_m=float(np.hypot(*(sc.start[:2] - sc.door.midpoint)))
                   if sc.door else None)
        if task.fault == "raise":
            raise RuntimeError(f"fault injected for seed {task.seed} (test hook)")
        if task.fault == "crash":
            os._exit(77)
        # each run gets its own copy of the config (the pipeline writes into it)
        import copy

        result = run_scenario(sc, seed=task.seed, config=copy.deepcopy(task.config))
    except Exception as exc:  # noqa: BLE001 - every failure must become a row
        tb = traceback.extract_tb(exc.__traceback__)
        where = f" (at {tb[-1].filename.rsplit('/', 1)[-1]}:{tb[-1].lineno})" if tb else ""
        row["error"] = f"{type(exc).__name__}: {exc}{where}"
        row["success"] = False
        return row
    m = result.metrics.to_dict()
    row.update(m)
    row["success"] = bool(m["crossed"] and not m["collision"])
    return row


def run_chunk(tasks: Sequence[RunTask]) -> list[dict]:
    """Rows of several tasks, run one after the other in this process."""
    return [run_one(t) for t in tasks]


def _worker_init() -> None:
    """Pool worker start: Ctrl-C is the parent's business; warm the imports and load the
    compiled kernels (``pipeline.jit.warm_up``) before the first run."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.environ.setdefault("MUJOCO_GL", "egl")
    for name in PRELOAD:
        try:
            __import__(name)
        except ImportError:
            pass
    from pipeline.jit import warm_up

    warm_up()


def _warm(_: object = None) -> int:
    return os.getpid()


# --------------------------------------------------------------------------- backends

def default_chunk(n: int, workers: int) -> int:
    """Runs per chunk: about eight chunks per worker, at most four runs each."""
    return max(1, min(4, math.ceil(n / (8 * max(1, workers)))))


def _chunks(tasks: Sequence[RunTask], size: int) -> list[list[RunTask]]:
    return [list(tasks[i:i + size]) for i in range(0, len(tasks), size)]


def _context():
    methods = mp.get_all_start_methods()
    if "forkserver" in methods:
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(list(PRELOAD))
        return ctx
    return mp.get_context("spawn")


def new_pool(workers: int) -> ProcessPoolExecutor:
    """A process pool of warm workers (see the module doc)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    return ProcessPoolExecutor(max_workers=workers, mp_context=_context(),
                               initializer=_worker_init)


def _kill(ex: ProcessPoolExecutor) -> None:
    """Stop a pool now, without waiting for the runs in flight."""
    procs = list((getattr(ex, "_processes", None) or {}).values())
    for p in procs:
        try:
            p.terminate()
        except Exception:  # noqa: BLE001 - already gone
            pass
    ex.shutdown(wait=False, cancel_futures=True)


class _Collector:
    """Gathers rows, drives the progress bar and the per-row callback."""

    def __init__(self, total: int, progress, on_row) -> None:
        self.rows: dict[int, dict] = {}
        self.total = total
        self.progress = progress
        self.on_row = on_row

    def add(self, task: RunTask, row: dict) -> None:
        self.rows[task.index] = row
        if self.progress is not None:
            self.progress(len(self.rows) / max(1, self.total))
        if self.on_row is not None:
            self.on_row(row)

    def ordered(self) -> list[dict]:
        return [self.rows[i] for i in sorted(self.rows)]


def _run_isolated(task: RunTask) -> dict:
    """Run one task alone in a fresh one-worker pool: a row, or a crash row if the
    worker dies again."""
    ex = new_pool(1)
    try:
        return ex.submit(run_one, task).result()
    except BrokenProcessPool:
        return error_row(task, "worker process died while running this seed "
                         "(re-run alone, it died again)")
    finally:
        ex.shutdown(wait=True, cancel_futures=True)


def _local(tasks: list[RunTask], workers: int, chunk: int, col: _Collector,
           res: SweepResult, pool: ProcessPoolExecutor | None = None) -> None:
    pending = deque(_chunks(tasks, chunk))
    window = 2 * workers
    own = pool is None
    ex = pool or new_pool(workers)
    inflight: dict[Future, list[RunTask]] = {}
    try:
        while pending or inflight:
            while pending and len(inflight) < window:
                ch = pending.popleft()
                inflight[ex.submit(run_chunk, ch)] = ch
            done, _ = wait(inflight, return_when=FIRST_COMPLETED)
            broken: list[list[RunTask]] = []
            for f in done:
                ch = inflight.pop(f)
                try:
                    rows = f.result()
                except BrokenProcessPool:
                    broken.append(ch)
                    continue
                except Exception as exc:  # noqa: BLE001 - e.g. a task that cannot pickle
                    rows = [error_row(t, f"{type(exc).__name__}: {exc}") for t in ch]
                for t, row in zip(ch, rows, strict=True):
                    col.add(t, row)
            if broken:
                # the pool is dead and took every chunk in flight with it: re-run those
                # one run at a time, alone, to find the one that kills its worker
                res.crashes += 1
                suspects = broken + list(inflight.values())
                inflight.clear()
                _kill(ex)
                for ch in suspects:
                    for t in ch:
                        col.add(t, _run_isolated(t))
                ex = new_pool(workers)
                own = True
    except KeyboardInterrupt:
        res.interrupted = True
        _kill(ex)
        own = False
    finally:
        if own:
            ex.shutdown(wait=True)


def _client(scheduler):
    try:
        import distributed
    except ImportError:
        raise InputError("<argument>", "--scheduler", "needs dask.distributed: "
                         "pip install 'wheelchair-twin[cluster]'") from None
    if isinstance(scheduler, distributed.Client):
        return scheduler, False
    address = getattr(scheduler, "scheduler_address", scheduler)
    try:
        return distributed.Client(address, timeout=10), True
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError("<argument>", "--scheduler",
                         f"cannot reach a Dask scheduler at {address!r} ({exc})") from None


def _dask(tasks: list[RunTask], scheduler, chunk: int, col: _Collector,
          res: SweepResult) -> None:
    client, own = _client(scheduler)  # a clear InputError when dask is missing
    from distributed import as_completed

    futures = []
    try:
        res.workers = max(1, sum(client.nthreads().values()))
        chunks = _chunks(tasks, chunk)
        futures = [client.submit(run_chunk, ch, pure=False) for ch in chunks]
        owner = {f.key: ch for f, ch in zip(futures, chunks, strict=True)}
        ac = as_completed(futures)
        for f in ac:
            ch = owner[f.key]
            try:
                rows = f.result()
            except Exception as exc:  # noqa: BLE001 - KilledWorker and the like
                if len(ch) > 1:  # find the run at fault: resubmit them one by one
                    for t in ch:
                        g = client.submit(run_chunk, [t], pure=False)
                        owner[g.key] = [t]
                        futures.append(g)
                        ac.add(g)
                    continue
                rows = [error_row(t, f"{type(exc).__name__}: {exc}") for t in ch]
            for t, row in zip(ch, rows, strict=True):
                col.add(t, row)
    except KeyboardInterrupt:
        res.interrupted = True
        client.cancel(futures)
    finally:
        if own:
            client.close()


def _cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def run_sweep(tasks: Sequence[RunTask], *, workers: int | None = None, scheduler=None,
              chunk: int | None = None, progress: Callable[[float], None] | None = None,
              on_row: Callable[[dict], None] | None = None,
              pool: ProcessPoolExecutor | None = None) -> SweepResult:
    """Run the tasks and collect their rows (in task order).

    Args:
        workers: local worker processes (default: the CPU count); 0 runs in this process.
        scheduler: a Dask scheduler address, ``LocalCluster`` or ``Client``: run there.
        chunk: runs per chunk sent to a worker (default :func:`default_chunk`).
        progress: called with the fraction of runs done.
        on_row: called with each row as it arrives (a ``KeyboardInterrupt`` raised here
            stops the sweep like Ctrl-C).
        pool: an already warm pool to use (the bench); it is left open.
    """
    tasks = list(tasks)
    t0 = time.perf_counter()
    col = _Collector(len(tasks), progress, on_row)
    if scheduler is not None:
        res = SweepResult([], len(tasks), backend="dask")
        _dask(tasks, scheduler, chunk or default_chunk(len(tasks), 4), col, res)
    else:
        n = _cpus() if workers is None else workers
        res = SweepResult([], len(tasks), backend="local" if n else "serial", workers=max(n, 1))
        if n == 0:
            try:
                for t in tasks:
                    col.add(t, run_one(t))
            except KeyboardInterrupt:
                res.interrupted = True
        else:
            _local(tasks, n, chunk or default_chunk(len(tasks), n), col, res, pool)
    res.rows = col.ordered()
    res.wall_s = time.perf_counter() - t0
    if res.interrupted:
        res.notes.append(f"interrupted: {len(res.rows)} of {len(tasks)} runs finished")
    return res


# --------------------------------------------------------------------------- verdicts

def wilson_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a success rate k/n (scipy.stats.binomtest)."""
    if n == 0:
        return (0.0, 1.0)
    from scipy.stats import binomtest

    ci = binomtest(k, n).proportion_ci(confidence_level=confidence, method="wilson")
    return (float(ci.low), float(ci.high))


def quantiles(values: Sequence[float]) -> dict:
    """n, mean, min, p5, p25, p50, p75, p95, max of the finite values (None when empty)."""
    import numpy as np

    v = np.array([x for x in values if isinstance(x, (int, float)) and x is not None
                  and math.isfinite(x)], float)
    keys = ("min", "p5", "p25", "p50", "p75", "p95", "max")
    if v.size == 0:
        return {"n": 0, "mean": None, **{k: None for k in keys}}
    q = np.quantile(v, [0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0])
    return {"n": int(v.size), "mean": float(v.mean()),
            **{k: float(x) for k, x in zip(keys, q, strict=True)}}


def comfort_violations(row: dict, limits) -> list[str]:
    """:meth:`pipeline.comfort.ComfortLimits.violations` of a row (missing → no check)."""
    from types import SimpleNamespace

    keys = ("peak_accel_mps2", "peak_jerk_mps3", "min_clearance_m", "peak_speed_near_door_mps")
    vals = {k: (row.get(k) if row.get(k) is not None else math.nan) for k in keys}
    return limits.violations(SimpleNamespace(**vals))


@dataclass
class Verdict:
    """A gain set judged against the criteria of its gains file."""

    gain_set: str
    runs: int
    successes: int
    success_rate: float
    ci95: tuple[float, float]
    required_rate: float
    collisions: int
    allowed_collisions: int
    comfort_violations: int  # crossed runs that break a comfort limit
    errors: int
    passed: bool
    reasons: list[str]
    quantiles: dict
    worst: list[dict]
    limits: object = None  # the ComfortLimits applied

    def to_dict(self) -> dict:
        d = {k: v for k, v in self.__dict__.items() if k != "limits"}
        d["ci95"] = list(self.ci95)
        if self.limits is not None:
            d["comfort_limits"] = dict(self.limits.__dict__)
        return d


def _badness(row: dict, limits) -> tuple:
    """Sort key, worst first: errors, collisions, not crossed, comfort, then the run
    closest to a limit (largest value / limit ratio)."""
    def ratio(key, lim, inverse=False):
        v = row.get(key)
        if v is None or not math.isfinite(v):
            return 0.0
        return lim / max(v, 1e-6) if inverse else v / lim

    closest = max(ratio("peak_accel_mps2", limits.peak_accel_mps2),
                  ratio("peak_jerk_mps3", limits.peak_jerk_mps3),
                  ratio("peak_speed_near_door_mps", limits.max_speed_near_door_mps),
                  ratio("min_clearance_m", limits.min_clearance_m, inverse=True))
    if row.get("error"):
        cat = 0
    elif row.get("collision"):
        cat = 1
    elif not row.get("crossed"):
        cat = 2
    elif comfort_violations(row, limits):
        cat = 3
    else:
        cat = 4
    return (cat, -closest, row["seed"])


def _why(row: dict, limits) -> str:
    if row.get("error"):
        return f"error: {row['error']}"
    if row.get("collision"):
        return f"collision with {', '.join(row.get('contacts') or [])} ({row.get('result')})"
    if not row.get("crossed"):
        return f"not crossed ({row.get('result')})"
    v = comfort_violations(row, limits)
    if v:
        return "comfort: " + "; ".join(v)
    return (f"passed; closest to the limits (accel {row['peak_accel_mps2']:.2f} m/s², jerk "
            f"{row['peak_jerk_mps3']:.2f} m/s³, clearance {row['min_clearance_m']:.3f} m)")


def judge(gain_set: str, rows: Sequence[dict], criteria, *, worst: int = 5) -> Verdict:
    """The verdict of one gain set's rows against :class:`pipeline.gains.Criteria`.

    Passes when the success rate (crossed, no collision; a run that raised counts as a
    failure) is at least ``criteria.success_rate``, collisions ≤ ``criteria.collisions``,
    no crossed run breaks a comfort limit, and no run raised. The 95 % Wilson interval of
    the rate is reported next to it (its lower bound is what the runs prove).
    """
    limits = criteria.comfort
    n = len(rows)
    k = sum(bool(r.get("success")) for r in rows)
    coll = sum(bool(r.get("collision")) for r in rows)
    errors = sum(bool(r.get("error")) for r in rows)
    comfort = sum(1 for r in rows if r.get("crossed") and not r.get("error")
                  and comfort_violations(r, limits))
    rate = k / n if n else 0.0
    reasons = []
    if n == 0:
        reasons.append("no runs finished")
    if rate < criteria.success_rate:
        reasons.append(f"success rate {100 * rate:.1f} % < {100 * criteria.success_rate:.1f} %")
    if coll > criteria.collisions:
        reasons.append(f"{coll} run(s) with a collision (allowed {criteria.collisions})")
    if comfort:
        reasons.append(f"{comfort} crossed run(s) break a comfort limit")
    if errors:
        reasons.append(f"{errors} run(s) raised an error")
    ranked = sorted(rows, key=lambda r: _badness(r, limits))[:worst]
    return Verdict(
        gain_set, n, k, rate, wilson_interval(k, n), criteria.success_rate, coll,
        criteria.collisions, comfort, errors, not reasons, reasons,
        {key: quantiles([r.get(key) for r in rows]) for key in METRIC_KEYS},
        [{"seed": r["seed"], "why": _why(r, limits)} for r in ranked], limits)


# --------------------------------------------------------------------------- replay

def _deg_exact(rad: float) -> float:
    """A degree value whose ``math.radians`` is exactly ``rad`` (for bit-exact replay)."""
    d = math.degrees(rad)
    for _ in range(64):
        r = math.radians(d)
        if r == rad:
            return d
        d = math.nextafter(d, math.inf if r < rad else -math.inf)
    return math.degrees(rad)


def scenario_toml(sc) -> str:
    """A scenario file (``twin.scenario`` format) that loads back into ``sc``'s run:
    ``wheelchair-twin run FILE.toml`` replays a sweep run bit for bit."""
    r = sc.room
    if r is None or r.furniture or r.patches:
        raise ValueError("scenario_toml writes generated rooms without furniture only")
    lines = [f"# replay of {sc.source}", f'name = "{sc.name}"', f"seed = {sc.seed}",
             f"time_limit = {sc.time_limit!r}", "", "[room]",
             f"width = {r.width!r}", f"depth = {r.depth!r}",
             f"wall_thickness = {r.wall_thickness!r}", f"wall_height = {r.wall_height!r}"]
    if r.door_width is None:
        lines.append("no_door = true")
    else:
        lines.append(f"door_width = {r.door_width!r}")
    lines += [f'disposition = "{r.disposition}"', f"door_offset = {r.door_offset!r}",
              f"beyond = {r.beyond!r}", "", "[start]", f"x = {float(sc.start[0])!r}",
              f"y = {float(sc.start[1])!r}", f"psi_deg = {_deg_exact(float(sc.start[2]))!r}"]
    if sc.person is not None:
        wps = ", ".join("[" + ", ".join(repr(float(x)) for x in w) + "]"
                        for w in sc.person.waypoints)
        lines += ["", "[person]", f"waypoints = [{wps}]", f"radius = {sc.person.radius!r}"]
    n = sc.noise
    lines += ["", "[sensor]", f"range_sigma = {n.range_sigma!r}", f"dropout = {n.dropout!r}",
              f"max_range = {n.max_range!r}", f"beams = {n.beams}", f"fov_deg = {n.fov_deg!r}",
              f"encoder_ticks = {n.encoder_ticks}", "", "[chair]",
              f"occupant_mass = {float(sc.occupant_mass)!r}", ""]
    return "\n".join(lines)


def warm_pool(workers: int) -> ProcessPoolExecutor:
    """A pool whose workers have all started and imported the pipeline."""
    ex = new_pool(workers)
    # one no-op per worker, a few at once so that every process gets started
    list(ex.map(_warm, range(4 * workers)))
    return ex


if __name__ == "__main__":  # pragma: no cover
    sys.exit("use `wheelchair-twin validate`")
