"""The scenario a command runs: a preset or file, with ``--chair`` and ``--occupant-mass``
applied (shared by ``run``, ``excite`` and ``view``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from wheelchair_twin.twin.errors import InputError


def load_scenario(args: argparse.Namespace):
    """``args.scenario`` loaded, with the chair and occupant options applied."""
    from wheelchair_twin.twin.scenario import load

    sc = load(args.scenario)
    if getattr(args, "chair", None):
        chair = Path(args.chair)
        if not chair.exists():
            raise InputError(chair, "--chair", "no such file")
        sc = sc.with_(chair_xml=chair.resolve())
    if getattr(args, "occupant_mass", None) is not None:
        sc = sc.with_(occupant_mass=args.occupant_mass)
    return sc
