"""``wheelchair-twin identify LOG…``: θ1…θ6, 95 % intervals and fit from logs.

A thin layer over :func:`identification.api.identify`. Exit codes:

* 0: identified, every check passed;
* 1: the logs cannot identify θ (refused before the fit: the same experiment twice, a
  constant command, a parked chair, too little excitation — one line on stderr, nothing
  written), or the fit failed a check (not converged, time limit, degenerate or very wide
  intervals, held-out fit below 90 %): the table is printed under a ``NOT IDENTIFIED``
  line with what went wrong and what to try, and ``--json``/``--report`` are written
  with ``"ok": false``;
* 2: bad input (:class:`twin.errors.InputError`, one line, nothing written);
* 130: interrupted (Ctrl-C), nothing written.

Progress (stage, iterations, cost, elapsed time) is drawn on stderr with tqdm when stderr
is a terminal.
"""

from __future__ import annotations

import argparse
import json
import sys

from wheelchair_twin.pipeline.cli.options import (
    console,
    input_path,
    number,
    output_file,
    output_folder,
)
from wheelchair_twin.twin import interrupts
from wheelchair_twin.twin.errors import InputError
from wheelchair_twin.twin.schema import Number

HOLDOUT = Number(lo=0.0, hi=1.0, hi_open=True, doc="fraction of each log held out")
GAP_FACTOR = Number(lo=1.0, hi=1000.0, lo_open=True, doc="gap factor")
WINDOW = Number(lo=0.0, hi=0.1, hi_open=True, unit="s", doc="encoder averaging window")
DELAY = Number(lo=-0.5, hi=2.0, unit="s", doc="input delay")
MAX_SECONDS_SPEC = Number(lo=0.0, hi=86400.0, lo_open=True, unit="s", doc="time limit")


def register(subparsers) -> None:
    from wheelchair_twin.identification import MAX_SECONDS

    p = subparsers.add_parser(
        "identify", help="identify θ1…θ6 of the dynamic model from logs",
        description="Identify θ1…θ6 (paper §II-E) from CSV (t,u_ref,w_ref,u,w) logs or ROS "
        "bags (rosbag2 folders, .mcap, .db3, ROS 1 .bag), with 95 % confidence intervals, "
        "the input delay and the fit on held-out data.")
    p.add_argument("logs", nargs="+", metavar="LOG", type=input_path("LOG", folders=True),
                   help="log files (.csv, .mcap, .db3, .bag) or rosbag2 folders")
    p.add_argument("--method", choices=("casadi", "ls", "oe"), default="casadi",
                   help="casadi: the output-error estimator (default; 'oe' is another name "
                   "of it); ls: the least-squares baseline")
    p.add_argument("--json", metavar="OUT", type=output_file("--json"),
                   help="write the result as JSON (- for stdout)")
    p.add_argument("--report", metavar="DIR", type=output_folder("--report"),
                   help="write plots and JSON into DIR")
    p.add_argument("--cmd-topic", default="/cmd_vel",
                   help="bag topic of the commands (Twist or TwistStamped)")
    p.add_argument("--odom-topic", default="/odom", help="bag topic of the odometry")
    p.add_argument("--time-source", choices=("auto", "header", "log"), default="auto",
                   help="bag times: header.stamp of stamped messages and log_time of plain "
                   "Twist (auto, default), header stamps only, or log_time only")
    p.add_argument("--holdout", type=number("--holdout", HOLDOUT), default=0.2,
                   metavar="FRACTION",
                   help="fraction of each log (its end) held out for the fit (default 0.2)")
    p.add_argument("--gap-factor", type=number("--gap-factor", GAP_FACTOR), default=3.0,
                   metavar="K",
                   help="a time step > K × the median splits a segment (default 3; in a "
                   "bag also > 0.5 s, its commands being known in between)")
    p.add_argument("--window", type=number("--window", WINDOW), default=None, metavar="S",
                   help="encoder averaging window of the measurement model (s; default: "
                   "what the log records — the twin's logs do — else 0, instantaneous)")
    p.add_argument("--delay", type=_delay, default="auto", metavar="S|auto",
                   help="input delay between command and motor (s); default auto: what the "
                   "log records, else estimated")
    p.add_argument("--max-seconds", type=number("--max-seconds", MAX_SECONDS_SPEC),
                   default=MAX_SECONDS, metavar="S",
                   help=f"time limit of the estimation (default {MAX_SECONDS:g} s)")
    p.set_defaults(func=run)


class _Bar:
    """tqdm on stderr while identify runs (nothing when stderr is not a terminal)."""

    def __init__(self) -> None:
        import shutil

        from tqdm import tqdm

        size = shutil.get_terminal_size((80, 24))
        # a terminal that reports 0 rows (a bare pty) would make tqdm hide its only line
        self.bar = tqdm(total=None, desc="identify", file=sys.stderr, leave=False,
                        disable=not sys.stderr.isatty(), ncols=size.columns or 80,
                        nrows=max(size.lines, 2), bar_format="{desc} [{elapsed}]{postfix}")

    def __call__(self, stage: str, info: dict) -> None:
        self.bar.set_description_str(f"identify: {stage}", refresh=False)
        if "iteration" in info:
            self.bar.set_postfix_str(f"iteration {info['iteration']}, cost "
                                     f"{info['cost']:.6g}")
        elif "file" in info:
            self.bar.set_postfix_str(info["file"])
        else:
            self.bar.set_postfix_str("")

    def close(self) -> None:
        self.bar.close()


def _delay(text: str) -> float | str:
    """``--delay``: ``auto`` or seconds in :data:`DELAY`'s range."""
    if text == "auto":
        return "auto"
    try:
        d = float(text)
    except ValueError:
        raise InputError("<argument>", "--delay",
                         f"{text!r}; expected 'auto' or {DELAY.allowed()}") from None
    if not DELAY.ok(d):
        raise InputError("<argument>", "--delay", f"{text}; expected {DELAY.allowed()}")
    return d


def run(args: argparse.Namespace) -> int:
    from wheelchair_twin.identification.api import IdentificationRefused, identify
    from wheelchair_twin.identification.report import summary_table, write_report

    delay = args.delay
    bar = _Bar()
    try:
        res = identify(args.logs, args.method, holdout=args.holdout, cmd_topic=args.cmd_topic,
                       odom_topic=args.odom_topic, gap_factor=args.gap_factor,
                       window=args.window, delay=delay, time_source=args.time_source,
                       max_seconds=args.max_seconds, progress=bar)
    except IdentificationRefused as exc:
        bar.close()
        interrupts.raise_if_pending()
        print(f"identification refused: {exc}", file=sys.stderr)
        return 1
    finally:
        bar.close()
    interrupts.raise_if_pending()  # a Ctrl-C that something swallowed: nothing is written
    print(summary_table(res), file=console(args))
    if args.json:
        args.json.write_text(json.dumps(res.to_json(), indent=2) + "\n")
    if args.report:
        write_report(res, args.report)
    return 0 if res.ok else 1
