"""``wheelchair-twin excite --out LOG``: drive the chair with a rich excitation and log it
(the identification experiment, :mod:`wheelchair_twin.twin.excite`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from wheelchair_twin.pipeline.cli.scenario_args import load_scenario
from wheelchair_twin.twin.errors import InputError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("excite", help="drive the chair with a rich excitation and log it",
                       description="Drive the chair in a scenario (default open-room) with a "
                       "seeded rich excitation inside safe limits and write the log that "
                       "`wheelchair-twin identify` reads.")
    p.add_argument("--out", required=True, help="LOG.csv or LOG.mcap")
    p.add_argument("--duration", type=float, default=300.0, help="seconds (default 300)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--scenario", default="open-room", help="preset name or TOML file")
    p.add_argument("--chair", help="chair MJCF (e.g. from `wheelchair-twin calibrate`)")
    p.add_argument("--occupant-mass", type=float, help="kg (default chair only)")
    p.set_defaults(func=cmd_excite)


def cmd_excite(args: argparse.Namespace) -> int:
    from wheelchair_twin.twin.excite import run_excitation
    from wheelchair_twin.twin.progress import Progress

    if Path(args.out).suffix.lower() not in (".csv", ".mcap"):
        raise InputError(args.out, "--out", "use a .csv or .mcap file name")
    if not args.duration > 0:
        raise InputError("<argument>", "--duration", "must be positive")
    sc = load_scenario(args)
    with Progress("excite") as bar:
        out = run_excitation(sc, args.out, duration=args.duration, seed=args.seed,
                             progress=bar)
    print(f"wrote {out} ({args.duration:g} s at 10 Hz, seed {args.seed})")
    return 0
