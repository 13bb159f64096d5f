"""The ``wheelchair-twin`` command: a thin layer over the Python API.

Every subcommand is a module of this package with ``register(subparsers)``; they are
imported by name in :func:`build_parser`, so a missing one is an ``ImportError`` at start,
never a command that silently is not there. This module owns the error policy:

* exit 0: the job ran and its check passed;
* exit 1: the job ran and its check failed (the chair did not cross, gains failed, ...);
* exit 2: bad input — an argument, a file or a field out of its range, an output that
  cannot be written — printed as one line ``error: FILE: FIELD: message``, no traceback
  (:class:`wheelchair_twin.twin.errors.InputError`, and ``argparse``'s own errors);
* exit 130 / 143 / 129: interrupted by SIGINT (Ctrl-C) / SIGTERM / SIGHUP, at any moment:
  temporary files removed, no output left (``validate`` keeps what it promises).

A command's files are written inside :func:`wheelchair_twin.twin.atomic.staged`: all of
them are moved into place when it returns, none when it raises or is interrupted.

Signal handlers are installed before anything heavy is imported
(:mod:`wheelchair_twin.twin.interrupts`), so that Ctrl-C in ``import mujoco`` is handled
like Ctrl-C anywhere else.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from wheelchair_twin.twin import interrupts

interrupts.install()  # first: an import below may be what the user interrupts

import argparse  # noqa: E402
import os  # noqa: E402


class UsageError(Exception):
    """A command line that ``argparse`` rejected (exit 2, one line)."""

    def __init__(self, prog: str, message: str) -> None:
        super().__init__(message)
        self.prog = prog
        self.message = message


class Parser(argparse.ArgumentParser):
    """``argparse`` that raises :class:`UsageError` instead of printing the usage and
    exiting, so that :func:`main` prints one line (and tests can call :func:`main`)."""

    def error(self, message: str):
        raise UsageError(self.prog, message)


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("wheelchair-twin")
    except PackageNotFoundError:  # pragma: no cover - run from a bare checkout
        return "unknown"


def commands() -> tuple:
    """The subcommand modules, in the order ``--help`` lists them."""
    from wheelchair_twin.pipeline.cli import (
        bench,
        calibrate,
        excite,
        identify,
        perceive,
        run,
        scenarios,
        validate,
        view,
    )

    return (scenarios, run, view, validate, excite, identify, calibrate, perceive, bench)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="wheelchair-twin",
                    description="MuJoCo digital twin of a door-crossing robotic wheelchair.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="no progress bars or notes on stderr (errors still print)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for module in commands():
        module.register(sub)
    for p in sub.choices.values():  # -q on every command, also those that do not add it
        if "--quiet" not in p._option_string_actions:
            p.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS,
                           help="no progress bars or notes on stderr (errors still print)")
    return parser


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _run(argv: Sequence[str] | None) -> int:
    from wheelchair_twin.pipeline.cli.options import check_one_stdout
    from wheelchair_twin.twin.atomic import staged
    from wheelchair_twin.twin.errors import InputError
    from wheelchair_twin.twin.progress import set_quiet

    parser = build_parser()
    try:
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:  # --help, --version
            return int(exc.code or 0)
        set_quiet(getattr(args, "quiet", False))
        args.argv = list(sys.argv[1:] if argv is None else argv)  # e.g. for a log's metadata
        check_one_stdout(args)
        with staged(commit=False) as stage:  # every output of the command, or none
            code = int(args.func(args) or 0)
            with interrupts.deferred():
                if interrupts.pending() is None:
                    interrupts.seal()  # decided: a signal from now on changes nothing
                    stage.commit()
        return code
    except UsageError as exc:
        msg = exc.message
        if msg.startswith("argument "):  # "argument --seed: must be …"
            msg = msg[len("argument "):]
        print(f"error: <argument>: {_one_line(msg)} (see {exc.prog} --help)", file=sys.stderr)
        return 2
    except InputError as exc:
        print(f"error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. `wheelchair-twin scenarios | head`
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        raise
    except Exception:
        if interrupts.pending() is not None:  # a library turned the signal into an error
            raise interrupts.Interrupted(interrupts.pending()) from None
        raise


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line ``argv`` (None: ``sys.argv``, the program itself — which then
    ignores signals once its exit code is decided); the exit code (module doc)."""
    interrupts.install()
    code = 1
    try:
        code = _run(argv)
    except KeyboardInterrupt as exc:
        signum = getattr(exc, "signum", None) or interrupts.pending() or 2
        code = interrupts.exit_code(signum)
    finally:
        interrupts.defer()  # the last words: a signal now is noted, never raised
        from wheelchair_twin.twin.atomic import remove_temps

        remove_temps()
    signum = interrupts.pending()
    if signum is not None and code < 128:  # interrupted, though the work carried on
        code = interrupts.exit_code(signum)
    if code >= 128:
        import signal

        try:
            name = signal.Signals(code - 128).name
        except ValueError:
            name = "a signal"
        print(f"interrupted ({name})", file=sys.stderr, flush=True)
    if argv is None:  # the program itself: nothing may interrupt its shutdown now
        interrupts.ignore_from_now_on()
    interrupts.reset()
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
