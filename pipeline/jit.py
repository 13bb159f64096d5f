"""The decorator of the pipeline's compiled kernels: numba's ``njit``, cached on disk.

The per-scan stages (feature extraction, the sequential EKF) are loops over a few hundred
points and a few dozen small matrices; in plain numpy each step costs a numpy call
(≈1 µs of overhead) for a few flops. numba compiles those loops once (the first call in a
fresh install, a few seconds; then loaded from numba's cache next to the module, or
numba's per-user cache when that folder is read-only). ``NUMBA_DISABLE_JIT=1`` runs the
same kernels as plain Python (slow, for debugging with pdb).

Kernels are compiled without ``fastmath`` so that results are IEEE-exact and identical on
every run (the sweeps rely on runs being pure functions of their seed).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

import numba

F = TypeVar("F", bound=Callable)


def kernel(fn: F) -> F:
    """Compile ``fn`` with ``numba.njit(cache=True)``."""
    return numba.njit(cache=True, nogil=True)(fn)
