"""``wheelchair-twin calibrate THETA.json --out CHAIR.xml``: a chair MJCF whose physics
implies θ (:mod:`wheelchair_twin.twin.calibrate`), and what of θ cannot be met."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from wheelchair_twin.pipeline.cli.options import console, input_path, number, output_file
from wheelchair_twin.twin.schema import OCCUPANT_MASS, load_theta_json


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("calibrate", help="write a chair MJCF whose physics implies a θ",
                       description="Fit the chair's physical constants (servo gains, wheel "
                       "inertia and friction, occupant) so that they imply the θ in THETA.json "
                       "(key 'theta', as written by `identify --json`), and write the chair.")
    p.add_argument("theta_json", metavar="THETA.json", type=input_path("THETA.json"))
    p.add_argument("--out", required=True, metavar="CHAIR.xml",
                   type=output_file("--out", (".xml",)), help="the chair MJCF (- for stdout)")
    p.add_argument("--occupant-mass", type=number("--occupant-mass", OCCUPANT_MASS),
                   help="fix the occupant's mass (kg)")
    p.add_argument("--strict", action="store_true",
                   help="exit 1 when some θ cannot be met (the closest chair is still written)")
    p.set_defaults(func=cmd_calibrate)


def cmd_calibrate(args: argparse.Namespace) -> int:
    from wheelchair_twin.twin.calibrate import calibrate
    from wheelchair_twin.twin.chair import chair_mjcf

    theta = np.array(load_theta_json(args.theta_json))
    res = calibrate(theta, occupant_mass=args.occupant_mass)
    args.out.write_text(chair_mjcf(res.parameters))
    out = console(args)
    print("        requested   achieved", file=out)
    for i, (a, b) in enumerate(zip(res.theta_requested, res.theta_achieved, strict=True)):
        print(f"θ{i + 1}   {a:10.4f} {b:10.4f}", file=out)
    p = res.parameters
    print(f"kPT {p.kpt:.1f} V/(m/s), kPR {p.kpr:.1f} V/(rad/s), kDT {p.kdt:.2f} V/(m/s²), "
          f"Ra {p.motor_ra:.2f} Ω, Ie {p.wheel_inertia:.3f} kg·m², Be {p.wheel_damping:.3f}, "
          f"occupant {p.occupant_mass:.1f} kg at x = {p.occupant_x:+.3f} m", file=out)
    for line in res.unmet:
        print(f"cannot be met: {line}", file=sys.stderr)
    print(f"wrote {args.out}", file=out)
    return 1 if (res.unmet and args.strict) else 0
