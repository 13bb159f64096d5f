"""The verdict of a gain sweep: success rate with its Wilson interval, collisions, comfort
limits in every crossed run, metric quantiles and the worst runs, against a gains file's
``[criteria]`` (:class:`wheelchair_twin.pipeline.sweeps.gains.Criteria`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

#: numeric metrics of a row (pipeline.evaluation.metrics.Metrics), for quantiles and plots
METRIC_KEYS = ("min_clearance_m", "time_s", "rms_tracking_m", "peak_accel_mps2",
               "peak_jerk_mps3", "peak_yaw_accel_radps2", "peak_speed_near_door_mps",
               "slam_error_at_door_m", "slam_heading_error_at_door_deg", "nees_mean")



def wilson_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a success rate k/n (scipy.stats.binomtest)."""
    if n == 0:
        return (0.0, 1.0)
    from scipy.stats import binomtest

    ci = binomtest(k, n).proportion_ci(confidence_level=confidence, method="wilson")
    return (float(ci.low), float(ci.high))


def quantiles(values: Sequence[float]) -> dict:
    """n, mean, min, p5, p25, p50, p75, p95, max of the finite values (None when empty)."""
    import numpy as np

    v = np.array([x for x in values if isinstance(x, (int, float)) and x is not None
                  and math.isfinite(x)], float)
    keys = ("min", "p5", "p25", "p50", "p75", "p95", "max")
    if v.size == 0:
        return {"n": 0, "mean": None, **{k: None for k in keys}}
    q = np.quantile(v, [0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0])
    return {"n": int(v.size), "mean": float(v.mean()),
            **{k: float(x) for k, x in zip(keys, q, strict=True)}}


def comfort_violations(row: dict, limits) -> list[str]:
    """:meth:`pipeline.evaluation.comfort.ComfortLimits.violations` of a row (missing → no
    check)."""
    from types import SimpleNamespace

    keys = ("peak_accel_mps2", "peak_jerk_mps3", "min_clearance_m", "peak_speed_near_door_mps")
    vals = {k: (row.get(k) if row.get(k) is not None else math.nan) for k in keys}
    return limits.violations(SimpleNamespace(**vals))


@dataclass
class Verdict:
    """A gain set judged against the criteria of its gains file."""

    gain_set: str
    runs: int
    successes: int
    success_rate: float
    ci95: tuple[float, float]
    required_rate: float
    collisions: int
    allowed_collisions: int
    comfort_violations: int  # crossed runs that break a comfort limit
    errors: int
    passed: bool
    reasons: list[str]
    quantiles: dict
    worst: list[dict]
    limits: object = None  # the ComfortLimits applied
    success_over: str = "all"  # the runs the rate counts: "all" or "feasible"
    counted: int | None = None  # the runs the rate counts (``runs`` when over all)

    def to_dict(self) -> dict:
        d = {k: v for k, v in self.__dict__.items() if k != "limits"}
        d["ci95"] = list(self.ci95)
        if self.limits is not None:
            d["comfort_limits"] = dict(self.limits.__dict__)
        return d


def _badness(row: dict, limits) -> tuple:
    """Sort key, worst first: errors, collisions, not crossed, comfort, then the run
    closest to a limit (largest value / limit ratio)."""
    def ratio(key, lim, inverse=False):
        v = row.get(key)
        if v is None or not math.isfinite(v):
            return 0.0
        return lim / max(v, 1e-6) if inverse else v / lim

    closest = max(ratio("peak_accel_mps2", limits.peak_accel_mps2),
                  ratio("peak_jerk_mps3", limits.peak_jerk_mps3),
                  ratio("peak_speed_near_door_mps", limits.max_speed_near_door_mps),
                  ratio("min_clearance_m", limits.min_clearance_m, inverse=True))
    if row.get("error"):
        cat = 0
    elif row.get("collision"):
        cat = 1
    elif not row.get("crossed"):
        cat = 2 if row.get("feasible") is not False else 4  # no way: nothing to blame
    elif comfort_violations(row, limits):
        cat = 3
    else:
        cat = 4
    return (cat, -closest, row["seed"])


def _why(row: dict, limits) -> str:
    if row.get("error"):
        return f"error: {row['error']}"
    if row.get("collision"):
        return f"collision with {', '.join(row.get('contacts') or [])} ({row.get('result')})"
    if not row.get("crossed"):
        way = " in a room with no footprint-clear way" if row.get("feasible") is False else ""
        return f"not crossed ({row.get('result')}){way}"
    v = comfort_violations(row, limits)
    if v:
        return "comfort: " + "; ".join(v)
    return (f"passed; closest to the limits (accel {row['peak_accel_mps2']:.2f} m/s², jerk "
            f"{row['peak_jerk_mps3']:.2f} m/s³, clearance {row['min_clearance_m']:.3f} m)")


def judge(gain_set: str, rows: Sequence[dict], criteria, *, worst: int = 5) -> Verdict:
    """The verdict of one gain set's rows against :class:`pipeline.sweeps.gains.Criteria`.

    Passes when the success rate (crossed, no collision; a run that raised counts as a
    failure) is at least ``criteria.success_rate``, collisions ≤ ``criteria.collisions``,
    no crossed run breaks a comfort limit, and no run raised. The 95 % Wilson interval of
    the rate is reported next to it (its lower bound is what the runs prove). With
    ``criteria.success_over == "feasible"`` the rate counts only the rows whose room has
    a footprint-clear way (``feasible``, :func:`pipeline.sweeps.runner.make_tasks` with
    ``oracle``; a row without the field is counted); collisions, comfort and errors are
    judged in every row.
    """
    limits = criteria.comfort
    over = criteria.success_over
    counted = [r for r in rows if over != "feasible" or r.get("feasible", True)]
    n = len(counted)
    k = sum(bool(r.get("success")) for r in counted)
    coll = sum(bool(r.get("collision")) for r in rows)
    errors = sum(bool(r.get("error")) for r in rows)
    comfort = sum(1 for r in rows if r.get("crossed") and not r.get("error")
                  and comfort_violations(r, limits))
    rate = k / n if n else 0.0
    reasons = []
    if not rows:
        reasons.append("no runs finished")
    if rate < criteria.success_rate:
        reasons.append(f"success rate {100 * rate:.1f} % < {100 * criteria.success_rate:.1f} %")
    if coll > criteria.collisions:
        reasons.append(f"{coll} run(s) with a collision (allowed {criteria.collisions})")
    if comfort:
        reasons.append(f"{comfort} crossed run(s) break a comfort limit")
    if errors:
        reasons.append(f"{errors} run(s) raised an error")
    ranked = sorted(rows, key=lambda r: _badness(r, limits))[:worst]
    return Verdict(
        gain_set, len(rows), k, rate, wilson_interval(k, n), criteria.success_rate, coll,
        criteria.collisions, comfort, errors, not reasons, reasons,
        {key: quantiles([r.get(key) for r in rows]) for key in METRIC_KEYS},
        [{"seed": r["seed"], "why": _why(r, limits)} for r in ranked], limits, over, n)
