"""Identification bench (issue 3 "Must show", issue 12 item 6): 3000 samples, timed.

``run()`` simulates a 125 kg log (θ of Martins et al. 2008), 300 s at 10 Hz = 3000 samples,
σ = 0.01 noise on u and ω, seed 0, and identifies it with both methods on all samples (no
hold-out, the delay known to be 0): wall times ``identify_s`` (output error, started from
the least-squares estimate, which is included in the time) and ``identify_ls_s``, and
errors ``identify_error`` / ``identify_ls_error``: the largest of the *relative* errors of
θ1, θ4, θ6 and the *absolute* errors of θ3, θ5 (the shape of the issue's acceptance: 1 %
and ±0.002), plus the per-parameter relative errors under ``*_rel_errors``.

``identify_async_s``: the same for an asynchronous log as a real chair's bag has it —
3000 odometry samples at 50 Hz and commands at 20 Hz with their own phases and 1 ms jitter,
acting 50 ms after their stamps — with the delay *estimated* (``identify_async_delay_s``
the estimate). The numba kernel is compiled (or loaded) before the clocks start.
The ``wheelchair-twin bench`` command merges this dict into its JSON.
"""

from __future__ import annotations

import time

import numpy as np

from wheelchair_twin.identification.api import identify_segments
from wheelchair_twin.identification.simulate import simulated_async_log, simulated_log
from wheelchair_twin.twin.dynamics import THETA_125KG

ASYNC_DELAY = 0.05


def theta_error(theta: np.ndarray, truth: np.ndarray = THETA_125KG) -> float:
    """max(|Δθ_i|/θ_i for i = 1, 4, 6; |Δθ_i| for i = 3, 5)."""
    theta = np.asarray(theta, float)
    rel = np.abs(theta[[0, 3, 5]] - truth[[0, 3, 5]]) / np.abs(truth[[0, 3, 5]])
    ab = np.abs(theta[[2, 4]] - truth[[2, 4]])
    return float(max(rel.max(), ab.max()))


def run(seed: int = 0, samples: int = 3000) -> dict:
    """Time and score both estimators on one simulated log, and the asynchronous one."""
    seg, _ = simulated_log(THETA_125KG, duration=samples * 0.1, sigma=0.01, seed=seed)
    identify_segments([seg.slice(slice(0, 100))], checks=False)  # compile / load the kernel
    out: dict = {"identify_samples": len(seg)}
    for key, method in (("identify", "casadi"), ("identify_ls", "ls")):
        t0 = time.perf_counter()
        res = identify_segments([seg], method=method, delay=0.0)
        out[f"{key}_s"] = time.perf_counter() - t0
        out[f"{key}_error"] = theta_error(res.theta)
        out[f"{key}_rel_errors"] = [float(v) for v in (res.theta - THETA_125KG) / THETA_125KG]
    aseg = simulated_async_log(THETA_125KG, samples, delay=ASYNC_DELAY, seed=seed)
    t0 = time.perf_counter()
    res = identify_segments([aseg], delay=None)
    out["identify_async_s"] = time.perf_counter() - t0
    out["identify_async_error"] = theta_error(res.theta)
    out["identify_async_rel_errors"] = [float(v)
                                        for v in (res.theta - THETA_125KG) / THETA_125KG]
    out["identify_async_delay_s"] = float(res.delay)
    return out


if __name__ == "__main__":  # pragma: no cover
    import json

    print(json.dumps(run(), indent=2))
