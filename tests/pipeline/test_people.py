"""People in the way (issue 13): the person presets and a seeded sweep with 0–3 people.

Seeds: the loop was tuned on the door-person presets, the random rooms 0–39 with people
and the sweep seeds 20000–20099 (the previous held-out range, seen in its failures); the
sweep below asserts on the held-out seeds 40000–40499, not looked at before these
assertions were written. Feasibility (is there a footprint-clear way at all, from the
scenario's truth) is :func:`pipeline.evaluation.feasible.clear_path_exists`.
"""

from __future__ import annotations

import pytest

from wheelchair_twin.pipeline.evaluation.comfort import ComfortLimits
from wheelchair_twin.pipeline.evaluation.feasible import clear_path_exists
from wheelchair_twin.pipeline.evaluation.run import run_scenario
from wheelchair_twin.pipeline.loop import LoopConfig
from wheelchair_twin.pipeline.sweeps.gains import GainSet, ScenarioDistribution
from wheelchair_twin.pipeline.sweeps.runner import make_tasks, run_sweep
from wheelchair_twin.twin.scenario import load

HELD_OUT = 40000
RUNS = 500
DIST = ScenarioDistribution(person_probability=0.0, people=(0, 3))
LIMITS = ComfortLimits()  # the defaults of the criteria (evaluation/comfort.py)


def _person_contacts(contacts) -> list[str]:
    return [c for c in contacts or () if str(c).startswith("person")]


def _wall_contacts(contacts) -> list[str]:
    return [c for c in contacts or () if not str(c).startswith("person")]


@pytest.mark.slow
@pytest.mark.parametrize("preset", ["door-person", "door-person-aside", "door-person-crossing"])
def test_person_presets_never_touch_a_person(preset):
    for seed in range(5):
        m = run_scenario(load(preset), seed=seed).metrics
        assert not _person_contacts(m.contacts), (seed, m.contacts)
        assert m.min_person_clearance_m > 0.0


@pytest.fixture(scope="module")
def sweep() -> list[dict]:
    """The 500 held-out runs with 0–3 people (default gains), each row with ``feasible``."""
    tasks = make_tasks([GainSet("default", LoopConfig())], DIST, RUNS, seed_offset=HELD_OUT)
    rows = run_sweep(tasks, workers=2).rows
    for r in rows:
        r["feasible"] = clear_path_exists(DIST.scenario(r["seed"]))
    _report(rows)
    return rows


def _report(rows: list[dict]) -> None:
    """The sweep's figures (``pytest -s`` shows them): runs, contacts, crossed of the
    feasible, waits, peak jerk and acceleration of the crossed runs."""
    import numpy as np

    feasible = [r for r in rows if r["feasible"]]
    crossed = [r for r in rows if r["crossed"]]
    waited = [r["wait_s"] for r in rows if (r.get("wait_s") or 0) > 0]
    jerk = np.array([r["peak_jerk_mps3"] for r in crossed], float)
    acc = np.array([r["peak_accel_mps2"] for r in crossed], float)
    print(f"\n{len(rows)} runs (seeds {HELD_OUT}–{HELD_OUT + RUNS - 1}), "
          f"{sum(bool(r.get('error')) for r in rows)} errors; person contacts in "
          f"{sum(bool(_person_contacts(r.get('contacts'))) for r in rows)}, wall contacts in "
          f"{sum(bool(_wall_contacts(r.get('contacts'))) for r in rows)}; crossed "
          f"{sum(r['crossed'] for r in feasible)} of {len(feasible)} with a way "
          f"({100.0 * sum(r['crossed'] for r in feasible) / max(len(feasible), 1):.1f} %), "
          f"{len(crossed)} of {len(rows)} in all; waited in {len(waited)} "
          f"(median {np.median(waited) if waited else 0:.0f} s, max "
          f"{max(waited, default=0):.0f} s); crossed runs' peak jerk median "
          f"{np.median(jerk):.1f}, p95 {np.percentile(jerk, 95):.1f}, max {jerk.max():.1f} "
          f"m/s³, peak acceleration median {np.median(acc):.2f}, max {acc.max():.2f} m/s²")


@pytest.mark.slow
def test_500_random_runs_with_people_run_and_touch_no_wall(sweep):
    assert len(sweep) == RUNS and not [r["seed"] for r in sweep if r.get("error")]
    assert not [r["seed"] for r in sweep if _wall_contacts(r.get("contacts"))]


@pytest.mark.slow
def test_500_random_runs_with_people_touch_no_one(sweep):
    assert not [r["seed"] for r in sweep if _person_contacts(r.get("contacts"))]


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="not met yet: 6 crossed runs over a comfort limit "
                   "(40043, 40070, 40105, 40198, 40348, 40467; up to 8.4 m/s³ of jerk): "
                   "instant stops for people walking across, and the controller catching "
                   "up after a stop")
def test_500_random_runs_with_people_keep_the_comfort_limits(sweep):
    crossed = [r for r in sweep if r["crossed"]]
    assert len(crossed) > RUNS // 2
    too_hard = [r["seed"] for r in crossed
                if r["peak_accel_mps2"] > LIMITS.peak_accel_mps2
                or r["peak_jerk_mps3"] > LIMITS.peak_jerk_mps3]
    assert not too_hard


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="not met yet: the chair crosses about 72 % of the "
                   "runs in which a footprint-clear way exists (target 98 %); see the "
                   "closing note of issue 13 for the figures")
def test_500_random_runs_with_people_cross_where_a_way_exists(sweep):
    feasible = [r for r in sweep if r["feasible"]]
    crossed = [r for r in feasible if r["crossed"]]
    assert len(crossed) >= 0.98 * len(feasible), (len(crossed), len(feasible))
