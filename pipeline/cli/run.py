"""Pipeline subcommands: ``run`` (one door-crossing scenario, closed loop)."""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Iterator
from contextlib import contextmanager

from wheelchair_twin.pipeline.cli.options import (
    console,
    input_path,
    number,
    output_file,
    written_path,
)
from wheelchair_twin.pipeline.cli.scenario_args import load_scenario
from wheelchair_twin.twin.errors import InputError
from wheelchair_twin.twin.schema import OCCUPANT_MASS, SEED


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run", help="run the door-crossing pipeline on a scenario (closed loop, headless)",
        description="Run SLAM, planning and adaptive control against the MuJoCo twin on a "
        "scenario preset or TOML file. Exit 0 when the chair crossed without collision, "
        "1 when it did not, 2 on bad input.")
    p.add_argument("scenario", metavar="SCENARIO|FILE.toml",
                   help="preset name (see `wheelchair-twin scenarios`) or scenario file")
    p.add_argument("--seed", type=number("--seed", SEED),
                   help="noise seed (default: the scenario's)")
    p.add_argument("--json", metavar="OUT", type=output_file("--json"),
                   help="write the metrics as JSON (- for stdout)")
    p.add_argument("--log", metavar="RUN.mcap|RUN.csv",
                   type=output_file("--log", (".csv", ".mcap")),
                   help="log commands, encoders, scans (- for CSV on stdout)")
    p.add_argument("--chair", metavar="CHAIR.xml", type=input_path("--chair"),
                   help="chair MJCF (wheelchair-twin calibrate)")
    p.add_argument("--occupant-mass", type=number("--occupant-mass", OCCUPANT_MASS),
                   help="occupant mass of the default chair (kg)")
    p.add_argument("--gains", metavar="GAINS.toml", type=input_path("--gains"),
                   help="controller gains file")
    p.add_argument("--gain-set", help="which [gains.NAME] of the file (default: the first)")
    p.add_argument("--localization", choices=("slam", "odometry"), default="slam",
                   help="pose source: the paper's SLAM (default) or encoder odometry")
    p.add_argument("--no-adapt", action="store_true", help="keep θ̂ fixed at θ̂0")
    p.add_argument("--plot", metavar="RUN.png", type=output_file("--plot", (".png",)),
                   help="draw the run from above (- for PNG on stdout)")
    from wheelchair_twin.pipeline.cli.view import (
        add_run_arguments,  # --meshcat, --record (pipeline.view.meshcat)
    )

    add_run_arguments(p)
    p.set_defaults(func=cmd_run)


def build_config(args: argparse.Namespace):
    from wheelchair_twin.pipeline.loop import LoopConfig

    if args.gains:
        from wheelchair_twin.pipeline.sweeps.gains import load_gains

        gf = load_gains(args.gains, "--gains")
        names = [s.name for s in gf.sets]
        if args.gain_set and args.gain_set not in names:
            raise InputError("<argument>", "--gain-set", f"no gain set {args.gain_set!r} in "
                             f"{args.gains}; it has {', '.join(names)}")
        chosen = next(s for s in gf.sets if s.name == (args.gain_set or names[0]))
        cfg = chosen.config
    else:
        cfg = LoopConfig()
    cfg.localization = args.localization
    if args.no_adapt:
        cfg.adapt = False
    return cfg


def summary(result) -> str:
    m = result.metrics
    sc = result.scenario

    def f(x, unit, fmt=".2f"):
        return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else \
            f"{x:{fmt}} {unit}"

    lines = [
        f"scenario   {sc.name} (door {sc.door.width:.2f} m, {sc.door.disposition})"
        if sc.door else f"scenario   {sc.name} (no door declared)" if sc.mjcf
        else f"scenario   {sc.name} (no door)",
        f"result     {m.result}{'' if m.crossed else '  — not crossed'}",
        f"doorway    {_doorway(m)}",
        f"collision  {'yes: ' + ', '.join(m.contacts) if m.collision else 'no'}",
        f"clearance  {f(m.min_clearance_m, 'm', '.3f')} (closest approach)",
        f"time       {f(m.time_s, 's', '.1f')}",
        f"tracking   {f(m.rms_tracking_m, 'm', '.3f')} RMS (desired h vs estimated h)",
        f"comfort    accel {f(m.peak_accel_mps2, 'm/s²')}, jerk {f(m.peak_jerk_mps3, 'm/s³')},"
        f" yaw accel {f(m.peak_yaw_accel_radps2, 'rad/s²')}",
        f"SLAM       error at the door {f(m.slam_error_at_door_m, 'm', '.3f')}, "
        f"{f(m.slam_heading_error_at_door_deg, '°', '.2f')}; mean NEES {f(m.nees_mean, '')}",
        "θ̂          " + " ".join(f"{v:.4f}" for v in m.theta_hat),
    ]
    return "\n".join(lines)


def _doorway(m) -> str:
    """Which doorway: the pipeline's estimate placed in the world, and the true one."""
    est = "none found" if m.doorway_estimate_xy is None else (
        f"({m.doorway_estimate_xy[0]:.2f}, {m.doorway_estimate_xy[1]:.2f}) m, "
        f"{m.doorway_estimate_width_m:.2f} m wide (the pipeline's estimate)")
    if m.doorway_xy is None:
        return est + "; the chair went through none"
    return (f"{est}; true ({m.doorway_xy[0]:.2f}, {m.doorway_xy[1]:.2f}) m, "
            f"{m.doorway_width_m:.2f} m")


def cmd_run(args: argparse.Namespace) -> int:
    from wheelchair_twin.pipeline.evaluation.run import run_scenario
    from wheelchair_twin.twin.progress import Progress

    if args.gain_set is not None and args.gains is None:
        raise InputError("<argument>", "--gain-set", "needs --gains FILE")
    sc = load_scenario(args, preflight=True)
    cfg = build_config(args)
    from wheelchair_twin.pipeline.cli.view import run_view
    from wheelchair_twin.pipeline.warmup import warm_up

    warm_up()  # says so when it compiles (the first run after an install)
    with run_view(args) as view:
        with _log(args) as log, Progress(f"run {sc.name}") as bar:
            result = run_scenario(sc, seed=args.seed, config=cfg, log=log, progress=bar,
                                  on_step=view.on_step)
        view.finish()
        print(summary(result), file=console(args))
        if args.json:
            args.json.write_text(json.dumps(result.metrics.to_dict(), indent=2) + "\n")
        if args.plot:
            from wheelchair_twin.pipeline.view.plot_run import plot_run

            plot_run(result, args.plot)
        view.linger()
    m = result.metrics
    return 0 if (m.crossed and not m.collision) else 1


@contextmanager
def _log(args: argparse.Namespace) -> Iterator:
    """The run's :class:`twin.logs.LogWriter` (None without ``--log``): finished when the
    run ends, discarded when it raises. ``--log -`` writes CSV to stdout once the run is
    complete (:func:`pipeline.cli.options.written_path`)."""
    if args.log is None:
        yield None
        return
    from wheelchair_twin.twin.logs import TRUTH_COLUMNS, LogWriter

    with written_path(args.log, ".csv") as path, \
            LogWriter(path, extra_columns=TRUTH_COLUMNS) as log:
        yield log
