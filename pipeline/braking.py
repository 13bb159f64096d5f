"""The deceleration profile of a stop with the drives, jerk-limited at the control period.

A stop from speed ``s`` brakes at a deceleration ``a_k`` held over each period ``DT``:
it grows by at most ``J·DT`` a period up to ``a_max``, and it must come back to 0 at that
rate as the speed does. In continuous time the second condition is ``a ≤ √(2 J s)`` (a
ramp down at ``J`` that ends with ``s`` and ``a`` both 0). At 0.1 s periods that bound
comes too late: a stop braking at ``√(2 J s)`` reaches ``s = 0`` with ``a`` still at
0.5–0.9 m/s², and the step from there to rest is a jerk of 5–9 m/s³ (the comfort
limit is 5; the issue-13 sweeps' stops did exactly this).

**Discrete ramp down.** Braking at ``n J DT``, ``(n−1) J DT``, …, ``J DT`` over the next
``n`` periods takes off ``J DT² n(n+1)/2`` of speed. So from speed ``s`` the largest
deceleration that can still fall to 0 by ``J DT`` a period is ``a = n J DT`` with
``n = (√(1 + 8 s / (J DT²)) − 1) / 2`` (real ``n``: the last period takes what is left,
with a last step below ``J DT``). Braking at it leaves ``s − n J DT²``, from which the
same rule gives ``n − 1``: the profile runs down by ``J DT`` a period to rest.

Each period the rule is applied to the *measured* speed (the chair does not follow the
command exactly), and to the deceleration *aimed at* the period before (not the measured
one: a chair that overshot one period's aim would raise the next one by its overshoot
as well, and the realised jerk would run over ``J``).
"""

from __future__ import annotations

import math


def braking_decel(speed: float, previous: float, jerk: float, most: float,
                  dt: float) -> float:
    """The deceleration (m/s², ≥ 0) to brake at over the next period from ``speed``
    (m/s, ≥ 0), the deceleration ``previous`` aimed at the period before (or measured as
    the stop begins; < 0 if the chair was speeding up), the jerk limit ``jerk`` (m/s³) and
    the most deceleration ``most`` (m/s²), at control period ``dt`` (s) (module doc);
    ``jerk`` inf: no limit."""
    if speed <= 0.0:
        return 0.0
    if math.isinf(jerk):  # no jerk limit: the most deceleration, to rest in this period
        return min(most, speed / dt)
    step = jerk * dt
    periods = 0.5 * (math.sqrt(1.0 + 8.0 * speed / (step * dt)) - 1.0)
    return max(0.0, min(most, previous + step, step * periods))


def stop_profile(speed: float, previous: float, jerk: float, most: float,
                 dt: float) -> list[float]:
    """The decelerations of a whole stop from ``speed`` if the chair followed each aim
    exactly (``braking_decel`` period after period, to rest)."""
    out = []
    while speed > 1e-12 and len(out) < 10_000:
        previous = braking_decel(speed, previous, jerk, most, dt)
        out.append(previous)
        speed = max(0.0, speed - previous * dt)
    return out
