"""Compile (or load from numba's cache) every kernel of the pipeline before a run.

The first run after an install compiles the perception and SLAM kernels (about 20 s);
:func:`warm_up` does it up front — before a process pool starts, so that the workers load
the cache rather than each compile it — and :func:`announce_compilation` says so in one
line. This module sits above the kernel modules it compiles
(:mod:`wheelchair_twin.pipeline.kernels` imports nothing of the pipeline). With
``NUMBA_DISABLE_JIT=1`` the kernels are plain Python functions: there is nothing to
compile, :func:`compiled_on_disk` is True and :func:`warm_up` does nothing.
"""

from __future__ import annotations

from contextlib import contextmanager

from wheelchair_twin.pipeline.kernels import JIT, kernels_of
from wheelchair_twin.pipeline.perception import doorway, features
from wheelchair_twin.pipeline.planning import footprint, lattice
from wheelchair_twin.pipeline.slam import ekf

#: the modules whose kernels :func:`warm_up` compiles
KERNEL_MODULES = (features, doorway, ekf, footprint, lattice)


def _kernels(*modules) -> list:
    """The kernels of these modules (compiled dispatchers, or plain functions with JIT
    disabled)."""
    return kernels_of(*modules)


def compiled_on_disk(*modules) -> bool:
    """Whether numba's cache holds an entry for every kernel of these modules (False
    after a fresh install, until the first run has compiled them; True with JIT
    disabled, where nothing is compiled)."""
    import os

    if not JIT:
        return True
    for k in _kernels(*modules):
        cache = getattr(k, "_cache", None)
        index = getattr(getattr(cache, "_cache_file", None), "_index_path", None)
        if index is not None and not os.path.exists(index):
            return False
    return True


def announce_compilation(stream=None) -> None:
    """One line on ``stream`` (stderr) when the pipeline's kernels are about to be
    compiled (the first run after an install takes ~20 s longer), nothing otherwise."""
    import sys

    if not compiled_on_disk(*KERNEL_MODULES):
        print("wheelchair-twin: compiling the perception and SLAM kernels "
              "(once after an install, about 20 s)…", file=stream or sys.stderr, flush=True)


def warm_up() -> None:
    """Compile (or load from the cache) every kernel now, on a small synthetic scan: a
    wall 2 m ahead with a 1 m doorway in it and a side wall. Call it before starting a
    process pool, so that the workers load the cache rather than each compile it.
    Nothing to do with JIT disabled."""
    if not JIT:
        return
    announce_compilation()
    with _interruptible():
        _compile_all()


@contextmanager
def _interruptible():
    """Ctrl-C while numba compiles: numba may turn the KeyboardInterrupt into an error of
    its own (e.g. a RuntimeError while saving the cache); report it as the interrupt it
    was. An interrupted save leaves nothing that the next run would load."""
    import signal
    import threading

    hit = []

    def on_sigint(signum, frame):
        hit.append(signum)
        raise KeyboardInterrupt

    # only where Ctrl-C raises KeyboardInterrupt now (not in pool workers, which ignore it)
    main = threading.current_thread() is threading.main_thread() and \
        signal.getsignal(signal.SIGINT) is signal.default_int_handler
    old = signal.signal(signal.SIGINT, on_sigint) if main else None
    try:
        yield
    except Exception:
        if hit:
            raise KeyboardInterrupt from None
        raise
    finally:
        if main:
            signal.signal(signal.SIGINT, old)


def _compile_all() -> None:
    import math

    import numpy as np

    from wheelchair_twin.pipeline.perception.doorway import Doorway, detect_all
    from wheelchair_twin.pipeline.perception.features import extract
    from wheelchair_twin.pipeline.slam.ekf import Slam
    from wheelchair_twin.twin.observation import Scan

    ang = np.linspace(-math.pi / 2, math.pi / 2, 181)
    with np.errstate(divide="ignore"):
        front = 2.0 / np.cos(ang)  # the wall x = 2
        side = 1.5 / np.abs(np.sin(ang))  # side walls y = ±1.5
    r = np.minimum(front, side)
    y = r * np.sin(ang)
    r[(np.abs(y) < 0.5) & (front <= side)] = np.inf  # the doorway
    scan = Scan(0.0, r, ang, 10.0, (0.0, 0.0))
    f = extract(scan)
    detect_all(scan, f)
    door = Doorway(np.array([2.0, 0.0]), 1.0, 1e-4 * np.eye(2), "middle",
                   np.array([[2.0, 0.5], [2.0, -0.5]]), np.array([1.0, 0.0]))
    slam = Slam()
    slam.start(f, door)
    slam.predict(0.1, 0.0, 0.1)
    slam.update(f, door)
    body = footprint.Body(0.25, 0.75, 0.31, 0.7)
    h = np.column_stack((np.linspace(0.7, 1.5, 5), np.zeros(5)))
    psi = footprint.headings(h, 0.0, body.a)
    poses = np.column_stack((h[:, 0] - body.a * np.cos(psi), h[:, 1], psi))
    known = footprint.Obstacles(np.array([[2.0, 1.0]]), np.array([0.05]),
                                np.array([[2.0, -1.0, 0.0, 0.0, 0.22, 0.0]]))
    footprint.first_conflict(poses, 0.1 * np.arange(5), body, known)
    lattice.search(poses[0], np.array([2.0, 0.0]), np.array([1.0, 0.0]), body, known, 0.0,
                   params=lattice.LatticeParams(max_expansions=20))
