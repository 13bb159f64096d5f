"""What the twin hands out: plain dataclasses of numpy arrays (no MuJoCo types).

These are the only things the pipeline may see of the simulation (``Observation``);
``GroundTruth`` is for metrics and tests alone.

Laser conventions (paper §II-A, DESIGN.md "Conventions"):

* beam ``i`` points at angle ``(i - (n-1)/2) * fov/(n-1)`` in the laser frame, i.e. for
  the default 181-beam, 180° fan, beam ``i`` is at ``(i - 90)°``: beam 0 looks right
  (−90°), beam 90 straight ahead, beam 180 left (+90°);
* the laser frame is the chair frame (x forward, y left) shifted by ``Scan.mount``
  (x, y of the laser in the chair frame, metres), yaw aligned;
* ranges follow ROS REP 117: ``+inf`` means no return within ``max_range``; ``nan`` means
  an erroneous reading (a dropout); a finite value is a return in metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Scan:
    """One laser scan taken at time ``t``.

    Attributes:
        t: time of the scan (s).
        ranges: (n,) metres; ``inf`` no return, ``nan`` dropout (REP 117).
        angles: (n,) beam angles in the laser frame (rad), increasing (right to left).
        max_range: the sensor's maximum range (m).
        mount: (x, y) of the laser origin in the chair frame (m).
    """

    t: float
    ranges: np.ndarray
    angles: np.ndarray
    max_range: float = 10.0
    mount: tuple[float, float] = (0.0, 0.0)

    def points(self) -> np.ndarray:
        """(k, 2) Cartesian points of the finite returns, in the laser frame."""
        ok = np.isfinite(self.ranges)
        r = self.ranges[ok]
        a = self.angles[ok]
        return np.column_stack((r * np.cos(a), r * np.sin(a)))


@dataclass(frozen=True)
class Encoders:
    """Wheel encoders, as the chair's low-level board reports them.

    Attributes:
        t: time (s).
        ticks: (2,) cumulative ticks of the (right, left) drive wheels (int64).
        ticks_per_rev: encoder ticks per wheel revolution (after the gearbox).
        u: forward speed of the axle centre from the encoders (m/s), over the last
            ``window`` seconds.
        w: yaw rate from the encoders (rad/s), over the same window.
        window: the differencing window (s).
    """

    t: float
    ticks: np.ndarray
    ticks_per_rev: int
    u: float
    w: float
    window: float


@dataclass(frozen=True)
class Observation:
    """What a real chair would know after one control period."""

    t: float
    scan: Scan | None
    encoders: Encoders


@dataclass(frozen=True)
class GroundTruth:
    """The simulator's truth at time ``t``; never fed to the pipeline.

    Attributes:
        t: time (s).
        axle: (x, y, psi) of the wheel-axle centre in the world (m, m, rad).
        h: (x, y) of the control point h, ``a`` ahead of the axle centre (m).
        u: true forward speed of the axle centre (m/s).
        w: true yaw rate (rad/s).
        accel: (2,) forward and lateral acceleration of the chair body at the axle (m/s²).
        contacts: names of obstacle geoms the chair touches now.
        clearance: closest distance between the chair and any obstacle (m); 0 or less on
            contact; ``inf`` if nothing is within the search radius.
        person: (x, y) of each moving agent (m).
    """

    t: float
    axle: np.ndarray
    h: np.ndarray
    u: float
    w: float
    accel: np.ndarray
    contacts: tuple[str, ...] = ()
    clearance: float = float("inf")
    person: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
