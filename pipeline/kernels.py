"""The decorator of the pipeline's compiled kernels: numba's ``njit``, cached on disk.

The per-scan stages (feature extraction, doorway detection, the sequential EKF) are loops
over a few hundred points and a few dozen small matrices; in plain numpy each step costs a
numpy call (≈1 µs of overhead) for a few flops. numba compiles those loops once (the first
call in a fresh install, a few seconds; then loaded from numba's cache next to the module,
or numba's per-user cache when that folder is read-only).

**Numerics.** Kernels are plain numeric code compiled with IEEE semantics: no
``fastmath`` (no reassociation, no fused multiply-add contraction, nan and inf honoured)
and ``error_model="numpy"`` (a float division by zero gives ±inf or nan as in numpy rather
than raising). The same inputs therefore give the same results on every run on one
machine — the sweeps rely on runs being pure functions of their seed. The kernels avoid
dividing by zero where an input can make a divisor vanish, so that they behave the same
when run as plain Python.

**Plain Python.** With ``NUMBA_DISABLE_JIT=1`` in the environment :func:`kernel` returns
the function itself: every kernel runs as ordinary Python, so that a debugger can step
through it — slower (a scan's extraction ≈2 ms instead of ≈0.03 ms, an EKF scan with 200
features in the state ≈1.4 s instead of ≈1.5 ms), with the same results, to the bit, as
compiled (``tests/pipeline/test_kernels.py`` checks it). For that the kernels use only
operations that round identically in both: ``+ − × /``, ``math.sqrt``, the C library's
``cos``/``sin``/``atan2``, and :func:`pipeline.geometry.distance` rather than
``math.hypot`` (which CPython computes with its own algorithm).

**Parameters.** A kernel's settings and inputs travel as one ``typing.NamedTuple`` record
per call site (e.g. ``doorway._Limits``, ``features._SegmentArgs``) rather than as two
dozen positional arguments: numba compiles a NamedTuple into a struct with named, typed
fields, it works unchanged as plain Python, and unlike a parameter array with index
constants the field names are checked and mixed types (counts and lengths) need no
casting. A record crosses from Python into a kernel as a plain tuple (``tuple(record)``)
and the kernel names it again on its first line (``lim = _Limits(*limits)``): numba's
dispatcher types a plain tuple of arrays and numbers in C, a NamedTuple through Python,
which costs about 1 µs per argument and call. The Python wrappers build the records with
explicit ``float``/``int`` conversions, so that every call has the same compiled
signature, and cache those that depend only on a frozen parameter dataclass.
"""

from __future__ import annotations

from collections.abc import Callable
from types import ModuleType
from typing import TypeVar

import numba
import numpy as np

F = TypeVar("F", bound=Callable)

#: whether kernels are compiled (False with ``NUMBA_DISABLE_JIT=1``: plain Python)
JIT = not numba.config.DISABLE_JIT

#: the options every kernel is compiled with (module docstring, "Numerics")
OPTIONS = dict(cache=True, nogil=True, error_model="numpy", fastmath=False)


def kernel(fn: F) -> F:
    """Compile ``fn`` with ``numba.njit`` and :data:`OPTIONS` (the function itself, marked
    as a kernel, when ``NUMBA_DISABLE_JIT=1``)."""
    fn.__pipeline_kernel__ = True
    return numba.njit(**OPTIONS)(fn)


def is_kernel(obj) -> bool:
    """Whether ``obj`` was made by :func:`kernel` (compiled or, with JIT disabled, plain)."""
    py = getattr(obj, "py_func", obj)
    return getattr(py, "__pipeline_kernel__", False) is True


def kernels_of(*modules: ModuleType) -> list:
    """The kernels defined in these modules (not those they import)."""
    return [v for m in modules for k, v in vars(m).items()
            if is_kernel(v) and getattr(v, "__module__", None) == m.__name__]


def as_f64(a) -> np.ndarray:
    """``a`` as a contiguous float64 array, the layout the kernels are compiled for (no
    copy when it already is one)."""
    return np.ascontiguousarray(a, np.float64)
