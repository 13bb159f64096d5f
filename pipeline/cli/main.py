"""The ``wheelchair-twin`` command: a thin layer over the Python API.

Every subcommand is a module of this package with ``register(subparsers)``; they are
imported here by name, so a missing one is an ``ImportError`` at start, never a command
that silently is not there. This module owns the error policy:

* exit 0: the job ran and its check passed;
* exit 1: the job ran and its check failed (the chair did not cross, gains failed, ...);
* exit 2: bad input (:class:`wheelchair_twin.twin.errors.InputError`), printed as one
  line, no traceback;
* exit 130: interrupted (Ctrl-C).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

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
from wheelchair_twin.twin.errors import InputError

#: the subcommands, in the order ``--help`` lists them
COMMANDS = (scenarios, run, view, validate, excite, identify, calibrate, perceive, bench)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wheelchair-twin",
        description="MuJoCo digital twin of a door-crossing robotic wheelchair.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for module in COMMANDS:
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")  # no GLFW warning on headless machines
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `wheelchair-twin scenarios | head`
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
