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
a_max = 0.8
j_max = 1.5
a_lat = 0.8              # sideways acceleration v²κ (m/s²)
j_lat = 1.5              # jerk of the curvature's change v³·|dκ/dσ| (m/s³)
lead = 0.7               # s: a replan in motion skips the nodes it would reach sooner
localization = "slam"    # pose source of the loop: "slam" or "odometry" (quicker sweeps)
start_room_behind = 0.0  # m behind the start known clear (a back-off may use it before the
                         # chair drove; 0: the laser never saw it)
emergency_decel = 2.5    # m/s² of the stop when no gentler one keeps the margins, reached
emergency_jerk = 3.5     #   and left at this rate (m/s³; pipeline.braking)

# [gains.mine]           # a set may run your own controller instead (README "Python API"):
# policy = "my_policy.py:MyPolicy"   # module:Class or file.py:Class (relative to this
#                                    # file); such a set has no other key

[scenarios]              # the randomized scenario distribution (sweeps); defaults shown
# (a range is [low, high] drawn uniformly, or one number; ScenarioDistribution)
door_width = [0.8, 1.1]
dispositions = ["left", "middle", "right"]
start_distance = [2.0, 6.0]
heading_offset_deg = 45.0
person_probability = 0.33
people = [0, 0]
people_kinds = ["beside", "doorway", "across_room", "across_door", "toward"]
occupant_mass = [55.0, 125.0]
range_sigma = 0.01
dropout = 0.0
clutter = 0.0            # chances of clutter (twin.clutter): furniture against the walls
furniture = [2, 6]       #   and in the corners (this many pieces), a recess narrower than
recess = 0.0             #   the chair, an alcove wider than a door, the room turned, thick
wide_opening = 0.0       #   walls with a stepped reveal, a second doorway
rotate = 0.0
thick_walls = 0.0
second_door = 0.0

[criteria]               # pass criteria (pipeline.evaluation.comfort.ComfortLimits + success);
                         #   peak_accel and peak_jerk also bound every plan's start
success_rate = 0.98
success_over = "all"     # or "feasible": over the runs in which a footprint-clear way exists
collisions = 0
peak_accel_mps2 = 1.5
peak_jerk_mps3 = 5.0
min_clearance_m = 0.02
max_speed_near_door_mps = 0.6

[clearance]              # margins of the swept-footprint test (pipeline.planning.footprint)
person_m = 0.2
wall_m = 0.05
jamb_m = 0.02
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
from wheelchair_twin.pipeline.planning.footprint import Clearance
from wheelchair_twin.pipeline.planning.trajectory import Limits
from wheelchair_twin.twin.errors import InputError, read_toml
from wheelchair_twin.twin.scenario import DISPOSITIONS, MIN_DOOR_WIDTH, PERSON_KINDS
from wheelchair_twin.twin.schema import (
    OCCUPANT_MASS,
    REQUIRED,
    THETA,
    Choice,
    Choices,
    Flag,
    Named,
    Number,
    OneOf,
    Span,
    Table,
    Text,
    Vector,
)

# --------------------------------------------------------------------------- the schema

_KA = Number(lo=0.0, hi=1e7)
_SPEED = Number(lo=0.0, hi=2.0, lo_open=True, unit="m/s")

