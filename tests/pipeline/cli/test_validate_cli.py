"""``wheelchair-twin validate``: exit codes, bad gains files, the report, Ctrl-C, and —
slow — the example's good gain set passing and its bad one failing on 100 runs each."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from paths import REPO as ROOT

from wheelchair_twin.pipeline.cli.main import main
from wheelchair_twin.pipeline.sweeps import runner as sweep

EXAMPLE = ROOT / "models" / "gains" / "example.toml"

QUICK = """
runs = 3
[gains.quick]
localization = "odometry"
[gains.slow_adapt]
localization = "odometry"
KA2 = 100.0
[scenarios]
start_distance = [2.0, 3.0]
person_probability = 0.0
[criteria]
success_rate = 0.5
peak_jerk_mps3 = 50.0
"""


def _write(tmp_path: Path, text: str, name: str = "g.toml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


BAD_FILES = [
    ("[gains.a]\nK2 = [1.0]\n", "gains.a.K2"),
    ("[gains.a]\nK9 = 1.0\n", "gains.a.K9"),
    ("[gains.a]\nlocalization = 'gps'\n", "gains.a.localization"),
    ("[gains.a]\n[scenarios]\ndoor_width = [1.1, 0.8]\n", "scenarios.door_width"),
    ("[gains.a]\n[scenarios]\ndispositions = ['up']\n", "scenarios.dispositions"),
    ("[gains.a]\n[scenarios]\nperson_probability = 1.5\n", "scenarios.person_probability"),
    ("[gains.a]\n[scenarios]\noccupant_mass = 'heavy'\n", "scenarios.occupant_mass"),
    ("[gains.a]\n[scenarios]\nroom_size = 3\n", "scenarios.room_size"),
    ("[gains.a]\n[criteria]\nsuccess_rate = 2.0\n", "criteria.success_rate"),
    ("[gains.a]\n[criteria]\ncollisions = -1\n", "criteria.collisions"),
    ("[gains.a]\nruns = 0\n", "gains.a.runs"),  # `runs` inside a set is unknown there
    ("runs = 0\n[gains.a]\n", "runs"),
    ("[scenarios]\n", "gains"),
    ("[gains.a\n", ""),  # not TOML
]


@pytest.mark.parametrize(("text", "field"), BAD_FILES)
def test_bad_gains_file_exit_2_naming_file_and_field(tmp_path, capsys, text, field):
    p = _write(tmp_path, text)
    assert main(["validate", str(p), "--workers", "0", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: {p}")
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    if field:
        assert f"{p}: {field}:" in err


def test_bad_arguments_exit_2(tmp_path, capsys):
    p = _write(tmp_path, QUICK)
    assert main(["validate", str(p), "--runs", "0"]) == 2
    assert "--runs" in capsys.readouterr().err
    assert main(["validate", str(tmp_path / "missing.toml")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_scheduler_without_dask_is_a_clear_error(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import fails as if absent
    p = _write(tmp_path, QUICK)
    assert main(["validate", str(p), "--scheduler", "tcp://127.0.0.1:8786", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--scheduler" in err and "cluster" in err


def test_example_file_loads_with_a_good_and_a_bad_set():
    from wheelchair_twin.pipeline.sweeps.gains import load_gains

    gf = load_gains(EXAMPLE)
    names = [s.name for s in gf.sets]
    assert names == ["careful", "ka2_too_high"]
    good, bad = (s.config for s in gf.sets)
    assert bad.gains.KA2_inv[0, 0] > 100 * good.gains.KA2_inv[0, 0]
    assert bad.limits == good.limits  # K_A2 is the only difference


def test_format_example_in_the_gains_docstring_loads(tmp_path):
    from wheelchair_twin.pipeline.sweeps import gains

    text = gains.__doc__.split("```toml")[1].split("```")[0]
    gf = gains.load_gains(_write(tmp_path, text))
    assert gf.runs == 100 and gf.scenarios.person_probability == 0.33
    assert gf.criteria.comfort.peak_jerk_mps3 == 5.0


def test_trajectory_limits_of_a_gain_set_reach_the_loop(tmp_path):
    """Every trajectory key of a gain set lands in its ``LoopConfig.limits``; what is left
    out keeps the default of ``Limits``."""
    from wheelchair_twin.pipeline.planning.trajectory import Limits
    from wheelchair_twin.pipeline.sweeps.gains import load_gains

    gf = load_gains(_write(tmp_path, """
