"""Identification refuses what it cannot identify (issue 16 item 4) and fails loudly
(issue 12 item 3): exit 1 with the reason and what to log instead, never a confident
table; nonsense values and arguments are bad input (exit 2); Ctrl-C is exit 130."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from wheelchair_twin.identification.api import identify
from wheelchair_twin.identification.simulate import simulated_log, write_log
from wheelchair_twin.pipeline.cli.main import main
from wheelchair_twin.twin.dynamics import THETA_125KG


def _csv(path, t, u_ref, w_ref, u, w):
    rows = ["t,u_ref,w_ref,u,w"] + [",".join(repr(float(v)) for v in (a, b, c, d, e))
                                    for a, b, c, d, e in zip(t, u_ref, w_ref, u, w,
                                                             strict=True)]
    path.write_text("\n".join(rows) + "\n")
    return path


def _refused(capsys, tmp_path, *argv, expect=()):
    out = tmp_path / "out.json"
    rc = main(["identify", *map(str, argv), "--json", str(out)])
    cap = capsys.readouterr()
    assert rc == 1, cap
    assert cap.err.startswith("identification refused: ") and cap.err.count("\n") == 1
    assert "Traceback" not in cap.err
    for e in expect:
        assert e in cap.err, cap.err
    assert not out.exists() and cap.out == ""
    return cap.err


@pytest.fixture(scope="module")
def good_csv(tmp_path_factory):
    seg, _ = simulated_log(THETA_125KG, duration=60.0, sigma=0.01, seed=2)
    path = tmp_path_factory.mktemp("good") / "good.csv"
    write_log(path, seg)
    return path


def test_parked_chair_is_refused(capsys, tmp_path):
    t = np.arange(600) * 0.1
    z = np.zeros_like(t)
    path = _csv(tmp_path / "parked.csv", t, z, z, z, z)
    _refused(capsys, tmp_path, path, expect=("never moved", "excite"))
    # with sensor noise on the encoders, still parked
    rng = np.random.default_rng(0)
    _csv(path, t, z, z, 0.002 * rng.standard_normal(t.size), 0.002 * rng.standard_normal(t.size))
    _refused(capsys, tmp_path, path, expect=("never moved",))


@pytest.mark.parametrize("channel", ["u_ref", "w_ref"])
def test_constant_command_is_refused(capsys, tmp_path, channel):
    """A command that never changes on a channel (the chair at its steady state, or
    driving straight) gave θ1 = θ4 = θ6 with 'Solve_Succeeded' before."""
    seg, _ = simulated_log(THETA_125KG, duration=60.0, seed=1)
    rng = np.random.default_rng(1)
    n = len(seg)
    if channel == "u_ref":
        u_ref, w_ref = np.full(n, 0.5), seg.w_ref
    else:
        u_ref, w_ref = seg.u_ref, np.full(n, 0.2)
    from wheelchair_twin.identification.model import simulate

    _, y = simulate(THETA_125KG, seg.t, u_ref, w_ref, (0.5 / THETA_125KG[3], 0.0))
    y = y + 0.005 * rng.standard_normal(y.shape)
    path = _csv(tmp_path / "const.csv", seg.t, u_ref, w_ref, y[:, 0], y[:, 1])
    _refused(capsys, tmp_path, path, expect=(f"the command {channel} never changes",
                                             "both channels"))


def test_the_same_experiment_twice_is_refused(capsys, tmp_path, good_csv):
    _refused(capsys, tmp_path, good_csv, good_csv, expect=("is given twice",))
    copy = tmp_path / "copy.csv"
    shutil.copy(good_csv, copy)
    _refused(capsys, tmp_path, good_csv, copy, expect=("holds the same data as",
                                                       "duplicated experiment"))
    # the same run as a bag: the same measurements, another container
    bag = tmp_path / "same.mcap"
    seg, _ = simulated_log(THETA_125KG, duration=60.0, sigma=0.01, seed=2)
    write_log(bag, seg)
    _refused(capsys, tmp_path, good_csv, bag, expect=("holds the same data as",))


def test_a_channel_without_signal_is_refused(capsys, tmp_path):
    """Commands vary in both channels but the odometry reports ω = 0 throughout (a yaw
    rate never published): the regressor's ω̇, uω, ω columns are empty — refused before
    the fit, naming the parameters it cannot see."""
    seg, _ = simulated_log(THETA_125KG, duration=60.0, seed=1)
    path = _csv(tmp_path / "no_yaw.csv", seg.t, seg.u_ref, seg.w_ref, seg.u,
                np.zeros(len(seg)))
    _refused(capsys, tmp_path, path, expect=("no signal for θ2 (ω̇), θ3 (ω²), θ5 (uω), θ6 (ω)",))


def test_poor_fit_fails_loudly_with_what_to_try(capsys, tmp_path, good_csv):
    """A log whose second half is another chair: the held-out fit is poor — exit 1, the
    table under NOT IDENTIFIED with the problem and hints, the JSON says ok: false."""
    a, _ = simulated_log(THETA_125KG, duration=100.0, sigma=0.01, seed=4)
    other = THETA_125KG * np.array([2.0, 3.0, 1.0, 0.5, 1.0, 2.0])
    b, _ = simulated_log(other, duration=100.0, sigma=0.01, seed=4)
    n = len(a) // 2
    cat = lambda x, y: np.r_[x[:n], y[n:]]  # noqa: E731
    path = _csv(tmp_path / "mixed.csv", a.t, a.u_ref, a.w_ref, cat(a.u, b.u), cat(a.w, b.w))
    out = tmp_path / "out.json"
    rc = main(["identify", str(path), "--json", str(out), "--delay", "0"])
    printed = capsys.readouterr().out
    assert rc == 1
    assert printed.startswith("NOT IDENTIFIED")
    assert "problem: the held-out fit of" in printed and "try: check the encoder window" \
        in printed
    data = json.loads(out.read_text())
    assert data["ok"] is False and data["problems"] and data["hints"]
    # and calibrate will not build a twin from it
    chair = tmp_path / "chair.xml"
    assert main(["calibrate", str(out), "--out", str(chair)]) == 2
    err = capsys.readouterr().err
    assert "ok: the identification failed (" in err and "held-out fit" in err
    assert not chair.exists()


def test_good_log_passes_every_check_and_reports_window_and_delay(capsys, tmp_path,
                                                                  good_csv):
    out = tmp_path / "out.json"
    rc = main(["identify", str(good_csv), "--json", str(out)])
    printed = capsys.readouterr().out
    assert rc == 0, printed
    assert "NOT IDENTIFIED" not in printed and "problem:" not in printed
    assert "encoder window: 0 ms (log)" in printed
    assert "input delay:" in printed and "(estimated, 95 %" in printed
    assert "limit 600 s, --max-seconds" in printed
    data = json.loads(out.read_text())
    assert data["ok"] is True
    assert data["encoder_window"] == {"seconds": 0.0, "source": "log", "step": 0.0}
    assert data["delay"]["source"] == "estimated" and abs(data["delay"]["seconds"]) < 0.005
    assert data["max_seconds"] == 600.0
    res = identify([good_csv], delay=0.0, window=0.0)
    assert res.delay_source == "argument" and res.window_source == "argument"


def test_time_limit_is_a_failure(capsys, tmp_path, good_csv):
    out = tmp_path / "out.json"
    rc = main(["identify", str(good_csv), "--json", str(out), "--max-seconds", "1e-6"])
    printed = capsys.readouterr().out
    assert rc == 1 and "time limit" in printed and "--max-seconds" in printed
    assert json.loads(out.read_text())["solver"]["status"] == "time limit"


def test_values_around_1e300_are_bad_input_for_ls_too(capsys, tmp_path):
    seg, _ = simulated_log(THETA_125KG, duration=30.0, seed=0)
    u = seg.u.copy()
    u[17] = 1e300
    path = _csv(tmp_path / "huge.csv", seg.t, seg.u_ref, seg.w_ref, u, seg.w)
    for method in ("ls", "casadi", "oe"):
        rc = main(["identify", str(path), "--method", method])
        err = capsys.readouterr().err
        assert rc == 2 and err.count("\n") == 1 and "Traceback" not in err
        assert "line 19" in err and "u = 1e+300 m/s is outside ±100 m/s" in err
    t = seg.t.copy()
    t[5:] += 1e300
    _csv(path, t, seg.u_ref, seg.w_ref, seg.u, seg.w)
    assert main(["identify", str(path), "--method", "ls"]) == 2
    assert "line 7" in capsys.readouterr().err


@pytest.mark.parametrize("value", ["nan", "inf", "-1", "0"])
def test_bad_max_seconds_and_delay(capsys, good_csv, value):
    assert main(["identify", str(good_csv), "--max-seconds", value]) == 2
    assert "--max-seconds" in capsys.readouterr().err
    assert main(["identify", str(good_csv), "--delay", "nan" if value == "0" else value + "0"]
                ) == 2
    assert "--delay" in capsys.readouterr().err


@pytest.mark.parametrize("duration", ["inf", "1e12", "0.04", "nan", "-5"])
def test_excite_duration_outside_its_range_is_bad_input(capsys, tmp_path, duration):
    out = tmp_path / "x.csv"
    rc = main(["excite", "--out", str(out), "--duration", duration])
    err = capsys.readouterr().err
    assert rc == 2 and "--duration" in err and "[10, 86400]" in err
    assert not out.exists()


def _interrupt_child(tmp_path, argv, *, after: float) -> subprocess.CompletedProcess:
    env = dict(os.environ, MUJOCO_GL="egl", PYTHONUNBUFFERED="1")
    code = "from wheelchair_twin.pipeline.cli.main import main; import sys; " \
        "sys.exit(main(sys.argv[1:]))"
    proc = subprocess.Popen([sys.executable, "-c", code, *argv],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                            cwd=tmp_path, preexec_fn=lambda: signal.signal(signal.SIGINT,
                                                                           signal.SIG_DFL))
    time.sleep(after)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


@pytest.mark.parametrize("iteration", [1, 3])
def test_ctrl_c_inside_the_solver_exits_130_and_writes_nothing(capsys, tmp_path, good_csv,
                                                               monkeypatch, iteration):
    """A real SIGINT delivered at a solver iteration (where IPOPT used to swallow it and
    carry on to exit 0): exit 130, no JSON, no report."""
    from wheelchair_twin.pipeline.cli import identify as cli

    original = cli._Bar.__call__

    def call(self, stage, info):
        original(self, stage, info)
        if stage == "output error" and info.get("iteration") == iteration:
            os.kill(os.getpid(), signal.SIGINT)

    monkeypatch.setattr(cli._Bar, "__call__", call)
    out = tmp_path / "theta.json"
    rc = main(["identify", str(good_csv), "--json", str(out), "--report",
               str(tmp_path / "rep")])
    err = capsys.readouterr().err
    assert rc == 130 and "interrupted" in err and "Traceback" not in err
    assert not out.exists() and not (tmp_path / "rep").exists()


CASADI_SIGINT = """
import os, signal, sys, threading, time
import numpy as np
from wheelchair_twin.twin import interrupts
from wheelchair_twin.identification.grid import build_grid
from wheelchair_twin.identification.model import shoot
from wheelchair_twin.identification.simulate import simulated_log
from wheelchair_twin.twin.dynamics import THETA_125KG
interrupts.install()
seg, _ = simulated_log(THETA_125KG, duration=1500.0, seed=0)
grid = build_grid([seg], 0.0, 0.0)
t0 = time.monotonic()
shoot(THETA_125KG, grid, np.zeros((1, 2)), derivs=True)
whole = time.monotonic() - t0
threading.Timer(whole / 3, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
t0 = time.monotonic()
try:
    shoot(THETA_125KG, grid, np.zeros((1, 2)), derivs=True)
    print("finished", whole)
except BaseException as exc:
    print(type(exc).__name__, interrupts.pending(), (time.monotonic() - t0) / whole)
"""


def test_ctrl_c_inside_a_casadi_simulation_is_our_interrupt():
    """A SIGINT while casadi evaluates the simulation (150 000 RK4 steps with their
    sensitivities) stops it within a block, as twin.interrupts' exception — not an error of
    casadi's, not after the simulation."""
    done = subprocess.run([sys.executable, "-c", CASADI_SIGINT], capture_output=True,
                          text=True, timeout=300,
                          env=dict(os.environ, MUJOCO_GL="egl"))
    assert done.returncode == 0, done.stderr[-2000:]
    name, signum, fraction = done.stdout.split()
    assert name == "Interrupted" and int(signum) == signal.SIGINT
    assert float(fraction) < 0.8, fraction


def test_ctrl_c_in_a_child_process_exits_130(tmp_path):
    """The same from outside: SIGINT sent to a ``wheelchair-twin identify`` process in
    the middle of its run (eight 300 s logs: reading, least squares, the fit)."""
    logs = []
    for k in range(8):
        s, _ = simulated_log(THETA_125KG, duration=300.0, sigma=0.01, seed=30 + k)
        logs.append(tmp_path / f"run{k}.csv")
        write_log(logs[-1], s)
    out = tmp_path / "theta.json"
    argv = ["identify", *map(str, logs), "--json", str(out)]
    child = [sys.executable, "-c", "from wheelchair_twin.pipeline.cli.main import main; "
             "import sys; sys.exit(main(sys.argv[1:]))"]
    subprocess.run([*child, "--help"], capture_output=True, timeout=120)  # warm caches
    t0 = time.monotonic()
    done = subprocess.run([*child, *argv], capture_output=True, cwd=tmp_path, timeout=300)
    whole = time.monotonic() - t0
    assert done.returncode == 0 and out.exists()
    out.unlink()
    got = []
    for frac in (0.6, 0.45, 0.3):  # earlier if the run finished before the signal
        res = _interrupt_child(tmp_path, argv, after=frac * whole)
        assert b"Traceback" not in res.stderr, res.stderr[-2000:]
        got.append(res.returncode)
        if res.returncode == 130:
            assert b"interrupted" in res.stderr and not out.exists()
            break
        assert res.returncode == 0 and out.exists()  # finished first: a whole result
        out.unlink()
    assert got[-1] == 130, got
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".theta.json")]


def test_progress_on_a_terminal_and_quiet_elsewhere(tmp_path, good_csv, capsys):
    """tqdm draws the stage, the iteration and the cost on a terminal's stderr; with
    stderr not a terminal (a pipe, a CI log) nothing but the result is written."""
    import pty

    pid, fd = pty.fork()
    if pid == 0:  # pragma: no cover - the child
        os.environ["MUJOCO_GL"] = "egl"
        os.execv(sys.executable, [sys.executable, "-c", "import sys; from pipeline.cli.main import "
                                  "main; sys.exit(main(sys.argv[1:]))", "identify",
                                  str(good_csv)])
    out = b""
    while True:
        try:
            chunk = os.read(fd, 4096)
        except OSError:
            break
        if not chunk:
            break
        out += chunk
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0
    assert b"identify: output error" in out and b"iteration 1, cost" in out
    assert main(["identify", str(good_csv)]) == 0
    assert capsys.readouterr().err == ""
