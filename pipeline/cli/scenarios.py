"""``wheelchair-twin scenarios``: the shipped scenario presets, one line each, or as JSON."""

from __future__ import annotations

import argparse
import json

from wheelchair_twin.pipeline.cli.options import console, output_file


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("scenarios", help="list the shipped scenario presets",
                       description="List the shipped scenario presets: name, doorway, person.")
    p.add_argument("--json", metavar="OUT", nargs="?", const="-", type=output_file("--json"),
                   help="the presets as JSON: name, file, room, door, start, person, seed, "
                   "time limit (to OUT, or stdout without it)")
    p.set_defaults(func=cmd_scenarios)


def describe(sc) -> dict:
    """A preset as plain JSON-able data."""
    import math

    door = None if sc.door is None else {
        "width_m": round(sc.door.width, 6), "disposition": sc.door.disposition,
        "jambs": [[float(v) for v in j] for j in sc.door.jambs]}
    room = None if sc.room is None else {
        "width_m": sc.room.width, "depth_m": sc.room.depth, "beyond_m": sc.room.beyond}
    return {
        "name": sc.name, "file": sc.source, "seed": sc.seed, "time_limit_s": sc.time_limit,
        "room": room, "door": door,
        "start": {"x": float(sc.start[0]), "y": float(sc.start[1]),
                  "psi_deg": math.degrees(float(sc.start[2]))},
        "person": sc.person is not None, "occupant_mass_kg": sc.occupant_mass,
    }


def cmd_scenarios(args: argparse.Namespace) -> int:
    from wheelchair_twin.twin.scenario import load, preset_names

    presets = [load(name) for name in preset_names()]
    if args.json is not None:
        args.json.write_text(json.dumps([describe(sc) for sc in presets], indent=2) + "\n")
        if args.json.to_stdout:
            return 0
    say = console(args)
    for name, sc in zip(preset_names(), presets, strict=True):
        door = (f"door {sc.door.width:.2f} m {sc.door.disposition}" if sc.door else "no door")
        extra = ", person" if sc.person else ""
        print(f"{name:14s} {door}{extra}", file=say)
    return 0
