"""Signals: Ctrl-C (SIGINT), SIGTERM and SIGHUP at any moment of any command exit 128 + the
signal, leave no temporary file and no output (``validate``: the runs finished so far, as
promised), print no traceback; child processes (meshcat server, pool workers) die with
their parent, also when the parent is killed with SIGKILL.

The slow test sends signals at ≥ 50 seeded random instants spread over the commands.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import psutil
import pytest
from test_bad_inputs import _carmen

TAG = "WHEELCHAIR_TWIN_SIGNAL_TEST"
QUICK = """
runs = 6
[gains.quick]
localization = "odometry"
[scenarios]
start_distance = [2.0, 3.0]
person_probability = 0.0
[criteria]
success_rate = 0.5
peak_jerk_mps3 = 50.0
"""


def _start(argv: list[str], folder: Path, tag: str) -> subprocess.Popen:
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    env[TAG] = tag
    # SIGINT back to its default in the child: a CI job started in the background inherits
    # it ignored, and then Python installs no KeyboardInterrupt handler
    return subprocess.Popen([sys.executable, "-m", "wheelchair_twin.pipeline.cli", *argv],
                            cwd=folder, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _tagged(tag: str) -> list[psutil.Process]:
    out = []
    for p in psutil.process_iter():
        try:
            if p.environ().get(TAG) == tag:
                out.append(p)
        except (psutil.NoSuchProcess, psutil.AccessDenied, psutil.ZombieProcess):
            continue
    return out


def _no_survivors(tag: str, within: float = 6.0) -> list[psutil.Process]:
    end = time.monotonic() + within
    alive = _tagged(tag)
    while alive and time.monotonic() < end:
        time.sleep(0.1)
        alive = [p for p in _tagged(tag) if p.status() != psutil.STATUS_ZOMBIE]
    return alive


def _files(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def _warm() -> None:
    """Compile the kernels and build matplotlib's font cache once (a fresh install's first
    plot spends seconds on it), so that the commands' timings and the instants below fall
    in the commands' own work."""
    subprocess.run([sys.executable, "-c",
                    "from wheelchair_twin.pipeline.warmup import warm_up; warm_up()\n"
                    "import matplotlib; matplotlib.use('Agg')\n"
                    "import matplotlib.pyplot as plt; plt.figure().savefig(__import__('io')"
                    ".BytesIO(), format='png')"],
                   check=True, capture_output=True)


def test_sigterm_during_a_run_exits_143_and_leaves_nothing(tmp_path):
    """SIGTERM at 40 % of the run's own duration on this machine (timed by runs to their
    end first: a fixed instant became the run's end as the scene assembly got faster)."""
    _warm()
    argv = ["run", "door-left", "--json", "m.json", "--plot", "p.png", "--log", "l.mcap"]
    duration = _duration(argv, tmp_path / "timing")
    folder = tmp_path / "run"
    folder.mkdir()
    tag = uuid.uuid4().hex
    proc = _start(argv, folder, tag)
    time.sleep(0.4 * duration)  # the timing run may be the slower (cold caches)
    assert proc.poll() is None, "the run ended before the signal"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert "Traceback" not in err and err.strip().splitlines()[-1] == "interrupted (SIGTERM)"
    assert _files(folder) == set()
    assert _no_survivors(tag) == []


def test_the_meshcat_server_dies_with_a_killed_parent(tmp_path):
    tag = uuid.uuid4().hex
    proc = _start(["view", "door-left"], tmp_path, tag)
    line = proc.stdout.readline()
    assert line.startswith("meshcat: http"), line + proc.stderr.read()
    children = psutil.Process(proc.pid).children(recursive=True)
    assert children, "the server runs in a child process"
    proc.kill()  # SIGKILL: no handler, no close(), no atexit
    proc.wait(timeout=10)
    gone, alive = psutil.wait_procs(children, timeout=6)
    assert alive == []


def test_ctrl_c_while_serving_exits_130_and_stops_the_server(tmp_path):
    tag = uuid.uuid4().hex
    proc = _start(["view", "door-left"], tmp_path, tag)
    assert proc.stdout.readline().startswith("meshcat: http")
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130 and "Traceback" not in err, err
    assert _no_survivors(tag) == []