#: one ``[gains.NAME]`` table; every field optional (the defaults of
#: :class:`pipeline.control.Gains` and :class:`pipeline.planning.trajectory.Limits`)
GAIN_SET = Table(fields={
    "K1": Vector(n=2, item=Number(lo=0.0, hi=100.0, lo_open=True, unit="1/s"),
                 doc="diagonal of K1, velocity-error gain (default [6, 6])"),
    "K2": Vector(n=2, item=Number(lo=0.0, hi=1000.0, lo_open=True, unit="1/s²"),
                 doc="diagonal of K2, position-error gain (default [9, 9])"),
    "KA1": OneOf(choices=(_KA, Vector(n=6, item=_KA)),
                 doc="K_A1⁻¹ (Con = 1): × the per-parameter scale, or its 6 diagonal "
                 "values (default 20)"),
    "KA2": OneOf(choices=(_KA, Vector(n=6, item=_KA)),
                 doc="K_A2⁻¹ (Con = 2), likewise (default 200)"),
    "C_V3": Number(lo=0.0, hi=1.0, lo_open=True, doc="dead-zone threshold on V_eT "
                   "(default 2e-4)"),
    "S_A": Number(lo=0.0, hi=5.0, lo_open=True, unit="m",
                  doc="radius of the set S_A (default 0.15)"),
    "theta_floor": Vector(n=2, item=Number(lo=0.0, hi=10.0, lo_open=True, unit="s"),
                          doc="projection floors l1, l2 of θ̂1, θ̂2 (default [0.1, 0.005])"),
    "theta0": dataclasses.replace(THETA, doc="initial θ̂ (default: the 55 kg chair), above "
                                  "the floors"),
    "adapt": Flag(default=True, doc="adapt θ̂ (false: fixed θ̂0)"),
    "switching": Flag(default=True, doc="switching logic Con = 1 → 2 → 3 ↔ 2"),
    "v_max": dataclasses.replace(_SPEED, doc="cruise speed of the trajectory (default 0.8)"),
    "v_slow": dataclasses.replace(_SPEED, doc="speed near the doorway, ≤ v_max "
                                  "(default 0.45)"),
    "a_max": Number(lo=0.0, hi=5.0, lo_open=True, unit="m/s²",
                    doc="planned acceleration limit (default 0.8)"),
    "j_max": Number(lo=0.0, hi=50.0, lo_open=True, unit="m/s³",
                    doc="planned jerk limit (default 1.5)"),
    "a_lat": Number(lo=0.0, hi=5.0, lo_open=True, unit="m/s²",
                    doc="planned sideways (centripetal) acceleration limit v²κ (default 0.8)"),
    "j_lat": Number(lo=0.0, hi=50.0, lo_open=True, unit="m/s³",
                    doc="planned jerk of the curvature's change, v³ times dκ/dσ (default 1.5)"),
    "lead": Number(lo=0.0, hi=5.0, unit="s",
                   doc="a replan in motion skips the nodes it would reach within this time "
                   "(default 0.7)"),
    "localization": Choice(options=("slam", "odometry"), default="slam",
                           doc="pose source of the loop"),
    "start_room_behind": Number(lo=0.0, hi=2.0, unit="m",
                                doc="room behind the chair's start taken as clear for a "
                                "back-off before it drove (default 0: the laser never saw "
                                "it; pipeline.loop.LoopConfig)"),
    "emergency_decel": Number(lo=0.5, hi=5.0, unit="m/s²",
                              doc="the stop when no gentler one keeps the margins, braking "
                              "with the drives by the model θ̂ (default 2.5)"),
    "emergency_jerk": Number(lo=0.5, hi=100.0, unit="m/s³",
                             doc="how fast that stop's deceleration may grow and fall "
                             "(default 3.5)"),
    "policy": Text(max_len=1000, doc="run this controller instead of the paper's pipeline: "
                   "module:Class or file.py:Class (relative to this file's folder); the set "
                   "has no other key then"),
})
def _CHANCE(what: str) -> Number:  # noqa: N802 - reads as a field type
    return Number(lo=0.0, hi=1.0, default=0.0, doc=f"chance of {what}")


