"""``wheelchair-twin excite --out LOG``: drive the chair with a rich excitation and log it
(the identification experiment, :mod:`wheelchair_twin.twin.excite`)."""

from __future__ import annotations

import argparse

from wheelchair_twin.pipeline.cli.options import (
    console,
    input_path,
    number,
    output_file,
    written_path,
)
from wheelchair_twin.pipeline.cli.scenario_args import load_scenario
from wheelchair_twin.twin.schema import OCCUPANT_MASS, SEED, Number


def _duration_spec() -> Number:
    from wheelchair_twin.twin.excite import MAX_DURATION, MIN_DURATION

    return Number(lo=MIN_DURATION, hi=MAX_DURATION, unit="s",
                  doc="length of the excitation (shorter logs cannot identify θ)")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("excite", help="drive the chair with a rich excitation and log it",
                       description="Drive the chair in a scenario (default open-room) with a "
                       "seeded rich excitation inside safe limits and write the log that "
                       "`wheelchair-twin identify` reads.")
    p.add_argument("--out", required=True, type=output_file("--out", (".csv", ".mcap")),
                   help="LOG.csv or LOG.mcap (- for CSV on stdout)")
    spec = _duration_spec()
    p.add_argument("--duration", type=number("--duration", spec), default=300.0,
                   help=f"seconds, {spec.lo:g} to {spec.hi:g} (default 300)")
    p.add_argument("--seed", type=number("--seed", SEED), default=0)
    p.add_argument("--scenario", default="open-room", help="preset name or TOML file")
    p.add_argument("--chair", type=input_path("--chair"),
                   help="chair MJCF (e.g. from `wheelchair-twin calibrate`)")
    p.add_argument("--occupant-mass", type=number("--occupant-mass", OCCUPANT_MASS),
                   help="kg (default chair only)")
    p.set_defaults(func=cmd_excite)


def cmd_excite(args: argparse.Namespace) -> int:
    from wheelchair_twin.twin.excite import run_excitation
    from wheelchair_twin.twin.progress import Progress

    sc = load_scenario(args, preflight=True)
    with Progress("excite") as bar, written_path(args.out, ".csv") as path:
        run_excitation(sc, path, duration=args.duration, seed=args.seed, progress=bar)
    print(f"wrote {args.out} ({args.duration:g} s at 10 Hz, seed {args.seed})",
          file=console(args))
    return 0