@pytest.mark.slow
def test_pool_workers_die_with_a_killed_parent(tmp_path):
    _warm()
    (tmp_path / "g.toml").write_text(QUICK.replace("runs = 6", "runs = 400"))
    tag = uuid.uuid4().hex
    proc = _start(["validate", "g.toml", "--workers", "2", "-q"], tmp_path, tag)
    end = time.monotonic() + 60
    while time.monotonic() < end and len(psutil.Process(proc.pid).children(recursive=True)) < 3:
        time.sleep(0.2)  # the fork server and two workers
    assert len(psutil.Process(proc.pid).children(recursive=True)) >= 3
    time.sleep(1.0)
    proc.kill()
    proc.wait(timeout=10)
    assert _no_survivors(tag, within=10) == []


# --------------------------------------------------------------------------- random instants

def _perceive_log(folder: Path) -> None:
    (folder / "scan.log").write_text(_carmen(180, 2.0) * 1000)


#: command, argv, what it may leave after a signal. The instants are drawn in [START, the
#: command's own duration on this machine, measured by one run without a signal first]:
#: commands get faster (the MjSpec scene assembly halved `run`), and machines differ.
#: The first instant: before it the interpreter itself is starting, and our handlers are
#: not installed yet (SIGTERM then kills silently, as for any program; SIGINT prints
#: Python's own KeyboardInterrupt) — from the first line of ``pipeline.cli.main`` on, every
#: instant is ours
START = 0.4
COMMANDS = [
    ("run", ["run", "door-left", "--json", "m.json", "--plot", "p.png", "--log", "l.csv"],
     None),
    ("run-record", ["run", "door-right", "--localization", "odometry", "--record", "r.html",
                    "--json", "-"], None),
    ("validate", ["validate", "g.toml", "--runs", "40", "--workers", "2", "--json", "v.json",
                  "--report", "rep"], "validate"),
    ("view", ["view", "door-left", "--seconds", "8"], None),
    ("view-record", ["view", "door-middle", "--record", "s.html"], None),
    ("excite", ["excite", "--out", "e.mcap", "--duration", "600"], None),
    ("perceive", ["perceive", "scan.log", "--json", "p.json", "--plot", "pics"], None),
    ("scenarios", ["scenarios", "--json", "s.json"], None),
]


def _setup(folder: Path) -> None:
    folder.mkdir()
    (folder / "g.toml").write_text(QUICK)
    _perceive_log(folder)


def _duration(argv: list[str], folder: Path) -> float:
    """Wall time of a run of the command to its end (s): the shorter of two (the first
    of a fresh install can be the slower by far: caches)."""
    _setup(folder)
    times = []
    for _ in range(2):
        t0 = time.monotonic()
        proc = _start(argv, folder, uuid.uuid4().hex)
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, err
        times.append(time.monotonic() - t0)
    return min(times)


def _check_validate_outputs(folder: Path) -> None:
    """After a signal, validate may leave the report of the runs finished so far: whatever
    is there is complete and says it was interrupted."""
    for f in (folder / "v.json", folder / "rep" / "summary.json"):
        if f.exists():
            doc = json.loads(f.read_text())
            assert doc["interrupted"] and doc["finished"] < doc["total"]


@pytest.mark.slow
def test_signals_at_random_instants_of_every_command(tmp_path):
    _warm()
    spans = {name: _duration(argv, tmp_path / f"timing-{name}") for name, argv, _ in COMMANDS}
    rng = random.Random(20261214)
    sigs = (signal.SIGINT, signal.SIGTERM, signal.SIGINT, signal.SIGHUP)
    plan = [(cmd, rng.uniform(START, max(START, 0.95 * spans[cmd[0]])), rng.choice(sigs))
            for _ in range(10) for cmd in COMMANDS]
    hits = 0
    for i, ((name, argv, promise), at, sig) in enumerate(plan):
        folder = tmp_path / f"{i:02d}-{name}"
        _setup(folder)
        before = _files(folder)
        tag = uuid.uuid4().hex
        proc = _start(argv, folder, tag)
        time.sleep(at)
        finished = proc.poll() is not None
        if not finished:
            proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)
        what = f"{name} at {at:.2f} s with {signal.Signals(sig).name}"
        assert "Traceback" not in err, f"{what}: {err}"
        assert _no_survivors(tag) == [], what
        left = _files(folder) - before
        assert not [f for f in left if f.endswith(".tmp")], f"{what}: {left}"
        if finished or proc.returncode in (0, 1):  # it was done before the signal came
            continue
        hits += 1
        assert proc.returncode == 128 + sig, f"{what}: {proc.returncode} {err}"
        if promise == "validate":
            _check_validate_outputs(folder)
        else:
            assert left == set(), f"{what}: {left}"
    assert hits >= 50, (f"only {hits} of {len(plan)} signals landed while a command ran "
                        f"(durations {spans})")
