"""``wheelchair-twin scenarios``: the shipped scenario presets, one line each."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("scenarios", help="list the shipped scenario presets")
    p.set_defaults(func=cmd_scenarios)


def cmd_scenarios(args: argparse.Namespace) -> int:
    from wheelchair_twin.twin.scenario import load, preset_names

    for name in preset_names():
        sc = load(name)
        door = (f"door {sc.door.width:.2f} m {sc.door.disposition}" if sc.door else "no door")
        extra = ", person" if sc.person else ""
        print(f"{name:14s} {door}{extra}")
    return 0
