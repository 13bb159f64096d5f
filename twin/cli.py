"""The ``wheelchair-twin`` command: a thin layer over the Python API.

Each package contributes its subcommands through a ``register(subparsers)`` function in
its own ``cli`` module, so this file only wires them together and owns the error policy:

* exit 0: the job ran and its check passed;
* exit 1: the job ran and its check failed (the chair did not cross, gains failed, ...);
* exit 2: bad input (:class:`twin.errors.InputError`), printed as one line, no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from twin.errors import InputError

# Modules that provide ``register(subparsers)``. A module that is not there yet is skipped
# so that the CLI keeps working while the project grows.
COMMAND_MODULES = (
    "twin.commands",
    "identification.cli",
    "pipeline.cli",
    "pipeline.cli_view",
    "pipeline.cli_validate",
    "pipeline.cli_perceive",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wheelchair-twin",
        description="MuJoCo digital twin of a door-crossing robotic wheelchair.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMAND_MODULES:
        module = import_if_present(name)
        if module is not None:
            module.register(sub)
    return parser


def import_if_present(name: str):
    """The module ``name``, or ``None`` if it does not exist (an error inside it raises)."""
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name == name:
            return None
        raise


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
