"""What the pipeline believes, read out as plain arrays: the SLAM map and pose, the plan,
their 2-σ ellipses — for the views (:mod:`wheelchair_twin.pipeline.view.overlays`) and for
the bags (:class:`wheelchair_twin.twin.logs.Beliefs`, :func:`beliefs`).

One reader for both, so that what a recording shows and what a bag holds cannot differ.
Everything here is in the pipeline's global frame (the SLAM frame) unless a ``frame`` (its
world pose) is given.
"""

from __future__ import annotations

import numpy as np

from wheelchair_twin.pipeline.geometry import points_to_parent
from wheelchair_twin.twin.logs import Beliefs

_CIRCLE = np.linspace(0, 2 * np.pi, 24, endpoint=False)
_CIRCLE_IDX = np.stack((np.arange(24), np.roll(np.arange(24), -1)), axis=1).ravel()
#: vertices of one ellipse drawn by :func:`ellipses` (24 segments, two end points each)
ELLIPSE_POINTS = _CIRCLE_IDX.size


def ellipses(means: np.ndarray, covs: np.ndarray, k: float = 2.0) -> np.ndarray:
    """k-σ ellipses of 2-D Gaussians as line segments, (m · 24 · 2, 2) points.

    The unit circle mapped by the Cholesky factor of each covariance (any square root
    of Σ draws the same ellipse), for all ellipses at once.
    """
    means = np.asarray(means, float).reshape(-1, 2)
    covs = np.asarray(covs, float).reshape(-1, 2, 2)
    if not len(means):
        return np.zeros((0, 2))
    a = np.maximum(covs[:, 0, 0], 1e-18)
    l11 = np.sqrt(a)
    l21 = 0.5 * (covs[:, 0, 1] + covs[:, 1, 0]) / l11
    l22 = np.sqrt(np.maximum(covs[:, 1, 1] - l21 ** 2, 0.0))
    c, s_ = np.cos(_CIRCLE)[None, :], np.sin(_CIRCLE)[None, :]
    x = means[:, :1] + k * l11[:, None] * c
    y = means[:, 1:] + k * (l21[:, None] * c + l22[:, None] * s_)
    pts = np.stack((x, y), axis=-1)  # (m, 24, 2)
    return pts[:, _CIRCLE_IDX].reshape(-1, 2)


def _corner_covs(loc) -> list[np.ndarray]:
    """2×2 covariances of the SLAM map's corners, where the localizer exposes them."""
    return [np.asarray(c, float) for c in getattr(loc, "corner_covs", ())]


def slam_raw(loc) -> dict:
    """The SLAM map and pose as the localizer has them (global frame), copied cheaply."""
    segs = getattr(loc, "segments", None)
    segs = [np.asarray(g, float).reshape(-1, 2, 2) for g in segs] if segs is not None else []
    return {
        "segments": np.concatenate(segs) if segs else np.zeros((0, 2, 2)),
        "corners": np.asarray(getattr(loc, "corners", np.zeros((0, 2))), float).reshape(-1, 2),
        "corner_covs": _corner_covs(loc),
        "door": np.asarray(loc.door, float), "door_cov": np.asarray(loc.door_cov, float),
        "pose": np.asarray(loc.pose, float), "pose_cov": np.asarray(loc.pose_cov, float),
    }


def plan_arrays(plan, frame) -> tuple[np.ndarray, np.ndarray]:
    """World nodes and sampled spline of a plan (empty arrays when there is none)."""
    if plan is None or frame is None:
        return np.zeros((0, 2)), np.zeros((0, 2))
    nodes = points_to_parent(frame, plan.nodes) if len(plan.nodes) else np.zeros((0, 2))
    spline = np.zeros((0, 2))
    if plan.trajectory is not None:
        sp = plan.trajectory.spline
        spline = points_to_parent(frame, sp(np.linspace(0, sp.x[-1], 100)))
    return nodes, spline


_GLOBAL = np.zeros(3)  # the global frame's pose in itself


class BeliefReader:
    """:class:`twin.logs.Beliefs` of a :class:`pipeline.loop.DoorCrossing`, step by step.

    The plan's arrays are computed once per plan (its ``plan_version`` counts the plans).
    """

    def __init__(self) -> None:
        self._plan = None
        self._plan_xy = np.zeros((0, 2))
        self._version = 0

    def read(self, pipe, full: bool = True) -> Beliefs | None:
        """The beliefs now; None before the pipeline has its global frame. ``full=False``
        reads the pose and the plan only (the map's fields are None)."""
        if not pipe.started:
            return None
        loc = pipe.localizer
        plan = pipe.path
        if plan is not self._plan:
            self._plan = plan
            self._version += 1
            self._plan_xy = plan_arrays(plan, _GLOBAL)[1]
        if not full:
            return Beliefs(pose=np.asarray(loc.pose, float).copy(),
                           pose_cov=np.asarray(loc.pose_cov, float).copy(), walls=None,
                           plan=self._plan_xy, plan_version=self._version)
        raw = slam_raw(loc)
        covs = raw["corner_covs"]
        corners = raw["corners"]
        corner_ell = ellipses(corners, np.asarray(covs, float).reshape(-1, 2, 2)) \
            if len(covs) == len(corners) and len(corners) else np.zeros((0, 2))
        normal = getattr(pipe, "_door_normal", None)
        return Beliefs(
            pose=raw["pose"].copy(), pose_cov=raw["pose_cov"].copy(),
            walls=raw["segments"], corners=corners, corner_ellipses=corner_ell,
            door=raw["door"].copy(), door_ellipse=ellipses(raw["door"], raw["door_cov"]),
            door_normal=None if normal is None else np.asarray(normal, float).copy(),
            plan=self._plan_xy, plan_version=self._version)
