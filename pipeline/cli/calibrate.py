"""``wheelchair-twin calibrate THETA.json --out CHAIR.xml``: a chair MJCF whose physics
implies θ (:mod:`wheelchair_twin.twin.calibrate`), and what of θ cannot be met."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from wheelchair_twin.twin.atomic import atomic_write_text
from wheelchair_twin.twin.errors import InputError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("calibrate", help="write a chair MJCF whose physics implies a θ",
                       description="Fit the chair's physical constants (servo gains, wheel "
                       "inertia and friction, occupant) so that they imply the θ in THETA.json "
                       "(key 'theta', as written by `identify --json`), and write the chair.")
    p.add_argument("theta_json", metavar="THETA.json")
    p.add_argument("--out", required=True, metavar="CHAIR.xml")
    p.add_argument("--occupant-mass", type=float, help="fix the occupant's mass (kg)")
    p.add_argument("--strict", action="store_true",
                   help="exit 1 when some θ cannot be met (the closest chair is still written)")
    p.set_defaults(func=cmd_calibrate)


def load_theta_json(path: Path) -> np.ndarray:
    """θ1…θ6 from a JSON file with key ``theta`` (as `identify --json` writes it)."""
    if not path.exists():
        raise InputError(path, "", "no such file")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(path, "", f"not valid JSON ({exc})") from None
    theta = doc.get("theta") if isinstance(doc, dict) else None
    if not isinstance(theta, list) or len(theta) != 6 or not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in theta
    ):
        raise InputError(path, "theta", "expected a list of 6 numbers θ1…θ6")
    theta = np.array(theta, float)
    if not np.all(np.isfinite(theta)):
        raise InputError(path, "theta", "values must be finite")
    for i in (0, 1, 3, 5):
        if theta[i] <= 0:
            raise InputError(path, f"theta[{i}]", f"θ{i + 1} must be positive")
    return theta


def cmd_calibrate(args: argparse.Namespace) -> int:
    from wheelchair_twin.twin.calibrate import calibrate
    from wheelchair_twin.twin.chair import chair_mjcf

    theta = load_theta_json(Path(args.theta_json))
    res = calibrate(theta, occupant_mass=args.occupant_mass)
    atomic_write_text(args.out, chair_mjcf(res.parameters))
    print("        requested   achieved")
    for i, (a, b) in enumerate(zip(res.theta_requested, res.theta_achieved, strict=True)):
        print(f"θ{i + 1}   {a:10.4f} {b:10.4f}")
    p = res.parameters
    print(f"kPT {p.kpt:.1f} V/(m/s), kPR {p.kpr:.1f} V/(rad/s), kDT {p.kdt:.2f} V/(m/s²), "
          f"Ra {p.motor_ra:.2f} Ω, Ie {p.wheel_inertia:.3f} kg·m², Be {p.wheel_damping:.3f}, "
          f"occupant {p.occupant_mass:.1f} kg at x = {p.occupant_x:+.3f} m")
    for line in res.unmet:
        print(f"cannot be met: {line}", file=sys.stderr)
    print(f"wrote {args.out}")
    return 1 if (res.unmet and args.strict) else 0
