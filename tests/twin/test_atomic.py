"""The atomic writer: regular files all-or-nothing, links kept, devices and FIFOs written
through and never replaced, every write error one ``InputError``, temp files gone after any
exception or signal."""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from wheelchair_twin.twin import atomic, interrupts
from wheelchair_twin.twin.errors import InputError


def _temps(folder: Path) -> list[str]:
    return [p.name for p in folder.iterdir() if p.name.endswith(".tmp")]


def test_regular_file_is_replaced_whole_and_no_temp_is_left(tmp_path):
    p = tmp_path / "out.json"
    p.write_text("old")
    atomic.atomic_write_text(p, "new")
    assert p.read_text() == "new" and _temps(tmp_path) == []


def test_a_failing_body_leaves_the_old_file_and_no_temp(tmp_path):
    p = tmp_path / "out.json"
    p.write_text("old")
    with pytest.raises(RuntimeError), atomic.atomic_write(p) as fh:
        fh.write("half")
        raise RuntimeError("boom")
    assert p.read_text() == "old" and _temps(tmp_path) == []


def test_a_symlink_is_followed_and_kept(tmp_path):
    real = tmp_path / "real.json"
    real.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(real)
    atomic.atomic_write_text(link, "new")
    assert link.is_symlink() and real.read_text() == "new"


def test_a_character_device_is_written_through_not_replaced():
    atomic.atomic_write_text("/dev/null", "nothing")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_a_full_device_is_one_input_error_naming_enospc():
    with pytest.raises(InputError, match="ENOSPC") as e:
        atomic.atomic_write_text("/dev/full", "x" * 100_000, field="--json")
    assert e.value.source == "/dev/full" and e.value.field == "--json"


def test_a_fifo_is_written_through_to_its_reader(tmp_path):
    fifo = tmp_path / "p"
    os.mkfifo(fifo)
    got = []
    ready = threading.Event()

    def read():
        with open(fifo, "rb") as fh:  # blocks until the writer opens
            ready.set()
            got.append(fh.read())

    t = threading.Thread(target=read)
    t.start()
    for _ in range(100):  # the reader must be there first (no reader: refused)
        try:
            atomic.atomic_write_text(fifo, "through the pipe")
            break
        except InputError:
            threading.Event().wait(0.02)
    t.join(5)
    assert got == [b"through the pipe"] and stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_a_fifo_without_reader_is_refused_at_once(tmp_path):
    fifo = tmp_path / "p"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="no reader"):
        atomic.atomic_write_text(fifo, "x")


@pytest.mark.parametrize(("make", "match"), [
    (lambda p: p.mkdir(), "folder"),
    (lambda p: (p.parent / "f").write_text("x"), "is a file"),
])
def test_folders_and_paths_under_files_are_refused(tmp_path, make, match):
    target = tmp_path / "out"
    make(target)
    path = target if target.exists() else tmp_path / "f" / "out.json"
    with pytest.raises(InputError, match=match):
        atomic.classify(path, "--json")
    assert _temps(tmp_path) == []


def test_dash_is_stdout(capsys):
    atomic.atomic_write_text("-", "to stdout\n")
    assert capsys.readouterr().out == "to stdout\n"


def test_dev_stdout_is_written_to_stdout_and_the_link_kept(tmp_path):
    # as root the old writer renamed a temp file over the /dev/stdout symlink
    code = ("from wheelchair_twin.twin.atomic import atomic_write_text;"
            "atomic_write_text('/dev/stdout', 'hello\\n')")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout == "hello\n" and os.path.islink("/dev/stdout")


def test_a_signal_swallowed_by_a_library_stops_the_rename(tmp_path, monkeypatch):
    monkeypatch.setitem(interrupts._state, "signum", signal.SIGINT)
    p = tmp_path / "out.json"
    with pytest.raises(interrupts.Interrupted):
        atomic.atomic_write_text(p, "x")
    assert not p.exists() and _temps(tmp_path) == []


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_a_signal_mid_write_removes_the_temp_file(tmp_path, sig):
    script = f"""
import os, sys, time
from wheelchair_twin.twin import atomic, interrupts
interrupts.install()
try:
    with atomic.atomic_write(sys.argv[1]) as fh:
        fh.write("partial")
        os.kill(os.getpid(), {int(sig)})
        time.sleep(10)
except KeyboardInterrupt as exc:
    sys.exit(interrupts.exit_code(exc.signum))
"""
    r = subprocess.run([sys.executable, "-c", script, str(tmp_path / "out.json")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 128 + sig, r.stderr
    assert list(tmp_path.iterdir()) == []


def _mount(path: Path, options: str) -> bool:
    path.mkdir()
    return subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)],
                          capture_output=True).returncode == 0


def test_a_full_file_system_keeps_the_old_file_and_removes_the_temp(tmp_path):
    fs = tmp_path / "small"
    if not _mount(fs, "size=64k"):
        pytest.skip("cannot mount a tmpfs here (needs root)")
    try:
        p = fs / "out.bin"
        p.write_bytes(b"old")
        with pytest.raises(InputError, match="ENOSPC"):
            atomic.atomic_write_bytes(p, b"x" * 1_000_000)
        assert p.read_bytes() == b"old" and _temps(fs) == []
    finally:
        subprocess.run(["umount", str(fs)], capture_output=True)


def test_a_read_only_file_system_is_refused_before_writing(tmp_path):
    fs = tmp_path / "ro"
    if not _mount(fs, "ro,size=64k"):
        pytest.skip("cannot mount a tmpfs here (needs root)")
    try:
        with pytest.raises(InputError, match="EROFS"):
            atomic.classify(fs / "out.json", "--json")
        with pytest.raises(InputError, match="EROFS"):
            atomic.atomic_write_text(fs / "out.json", "x")
    finally:
        subprocess.run(["umount", str(fs)], capture_output=True)
