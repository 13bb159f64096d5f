"""Monte Carlo gain sweeps: many seeded closed-loop runs, on a local process pool or a
Dask cluster (issue 7).

Each run is a pure function of (gain set, scenario seed): :func:`run_one` draws the room
with :meth:`pipeline.sweeps.gains.ScenarioDistribution.scenario` (``random_scenario(seed, …)``),
runs :func:`pipeline.evaluation.run.run_scenario` with the same seed for the twin's noise, and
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

from wheelchair_twin.pipeline.loop import LoopConfig
from wheelchair_twin.pipeline.sweeps.gains import GainSet, ScenarioDistribution
from wheelchair_twin.twin.errors import InputError

#: modules the fork server (and each worker) imports once, before the first run
PRELOAD = ("wheelchair_twin.twin.sim", "wheelchair_twin.pipeline.evaluation.run",
           "wheelchair_twin.pipeline.slam.ekf", "wheelchair_twin.pipeline.sweeps.runner")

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
    policy: str | None = None  # "module:Class" run instead of the pipeline (picklable)
    oracle: bool = False  # also decide ``feasible`` (pipeline.evaluation.feasible)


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
               seed_offset: int = 0, faults: dict[int, str] | None = None,
               oracle: bool = False) -> list[RunTask]:
    """The runs of a sweep: every gain set on the seeds ``seed_offset … seed_offset+runs−1``
    (the same rooms for every set, so that sets are compared on equal terms). ``oracle``:
    every row also says whether a footprint-clear way exists in its room (``feasible``,
    from the scenario's truth; about 0.4 s a run on one core)."""
    faults = faults or {}
    tasks = []
    for s in sets:
        for i in range(runs):
            seed = seed_offset + i
            tasks.append(RunTask(len(tasks), s.name, s.config, distribution, seed,
                                 faults.get(seed), s.policy, oracle))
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
    import numpy as np

    from wheelchair_twin.pipeline.evaluation.run import run_scenario

    row = _base_row(task)
    try:
        sc = task.distribution.scenario(task.seed)
        row.update(door_width_m=sc.door.width if sc.door else None,
                   disposition=sc.door.disposition if sc.door else None,
                   person=sc.person is not None, occupant_mass_kg=float(sc.occupant_mass),
                   start_distance_m=float(np.hypot(*(sc.start[:2] - sc.door.midpoint)))
                   if sc.door else None)
        if task.oracle:
            from wheelchair_twin.pipeline.evaluation.feasible import clear_path_exists

            row["feasible"] = bool(clear_path_exists(sc))
        if task.fault == "raise":
            raise RuntimeError(f"fault injected for seed {task.seed} (test hook)")
        if task.fault == "crash":
            os._exit(77)
        if task.policy is not None:
            from wheelchair_twin.pipeline.policy import load_policy

            result = run_scenario(sc, seed=task.seed, policy=load_policy(task.policy))
        else:
            result = run_scenario(sc, seed=task.seed, config=task.config)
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


def _worker_init(parent: int | None = None) -> None:
    """Pool worker start: signals are the parent's business (it stops the pool, SIGKILL),
    the worker dies with the parent (:func:`_watch_parent`); warm the imports and load the
    compiled kernels (``pipeline.warmup.warm_up``) before the first run."""
    for name in ("SIGINT", "SIGTERM", "SIGHUP"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_IGN)
    if parent is not None:
        _watch_parent(parent)
    for name in PRELOAD:
        try:
            __import__(name)
        except ImportError:
            pass
    from wheelchair_twin.pipeline.warmup import warm_up

    warm_up()


def _watch_parent(parent: int, period: float = 0.25) -> None:
    """A daemon thread that ends this process as soon as ``parent`` is gone (killed with
    SIGKILL, say, so that it could not stop its pool) or this process was re-parented."""
    import threading

    ppid = os.getppid()

    def watch() -> None:
        while True:
            time.sleep(period)
            try:
                os.kill(parent, 0)
            except ProcessLookupError:
                os._exit(1)
            except PermissionError:  # pragma: no cover - a reused pid of another user
                os._exit(1)
            if os.getppid() != ppid:
                os._exit(1)

    threading.Thread(target=watch, name="watch-parent", daemon=True).start()


def _warm(_: object = None) -> int:
    return os.getpid()


def _warm_busy(_: object = None) -> int:
    """The worker's pid, after a moment's work (so that each worker gets one)."""
    time.sleep(0.3)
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
    return ProcessPoolExecutor(max_workers=workers, mp_context=_context(),
                               initializer=_worker_init, initargs=(os.getpid(),))


def _signals_held():
    """SIGINT/SIGTERM/SIGHUP held back while the pool starts its workers
    (:func:`twin.interrupts.held`): a signal in the middle would leave a worker that the
    pool does not know, or one half-started that outlives the pool's semaphores."""
    from wheelchair_twin.twin.interrupts import held

    return held()


def _kill(ex: ProcessPoolExecutor) -> None:
    """Stop a pool now, without waiting for the runs in flight (SIGKILL: the workers
    ignore the polite signals, which are the parent's to handle), and reap the workers."""
    procs = list((getattr(ex, "_processes", None) or {}).values())
    for p in procs:
        try:
            p.kill()
        except Exception:  # noqa: BLE001 - already gone
            pass
    ex.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        try:
            p.join(timeout=5)
        except Exception:  # noqa: BLE001 - already reaped
            pass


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


def _started_pool(workers: int) -> ProcessPoolExecutor:
    """:func:`new_pool` with every worker started and initialised before it is used, and
    SIGINT/SIGTERM/SIGHUP held back until then (a few seconds at most): a worker caught
    half-started by a signal would outlive the pool's semaphores and print a traceback."""
    ex = new_pool(workers)
    try:
        with _signals_held():
            seen: set[int] = set()
            end = time.monotonic() + 60.0
            while len(seen) < workers and time.monotonic() < end:
                seen |= set(ex.map(_warm_busy, range(workers)))
    except BaseException:
        _kill(ex)
        raise
    return ex


def _run_isolated(task: RunTask) -> dict:
    """Run one task alone in a fresh one-worker pool: a row, or a crash row if the
    worker dies again."""
    ex = new_pool(1)
    try:
        with _signals_held():
            future = ex.submit(run_one, task)
        return future.result()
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
    ex = pool or _started_pool(workers)
    inflight: dict[Future, list[RunTask]] = {}
    try:
        while pending or inflight:
            while pending and len(inflight) < window:
                ch = pending.popleft()
                with _signals_held():  # a submit may start a worker: never half of one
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
                ex = _started_pool(workers)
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


def warm_pool(workers: int) -> ProcessPoolExecutor:
    """A pool whose workers have all started and imported the pipeline."""
    ex = new_pool(workers)
    # one no-op per worker, a few at once so that every process gets started
    list(ex.map(_warm, range(4 * workers)))
    return ex


if __name__ == "__main__":  # pragma: no cover
    sys.exit("use `wheelchair-twin validate`")
