"""The corpus of bad inputs (``tests/bad_inputs/``, one file per case), each run through the
real command line in a subprocess: the exit code, exactly one line on stderr that names the
field (and the file, where there is one), no traceback, no new file in the output folder.

A case file is TOML::

    # what it is (a comment)
    argv = ["run", "{tmp}/s.toml"]    # the command line; {tmp} is the case's own folder,
                                      # the working and output folder; {data}: tests/data
    field = "room.width"              # the stderr line must contain this
    source = "{tmp}/s.toml"           # ... and this (the file at fault), when given
    code = 2                          # the exit code (default 2)
    setup = ["dir out", "fifo p"]     # things to make first (see ``_setup``)
    requires = "mount"                # skipped where tmpfs cannot be mounted (not root)
    [files]                           # text files to write into {tmp} first
    "s.toml" = '''…'''

The subprocesses run two at a time (the machine has two cores). The default suite runs the
representative subset :data:`FAST`; ``-m slow`` the whole corpus.
"""

from __future__ import annotations

import gzip
import os
import socket
import subprocess
import sys
import tempfile
import tomllib
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import pytest
from paths import DATA, REPO

CORPUS = REPO / "tests" / "bad_inputs"
CASES = sorted(p.stem for p in CORPUS.glob("*.toml"))
#: the representative subset of the default (fast) suite: every input kind and writer once;
#: ``-m slow`` runs the whole corpus (about five minutes on two busy cores)
FAST = {
    "run-seed-negative", "run-occupant-nan", "run-json-folder", "run-json-under-file",
    "run-json-fifo-no-reader", "run-two-stdout", "run-gains-folder", "run-scenario-folder",
    "scenario-not-toml", "scenario-room-width-zero", "scenario-door-narrower-than-chair",
    "scenario-person-radius-3m", "scenario-encoder-ticks-one", "scenario-start-in-wall",
    "scenario-jambs-far-away", "gains-theta0-negative-theta4", "gains-v-max-1e6",
    "gains-sweep-door-narrow", "gains-criteria-accel-negative",
    "validate-seed-offset-negative", "validate-report-file", "view-seconds-negative",
    "perceive-truncated-gz", "perceive-millimetres", "bench-only-unknown",
    "scenarios-json-disk-full", "scenarios-json-read-only", "scenarios-json-full-fs",
    "scenarios-json-socket", "calibrate-theta-negative",
}
PARAMS = [pytest.param(n, marks=() if n in FAST else pytest.mark.slow) for n in CASES]


@dataclass
class Outcome:
    code: int
    stderr: str
    before: set[str]
    after: set[str]
    folder: Path
    skipped: str | None = None


def _listing(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def _mount(path: Path, options: str) -> bool:
    path.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)],
                       capture_output=True)
    return r.returncode == 0


def _carmen(n_beams: int, value: float) -> str:
    vals = " ".join(f"{value:.1f}" for _ in range(n_beams))
    return "".join(f"FLASER {n_beams} {vals} 0 0 0 0 0 0 {k * 0.2:.1f} host 0.0\n"
                   for k in range(3))


def _setup(folder: Path, recipe: str, mounts: list[Path]) -> str | None:
    """Make one thing of a case's ``setup``; a reason to skip, or None."""
    kind, name = recipe.split(" ", 1)
    p = folder / name
    if kind == "dir":
        p.mkdir()
    elif kind == "file":
        p.write_text("x\n")
    elif kind == "fifo":
        os.mkfifo(p)
    elif kind == "socket":
        s = socket.socket(socket.AF_UNIX)
        s.bind(str(p))
        s.close()
    elif kind == "latin1":
        p.write_bytes("name = 'caf\xe9'\n".encode("latin-1"))
    elif kind == "gz_truncated":
        data = gzip.compress(_carmen(180, 2.0).encode())
        p.write_bytes(data[: len(data) // 2])
    elif kind == "carmen_mm":
        p.write_text(_carmen(180, 1500.0))
    elif kind == "ro_mount":
        if not _mount(p, "ro,size=64k"):
            return "cannot mount a tmpfs here (needs root)"
        mounts.append(p)
    elif kind == "full_mount":
        if not _mount(p, "size=16k"):
            return "cannot mount a tmpfs here (needs root)"
        mounts.append(p)
        fd = os.open(p / "filler", os.O_WRONLY | os.O_CREAT)
        try:
            while os.write(fd, b"\0" * 4096):
                pass
        except OSError:
            pass
        finally:
            os.close(fd)
    else:  # pragma: no cover - a typo in a case file
        raise ValueError(f"unknown setup {recipe!r}")
    return None


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    env["PYTHONUNBUFFERED"] = "1"
    return env


def run_case(name: str, base: Path) -> Outcome:
    case = tomllib.loads((CORPUS / f"{name}.toml").read_text(encoding="utf-8"))
    folder = Path(tempfile.mkdtemp(prefix=f"{name}-", dir=base))
    mounts: list[Path] = []
    try:
        for fname, text in case.get("files", {}).items():
            (folder / fname).write_text(text.replace("{data}", str(DATA)), encoding="utf-8")
        for recipe in case.get("setup", []):
            why = _setup(folder, recipe, mounts)
            if why:
                return Outcome(0, "", set(), set(), folder, skipped=why)
        argv = [a.replace("{tmp}", str(folder)).replace("{data}", str(DATA))
                for a in case["argv"]]
        before = _listing(folder)
        r = subprocess.run([sys.executable, "-m", "wheelchair_twin.pipeline.cli", *argv],
                           cwd=folder, env=_env(), capture_output=True, text=True,
                           stdin=subprocess.DEVNULL, timeout=180)
        return Outcome(r.returncode, r.stderr, before, _listing(folder), folder)
    finally:
        for m in mounts:
            subprocess.run(["umount", str(m)], capture_output=True)


@pytest.fixture(scope="module")
def outcomes(request, tmp_path_factory) -> dict[str, Outcome]:
    """Every selected case run once, two at a time."""
    selected = [item.callspec.params["name"] for item in request.session.items
                if getattr(item, "originalname", "") == "test_bad_input"
                and hasattr(item, "callspec")]
    base = tmp_path_factory.mktemp("bad_inputs")
    with ThreadPoolExecutor(max_workers=2) as pool:
        return dict(zip(selected, pool.map(lambda n: run_case(n, base), selected),
                        strict=True))


def test_the_corpus_has_at_least_100_cases():
    assert len(CASES) >= 100


def test_the_fast_subset_names_real_cases():
    assert FAST <= set(CASES)


@pytest.mark.parametrize("name", PARAMS)
def test_bad_input(name, outcomes):
    case = tomllib.loads((CORPUS / f"{name}.toml").read_text(encoding="utf-8"))
    out = outcomes[name]
    if out.skipped:
        pytest.skip(out.skipped)
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert "Traceback" not in out.stderr, out.stderr
    assert out.code == case.get("code", 2), out.stderr
    assert len(lines) == 1, out.stderr
    line = lines[0]
    assert line.startswith("error: "), line
    sub = lambda s: s.replace("{tmp}", str(out.folder)).replace("{data}", str(DATA))  # noqa: E731
    assert sub(case["field"]) in line, line
    if "source" in case:
        assert sub(case["source"]) in line, line
    assert out.after == out.before, f"new files: {sorted(out.after - out.before)}"
