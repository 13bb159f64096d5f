"""Consistency metrics for SLAM: pose error against ground truth and NEES (paper §II-D).

The SLAM frame is the chair's (axle-centre) pose at the door detection that started the
SLAM (the first, or the next after a doorway left unconfirmed dropped it), so ground
truth is aligned at that instant: given the true pose ``T0`` then, a SLAM pose ``p``
corresponds to the world pose ``T0 ⊕ p``, and a true world pose ``q`` to the SLAM-frame
pose ``T0⁻¹ ⊕ q`` (:mod:`wheelchair_twin.pipeline.geometry`). NEES ``ε = eᵀ P⁻¹ e`` of the
pose error ``e`` (3 dof) is χ²(3) for a consistent filter; the average over N Monte Carlo
runs, times N, is χ²(3N), which gives the two-sided bounds of :func:`nees_bounds`
(scipy.stats.chi2).
"""

from __future__ import annotations

import numpy as np

from wheelchair_twin.pipeline.geometry import compose, inverse, wrap


class SlamFrame:
    """The running SLAM's frame in the world (module doc): the true axle pose at the step
    the SLAM started, taken again at each start — a pipeline whose doorway goes
    unconfirmed drops its SLAM, and the next detection starts another in the chair's
    frame then. ``frame`` is None before the first start. For the runner and the views."""

    def __init__(self) -> None:
        self.frame: np.ndarray | None = None
        self.started = False

    def update(self, started: bool, true_axle) -> np.ndarray | None:
        """Feed one step (does a SLAM run now? the true axle pose); the frame."""
        if started and not self.started:
            self.frame = np.asarray(true_axle, float).copy()
        self.started = bool(started)
        return self.frame


def to_world(T0: np.ndarray, slam_pose: np.ndarray) -> np.ndarray:
    """A SLAM-frame pose in the world, given the true pose ``T0`` at door detection."""
    return compose(T0, slam_pose)


def pose_error(T0: np.ndarray, true_pose: np.ndarray, slam_pose: np.ndarray) -> np.ndarray:
    """Error (dx, dy, dψ) of a SLAM pose in the SLAM frame: truth − estimate."""
    t = compose(inverse(T0), true_pose)
    e = t - np.asarray(slam_pose, float)
    e[2] = wrap(e[2])
    return e


def nees(err: np.ndarray, cov: np.ndarray) -> float:
    """Normalised estimation error squared ``eᵀ P⁻¹ e``."""
    err = np.asarray(err, float)
    return float(err @ np.linalg.solve(cov, err))


def nees_bounds(dof: int = 3, runs: int = 1, p: float = 0.95) -> tuple[float, float]:
    """Two-sided ``p`` bounds of the NEES averaged over ``runs`` Monte Carlo runs."""
    from scipy.stats import chi2  # scipy.stats takes a while to import; only needed here

    lo, hi = chi2.ppf([(1 - p) / 2, (1 + p) / 2], dof * runs)
    return float(lo / runs), float(hi / runs)


def fraction_inside(avg_nees: np.ndarray, dof: int = 3, runs: int = 1, p: float = 0.95):
    """Fraction of steps whose (run-averaged) NEES lies inside the ``p`` bounds."""
    lo, hi = nees_bounds(dof, runs, p)
    a = np.asarray(avg_nees, float)
    return float(np.mean((a >= lo) & (a <= hi)))