#: the ``[scenarios]`` table (the defaults of :class:`ScenarioDistribution`)
SCENARIOS = Table(default={}, fields={
    "door_width": Span(item=Number(lo=MIN_DOOR_WIDTH, hi=4.0, unit="m"), default=(0.8, 1.1),
                       doc="door width, uniform"),
    "dispositions": Choices(options=DISPOSITIONS, default=DISPOSITIONS,
                            doc="door placements drawn from (paper Fig. 3)"),
    "start_distance": Span(item=Number(lo=1.0, hi=20.0, unit="m"), default=(2.0, 6.0),
                           doc="axle centre to the door's midpoint at the start"),
    "heading_offset_deg": Number(lo=0.0, hi=90.0, unit="°", default=45.0,
                                 doc="start heading within ± this of the bearing to the door"),
    "person_probability": Number(lo=0.0, hi=1.0, default=0.33,
                                 doc="chance of a person crossing the doorway"),
    "people": Span(item=Number(lo=0, hi=10, integer=True), default=(0, 0),
                   doc="how many more people, uniform (twin.scenario.random_scenario)"),
    "people_kinds": Choices(options=PERSON_KINDS, default=PERSON_KINDS,
                            doc="what they do: stand beside the path, stand in the doorway "
                            "a while, walk across the room or the doorway, walk towards "
                            "the chair"),
    "occupant_mass": Span(item=OCCUPANT_MASS, default=(55.0, 125.0),
                          doc="occupant mass, uniform"),
    "range_sigma": Number(lo=0.0, hi=0.5, unit="m", default=0.01, doc="laser range noise σ"),
    "dropout": Number(lo=0.0, hi=1.0, hi_open=True, default=0.0,
                      doc="probability that a beam returns nothing"),
    "clutter": _CHANCE("furniture against the walls and in the corners (twin.clutter)"),
    "furniture": Span(item=Number(lo=0, hi=30, integer=True), default=(2, 6),
                      doc="pieces of furniture in a furnished room, uniform"),
    "recess": _CHANCE("a recess narrower than the chair in a wall"),
    "wide_opening": _CHANCE("an opening wider than a doorway, into an alcove"),
    "rotate": _CHANCE("the room turned by a uniform angle (walls at any angle to the axes)"),
    "thick_walls": _CHANCE("thick walls (0.2–0.4 m) with a stepped reveal at the doorway"),
    "second_door": _CHANCE("a second doorway, in a side or the back wall"),
})
#: the ``[criteria]`` table (success and :class:`ComfortLimits`)
CRITERIA = Table(default={}, fields={
    "success_rate": Number(lo=0.0, hi=1.0, default=0.98,
                           doc="crossed without collision, point estimate over the runs"),
    "success_over": Choice(options=("all", "feasible"), default="all",
                           doc="the runs the success rate counts: all, or those in which a "
                           "footprint-clear way through the doorway exists within the time "
                           "limit (pipeline.evaluation.feasible, from the scenario's truth)"),
    "collisions": Number(lo=0, hi=10**9, integer=True, default=0,
                         doc="runs with any contact allowed"),
    "peak_accel_mps2": Number(lo=0.0, hi=20.0, lo_open=True, unit="m/s²", default=1.5,
                              doc="peak linear acceleration of every crossed run; also "
                              "the most a plan's h may accelerate in its first 3 s"),
    "peak_jerk_mps3": Number(lo=0.0, hi=1000.0, lo_open=True, unit="m/s³", default=5.0,
                             doc="peak linear jerk; also the fastest a plan's h may "
                             "change its acceleration in its first 3 s"),
    "min_clearance_m": Number(lo=0.0, hi=1.0, unit="m", default=0.02,
                              doc="closest approach to walls, jambs, people"),
    "max_speed_near_door_mps": Number(lo=0.0, hi=5.0, lo_open=True, unit="m/s", default=0.6,
                                      doc="speed of h within 1 m of the doorway"),
})
#: the ``[clearance]`` table: margins of the swept-footprint test
#: (:class:`pipeline.planning.footprint.Clearance`), for every gain set
CLEARANCE = Table(default={}, fields={
    "person_m": Number(lo=0.0, hi=1.0, unit="m", default=0.2,
                       doc="planned clearance of the whole chair from a person"),
    "wall_m": Number(lo=0.0, hi=0.5, unit="m", default=0.05,
                     doc="from walls and furniture, away from the doorway's jambs"),
    "jamb_m": Number(lo=0.0, hi=0.2, unit="m", default=0.02,
                     doc="from the doorway's jambs and the wall next to them"),
})
#: a gains file
GAINS_FILE = Table(fields={
    "runs": Number(lo=1, hi=100_000, integer=True, default=100, doc="runs per gain set"),
    "gains": Named(table=GAIN_SET, default=REQUIRED, doc="the gain sets"),
    "scenarios": SCENARIOS,
    "criteria": CRITERIA,
    "clearance": CLEARANCE,
})
GAIN_KEYS = set(GAIN_SET.fields)
SCENARIO_KEYS = set(SCENARIOS.fields)
CRITERIA_KEYS = set(CRITERIA.fields)


