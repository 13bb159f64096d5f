"""People in the way (issue 13): the person presets and a seeded sweep with 0–3 people.

Seeds: the loop was tuned on the door-person presets, the random rooms 0–39 with people
and the sweep seeds 20000–20199; the earlier held-out ranges 40000–40499 and 60000–60499
were inspected in their failures (two wall contacts of 60000–60499 are the regression
test below). The sweep asserts on the seeds 70000–70499, run once with the code as it
stands and not looked into before these assertions were written; since then its three
runs that came within 2 cm of a wall (70242, 70342, 70461: a back-off at the start into a
wall never seen, a start 5 mm from a wall) were looked into and mended, and later its
new comfort violations under the lattice's shorter view rule (which then applied from a
moving start too: 70416, 70330, 70141), and its comfort violations' traces (with those of
20000–20199 and 90000–90199) when the stop with the drives was made jerk-limited, so it is
no longer untouched (that change was then run once on the unseen 110000–110199); the
cap on the jerk of changing curvature (``Limits.j_lat``) was kept after this sweep was run
with and without it (357 and 364 crossed, 1 and 4 comfort violations); the waiting chair's
patience (``planning.around.PATIENCE``) was built on 20000–20199 and run once here.
Feasibility (is there a footprint-clear way at all, from the scenario's truth) is
:func:`pipeline.evaluation.feasible.clear_path_exists`.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from wheelchair_twin.pipeline.evaluation.run import run_scenario
from wheelchair_twin.pipeline.loop import LoopConfig
from wheelchair_twin.pipeline.sweeps.gains import ScenarioDistribution, load_gains
from wheelchair_twin.pipeline.sweeps.runner import make_tasks, run_sweep
from wheelchair_twin.pipeline.sweeps.verdict import comfort_violations, judge
from wheelchair_twin.twin.scenario import load

#: the gains file of this sweep (`wheelchair-twin validate models/gains/people.toml
#: --seed-offset 70000` runs the same)
PEOPLE = Path(__file__).resolve().parents[2] / "models" / "gains" / "people.toml"
GAINS = load_gains(PEOPLE)
HELD_OUT = 70000
RUNS = GAINS.runs
DIST = GAINS.scenarios
LIMITS = GAINS.criteria.comfort


def test_the_people_gains_file_is_the_issue_13_sweep():
    """models/gains/people.toml: the default gains, 0–3 people of every kind in 500 rooms,
    the success rate over the runs with a footprint-clear way."""
    assert RUNS == 500 and DIST == ScenarioDistribution(person_probability=0.0, people=(0, 3))
    assert [s.name for s in GAINS.sets] == ["default"]
    cfg = GAINS.sets[0].config
    default = LoopConfig()
    assert cfg.clearance == default.clearance and cfg.limits == default.limits
    assert (cfg.gains.K1 == default.gains.K1).all() and (cfg.gains.KA2_inv
                                                         == default.gains.KA2_inv).all()
    assert GAINS.criteria.success_over == "feasible" and GAINS.criteria.success_rate == 0.98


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


@pytest.mark.slow
@pytest.mark.parametrize("seed", [60120, 60277])
def test_a_stop_for_a_blocked_path_keeps_off_the_walls(seed):
    """Two runs of a range fresh at the time (60000–60499) that touched a side wall: a
    detour at 0.74 m/s found blocked 0.45 m from the wall; the look-ahead's brake chose
    a stop that kept the margins only if the drives answered at once. Each stop is now
    tested after the drives' lag (``loop.BRAKE_LAG``)."""
    m = run_scenario(DIST.scenario(seed), seed=seed).metrics
    assert not m.contacts, m.contacts
    assert m.min_clearance_m > 0.0


@pytest.mark.slow
def test_a_back_off_does_not_turn_into_a_person_standing_unseen_beside_the_chair():
    """Run 80164 of a range fresh at the time (80000–80199), the one contact found there:
    a person who walked across in front of the chair stopped beside it, behind the
    laser's fan; their track faded unseen, and the back-off's turn towards the doorway's
    axis swung the chair's front corner into them at 0.1 m/s. Where a person was ever
    seen the back-off now goes straight back."""
    m = run_scenario(DIST.scenario(80164), seed=80164).metrics
    assert not _person_contacts(m.contacts), m.contacts