[gains.a]
v_max = 0.7
a_lat = 0.6
j_lat = 3.0
lead = 0.4
[gains.b]
"""))
    a, b = (s.config.limits for s in gf.sets)
    assert (a.v_max, a.a_lat, a.j_lat, a.lead) == (0.7, 0.6, 3.0, 0.4)
    assert a.a_max == Limits().a_max and b == Limits()


def test_the_criteria_comfort_limits_bound_every_plans_start(tmp_path):
    """A plan is refused when its start would break the comfort limits the file judges a
    run by (``Limits.kink_*``, ``pipeline.planning.around.kinked``): they come from
    ``[criteria]``, for every set, and their defaults are the criteria's. The calm
    start of the 130128 replan (test_around) passes the default 5 m/s³ and is refused
    by a file that allows 1 m/s³."""
    import math

    import numpy as np

    from wheelchair_twin.pipeline.evaluation.comfort import ComfortLimits
    from wheelchair_twin.pipeline.planning.around import kinked
    from wheelchair_twin.pipeline.planning.trajectory import Limits, build_trajectory
    from wheelchair_twin.pipeline.sweeps.gains import load_gains

    assert (Limits().kink_accel, Limits().kink_jerk) == (ComfortLimits().peak_accel_mps2,
                                                         ComfortLimits().peak_jerk_mps3)
    strict = load_gains(_write(tmp_path, """
[gains.a]
v_max = 0.7
[gains.b]
[criteria]
peak_accel_mps2 = 1.2
peak_jerk_mps3 = 1.0
"""))
    for s in strict.sets:
        assert (s.config.limits.kink_accel, s.config.limits.kink_jerk) == (1.2, 1.0)
    assert strict.sets[0].config.limits.v_max == 0.7
    nodes = np.array([[0.96, -0.46], [0.96, -0.61], [0.91, -0.8], [1.0, -0.97],
                      [1.1, -1.14], [1.21, -1.31], [1.32, -1.48], [1.42, -1.65]])
    calm = build_trajectory(nodes, t0=17.4, heading=math.atan2(-0.40, 0.15))
    assert not kinked(calm, 17.4, Limits())
    assert kinked(calm, 17.4, strict.sets[1].config.limits)


def test_success_over_feasible_leaves_out_the_rooms_with_no_way(tmp_path, capsys):
    """``success_over = "feasible"``: the doorway person of seed 9 stands where no
    footprint-clear way is left (pipeline.evaluation.feasible); seeds 8 and 10 have one.
    The rate counts those two; the summary and the JSON say so; seed 9 is not blamed."""
    g = _write(tmp_path, """
