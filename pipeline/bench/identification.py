"""Identification bench (issue 3 "Must show"): casadi vs least squares on 3000 samples.

``run()`` simulates a 125 kg log (θ of Martins et al. 2008), 300 s at 10 Hz = 3000 samples,
σ = 0.01 noise on u and ω, seed 0, and identifies it with both methods on all samples (no
hold-out). It returns wall times ``identify_s`` (casadi output error, started from the
least-squares estimate, which is included in the time) and ``identify_ls_s``, and errors
``identify_error`` / ``identify_ls_error``: the largest of the *relative* errors of θ1, θ4,
θ6 and the *absolute* errors of θ3, θ5 (the shape of the issue's acceptance: 1 % and
±0.002), plus the per-parameter relative errors under ``*_rel_errors``.
The ``wheelchair-twin bench`` command merges this dict into its JSON.
"""

from __future__ import annotations

import time

import numpy as np
from wheelchair_twin.identification.api import identify_segments
from wheelchair_twin.identification.simulate import simulated_log
from wheelchair_twin.twin.dynamics import THETA_125KG


def theta_error(theta: np.ndarray, truth: np.ndarray = THETA_125KG) -> float:
    """max(|Δθ_i|/θ_i for i = 1, 4, 6; |Δθ_i| for i = 3, 5)."""
    theta = np.asarray(theta, float)
    rel = np.abs(theta[[0, 3, 5]] - truth[[0, 3, 5]]) / np.abs(truth[[0, 3, 5]])
    ab = np.abs(theta[[2, 4]] - truth[[2, 4]])
    return float(max(rel.max(), ab.max()))


def run(seed: int = 0, samples: int = 3000) -> dict:
    """Time and score both estimators on one simulated log."""
    seg, _ = simulated_log(THETA_125KG, duration=samples * 0.1, sigma=0.01, seed=seed)
    out: dict = {"identify_samples": len(seg)}
    for key, method in (("identify", "casadi"), ("identify_ls", "ls")):
        t0 = time.perf_counter()
        res = identify_segments([seg], method=method)
        out[f"{key}_s"] = time.perf_counter() - t0
        out[f"{key}_error"] = theta_error(res.theta)
        out[f"{key}_rel_errors"] = [float(v) for v in (res.theta - THETA_125KG) / THETA_125KG]
    return out


if __name__ == "__main__":  # pragma: no cover
    import json

    print(json.dumps(run(), indent=2))