@pytest.mark.slow
@pytest.mark.parametrize("seed", [20186, 20190])
def test_a_chair_that_has_waited_takes_a_way_with_less_to_spare(seed):
    """Two tuning runs (20000–20199) in which people stand for good near the doorway and
    a way in keeps the margins with less than the test's 5 cm hysteresis to spare (1.9
    and 1.4 cm): both waited out the 30 s ``blocked_timeout`` before. Once the chair has
    waited ``planning.around.PATIENCE`` s at rest it tests its plans without the spare
    (20186: the straight final approach; 20190: its own motions, then the final
    approach) and crosses, touching no one."""
    m = run_scenario(DIST.scenario(seed), seed=seed, config=GAINS.sets[0].config).metrics
    assert m.crossed and not m.contacts, m.contacts
    assert m.min_person_clearance_m > 0.1


@pytest.fixture(scope="module")
def sweep() -> list[dict]:
    """The 500 held-out runs with 0–3 people (default gains), each row with ``feasible``."""
    tasks = make_tasks(GAINS.sets, DIST, RUNS, seed_offset=HELD_OUT, oracle=True)
    rows = run_sweep(tasks, workers=2).rows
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


def test_patience_counts_only_while_every_tracked_person_stands_in_view():
    """``DoorCrossing._waited``, the clock of patience (``SweptPlanner.spare``): the time
    since the blockage began, but 0 while a confirmed person is not seen in this scan (a
    remembered person may have left) or walks. Counted for a remembered person who had
    walked out of the fan, patience planned round where they had stood, and in
    ``test_faults_for_20_seeds[pause]`` 13 of 20 seeds then gave up (hand-made tracks)."""
    import numpy as np
    from flat_world import CHAIR

    from wheelchair_twin.pipeline.loop import DoorCrossing
    from wheelchair_twin.pipeline.perception.obstacles import Track

    loop = DoorCrossing(CHAIR, LoopConfig())
    assert loop._waited(5.0) == 0.0  # no blockage
    loop.blocked_since = 1.0
    hits = loop.config.memory.confirm
    person = Track(np.array([2.0, 1.0, 0.0, 0.0]), np.eye(4), 0.25, 12.0, hits=hits, seen=12.0)
    loop.memory.tracks = [person]
    loop.memory.assigned = [(person, (80, 90))]
    assert loop._waited(12.0) == pytest.approx(11.0)  # standing, in view
    loop.memory.assigned = []
    assert loop._waited(12.0) == 0.0  # remembered, not seen in this scan
    person.x[2] = 0.6
    loop.memory.assigned = [(person, (80, 90))]
    assert loop._waited(12.0) == 0.0  # in view, walking
    person.x[2] = 0.0
    blip = Track(np.array([3.0, 0.0, 0.0, 0.0]), np.eye(4), 0.2, 12.0, hits=1, seen=11.0)
    loop.memory.tracks = [person, blip]
    assert loop._waited(12.0) == pytest.approx(11.0)  # a tentative track does not count


@pytest.mark.slow
def test_500_random_runs_with_people_run_and_touch_no_wall(sweep):
    assert len(sweep) == RUNS and not [r["seed"] for r in sweep if r.get("error")]
    assert not [r["seed"] for r in sweep if _wall_contacts(r.get("contacts"))]
    # validate's verdict counts the runs with a way, as the oracle marked them
    v = judge("default", sweep, GAINS.criteria)
    assert v.runs == RUNS and v.counted == sum(bool(r["feasible"]) for r in sweep) < RUNS


@pytest.mark.slow
def test_500_random_runs_with_people_touch_no_one(sweep):
    assert not [r["seed"] for r in sweep if _person_contacts(r.get("contacts"))]


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="not met yet: 2 crossed runs break a comfort limit "
                   "(70051: jerk 7.8 m/s³, 2.0 m/s²: a stop with the drives that only a "
                   "harder stop ends before a person stepping into the path; 70138: the "
                   "search's turn in place swept a corner 1.4 cm from a person)")
def test_500_random_runs_with_people_keep_the_comfort_limits(sweep):
    """Every limit of the file's ``[criteria]`` in every crossed run, as validate judges
    them (acceleration, jerk, clearance, speed near the doorway)."""
    crossed = [r for r in sweep if r["crossed"]]
    assert len(crossed) > RUNS // 2
    too_hard = [r["seed"] for r in crossed if comfort_violations(r, LIMITS)]
    assert not too_hard


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="not met yet: the chair crosses 379 of the 481 runs "
                   "in which a footprint-clear way exists (78.8 %, target 98 %); see the "
                   "closing note of issue 13 for the figures")
def test_500_random_runs_with_people_cross_where_a_way_exists(sweep):
    v = judge("default", sweep, GAINS.criteria)
    assert v.success_rate >= GAINS.criteria.success_rate, (v.successes, v.counted)
