"""The decorator of the pipeline's compiled kernels: numba's ``njit``, cached on disk.

The per-scan stages (feature extraction, the sequential EKF) are loops over a few hundred
points and a few dozen small matrices; in plain numpy each step costs a numpy call
(≈1 µs of overhead) for a few flops. numba compiles those loops once (the first call in a
fresh install, a few seconds; then loaded from numba's cache next to the module, or
numba's per-user cache when that folder is read-only). The kernels need numba: a few
use LLVM's fused multiply-add (``llvm.fma``, exact IEEE) to round as numpy's BLAS does, so
``NUMBA_DISABLE_JIT=1`` does not run them as plain Python.

Kernels are compiled without ``fastmath`` so that results are IEEE-exact and identical on
every run (the sweeps rely on runs being pure functions of their seed).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

import numba
import numpy as np

F = TypeVar("F", bound=Callable)


def kernel(fn: F) -> F:
    """Compile ``fn`` with ``numba.njit(cache=True)``."""
    return numba.njit(cache=True, nogil=True)(fn)


def as_f64(a) -> np.ndarray:
    """``a`` as a contiguous float64 array, the layout the kernels are compiled for (no
    copy when it already is one)."""
    return np.ascontiguousarray(a, np.float64)
