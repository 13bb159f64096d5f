"""The scenario a command runs: a preset or file, with ``--chair`` and ``--occupant-mass``
applied (shared by ``run``, ``excite`` and ``view``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from wheelchair_twin.twin.errors import input_file


def load_scenario(args: argparse.Namespace, *, preflight: bool = False):
    """``args.scenario`` loaded, with the chair and occupant options applied.

    With ``preflight``, the compiled scene is checked too (:func:`twin.preflight.check_scene`:
    the start pose free, a user room's doorway a real gap), so that a scenario that cannot
    run fails now, with exit code 2, not after the warm-up or mid-run."""
    from wheelchair_twin.twin.scenario import load

    sc = load(args.scenario)
    if getattr(args, "chair", None):
        chair = input_file(Path(args.chair), "--chair")
        sc = sc.with_(chair_xml=chair.resolve())
    if getattr(args, "occupant_mass", None) is not None:
        from wheelchair_twin.twin.schema import OCCUPANT_MASS

        sc = sc.with_(occupant_mass=OCCUPANT_MASS.check(args.occupant_mass, "<argument>",
                                                        "--occupant-mass"))
    if preflight:
        from wheelchair_twin.twin.preflight import check_scene

        check_scene(sc)
    return sc