@dataclass(frozen=True)
class GainSet:
    """One named gain set, ready to run: the loop config it makes, or the policy it runs
    instead of the paper's pipeline (``module:Class``, a file path absolute)."""

    name: str
    config: LoopConfig
    policy: str | None = None


@dataclass(frozen=True)
class Criteria:
    """The ``[criteria]`` of a gains file. ``success_over = "feasible"`` counts the success
    rate over the runs whose room leaves a footprint-clear way within the time limit
    (:func:`pipeline.evaluation.feasible.clear_path_exists`, the target of issue 13: a
    person who stands in the doorway for good makes a run no gains can cross); collisions
    and comfort are still judged in every run."""

    success_rate: float = 0.98
    collisions: int = 0
    comfort: ComfortLimits = field(default_factory=ComfortLimits)
    success_over: str = "all"  # "all" or "feasible"


@dataclass(frozen=True)
class ScenarioDistribution:
    """The randomized scenarios of a sweep (``[scenarios]``), drawn by
    :func:`twin.scenario.random_scenario` from a seed: the same seed, the same room."""

    door_width: tuple[float, float] = (0.8, 1.1)
    dispositions: tuple[str, ...] = ("left", "middle", "right")
    start_distance: tuple[float, float] = (2.0, 6.0)
    heading_offset_deg: float = 45.0
    person_probability: float = 0.33
    people: tuple[int, int] = (0, 0)
    people_kinds: tuple[str, ...] = PERSON_KINDS
    occupant_mass: tuple[float, float] = (55.0, 125.0)
    range_sigma: float = 0.01
    dropout: float = 0.0
    clutter: float = 0.0
    furniture: tuple[int, int] = (2, 6)
    recess: float = 0.0
    wide_opening: float = 0.0
    rotate: float = 0.0
    thick_walls: float = 0.0
    second_door: float = 0.0

    def scenario(self, seed: int):
        """The :class:`twin.scenario.Scenario` of ``seed``."""
        import math

        from wheelchair_twin.twin.clutter import Clutter
        from wheelchair_twin.twin.scenario import SensorNoise, random_scenario

        clutter = Clutter(furniture=self.clutter, pieces=self.furniture, recess=self.recess,
                          wide_opening=self.wide_opening, rotate=self.rotate,
                          thick_walls=self.thick_walls, second_door=self.second_door)
        return random_scenario(
            seed, door_width=self.door_width, dispositions=self.dispositions,
            start_distance=self.start_distance,
            heading_offset=math.radians(self.heading_offset_deg),
            person_probability=self.person_probability,
            people=self.people, people_kinds=tuple(self.people_kinds),
            noise=SensorNoise(range_sigma=self.range_sigma, dropout=self.dropout),
            occupant_mass=self.occupant_mass, clutter=clutter if clutter.any else None)


@dataclass(frozen=True)
class GainsFile:
    path: Path
    sets: list[GainSet]
    scenarios: ScenarioDistribution
    criteria: Criteria
    runs: int


