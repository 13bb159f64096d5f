"""Bring your own controller (issue 15 item 2): a hand-written user policy
(tests/support/policies.py) through ``run_scenario``, ``run --policy`` and ``validate``,
judged with the same metrics; the paper's pipeline is one implementation of the protocol;
bad policies are exit 2 naming the option."""

from __future__ import annotations

import dataclasses
import json
import shutil

import pytest
from paths import REPO
from policies import StraightThenStop

from wheelchair_twin.pipeline.cli.main import main
from wheelchair_twin.pipeline.evaluation.run import run_scenario
from wheelchair_twin.pipeline.loop import LoopConfig
from wheelchair_twin.pipeline.policy import DoorCrossingPolicy, Policy, ScenarioInfo
from wheelchair_twin.twin.observation import Observation
from wheelchair_twin.twin.scenario import load

POLICIES = REPO / "tests" / "support" / "policies.py"
GAINS = """
runs = 2
[gains.mine]
policy = "{spec}"
[scenarios]
start_distance = [2.0, 3.0]
person_probability = 0.0
[criteria]
success_rate = 0.5
"""


def _json(metrics) -> dict:
    return json.loads(json.dumps(metrics.to_dict()))


def test_a_user_policy_through_run_scenario():
    policy = StraightThenStop()
    assert isinstance(policy, Policy)
    r = run_scenario(load("door-middle"), seed=0, policy=policy)
    m = r.metrics
    # door-middle has the doorway straight ahead: straight on, stop before the far wall
    assert m.crossed and not m.collision and m.result == "done"
    assert m.theta_hat == [] and r.pipeline is None and r.policy is policy
    assert 19.0 < m.time_s < 22.0  # stopped at ~18 s, ended 1 s after it said done
    start, end = r.samples[0].axle, r.samples[-1].axle
    assert end[1] - start[1] > 4.0 and abs(end[0] - start[0]) < 0.05
    assert {s.phase for s in r.samples} == {"run"} and r.snapshots[0] is None
    # what it was told and what it saw: the chair and its sensors, never the truth
    assert isinstance(policy.info, ScenarioInfo)
    assert policy.info.chair.width == pytest.approx(0.62) and policy.info.period == 0.1
    assert not {f.name for f in dataclasses.fields(ScenarioInfo)} & {
        "door", "start", "room", "person", "mjcf"}
    assert all(type(o) is Observation for o in policy.seen)
    assert len(policy.seen) == len(r.samples)
    again = run_scenario(load("door-middle"), seed=0, policy=StraightThenStop())
    assert _json(again.metrics) == _json(m)


def test_the_papers_pipeline_is_one_policy():
    sc = load("door-left").with_(time_limit=12.0)
    a = run_scenario(sc, seed=3)
    b = run_scenario(sc, seed=3, policy=DoorCrossingPolicy())
    assert _json(a.metrics) == _json(b.metrics) and len(a.metrics.theta_hat) == 6
    assert [s.est_axle is None for s in a.samples] == [s.est_axle is None for s in b.samples]
    with pytest.raises(ValueError, match="config"):
        run_scenario(sc, seed=3, config=LoopConfig(), policy=DoorCrossingPolicy())


@pytest.mark.parametrize("spec", ["policies:StraightThenStop", f"{POLICIES}:StraightThenStop"])
def test_run_with_policy_reports_the_same_metrics(tmp_path, capsys, spec):
    out = tmp_path / "m.json"
    rc = main(["run", "door-middle", "--policy", spec, "--json", str(out), "--seed", "0",
               "--plot", str(tmp_path / "run.png")])
    assert rc == 0  # crossed, no collision
    printed = capsys.readouterr().out
    assert "policy     " in printed and "StraightThenStop" in printed
    ref = run_scenario(load("door-middle"), seed=0, policy=StraightThenStop())
    assert json.loads(out.read_text()) == _json(ref.metrics)
    assert (tmp_path / "run.png").stat().st_size > 10_000


def test_validate_a_policy_given_on_the_command_line(tmp_path, capsys):
    gains = tmp_path / "g.toml"
    gains.write_text(GAINS.format(spec="ignored.py:Nothing").replace(
        '[gains.mine]\npolicy = "ignored.py:Nothing"', "[gains.default]"))
    out = tmp_path / "v.json"
    rc = main(["validate", str(gains), "--policy", "policies:StraightThenStop", "--workers",
               "0", "--json", str(out), "--quiet", "--report", str(tmp_path / "rep")])
    doc = json.loads(out.read_text())
    assert [s["gain_set"] for s in doc["sets"]] == ["policies:StraightThenStop"]
    rows = doc["runs"]
    assert len(rows) == 2 and all(r["error"] is None for r in rows)
    assert all(isinstance(r["min_clearance_m"], float) and r["theta_hat"] == [] for r in rows)
    assert rc == (0 if doc["passed"] else 1)
    text = capsys.readouterr().out
    for w in doc["sets"][0]["worst"]:
        assert "--policy policies:StraightThenStop" in w["replay"]
    assert "policies:StraightThenStop" in text


