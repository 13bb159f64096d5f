"""People in the way (issue 13): the person presets and a seeded sweep with 0–3 people.

Seeds: the loop was tuned on the door-person presets and the random rooms 0–39 with
people; the sweep below asserts on the held-out seeds 20000–20499.
"""

from __future__ import annotations

import pytest

from wheelchair_twin.pipeline.evaluation.feasible import clear_path_exists
from wheelchair_twin.pipeline.evaluation.run import run_scenario
from wheelchair_twin.pipeline.loop import LoopConfig
from wheelchair_twin.pipeline.sweeps.gains import GainSet, ScenarioDistribution
from wheelchair_twin.pipeline.sweeps.runner import make_tasks, run_sweep
from wheelchair_twin.twin.scenario import load

HELD_OUT = 20000


def _person_contacts(contacts) -> list[str]:
    return [c for c in contacts or () if str(c).startswith("person")]


@pytest.mark.slow
@pytest.mark.parametrize("preset", ["door-person", "door-person-aside", "door-person-crossing"])
def test_person_presets_never_touch_a_person(preset):
    for seed in range(5):
        m = run_scenario(load(preset), seed=seed).metrics
        assert not _person_contacts(m.contacts), (seed, m.contacts)
        assert m.min_person_clearance_m > 0.0


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="not met yet: the chair touches a person in some of "
                   "the 500 held-out runs (20027, 20034, 20127, 20137, 20146, 20157, …); "
                   "see the closing note of issue 13 for the figures")
def test_500_random_runs_with_people_touch_no_one():
    dist = ScenarioDistribution(person_probability=0.0, people=(0, 3))
    tasks = make_tasks([GainSet("default", LoopConfig())], dist, 500, seed_offset=HELD_OUT)
    rows = run_sweep(tasks, workers=2).rows
    assert len(rows) == 500 and not [r["seed"] for r in rows if r.get("error")]
    assert not [r["seed"] for r in rows if _person_contacts(r.get("contacts"))]
    feasible = [r for r in rows if clear_path_exists(dist.scenario(r["seed"]))]
    crossed = [r for r in feasible if r["crossed"]]
    assert len(crossed) >= 0.98 * len(feasible), (len(crossed), len(feasible))
