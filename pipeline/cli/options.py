"""Option types shared by the subcommands: outputs, input files, numbers with ranges.

Each is an ``argparse`` ``type=``, so a bad value is rejected while the command line is
parsed — before anything is imported, compiled or simulated — as one line naming the
option and what is allowed (``pipeline.cli.main`` prints it, exit code 2):

* :func:`output_file` — ``--json OUT``: ``-`` is stdout; the path is classified now
  (:func:`twin.atomic.classify`): a folder, a path under a file, an unwritable or
  read-only place, a block device, a FIFO without reader are refused; the value is an
  :class:`Output`, which writers take as a path (``os.fspath``);
* :func:`output_folder` — ``--report DIR``: a folder that exists or can be made;
* :func:`input_path` — ``--gains FILE``: an existing, readable file, not a folder;
* :func:`number` — any numeric option, from a :mod:`twin.schema` field with its range.

:func:`stdout_taken` tells a command whether one of its outputs goes to stdout, and
:func:`console` is then stderr, so that the human summary never mixes into the data.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from wheelchair_twin.twin.atomic import STDOUT, check_folder, classify, hold_fifo
from wheelchair_twin.twin.errors import InputError, input_file
from wheelchair_twin.twin.schema import Number


@dataclass(frozen=True)
class Output:
    """An output named on the command line: ``flag``, the text given, and its kind
    (``stdout``, ``stderr``, ``file``, ``device``, ``fifo``; :class:`twin.atomic.Target`)."""

    flag: str
    text: str
    kind: str

    def __fspath__(self) -> str:
        return self.text

    def __str__(self) -> str:
        return "stdout" if self.kind == "stdout" else self.text

    @property
    def to_stdout(self) -> bool:
        return self.kind == "stdout"

    @property
    def suffix(self) -> str:
        return Path(self.text).suffix.lower() if not self.to_stdout else ""

    def write_text(self, text: str) -> None:
        """All of ``text``, atomically where it is a file."""
        from wheelchair_twin.twin.atomic import atomic_write_text

        atomic_write_text(self.text, text, field=self.flag)

    def write_bytes(self, data: bytes) -> None:
        from wheelchair_twin.twin.atomic import atomic_write_bytes

        atomic_write_bytes(self.text, data, field=self.flag)


def _fail(flag: str, text: str, message: str) -> InputError:
    """The error of an option's value: raised from the ``type=``, it passes through
    ``argparse`` untouched, and :func:`pipeline.cli.main.main` prints it as one line."""
    return InputError(text or "<argument>", flag, message)


def output_file(flag: str, suffixes: Sequence[str] = (), *, stdout: bool = True
                ) -> Callable[[str], Output]:
    """The ``type=`` of an output file option (module doc). ``suffixes``: the names a
    regular file may have (the format is chosen by it); empty: any."""

    def parse(text: str) -> Output:
        if text == STDOUT and not stdout:
            raise _fail(flag, "", "'-' (stdout) is not possible here; name a file")
        if not text:
            raise _fail(flag, "", "an empty path")
        target = classify(text, flag)
        if target.kind == "fifo":
            hold_fifo(text, flag)  # no reader: refused now, not after the work
        if target.kind == "file" and suffixes and Path(text).suffix.lower() not in suffixes:
            raise _fail(flag, text, f"use a {' or '.join(suffixes)} file name (or '-' for stdout)"
                        if stdout else f"use a {' or '.join(suffixes)} file name")
        return Output(flag, text, target.kind)

    parse.__name__ = "output"
    return parse


def output_folder(flag: str) -> Callable[[str], Path]:
    """The ``type=`` of an output folder option: it exists and is writable, or can be
    made (nothing is created now)."""

    def parse(text: str) -> Path:
        if not text:
            raise _fail(flag, "", "an empty path")
        return check_folder(text, flag)

    parse.__name__ = "folder"
    return parse


def input_path(flag: str, *, folders: bool = False) -> Callable[[str], Path]:
    """The ``type=`` of an input file option: it exists, can be read, is not a folder
    (``folders``: a readable folder is fine too, e.g. a rosbag2 recording)."""

    def parse(text: str) -> Path:
        if not text:
            raise _fail(flag, "", "an empty path")
        p = Path(text)
        if folders and p.is_dir():
            if not os.access(p, os.R_OK | os.X_OK):
                raise _fail(flag, text, "a folder that cannot be read")
            return p
        return input_file(text, flag)

    parse.__name__ = "file"
    return parse


def number(flag: str, spec: Number) -> Callable[[str], float | int]:
    """The ``type=`` of a numeric option, checked against the field ``spec``."""
    return spec.arg(flag)


@contextmanager
def written_path(out: Output, suffix: str) -> Iterator[Path]:
    """A path for a writer that needs one (:class:`twin.logs.LogWriter`, which picks its
    format by the suffix): ``out`` itself, or — for ``-`` — a scratch file named
    ``*suffix`` whose bytes go to stdout once the block ends normally (all or nothing)."""
    if not out.to_stdout:
        yield Path(out.text)
        return
    import shutil
    import tempfile

    from wheelchair_twin.twin.atomic import atomic_write, unstaged

    with tempfile.TemporaryDirectory(prefix="wheelchair-twin-") as tmp:
        path = Path(tmp) / f"out{suffix}"
        with unstaged():
            yield path
        with open(path, "rb") as src, atomic_write(STDOUT, "wb", field=out.flag) as dst:
            shutil.copyfileobj(src, dst)


def outputs(args: argparse.Namespace) -> list[Output]:
    """Every :class:`Output` among the parsed options."""
    out = []
    for v in vars(args).values():
        if isinstance(v, Output):
            out.append(v)
    return out


def check_one_stdout(args: argparse.Namespace) -> None:
    """At most one output may be stdout (two would interleave)."""
    to = [o.flag for o in outputs(args) if o.to_stdout]
    if len(to) > 1:
        raise InputError("<argument>", " and ".join(to),
                         "only one output can go to stdout ('-')")


def stdout_taken(args: argparse.Namespace) -> bool:
    """Whether one of the outputs is stdout (the summary then goes to stderr)."""
    return any(o.to_stdout for o in outputs(args))


def console(args: argparse.Namespace):
    """Where the human summary goes: stdout, or stderr when an output is stdout."""
    import sys

    return sys.stderr if stdout_taken(args) else sys.stdout


def fspath_or_none(value) -> str | None:
    """``os.fspath`` of an option's value, None for None."""
    return None if value is None else os.fspath(value)
