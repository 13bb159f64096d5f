"""Comfort and safety limits of a run, with where the numbers come from.

Defaults, overridable in a gains file (``[criteria]``):

* ``peak_accel_mps2`` = 1.5 — peak linear (forward) acceleration of the chair. The
  trajectory is planned at 0.8 m/s² (``pipeline.planning.trajectory.Limits``);
  powered-wheelchair comfort studies place comfortable starts and stops near 1 m/s², and
  ISO 7176-6 measures chairs' maximum acceleration; the margin on top allows for tracking
  corrections, measured from 10 Hz samples.
* ``peak_jerk_mps3`` = 5.0 — peak linear jerk (planned at 1.5 m/s³). Lift ride quality
  (ISO 18738-1) treats 1.5–2.5 m/s³ as comfortable for standing passengers; a seated,
  belted occupant tolerates more, and a second difference of 10 Hz samples reads noisier
  than the filtered signals of that standard.
* ``min_clearance_m`` = 0.02 — closest approach of the chair's outline to any obstacle;
  below 2 cm a real chair's tolerances (tyre bulge, footrest play) make contact likely.
* ``max_speed_near_door_mps`` = 0.6 — speed of h within 1 m of the doorway; planned at
  0.45 m/s.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ComfortLimits:
    peak_accel_mps2: float = 1.5
    peak_jerk_mps3: float = 5.0
    min_clearance_m: float = 0.02
    max_speed_near_door_mps: float = 0.6

    def violations(self, metrics) -> list[str]:
        """Which limits a run's :class:`pipeline.evaluation.metrics.Metrics` breaks (empty:
        none)."""
        out = []
        if metrics.peak_accel_mps2 > self.peak_accel_mps2:
            out.append(f"peak acceleration {metrics.peak_accel_mps2:.2f} > "
                       f"{self.peak_accel_mps2} m/s²")
        if metrics.peak_jerk_mps3 > self.peak_jerk_mps3:
            out.append(f"peak jerk {metrics.peak_jerk_mps3:.2f} > {self.peak_jerk_mps3} m/s³")
        if metrics.min_clearance_m < self.min_clearance_m:
            out.append(f"clearance {metrics.min_clearance_m:.3f} < {self.min_clearance_m} m")
        if metrics.peak_speed_near_door_mps > self.max_speed_near_door_mps:
            out.append(f"speed near the door {metrics.peak_speed_near_door_mps:.2f} > "
                       f"{self.max_speed_near_door_mps} m/s")
        return out