runs = 3
[gains.quick]
localization = "odometry"
[scenarios]
start_distance = [2.0, 3.0]
person_probability = 0.0
people = 1
people_kinds = ["doorway"]
[criteria]
success_over = "feasible"
success_rate = 1.0
peak_jerk_mps3 = 50.0
""")
    out = tmp_path / "v.json"
    rc = main(["validate", str(g), "--seed-offset", "8", "--workers", "0", "--json", str(out)])
    text = capsys.readouterr().out
    doc = json.loads(out.read_text())
    (v,) = doc["sets"]
    feasible = {r["seed"]: r["feasible"] for r in doc["runs"]}
    assert feasible == {8: True, 9: False, 10: True}
    assert v["runs"] == 3 and v["counted"] == 2 and v["success_over"] == "feasible"
    crossed = sum(r["success"] for r in doc["runs"] if r["feasible"])
    assert v["successes"] == crossed and v["success_rate"] == pytest.approx(crossed / 2)
    assert f"success {crossed}/2 = " in text and "footprint-clear way (2 of 3)" in text
    assert rc == (0 if crossed == 2 else 1)
    why9 = next((w["why"] for w in v["worst"] if w["seed"] == 9), "")
    assert not why9.startswith("not crossed") or "no footprint-clear way" in why9


def test_report_has_every_run_plots_and_a_failing_seed(tmp_path, capsys, monkeypatch):
    """A run that raises shows up with its seed and message in the summary, the JSON and
    the CSV; the other runs complete; the set with the error fails (exit 1)."""
    real = sweep.make_tasks
    monkeypatch.setattr(sweep, "make_tasks",
                        lambda *a, **k: real(*a, **{**k, "faults": {1: "raise"}}))
    p = _write(tmp_path, QUICK)
    rep = tmp_path / "rep"
    out = tmp_path / "out.json"
    rc = main(["validate", str(p), "--workers", "2", "--json", str(out), "--report", str(rep),
               "--quiet", "--seed-offset", "0"])
    printed = capsys.readouterr()
    assert rc == 1
    doc = json.loads(out.read_text())
    assert doc == json.loads((rep / "summary.json").read_text())
    assert doc["finished"] == doc["total"] == 6 and not doc["interrupted"]
    failed = [r for r in doc["runs"] if r["error"]]
    assert [(r["gain_set"], r["seed"]) for r in failed] == [("quick", 1), ("slow_adapt", 1)]
    assert "fault injected for seed 1" in failed[0]["error"]
    assert "seed 1" in printed.out and "fault injected" in printed.out
    assert "run failed: gain set quick, seed 1" in printed.err
    for s in doc["sets"]:
        assert not s["passed"] and s["errors"] == 1 and s["worst"][0]["seed"] == 1
        assert s["successes"] == sum(r["success"] for r in doc["runs"]
                                     if r["gain_set"] == s["gain_set"])
    with open(rep / "runs.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 6 and rows[1]["seed"] == "1" and "fault injected" in rows[1]["error"]
    for png in ("histograms.png", "vs_door_width.png", "by_disposition.png"):
        assert (rep / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    replay = doc["sets"][0]["worst"][1]
    assert Path(replay["scenario_file"]).exists()
    assert replay["replay"].startswith("wheelchair-twin run ")
    assert "--gain-set quick" in replay["replay"] and "--localization odometry" in replay["replay"]


def test_replay_command_reproduces_the_run(tmp_path, capsys):
    p = _write(tmp_path, QUICK.replace("runs = 3", "runs = 1"))
    rep = tmp_path / "rep"
    rc = main(["validate", str(p), "--workers", "0", "--report", str(rep), "--quiet",
               "--seed-offset", "5"])
    assert rc == 0, capsys.readouterr().out
    doc = json.loads((rep / "summary.json").read_text())
    w = doc["sets"][0]["worst"][0]
    args = w["replay"].split()[1:] + ["--json", str(tmp_path / "m.json"), "--quiet"]
    main(args)
    replayed = json.loads((tmp_path / "m.json").read_text())
    row = next(r for r in doc["runs"] if r["gain_set"] == "quick")
    assert {k: row[k] for k in replayed} == replayed


def test_ctrl_c_writes_the_runs_so_far_and_exits_130(tmp_path, monkeypatch, capsys):
    real = sweep.run_sweep

    def interrupting(tasks, **kw):
        seen = []

        def on_row(row):
            seen.append(row)
            if len(seen) == 2:
                raise KeyboardInterrupt

        return real(tasks, **{**kw, "on_row": on_row})

    monkeypatch.setattr(sweep, "run_sweep", interrupting)
    p = _write(tmp_path, QUICK)
    out = tmp_path / "out.json"
    assert main(["validate", str(p), "--workers", "2", "--json", str(out), "--quiet"]) == 130
    doc = json.loads(out.read_text())
    assert doc["interrupted"] and 2 <= doc["finished"] < 6 and not doc["passed"]
    assert "INTERRUPTED" in capsys.readouterr().out


def test_sigint_to_the_command_keeps_results(tmp_path):
    # far more runs than 12 s can finish (a run takes ~0.2–0.5 s of a core)
    p = _write(tmp_path, QUICK.replace("runs = 3", "runs = 1000"))
    out = tmp_path / "out.json"
    env = {**os.environ, "MUJOCO_GL": "egl"}
    # the kernels compiled for the package the command imports (from this folder: the
    # installed one, whose cache may still be empty), so that the 12 s are spent on runs
    warm = "from wheelchair_twin.pipeline.warmup import warm_up; warm_up()"
    subprocess.run([sys.executable, "-c", warm],
                   cwd=tmp_path, env=env, check=True, capture_output=True)
    # SIGINT back to its default in the child: a CI job started in the background inherits
    # it ignored, and then Python installs no KeyboardInterrupt handler
    proc = subprocess.Popen([sys.executable, "-m", "wheelchair_twin.pipeline.cli", "validate",
                             str(p), "--workers", "2", "--json", str(out)], cwd=tmp_path, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(12.0)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    doc = json.loads(out.read_text())
    assert doc["interrupted"] and 0 < doc["finished"] < doc["total"] == 2000
    assert "INTERRUPTED" in stdout


@pytest.mark.slow
def test_example_good_set_passes_and_bad_set_fails_on_100_runs(tmp_path, capsys):
    out = tmp_path / "example.json"
    rc = main(["validate", str(EXAMPLE), "--runs", "100", "--workers", "2", "--json", str(out),
               "--quiet"])
    doc = json.loads(out.read_text())
    sets = {s["gain_set"]: s for s in doc["sets"]}
    assert rc == 1 and doc["finished"] == 200
    good, bad = sets["careful"], sets["ka2_too_high"]
    assert good["runs"] == bad["runs"] == 100
    assert good["passed"], good["reasons"]
    assert good["errors"] == 0 and good["collisions"] == 0
    assert not bad["passed"] and bad["success_rate"] < good["ci95"][0]


def test_success_by_disposition_counts_the_runs_the_verdict_counts():
    """by_disposition.png's bars: with success_over "feasible" a room with no way is left
    out, as the verdict leaves it out (hand-written rows)."""
    from wheelchair_twin.pipeline.cli.validate import disposition_rates

    rows = [dict(gain_set="g", disposition="left", success=True, feasible=True),
            dict(gain_set="g", disposition="left", success=False, feasible=False),
            dict(gain_set="g", disposition="right", success=False, feasible=True),
            dict(gain_set="g", disposition="right", success=True),  # no oracle: counted
            dict(gain_set="other", disposition="left", success=False, feasible=True)]
    assert disposition_rates(rows, "g", "all") == [50.0, 0.0, 50.0]
    assert disposition_rates(rows, "g", "feasible") == [100.0, 0.0, 50.0]