def test_validate_a_policy_set_of_a_gains_file_in_worker_processes(tmp_path):
    """``policy = "file.py:Class"`` relative to the gains file; the runs go to two pool
    workers (the task carries the policy as text) and give the rows of a serial run. They
    are the policy's runs (no θ̂), not the paper pipeline's: ``load_gains`` once rebuilt
    every set with its margins and dropped its policy."""
    shutil.copy(POLICIES, tmp_path / "my_policy.py")
    gains = tmp_path / "g.toml"
    gains.write_text(GAINS.format(spec="my_policy.py:StraightThenStop"))
    docs = []
    for workers in ("2", "0"):
        out = tmp_path / f"v{workers}.json"
        main(["validate", str(gains), "--workers", workers, "--json", str(out), "--quiet"])
        docs.append(json.loads(out.read_text()))
    pooled, serial = docs
    assert pooled["workers"] == 2 and pooled["runs"] == serial["runs"]
    assert all(r["error"] is None for r in pooled["runs"])
    assert all(r["theta_hat"] == [] for r in pooled["runs"])


def test_run_with_a_policy_set_of_a_gains_file_runs_that_policy(tmp_path, capsys):
    """``run --gains FILE --gain-set NAME`` where the set has ``policy =``: the policy's
    run, as validate runs it (it ran the paper's pipeline with default gains), and the
    pipeline's own options refused naming the set."""
    shutil.copy(POLICIES, tmp_path / "my_policy.py")
    gains = tmp_path / "g.toml"
    gains.write_text(GAINS.format(spec="my_policy.py:StraightThenStop") + "[gains.other]\n")
    out = tmp_path / "m.json"
    assert main(["run", "door-middle", "--gains", str(gains), "--gain-set", "mine",
                 "--json", str(out), "--seed", "0"]) == 0
    assert "StraightThenStop" in capsys.readouterr().out
    ref = run_scenario(load("door-middle"), seed=0, policy=StraightThenStop())
    assert json.loads(out.read_text()) == _json(ref.metrics)
    assert main(["run", "door-middle", "--gains", str(gains), "--gain-set", "mine",
                 "--no-adapt"]) == 2
    err = capsys.readouterr().err
    assert "--no-adapt" in err and "'mine'" in err and "Traceback" not in err


@pytest.mark.parametrize(("spec", "says"), [
    ("nosuchmodule:X", "no module named 'nosuchmodule'"),
    ("policies:NoAct", "has no act()"),
    ("policies:Missing", "has no 'Missing'"),
    ("policies", "expected module:Class"),
    ("nofile.py:X", "no such file"),
])
def test_bad_policy_is_exit_2_naming_the_option(capsys, spec, says):
    assert main(["run", "door-middle", "--policy", spec]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert err.startswith("error: <argument>: --policy:") and says in err


def test_policy_refuses_the_pipelines_own_options(capsys, tmp_path):
    for extra in (["--no-adapt"], ["--localization", "odometry"], ["--meshcat"]):
        assert main(["run", "door-middle", "--policy", "policies:StraightThenStop",
                     *extra]) == 2
        assert extra[0] in capsys.readouterr().err
    assert main(["validate", str(REPO / "models" / "gains" / "example.toml"), "--policy",
                 "policies:NoAct"]) == 2
    assert "--policy" in capsys.readouterr().err


def test_a_gains_set_with_a_policy_has_no_gain_keys(tmp_path, capsys):
    gains = tmp_path / "g.toml"
    gains.write_text('[gains.mine]\npolicy = "policies:StraightThenStop"\nK1 = [1.0, 1.0]\n')
    assert main(["validate", str(gains), "--workers", "0"]) == 2
    err = capsys.readouterr().err
    assert f"{gains}: gains.mine.K1:" in err
    gains.write_text('[gains.mine]\npolicy = "policies:NoAct"\n')
    assert main(["validate", str(gains), "--workers", "0"]) == 2
    assert f"{gains}: gains.mine.policy:" in capsys.readouterr().err


def test_start_time_option(tmp_path, capsys):
    from wheelchair_twin.pipeline.cli.run import start_time

    assert start_time("2026-03-01T09:30:00Z") == 1772357400.0
    assert start_time("2026-03-01T09:30:00") == 1772357400.0  # no zone: UTC
    assert start_time("1.5e9") == 1.5e9
    for bad in ("yesterday", "-1", "1e12"):
        assert main(["run", "door-middle", "--start-time", bad]) == 2
        err = capsys.readouterr().err
        assert "--start-time" in err and len(err.strip().splitlines()) == 1


def test_observation_never_carries_truth():
    assert {f.name for f in dataclasses.fields(Observation)} == {"t", "scan", "encoders"}
