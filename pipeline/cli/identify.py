"""``wheelchair-twin identify LOG…``: θ1…θ6, 95 % intervals and fit from logs.

A thin layer over :func:`identification.api.identify`; bad input raises
:class:`twin.errors.InputError`, which ``pipeline.cli.main`` prints as one line with exit code 2.
Exit code 1 when the casadi solver did not converge.
"""

from __future__ import annotations

import argparse
import json

from wheelchair_twin.twin.atomic import atomic_write_text
from wheelchair_twin.twin.errors import InputError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "identify", help="identify θ1…θ6 of the dynamic model from logs",
        description="Identify θ1…θ6 (paper §II-E) from CSV (t,u_ref,w_ref,u,w) or ROS 2 "
        "MCAP logs, with 95 %% confidence intervals and the fit on held-out data.")
    p.add_argument("logs", nargs="+", metavar="LOG", help="log files (.csv or .mcap)")
    p.add_argument("--method", choices=("casadi", "ls"), default="casadi",
                   help="output error with casadi (default) or the least-squares baseline")
    p.add_argument("--json", metavar="OUT", help="write the result as JSON")
    p.add_argument("--report", metavar="DIR", help="write plots and JSON into DIR")
    p.add_argument("--cmd-topic", default="/cmd_vel", help="MCAP command topic (Twist)")
    p.add_argument("--odom-topic", default="/odom", help="MCAP odometry topic")
    p.add_argument("--holdout", type=float, default=0.2, metavar="FRACTION",
                   help="fraction of each log (its end) held out for the fit (default 0.2)")
    p.add_argument("--gap-factor", type=float, default=3.0, metavar="K",
                   help="a time step > K × the median splits a segment (default 3)")
    p.add_argument("--window", type=float, default=None, metavar="S",
                   help="encoder averaging window of the measurement model (s; default: "
                   "what the log records — the twin's logs do — else 0, instantaneous)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from wheelchair_twin.identification.api import identify
    from wheelchair_twin.identification.report import summary_table, write_report

    if not 0.0 <= args.holdout < 1.0:
        raise InputError("<argument>", "--holdout", f"{args.holdout} is not in [0, 1)")
    if args.window is not None and not 0.0 <= args.window < 0.1:
        raise InputError("<argument>", "--window", f"{args.window} s; expected 0 ≤ S < 0.1")
    res = identify(args.logs, args.method, holdout=args.holdout, cmd_topic=args.cmd_topic,
                   odom_topic=args.odom_topic, gap_factor=args.gap_factor,
                   window=args.window)
    print(summary_table(res))
    if args.json:
        atomic_write_text(args.json, json.dumps(res.to_json(), indent=2) + "\n")
    if args.report:
        write_report(res, args.report)
    # IPOPT stops with Search_Direction_Becomes_Too_Small when the Gauss–Newton step
    # underflows at the optimum (seen on twin logs with 99.8 % held-out fit): converged.
    ok = args.method == "ls" or res.solver.get("status") in (
        "Solve_Succeeded", "Solved_To_Acceptable_Level", "Search_Direction_Becomes_Too_Small")
    return 0 if ok else 1
