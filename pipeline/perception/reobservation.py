"""A precision proxy for doorways on real scans: is a detection seen again (issue 14).

Real logs carry no labels of their doorways, but the CARMEN ``*-corrected`` logs carry the
laser's SLAM-corrected pose with every scan (:func:`pipeline.perception.carmen.read_log`).
A real doorway stays where it is: seen from the other poses that see it, it is detected
again at the same place. A doorway invented from clutter depends on the exact view and
is, mostly, not. So each detection's middle point is put in the log's frame
(``m_w = p + R(θ) m``, ``m`` in the laser frame), and its *re-observations* are the other
scans of the log with a detection within ``radius`` (0.15 m) of it. Reported: the
fraction of detections re-observed in at least ``min_scans`` (3) other scans, and the
number seen only once (re-observed in none).

This is a proxy, not a precision: a real doorway seen from one place only counts as
seen once, and a look-alike that stays put (the gap between two cabinets seen along a
corridor) counts as re-observed. It uses the log's poses, which the detector never sees;
it scores the detector, it is no part of it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from wheelchair_twin.pipeline.perception.doorway import Doorway


@dataclass(frozen=True)
class Reobservation:
    """Re-observations of every detection of a log.

    Attributes:
        scan: (k,) the scan of each detection.
        world: (k, 2) its middle point in the log's frame (m).
        count: (k,) the other scans with a detection within ``radius`` of it.
        radius: the radius used (m).
        min_scans: other scans needed to call a detection re-observed.
    """

    scan: np.ndarray
    world: np.ndarray
    count: np.ndarray
    radius: float
    min_scans: int

    @property
    def reobserved(self) -> np.ndarray:
        """(k,) detections re-observed in at least ``min_scans`` other scans."""
        return self.count >= self.min_scans

    @property
    def fraction_reobserved(self) -> float:
        """Of all detections, the fraction re-observed (1 when there are none)."""
        return float(self.reobserved.mean()) if self.count.size else 1.0

    @property
    def seen_once(self) -> int:
        """Detections that no other scan re-detects."""
        return int(np.sum(self.count == 0))


def to_world(pose: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Points ``p`` (…, 2) of the laser frame at ``pose`` (x, y, θ) in the log's frame."""
    c, s = math.cos(float(pose[2])), math.sin(float(pose[2]))
    p = np.asarray(p, float)
    return np.stack((pose[0] + c * p[..., 0] - s * p[..., 1],
                     pose[1] + s * p[..., 0] + c * p[..., 1]), axis=-1)


def reobservation(doors: Sequence[Sequence[Doorway]], poses: np.ndarray,
                  radius: float = 0.15, min_scans: int = 3) -> Reobservation:
    """Re-observations of the doorways ``doors[i]`` of scan ``i`` seen from ``poses[i]``
    (module docstring)."""
    scan = np.array([i for i, ds in enumerate(doors) for _ in ds], np.int64)
    world = np.array([to_world(poses[i], d.midpoint) for i, ds in enumerate(doors)
                      for d in ds]).reshape(-1, 2)
    count = np.zeros(scan.size, np.int64)
    for k in range(scan.size):
        near = np.hypot(*(world - world[k]).T) <= radius
        count[k] = np.unique(scan[near & (scan != scan[k])]).size
    return Reobservation(scan, world, count, float(radius), int(min_scans))
