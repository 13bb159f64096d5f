"""``wheelchair-twin bench``: the speed targets, each a ratio of two things measured side by
side in one run (:mod:`wheelchair_twin.pipeline.bench`)."""

from __future__ import annotations

import argparse
import json
import sys

from wheelchair_twin.twin.atomic import atomic_write_text
from wheelchair_twin.twin.errors import InputError


def register(sub: argparse._SubParsersAction) -> None:
    from wheelchair_twin.pipeline.bench import SECTIONS

    p = sub.add_parser("bench", help="speed benchmarks, measured side by side in one run")
    p.add_argument("--json", help="write the results as JSON here")
    p.add_argument("--only", nargs="*", metavar="SECTION",
                   help=f"bench sections to run (of: {', '.join(SECTIONS)})")
    p.set_defaults(func=cmd_bench)


def cmd_bench(args: argparse.Namespace) -> int:
    import importlib

    from wheelchair_twin.pipeline.bench import SECTIONS

    only = [s.split(".")[-1] for s in (args.only or [])]
    unknown = [s for s in only if s not in SECTIONS]
    if unknown:
        raise InputError("<argument>", "--only", f"no bench section {', '.join(unknown)}; "
                         f"the sections are {', '.join(SECTIONS)}")
    results: dict = {}
    for name in SECTIONS:
        if only and name not in only:
            continue
        print(f"running bench {name} …", file=sys.stderr)
        results.update(importlib.import_module(f"wheelchair_twin.pipeline.bench.{name}").run())
    width = max((len(k) for k in results), default=0)
    for key, value in results.items():
        shown = json.dumps(value) if isinstance(value, dict) else (
            f"{value:.4g}" if isinstance(value, float) else str(value))
        print(f"{key:{width}s}  {shown}")
    if args.json:
        atomic_write_text(args.json, json.dumps(results, indent=2) + "\n")
    return 0
