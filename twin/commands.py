"""Twin subcommands: ``scenarios``, ``excite``, ``calibrate``, ``bench``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from twin.atomic import atomic_write_text
from twin.cli import import_if_present
from twin.errors import InputError

#: modules whose ``run() -> dict`` make up ``wheelchair-twin bench`` (missing ones skipped)
BENCH_MODULES = (
    "twin.bench",
    "identification.bench",
    "pipeline.bench_perception",
    "pipeline.bench_control",
    "pipeline.bench_loop",
    "pipeline.bench_view",
    "pipeline.bench_sweep",
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("scenarios", help="list the shipped scenario presets")
    p.set_defaults(func=cmd_scenarios)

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

    p = sub.add_parser("bench", help="speed benchmarks, measured side by side in one run")
    p.add_argument("--json", help="write the results as JSON here")
    p.add_argument("--only", nargs="*", help="bench sections to run (module names)")
    p.set_defaults(func=cmd_bench)


def cmd_scenarios(args: argparse.Namespace) -> int:
    from twin.scenario import load, preset_names

    for name in preset_names():
        sc = load(name)
        door = (f"door {sc.door.width:.2f} m {sc.door.disposition}" if sc.door else "no door")
        extra = ", person" if sc.person else ""
        print(f"{name:14s} {door}{extra}")
    return 0


def _scenario_with_chair(args):
    from twin.scenario import load

    sc = load(args.scenario)
    if getattr(args, "chair", None):
        chair = Path(args.chair)
        if not chair.exists():
            raise InputError(chair, "--chair", "no such file")
        sc = sc.with_(chair_xml=chair.resolve())
    if getattr(args, "occupant_mass", None) is not None:
        sc = sc.with_(occupant_mass=args.occupant_mass)
    return sc


def cmd_excite(args: argparse.Namespace) -> int:
    from twin.excite import run_excitation
    from twin.progress import Progress

    if Path(args.out).suffix.lower() not in (".csv", ".mcap"):
        raise InputError(args.out, "--out", "use a .csv or .mcap file name")
    if not args.duration > 0:
        raise InputError("<argument>", "--duration", "must be positive")
    sc = _scenario_with_chair(args)
    with Progress("excite") as bar:
        out = run_excitation(sc, args.out, duration=args.duration, seed=args.seed,
                             progress=bar)
    print(f"wrote {out} ({args.duration:g} s at 10 Hz, seed {args.seed})")
    return 0


def load_theta_json(path: Path) -> np.ndarray:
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
    from twin.calibrate import calibrate
    from twin.chair import chair_mjcf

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


def cmd_bench(args: argparse.Namespace) -> int:
    results: dict = {}
    for name in BENCH_MODULES:
        if args.only and name not in args.only and name.split(".")[-1] not in args.only:
            continue
        module = import_if_present(name)
        if module is None:
            continue
        print(f"running {name} …", file=sys.stderr)
        results.update(module.run())
    width = max((len(k) for k in results), default=0)
    for key, value in results.items():
        shown = json.dumps(value) if isinstance(value, dict) else (
            f"{value:.4g}" if isinstance(value, float) else str(value))
        print(f"{key:{width}s}  {shown}")
    if args.json:
        atomic_write_text(args.json, json.dumps(results, indent=2) + "\n")
    return 0