def gain_set(src: Path, name: str, d: dict) -> GainSet:
    """A :class:`GainSet` from one ``[gains.NAME]`` table (raw, or as checked by
    :data:`GAIN_SET`)."""
    w = f"gains.{name}"
    v = GAIN_SET.check(d, src, w)
    if v["policy"] is not None:
        return policy_set(src, name, d, v["policy"])
    g = Gains()
    if v["K1"] is not None:
        g.K1 = np.diag(v["K1"])
    if v["K2"] is not None:
        g.K2 = np.diag(v["K2"])
    for key, attr in (("KA1", "KA1_inv"), ("KA2", "KA2_inv")):
        if isinstance(v[key], tuple):
            setattr(g, attr, np.diag(v[key]))
        elif v[key] is not None:
            setattr(g, attr, v[key] * _adaptation_scale())
    if v["C_V3"] is not None:
        g.C_V3 = v["C_V3"]
    if v["S_A"] is not None:
        g.S_A = v["S_A"]
    if v["theta_floor"] is not None:
        lo = v["theta_floor"]
        g.l = np.array([lo[0], lo[1], 0, 0, 0, 0], float)
    if v["theta0"] is not None:
        g.theta0 = np.array(v["theta0"], float)
    if g.theta0[0] <= g.l[0] or g.theta0[1] <= g.l[1]:
        raise InputError(src, f"{w}.theta0", f"θ̂1, θ̂2 must start above the floors "
                         f"l = [{g.l[0]:g}, {g.l[1]:g}] (theta_floor)")
    g.switching = v["switching"]
    lim = Limits()
    for key in ("v_max", "v_slow", "a_max", "j_max", "a_lat", "j_lat", "lead"):
        if v[key] is not None:
            setattr(lim, key, v[key])
    if lim.v_slow > lim.v_max:
        raise InputError(src, f"{w}.v_slow", f"must not exceed v_max = {lim.v_max:g} m/s, "
                         f"got {lim.v_slow:g}")
    cfg = LoopConfig(gains=g, limits=lim, adapt=v["adapt"], localization=v["localization"])
    for key in ("start_room_behind", "emergency_decel", "emergency_jerk"):
        if v[key] is not None:
            setattr(cfg, key, v[key])
    return GainSet(name, cfg)


def policy_set(src: Path, name: str, d: dict, spec: str) -> GainSet:
    """The set of ``[gains.NAME]`` with ``policy = "module:Class"``: checked now (the class
    loads and has reset() and act()), a file path made absolute."""
    from wheelchair_twin.pipeline.policy import absolute_spec, policy_class

    w = f"gains.{name}"
    others = sorted(set(d) - {"policy"})
    if others:
        raise InputError(src, f"{w}.{others[0]}", "a set with a policy runs that controller, "
                         "not the paper's pipeline: no gain keys beside policy")
    module, sep, attr = spec.rpartition(":")
    if sep and (module.endswith(".py") or "/" in module) and not Path(module).is_absolute():
        spec = f"{Path(src).parent / module}:{attr}"
    spec = absolute_spec(spec)
    policy_class(spec, f"{w}.policy", str(src))
    return GainSet(name, LoopConfig(), spec)


def load_gains(path: str | Path, field: str = "") -> GainsFile:
    """Load and validate a gains file (module doc for the format, :data:`GAINS_FILE` for
    the fields); ``field`` names the option that gave the path, for a missing file."""
    src = Path(path)
    doc = read_toml(src, field)
    v = GAINS_FILE.check(doc, src)
    cl = v["clearance"]
    margins = Clearance(person=cl["person_m"], wall=cl["wall_m"], jamb=cl["jamb_m"])
    c = v["criteria"]
    comfort = ComfortLimits(**{k: c[k] for k in (f.name for f in
                                                  dataclasses.fields(ComfortLimits))})
    # the planner refuses a plan whose start would break the comfort limits a run is
    # judged by (Limits.kink_accel, kink_jerk): the file's, not their defaults
    sets = [GainSet(s.name, dataclasses.replace(
                s.config, clearance=margins,
                limits=dataclasses.replace(s.config.limits,
                                           kink_accel=comfort.peak_accel_mps2,
                                           kink_jerk=comfort.peak_jerk_mps3)), s.policy)
            for s in (gain_set(src, name, d) for name, d in doc["gains"].items())]
    dist = ScenarioDistribution(**v["scenarios"])
    return GainsFile(src, sets, dist, Criteria(c["success_rate"], c["collisions"], comfort,
                                               c["success_over"]), v["runs"])


def scenario_distribution(src: Path, d: dict) -> ScenarioDistribution:
    """A :class:`ScenarioDistribution` from the ``[scenarios]`` table (defaults for what
    is missing), every field checked."""
    return ScenarioDistribution(**SCENARIOS.check(d, src, "scenarios"))
