"""Fuzzing the one schema layer (``twin.schema``) with hypothesis: scenario, gains and θ
documents. Valid documents — every field drawn inside its declared range — load, with the
values given; anything else raises :class:`InputError` naming the file, never another
exception."""

from __future__ import annotations

import copy
import datetime as dt
import json
import math
from pathlib import Path

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from paths import REPO

from wheelchair_twin.twin import schema
from wheelchair_twin.twin.errors import InputError
from wheelchair_twin.twin.scenario import SENSOR, from_dict

SRC = REPO / "fuzz.toml"
FUZZ = settings(max_examples=150, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])

BASE_SCENARIO = {"room": {"door_width": 0.9}, "start": {"x": 2.0, "y": 1.5}}


# --------------------------------------------------------------------------- strategies

def valid(spec: schema.Spec) -> st.SearchStrategy:
    """Values inside ``spec``'s declared range."""
    if isinstance(spec, schema.Number):
        if spec.integer:
            return st.integers(min_value=int(spec.lo), max_value=int(spec.hi))
        return st.floats(min_value=spec.lo, max_value=spec.hi, exclude_min=spec.lo_open,
                         exclude_max=spec.hi_open, allow_nan=False, allow_infinity=False)
    if isinstance(spec, schema.Flag):
        return st.booleans()
    if isinstance(spec, schema.Choice):
        return st.sampled_from(spec.options)
    if isinstance(spec, schema.Choices):
        return st.lists(st.sampled_from(spec.options), min_size=1, max_size=4)
    if isinstance(spec, schema.Text):
        return st.text(min_size=1, max_size=spec.max_len)
    if isinstance(spec, schema.Vector):
        items = spec.items or (spec.item,) * spec.n
        return st.tuples(*(valid(i) for i in items)).map(list)
    if isinstance(spec, schema.Span):
        one = valid(spec.item)
        return st.one_of(one, st.tuples(one, one).map(sorted))
    if isinstance(spec, schema.OneOf):
        return st.one_of(*(valid(c) for c in spec.choices))
    raise NotImplementedError(type(spec))


#: anything a TOML parser can hand over, and then some
SCALARS = st.one_of(
    st.integers(), st.floats(), st.booleans(), st.text(max_size=20),
    st.just(10**400), st.just(-(2**63)), st.datetimes(min_value=dt.datetime(1970, 1, 1)),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e300, -1e300, 0, -1, "", "nan"]),
)
JUNK = st.recursive(SCALARS, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=4)),
    max_leaves=12)


def _paths(spec: schema.Table, prefix=()) -> list[tuple[str, ...]]:
    out = []
    for k, s in spec.fields.items():
        out.append((*prefix, k))
        if isinstance(s, schema.Table):
            out += _paths(s, (*prefix, k))
    return out


def _set(doc: dict, path: tuple[str, ...], value) -> dict:
    d = doc
    for k in path[:-1]:
        if not isinstance(d.get(k), dict):
            d[k] = {}
        d = d[k]
    d[path[-1]] = value
    return doc


def _expect_input_error_or(fn, *args):
    try:
        return fn(*args)
    except InputError as exc:
        assert str(SRC) in str(exc) or exc.source == "<argument>" or exc.source.endswith(
            ".json"), exc
        return None


# --------------------------------------------------------------------------- scenarios

from wheelchair_twin.twin.scenario import ROOM, SCENARIO  # noqa: E402

SCENARIO_PATHS = _paths(SCENARIO) + [("room", k) for k in ROOM.fields]


@FUZZ
@given(edits=st.lists(st.tuples(st.sampled_from(SCENARIO_PATHS), JUNK), min_size=1,
                      max_size=4))
def test_any_scenario_document_loads_or_is_an_input_error(edits):
    doc = copy.deepcopy(BASE_SCENARIO)
    for path, value in edits:
        _set(doc, path, value)
    _expect_input_error_or(from_dict, doc, SRC)


@FUZZ
@given(junk=JUNK)
def test_a_scenario_document_of_junk_is_an_input_error(junk):
    _expect_input_error_or(from_dict, junk if isinstance(junk, dict) else {"x": junk}, SRC)


@FUZZ
@given(sensor=st.fixed_dictionaries({}, optional={k: valid(s) for k, s in SENSOR.fields.items()}),
       seed=valid(schema.SEED), mass=valid(schema.OCCUPANT_MASS),
       time_limit=valid(SCENARIO.fields["time_limit"]),
       psi=valid(SCENARIO.fields["start"].fields["psi_deg"]),
       name=valid(SCENARIO.fields["name"]))
