"""Gain sweeps (issue 7): runs are pure functions of (gain set, seed); failures become
rows; verdicts follow the criteria; the scenario of a run replays exactly."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wheelchair_twin.pipeline.evaluation.comfort import ComfortLimits
from wheelchair_twin.pipeline.evaluation.run import run_scenario
from wheelchair_twin.pipeline.loop import LoopConfig
from wheelchair_twin.pipeline.sweeps.gains import Criteria, GainSet, ScenarioDistribution
from wheelchair_twin.pipeline.sweeps.replay import scenario_toml
from wheelchair_twin.pipeline.sweeps.runner import (
    RunTask,
    error_row,
    make_tasks,
    run_one,
    run_sweep,
)
from wheelchair_twin.pipeline.sweeps.verdict import judge, wilson_interval
from wheelchair_twin.twin.scenario import load_file

# short, varied rooms: close starts keep runs quick; every disposition, some people
DIST = ScenarioDistribution(start_distance=(2.0, 3.0), person_probability=0.3)


def _sets(localization: str = "odometry") -> list[GainSet]:
    return [GainSet("default", LoopConfig(localization=localization))]


def test_pool_dask_and_serial_give_identical_rows():
    distributed = pytest.importorskip("distributed")
    tasks = make_tasks(_sets("slam"), DIST, 4, seed_offset=10)
    serial = run_sweep(list(reversed(tasks)), workers=0)  # other order, in this process
    pool = run_sweep(tasks, workers=2, chunk=1)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None, host="127.0.0.1") as cluster:
        dask = run_sweep(tasks, scheduler=cluster.scheduler_address, chunk=1)
    assert [r["seed"] for r in pool.rows] == [10, 11, 12, 13]
    assert not any(r["error"] for r in pool.rows), pool.rows
    assert dask.backend == "dask" and pool.backend == "local"
    # bit for bit: floats compared with ==, every key
    assert pool.rows == dask.rows
    assert sorted(serial.rows, key=lambda r: r["seed"]) == pool.rows
    # and the rows are not trivially equal: the rooms differ
    assert len({r["door_width_m"] for r in pool.rows}) == 4


def test_run_that_raises_becomes_a_row_and_the_sweep_completes():
    tasks = make_tasks(_sets(), DIST, 3, faults={1: "raise"})
    res = run_sweep(tasks, workers=2, chunk=2)
    assert [r["seed"] for r in res.rows] == [0, 1, 2]
    bad = res.rows[1]
    assert "RuntimeError" in bad["error"] and "seed 1" in bad["error"]
    assert bad["success"] is False and bad["door_width_m"] is not None
    assert all(r["error"] is None and "crossed" in r for r in (res.rows[0], res.rows[2]))
    v = judge("default", res.rows, Criteria(success_rate=0.0))
    assert not v.passed and v.errors == 1 and any("raised" in why for why in v.reasons)
    assert v.worst[0]["seed"] == 1 and "RuntimeError" in v.worst[0]["why"]


def test_a_worker_that_dies_is_reported_not_dropped():
    tasks = make_tasks(_sets(), DIST, 4, faults={2: "crash"})
    res = run_sweep(tasks, workers=2, chunk=1)
    assert [r["seed"] for r in res.rows] == [0, 1, 2, 3]
    assert res.crashes >= 1
    assert "worker process died" in res.rows[2]["error"]
    others = [r for r in res.rows if r["seed"] != 2]
    assert all(r["error"] is None for r in others), others
    # the runs re-done after the crash equal the same runs done without one
    clean = run_sweep([t for t in tasks if t.seed != 2], workers=0)
    assert clean.rows == others


def test_ctrl_c_keeps_the_rows_so_far():
    tasks = make_tasks(_sets(), DIST, 6)
    seen = []

    def on_row(row):
        seen.append(row)
        if len(seen) == 2:
            raise KeyboardInterrupt

    res = run_sweep(tasks, workers=2, chunk=1, on_row=on_row)
    assert res.interrupted
    assert 2 <= len(res.rows) < 6
    assert all(r["error"] is None for r in res.rows)
    assert "interrupted" in res.notes[0]


def test_replay_file_reproduces_the_run_exactly(tmp_path):
    task = RunTask(0, "default", LoopConfig(localization="odometry"), DIST, 7)
    row = run_one(task)
    sc = DIST.scenario(7)
    f = tmp_path / "replay.toml"
    f.write_text(scenario_toml(sc), encoding="utf-8")
    back = load_file(f)
    assert np.array_equal(back.start, sc.start)
    assert back.occupant_mass == sc.occupant_mass and back.room == sc.room
    assert (back.person is None) == (sc.person is None)
    again = run_scenario(back, seed=back.seed, config=LoopConfig(localization="odometry"))
    metrics = again.metrics.to_dict()
    assert {k: row[k] for k in metrics} == metrics


def _row(seed, *, crossed=True, collision=False, accel=0.5, jerk=2.0, clearance=0.1,
         error=None):
    if error:
        return {**error_row(RunTask(seed, "g", LoopConfig(), DIST, seed), error)}
    return {"gain_set": "g", "seed": seed, "error": None, "crossed": crossed,
            "collision": collision, "success": crossed and not collision,
            "result": "crossed" if crossed else "blocked", "contacts": ["wall"] if collision
            else [], "peak_accel_mps2": accel, "peak_jerk_mps3": jerk,
            "min_clearance_m": clearance, "peak_speed_near_door_mps": 0.4, "time_s": 10.0}


def _wilson(k, n, z=1.959963984540054):
    p = k / n
    c = (p + z * z / (2 * n)) / (1 + z * z / n)
    h = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return c - h, c + h


def test_wilson_interval_matches_the_formula():
    for k, n in ((100, 100), (97, 100), (0, 20), (13, 40)):
        lo, hi = wilson_interval(k, n)
        elo, ehi = _wilson(k, n)
        assert lo == pytest.approx(max(0.0, elo), abs=1e-9)
        assert hi == pytest.approx(min(1.0, ehi), abs=1e-9)


def test_verdict_follows_each_criterion():
    crit = Criteria(success_rate=0.9, collisions=0, comfort=ComfortLimits(peak_jerk_mps3=5.0))
    good = [_row(s) for s in range(20)]
    v = judge("g", good, crit)
    assert v.passed and v.successes == 20 and v.ci95[1] == pytest.approx(1.0)
    assert v.quantiles["peak_jerk_mps3"]["p50"] == pytest.approx(2.0)

    jerky = good[:-1] + [_row(19, jerk=6.0)]
    v = judge("g", jerky, crit)
    assert not v.passed and v.comfort_violations == 1 and v.worst[0]["seed"] == 19
    # a comfort breach in a run that did not cross is a failure to cross, not comfort
    v = judge("g", good[:-1] + [_row(19, crossed=False, jerk=6.0)], crit)
    assert v.comfort_violations == 0 and v.successes == 19 and v.passed  # 95 % ≥ 90 %

    crash = good[:-1] + [_row(19, collision=True)]
    v = judge("g", crash, crit)
    assert not v.passed and v.collisions == 1
    assert judge("g", crash, Criteria(success_rate=0.9, collisions=1)).passed

    few = [_row(s, crossed=s < 17) for s in range(20)]
    v = judge("g", few, crit)
    assert not v.passed and v.success_rate == pytest.approx(0.85)
    assert v.ci95[0] < 0.85 < v.ci95[1]


def test_success_over_the_feasible_runs_counts_only_rooms_with_a_way():
    """Issue 13's target: the rate over the runs in which a footprint-clear way exists.
    Runs without a way leave the rate, but still count for collisions and comfort."""
    rows = ([_row(s) for s in range(17)] + [_row(17, crossed=False)]
            + [{**_row(s, crossed=False), "feasible": False} for s in (18, 19)])
    for r in rows[:18]:
        r["feasible"] = True
    crit = Criteria(success_rate=0.9)
    over_all = judge("g", rows, crit)
    assert over_all.success_rate == pytest.approx(17 / 20) and not over_all.passed
    feas = judge("g", rows, Criteria(success_rate=0.9, success_over="feasible"), worst=20)
    assert feas.runs == 20 and feas.counted == 18 and feas.successes == 17
    assert feas.success_rate == pytest.approx(17 / 18) and feas.passed, feas.reasons
    # the worst run is the one that had a way and did not cross; no-way runs rank last
    assert feas.worst[0]["seed"] == 17
    assert "no footprint-clear way" in next(w["why"] for w in feas.worst if w["seed"] == 18)
    # a collision in a room with no way still fails the set
    rows[19] = {**_row(19, collision=True), "feasible": False}
    v = judge("g", rows, Criteria(success_rate=0.9, success_over="feasible"))
    assert not v.passed and v.collisions == 1


def test_the_oracle_marks_each_row_feasible_or_not():
    """``make_tasks(..., oracle=True)``: every row says whether its room has a way, as
    :func:`clear_path_exists` decides it for the same scenario (in this distribution the
    doorway person of seed 9 blocks the way, those of seeds 8 and 10 do not), a row of a
    run that raised included."""
    from wheelchair_twin.pipeline.evaluation.feasible import clear_path_exists

    dist = ScenarioDistribution(start_distance=(2.0, 3.0), person_probability=0.0,
                                people=(1, 1), people_kinds=("doorway",))
    tasks = make_tasks(_sets(), dist, 3, seed_offset=8, oracle=True, faults={10: "raise"})
    rows = [run_one(t) for t in tasks]
    assert [r["feasible"] for r in rows] == [True, False, True]
    assert [bool(clear_path_exists(dist.scenario(s))) for s in (8, 9, 10)] == [True, False,
                                                                               True]
    assert rows[2]["error"] and not rows[1]["crossed"]
    assert "feasible" not in run_one(make_tasks(_sets(), dist, 1)[0])


@pytest.mark.slow
def test_scheduler_sweep_of_100_runs_matches_the_pool():
    distributed = pytest.importorskip("distributed")
    tasks = make_tasks(_sets("slam"), ScenarioDistribution(), 100)
    pool = run_sweep(tasks, workers=2)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None, host="127.0.0.1") as cluster:
        dask = run_sweep(tasks, scheduler=cluster.scheduler_address)
    assert len(pool.rows) == 100 and pool.rows == dask.rows


@pytest.mark.slow
def test_dask_worker_that_dies_is_reported_with_its_seed():
    distributed = pytest.importorskip("distributed")
    import dask

    tasks = make_tasks(_sets(), DIST, 4, faults={1: "crash"})
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}), \
            distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                     dashboard_address=None, host="127.0.0.1") as cluster:
        res = run_sweep(tasks, scheduler=cluster.scheduler_address, chunk=2)
    assert [r["seed"] for r in res.rows] == [0, 1, 2, 3]
    assert "KilledWorker" in res.rows[1]["error"]
    # the run that shared a chunk with the crash was re-run on its own and is fine
    assert all(r["error"] is None for r in res.rows if r["seed"] != 1), res.rows
