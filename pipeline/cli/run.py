"""Pipeline subcommands: ``run`` (one door-crossing scenario, closed loop)."""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import UTC, datetime

from wheelchair_twin.pipeline.cli.options import (
    console,
    input_path,
    number,
    output_file,
    written_path,
)
from wheelchair_twin.pipeline.cli.scenario_args import load_scenario
from wheelchair_twin.twin.errors import InputError
from wheelchair_twin.twin.schema import OCCUPANT_MASS, SEED, Number

#: ``--start-time``: the bag's t = 0, s since the Unix epoch (up to 2100-01-01)
START_TIME = Number(lo=0.0, hi=4_102_444_800.0, unit="s", doc="start of the bag's stamps")
#: options that set up the paper's pipeline, meaningless with ``--policy``
PIPELINE_OPTIONS = (("gains", "--gains"), ("gain_set", "--gain-set"),
                    ("localization", "--localization"), ("no_adapt", "--no-adapt"),
                    ("meshcat", "--meshcat"), ("record", "--record"))


def start_time(text: str) -> float:
    """``--start-time``: seconds since the Unix epoch, or an ISO 8601 date and time
    (``2026-03-01T09:30:00Z``; without a zone it is UTC)."""
    try:
        value = float(text)
    except ValueError:
        try:
            when = datetime.fromisoformat(text.strip().replace("Z", "+00:00"))
        except ValueError:
            raise InputError("<argument>", "--start-time", "must be seconds since the "
                             "Unix epoch or an ISO 8601 time such as 2026-03-01T09:30:00Z, "
                             f"got {text!r}") from None
        if when.tzinfo is None:
            when = when.replace(tzinfo=UTC)
        value = when.timestamp()
    if not START_TIME.ok(value):
        raise InputError("<argument>", "--start-time", f"must be {START_TIME.allowed()} "
                         f"(1970 to 2100), got {text!r}")
    return value


start_time.__name__ = f"{START_TIME.allowed()} since the Unix epoch, or an ISO 8601 time"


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
    p.add_argument("--localization", choices=("slam", "odometry"),
                   help="pose source: the paper's SLAM (default) or encoder odometry")
    p.add_argument("--no-adapt", action="store_true", help="keep θ̂ fixed at θ̂0")
    p.add_argument("--policy", metavar="MODULE:CLASS",
                   help="drive with your own controller instead of the paper's pipeline: "
                   "a class with reset(info) and act(observation) -> (u_ref, w_ref), "
                   "importable or in a file (my_policy.py:MyPolicy); see README 'Python API'")
    p.add_argument("--start-time", type=start_time, metavar="TIME",
                   help="the MCAP log's t = 0: seconds since the Unix epoch or ISO 8601 "
                   "(default 2026-01-01T00:00:00Z)")
    p.add_argument("--plot", metavar="RUN.png", type=output_file("--plot", (".png",)),
                   help="draw the run from above (- for PNG on stdout)")
    from wheelchair_twin.pipeline.cli.view import (
        add_run_arguments,  # --meshcat, --record (pipeline.view.meshcat)
    )

    add_run_arguments(p)
    p.set_defaults(func=cmd_run)


def chosen_set(args: argparse.Namespace):
    """The gain set of ``--gains`` that ``--gain-set`` names (default: the file's first),
    or None without ``--gains``."""
    if not args.gains:
        return None
    from wheelchair_twin.pipeline.sweeps.gains import load_gains

    gf = load_gains(args.gains, "--gains")
    names = [s.name for s in gf.sets]
    if args.gain_set and args.gain_set not in names:
        raise InputError("<argument>", "--gain-set", f"no gain set {args.gain_set!r} in "
                         f"{args.gains}; it has {', '.join(names)}")
    return next(s for s in gf.sets if s.name == (args.gain_set or names[0]))


def build_config(args: argparse.Namespace, chosen=None):
    """The loop's config: the chosen gain set's (:func:`chosen_set`) or the defaults, with
    ``--localization`` and ``--no-adapt``."""
    from wheelchair_twin.pipeline.loop import LoopConfig

    cfg = chosen.config if chosen is not None else LoopConfig()
    cfg.localization = args.localization or "slam"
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
        "θ̂          " + (" ".join(f"{v:.4f}" for v in m.theta_hat) or "—"),
    ]
    if result.pipeline is None and result.policy is not None:
        pol = type(result.policy)
        lines.insert(1, f"policy     {pol.__module__}:{pol.__qualname__}")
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
    policy = None
    chosen = None if args.policy is not None else chosen_set(args)
    if args.policy is not None or (chosen is not None and chosen.policy is not None):
        from wheelchair_twin.pipeline.policy import load_policy

        # a gain set with ``policy =`` runs that controller, as validate runs it
        given = "--policy" if chosen is None else \
            f"--gain-set {chosen.name!r} of {args.gains} (a policy set)"
        for attr, flag in PIPELINE_OPTIONS:
            if chosen is not None and attr in ("gains", "gain_set"):
                continue
            if getattr(args, attr, None):
                raise InputError("<argument>", flag, "sets up the paper's pipeline (or "
                                 f"draws its beliefs); not with {given}")
        policy = load_policy(args.policy, "--policy") if chosen is None else \
            load_policy(chosen.policy, f"gains.{chosen.name}.policy", str(args.gains))
    sc = load_scenario(args, preflight=True)
    cfg = build_config(args, chosen) if policy is None else None
    from wheelchair_twin.pipeline.cli.view import run_view
    from wheelchair_twin.pipeline.warmup import warm_up

    warm_up()  # says so when it compiles (the first run after an install)
    with run_view(args) as view:
        with _log(args) as log, Progress(f"run {sc.name}") as bar:
            result = run_scenario(sc, seed=args.seed, config=cfg, policy=policy, log=log,
                                  progress=bar, on_step=view.on_step)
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
    from wheelchair_twin.twin.logs import DEFAULT_START_TIME, TRUTH_COLUMNS, LogWriter

    argv = getattr(args, "argv", None)
    line = shlex.join(["wheelchair-twin", *(sys.argv[1:] if argv is None else argv)])
    start = DEFAULT_START_TIME if args.start_time is None else args.start_time
    with written_path(args.log, ".csv") as path, \
            LogWriter(path, extra_columns=TRUTH_COLUMNS, start_time=start,
                      metadata={"command_line": line}) as log:
        yield log
