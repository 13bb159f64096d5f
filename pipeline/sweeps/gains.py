"""Gains files (TOML): named controller gain sets, and for sweeps the scenario
distribution, the number of runs and the pass criteria (issue 7). Everything is checked on
load; a problem raises :class:`twin.errors.InputError` naming the file and the field.
``models/gains/example.toml`` is a commented example (a good and a bad set).

```toml
runs = 100               # runs per gain set (top level, before the first table)

[gains.default]          # one table per gain set; every key optional
K1 = [6.0, 6.0]          # diagonal of K1 (1/s)
K2 = [9.0, 9.0]          # diagonal of K2 (1/s²)
KA1 = 20.0               # K_A1⁻¹ = KA1 · per-parameter scale (pipeline.control), or 6 numbers
KA2 = 200.0              # K_A2⁻¹, likewise
C_V3 = 2e-4              # dead-zone threshold on V_eT
S_A = 0.15               # radius of the set S_A
theta_floor = [0.1, 0.005]   # l1, l2 of the projection
theta0 = [0.3759, 0.0188, 0.0128, 1.0027, -0.0015, 0.9808]   # initial θ̂
adapt = true
switching = true
v_max = 0.8              # trajectory limits (pipeline.planning.trajectory.Limits)
v_slow = 0.45
a_max = 1.0
j_max = 2.0
localization = "slam"    # pose source of the loop: "slam" or "odometry" (quicker sweeps)

[scenarios]              # the randomized scenario distribution (sweeps); defaults shown
# (a range is [low, high] drawn uniformly, or one number; ScenarioDistribution)
door_width = [0.8, 1.1]
dispositions = ["left", "middle", "right"]
start_distance = [2.0, 6.0]
heading_offset_deg = 45.0
person_probability = 0.33
occupant_mass = [55.0, 125.0]
range_sigma = 0.01
dropout = 0.0

[criteria]               # pass criteria (pipeline.evaluation.comfort.ComfortLimits + success)
success_rate = 0.98
collisions = 0
peak_accel_mps2 = 1.5
peak_jerk_mps3 = 5.0
min_clearance_m = 0.02
max_speed_near_door_mps = 0.6
```
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from wheelchair_twin.pipeline.control import Gains, _adaptation_scale
from wheelchair_twin.pipeline.evaluation.comfort import ComfortLimits
from wheelchair_twin.pipeline.loop import LoopConfig
from wheelchair_twin.pipeline.planning.trajectory import Limits
from wheelchair_twin.twin.errors import InputError, read_toml

GAIN_KEYS = {"K1", "K2", "KA1", "KA2", "C_V3", "S_A", "theta_floor", "theta0", "adapt",
             "switching", "v_max", "v_slow", "a_max", "j_max", "localization"}
SCENARIO_KEYS = {"door_width", "dispositions", "start_distance", "heading_offset_deg",
                 "person_probability", "occupant_mass", "range_sigma", "dropout"}
CRITERIA_KEYS = {"success_rate", "collisions"} | {f.name for f in
                                                  dataclasses.fields(ComfortLimits)}


@dataclass(frozen=True)
class GainSet:
    """One named gain set, ready to run: the loop config it makes."""

    name: str
    config: LoopConfig


@dataclass(frozen=True)
class Criteria:
    success_rate: float = 0.98
    collisions: int = 0
    comfort: ComfortLimits = field(default_factory=ComfortLimits)


@dataclass(frozen=True)
class ScenarioDistribution:
    """The randomized scenarios of a sweep (``[scenarios]``), drawn by
    :func:`twin.scenario.random_scenario` from a seed: the same seed, the same room."""

    door_width: tuple[float, float] = (0.8, 1.1)
    dispositions: tuple[str, ...] = ("left", "middle", "right")
    start_distance: tuple[float, float] = (2.0, 6.0)
    heading_offset_deg: float = 45.0
    person_probability: float = 0.33
    occupant_mass: tuple[float, float] = (55.0, 125.0)
    range_sigma: float = 0.01
    dropout: float = 0.0

    def scenario(self, seed: int):
        """The :class:`twin.scenario.Scenario` of ``seed``."""
        import math

        from wheelchair_twin.twin.scenario import SensorNoise, random_scenario

        return random_scenario(
            seed, door_width=self.door_width, dispositions=self.dispositions,
            start_distance=self.start_distance,
            heading_offset=math.radians(self.heading_offset_deg),
            person_probability=self.person_probability,
            noise=SensorNoise(range_sigma=self.range_sigma, dropout=self.dropout),
            occupant_mass=self.occupant_mass)


@dataclass(frozen=True)
class GainsFile:
    path: Path
    sets: list[GainSet]
    scenarios: ScenarioDistribution
    criteria: Criteria
    runs: int


def _num(src, where: str, v, n: int | None = None, positive=False) -> float | list[float]:
    def one(x):
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not np.isfinite(x):
            raise InputError(src, where, f"expected a finite number, got {x!r}")
        if positive and x <= 0:
            raise InputError(src, where, f"must be positive, got {x}")
        return float(x)

    if n is None:
        return one(v)
    if not isinstance(v, list) or len(v) != n:
        raise InputError(src, where, f"expected a list of {n} numbers")
    return [one(x) for x in v]


def gain_set(src: Path, name: str, d: dict) -> GainSet:
    """A :class:`GainSet` from one ``[gains.NAME]`` table."""
    if not isinstance(d, dict):
        raise InputError(src, f"gains.{name}", "expected a table")
    for k in d:
        if k not in GAIN_KEYS:
            raise InputError(src, f"gains.{name}.{k}",
                             f"unknown field; expected one of {', '.join(sorted(GAIN_KEYS))}")
    w = f"gains.{name}"
    g = Gains()
    if "K1" in d:
        g.K1 = np.diag(_num(src, f"{w}.K1", d["K1"], 2, positive=True))
    if "K2" in d:
        g.K2 = np.diag(_num(src, f"{w}.K2", d["K2"], 2, positive=True))
    for key, attr in (("KA1", "KA1_inv"), ("KA2", "KA2_inv")):
        if key in d:
            v = d[key]
            if isinstance(v, list):
                setattr(g, attr, np.diag(_num(src, f"{w}.{key}", v, 6)))
            else:
                setattr(g, attr, _num(src, f"{w}.{key}", v) * _adaptation_scale())
            if np.any(np.diag(getattr(g, attr)) < 0):
                raise InputError(src, f"{w}.{key}", "adaptation gains must not be negative")
    if "C_V3" in d:
        g.C_V3 = _num(src, f"{w}.C_V3", d["C_V3"], positive=True)
    if "S_A" in d:
        g.S_A = _num(src, f"{w}.S_A", d["S_A"], positive=True)
    if "theta_floor" in d:
        lo = _num(src, f"{w}.theta_floor", d["theta_floor"], 2, positive=True)
        g.l = np.array([lo[0], lo[1], 0, 0, 0, 0], float)
    if "theta0" in d:
        g.theta0 = np.array(_num(src, f"{w}.theta0", d["theta0"], 6))
        if g.theta0[0] <= g.l[0] or g.theta0[1] <= g.l[1]:
            raise InputError(src, f"{w}.theta0", "θ̂1, θ̂2 must start above the floor l")
    for key in ("adapt", "switching"):
        if key in d and not isinstance(d[key], bool):
            raise InputError(src, f"{w}.{key}", "expected true or false")
    if "switching" in d:
        g.switching = d["switching"]
    if "localization" in d and d["localization"] not in ("slam", "odometry"):
        raise InputError(src, f"{w}.localization", "expected \"slam\" or \"odometry\"")
    lim = Limits()
    for key in ("v_max", "v_slow", "a_max", "j_max"):
        if key in d:
            setattr(lim, key, _num(src, f"{w}.{key}", d[key], positive=True))
    cfg = LoopConfig(gains=g, limits=lim, adapt=bool(d.get("adapt", True)),
                     localization=d.get("localization", "slam"))
    return GainSet(name, cfg)


def load_gains(path: str | Path) -> GainsFile:
    """Load and validate a gains file (module doc for the format)."""
    src = Path(path)
    doc = read_toml(src)
    for k in doc:
        if k not in ("gains", "scenarios", "criteria", "runs"):
            raise InputError(src, k, "unknown field; expected gains, scenarios, criteria, runs")
    gains = doc.get("gains")
    if not isinstance(gains, dict) or not gains:
        raise InputError(src, "gains", "need at least one [gains.NAME] table")
    sets = [gain_set(src, name, d) for name, d in gains.items()]
    scen = doc.get("scenarios", {})
    if not isinstance(scen, dict):
        raise InputError(src, "scenarios", "expected a table")
    dist = scenario_distribution(src, scen)
    crit = doc.get("criteria", {})
    if not isinstance(crit, dict):
        raise InputError(src, "criteria", "expected a table")
    for k in crit:
        if k not in CRITERIA_KEYS:
            raise InputError(src, f"criteria.{k}",
                             f"unknown field; expected one of {', '.join(sorted(CRITERIA_KEYS))}")
    comfort = ComfortLimits(**{k: _num(src, f"criteria.{k}", v) for k, v in crit.items()
                               if k not in ("success_rate", "collisions")})
    rate = _num(src, "criteria.success_rate", crit.get("success_rate", 0.98))
    if not 0 <= rate <= 1:
        raise InputError(src, "criteria.success_rate", "must lie in [0, 1]")
    coll = crit.get("collisions", 0)
    if isinstance(coll, bool) or not isinstance(coll, int) or coll < 0:
        raise InputError(src, "criteria.collisions", "expected a non-negative integer")
    runs = doc.get("runs", 100)
    if isinstance(runs, bool) or not isinstance(runs, int) or runs <= 0:
        raise InputError(src, "runs", "expected a positive integer")
    return GainsFile(src, sets, dist, Criteria(rate, coll, comfort), runs)


def _range(src, where: str, v, *, lo: float = 0.0, positive=True) -> tuple[float, float]:
    """A number or a ``[low, high]`` pair, as a (low, high) tuple with low ≤ high."""
    if isinstance(v, list):
        a, b = _num(src, where, v, 2, positive=positive)
    else:
        a = b = _num(src, where, v, positive=positive)
    if a > b:
        raise InputError(src, where, f"expected [low, high] with low ≤ high, got {v}")
    if a < lo:
        raise InputError(src, where, f"must be at least {lo}, got {a}")
    return (a, b)


def scenario_distribution(src: Path, d: dict) -> ScenarioDistribution:
    """A :class:`ScenarioDistribution` from the ``[scenarios]`` table (defaults for what
    is missing), every field checked."""
    from wheelchair_twin.twin.scenario import DISPOSITIONS

    for k in d:
        if k not in SCENARIO_KEYS:
            raise InputError(src, f"scenarios.{k}",
                             f"unknown field; expected one of {', '.join(sorted(SCENARIO_KEYS))}")
    out = ScenarioDistribution()
    kw: dict = {}
    if "door_width" in d:
        kw["door_width"] = _range(src, "scenarios.door_width", d["door_width"], lo=0.3)
        if kw["door_width"][1] > 4.0:
            raise InputError(src, "scenarios.door_width", "doors wider than 4 m do not fit "
                             "the generated rooms")
    if "dispositions" in d:
        v = d["dispositions"]
        if (not isinstance(v, list) or not v or
                any(not isinstance(x, str) or x not in DISPOSITIONS for x in v)):
            raise InputError(src, "scenarios.dispositions",
                             f"expected a non-empty list drawn from {list(DISPOSITIONS)}")
        kw["dispositions"] = tuple(v)
    if "start_distance" in d:
        kw["start_distance"] = _range(src, "scenarios.start_distance", d["start_distance"],
                                      lo=1.0)
    if "heading_offset_deg" in d:
        h = _num(src, "scenarios.heading_offset_deg", d["heading_offset_deg"])
        if not 0 <= h <= 90:
            raise InputError(src, "scenarios.heading_offset_deg", "must lie in [0, 90]")
        kw["heading_offset_deg"] = h
    if "person_probability" in d:
        p = _num(src, "scenarios.person_probability", d["person_probability"])
        if not 0 <= p <= 1:
            raise InputError(src, "scenarios.person_probability", "must lie in [0, 1]")
        kw["person_probability"] = p
    if "occupant_mass" in d:
        kw["occupant_mass"] = _range(src, "scenarios.occupant_mass", d["occupant_mass"],
                                     positive=False)
    if "range_sigma" in d:
        r = _num(src, "scenarios.range_sigma", d["range_sigma"])
        if r < 0:
            raise InputError(src, "scenarios.range_sigma", "must not be negative")
        kw["range_sigma"] = r
    if "dropout" in d:
        p = _num(src, "scenarios.dropout", d["dropout"])
        if not 0 <= p < 1:
            raise InputError(src, "scenarios.dropout", "must be a probability below 1")
        kw["dropout"] = p
    return dataclasses.replace(out, **kw)
