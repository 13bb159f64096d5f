"""``wheelchair-twin bench``: the speed targets, each a ratio of two things measured side by
side in one run (:mod:`wheelchair_twin.pipeline.bench`)."""

from __future__ import annotations

import argparse
import json
import sys

from wheelchair_twin.pipeline.cli.options import console, output_file
from wheelchair_twin.twin.errors import InputError


def register(sub: argparse._SubParsersAction) -> None:
    from wheelchair_twin.pipeline.bench import SECTIONS

    p = sub.add_parser("bench", help="speed benchmarks, measured side by side in one run")
    p.add_argument("--json", metavar="OUT", type=output_file("--json"),
                   help="write the results as JSON here (- for stdout)")
    p.add_argument("--only", nargs="+", metavar="SECTION", type=_section(SECTIONS),
                   help=f"bench sections to run (of: {', '.join(SECTIONS)})")
    p.set_defaults(func=cmd_bench)


def _section(sections):
    def parse(text: str) -> str:
        name = text.split(".")[-1]
        if name not in sections:
            raise InputError("<argument>", "--only", f"no bench section {text!r}; the "
                             f"sections are {', '.join(sections)}")
        return name

    parse.__name__ = "section"
    return parse


def cmd_bench(args: argparse.Namespace) -> int:
    import importlib

    from wheelchair_twin.pipeline.bench import SECTIONS
    from wheelchair_twin.twin.atomic import unstaged
    from wheelchair_twin.twin.progress import Progress, quiet

    only = args.only or []
    names = [n for n in SECTIONS if not only or n in only]
    results: dict = {}
    with Progress(f"bench {len(names)} sections") as bar:
        for i, name in enumerate(names):
            bar(i / len(names))
            if not quiet():
                print(f"running bench {name} …", file=sys.stderr)
            module = importlib.import_module(f"wheelchair_twin.pipeline.bench.{name}")
            with unstaged():  # the sections' scratch files (a recording, a bag) are read back
                results.update(module.run())
        bar(1.0)
    width = max((len(k) for k in results), default=0)
    say = console(args)
    for key, value in results.items():
        shown = json.dumps(value) if isinstance(value, dict) else (
            f"{value:.4g}" if isinstance(value, float) else str(value))
        print(f"{key:{width}s}  {shown}", file=say)
    if args.json:
        args.json.write_text(json.dumps(results, indent=2) + "\n")
    return 0