def test_valid_scenario_fields_load_with_their_values(sensor, seed, mass, time_limit, psi,
                                                       name):
    doc = copy.deepcopy(BASE_SCENARIO)
    doc.update(seed=seed, time_limit=time_limit, name=name, sensor=sensor,
               chair={"occupant_mass": mass})
    doc["start"]["psi_deg"] = psi
    sc = from_dict(doc, SRC)
    assert sc.seed == seed and sc.occupant_mass == mass and sc.time_limit == time_limit
    assert sc.name == name and sc.start[2] == pytest.approx(math.radians(psi))
    for k, v in sensor.items():
        assert getattr(sc.noise, k) == v


# --------------------------------------------------------------------------- gains files

from wheelchair_twin.pipeline.sweeps.gains import (  # noqa: E402
    CRITERIA,
    GAIN_SET,
    GAINS_FILE,
    SCENARIOS,
    gain_set,
    scenario_distribution,
)


def _load_gains_doc(doc: dict):
    from wheelchair_twin.pipeline.sweeps import gains

    v = GAINS_FILE.check(doc, SRC)
    sets = [gain_set(SRC, n, d) for n, d in doc["gains"].items()]
    return v, sets, gains


@FUZZ
@given(fields=st.fixed_dictionaries({}, optional={k: valid(s) for k, s in
                                                   GAIN_SET.fields.items() if k != "policy"}))
def test_valid_gain_sets_load(fields):
    """Sets of the paper's pipeline (a ``policy`` set stands alone: test_policy.py)."""
    floor = fields.get("theta_floor", [0.1, 0.005])
    theta0 = fields.get("theta0", [0.3759, 0.0188])
    assume(theta0[0] > floor[0] and theta0[1] > floor[1])
    assume(fields.get("v_slow", 0.45) <= fields.get("v_max", 0.8))
    gs = gain_set(SRC, "a", fields)
    if "v_max" in fields:
        assert gs.config.limits.v_max == fields["v_max"]
    if "localization" in fields:
        assert gs.config.localization == fields["localization"]
    if "theta0" in fields:
        assert list(gs.config.gains.theta0) == list(fields["theta0"])
    for key in ("start_room_behind", "emergency_decel", "emergency_jerk"):
        if key in fields:
            assert getattr(gs.config, key) == fields[key]


@FUZZ
@given(scen=st.fixed_dictionaries({}, optional={k: valid(s) for k, s in
                                                 SCENARIOS.fields.items()}),
       crit=st.fixed_dictionaries({}, optional={k: valid(s) for k, s in
                                                CRITERIA.fields.items()}))
def test_valid_scenarios_and_criteria_load(scen, crit):
    d = scenario_distribution(SRC, scen)
    if "dispositions" in scen:
        assert d.dispositions == tuple(scen["dispositions"])
    v = GAINS_FILE.check({"gains": {"a": {}}, "scenarios": scen, "criteria": crit}, SRC)
    for k, x in crit.items():
        assert v["criteria"][k] == x


@FUZZ
@given(edits=st.lists(st.tuples(st.sampled_from(_paths(GAINS_FILE)
                                                + [("gains", "a", k) for k in GAIN_SET.fields]),
                                JUNK), min_size=1, max_size=4))
def test_any_gains_document_loads_or_is_an_input_error(edits):
    doc = {"gains": {"a": {}}}
    for path, value in edits:
        _set(doc, path, value)
    _expect_input_error_or(_load_gains_doc, doc)


# --------------------------------------------------------------------------- θ documents

@FUZZ
@given(theta=valid(schema.THETA))
def test_valid_theta_documents_load(tmp_path_factory, theta):
    p = tmp_path_factory.mktemp("theta") / "t.json"
    p.write_text(json.dumps({"theta": theta, "other": 1}))
    assert list(schema.load_theta_json(p)) == theta


@FUZZ
@given(doc=st.one_of(JUNK.map(lambda j: {"theta": j}), JUNK,
                     st.lists(SCALARS, min_size=6, max_size=6).map(lambda t: {"theta": t})))
def test_any_theta_document_loads_or_is_an_input_error(tmp_path_factory, doc):
    p = tmp_path_factory.mktemp("theta") / "t.json"
    try:
        text = json.dumps(doc, default=str)
    except ValueError:  # nan in strict JSON is fine for Python's json; others are not
        return
    p.write_text(text)
    try:
        theta = schema.load_theta_json(p)
    except InputError as exc:
        assert exc.source == str(p)
        return
    assert all(s.ok(x) for s, x in zip(schema.THETA_ITEMS, theta, strict=True))


def test_text_that_is_not_json_is_an_input_error(tmp_path):
    p = tmp_path / "t.json"
    p.write_text("{theta: [1, 2")
    with pytest.raises(InputError, match="not valid JSON"):
        schema.load_theta_json(p)
    with pytest.raises(InputError, match="no such file"):
        schema.load_theta_json(Path(tmp_path / "none.json"))
