"""The README's reference of fields, written from the schema itself (:mod:`twin.schema`):
scenario files, gains files and the numeric options of every command, each with its
allowed range. ``python -m wheelchair_twin.pipeline.cli.reference`` prints it; a test
checks that the README holds exactly this."""

from __future__ import annotations

import dataclasses


def _scenario() -> str:
    from wheelchair_twin.twin.scenario import ROOM, SCENARIO, USER_ROOM
    from wheelchair_twin.twin.schema import reference_markdown

    both = dataclasses.replace(SCENARIO, fields={
        **{k: v for k, v in SCENARIO.fields.items() if k != "room"},
        "room": dataclasses.replace(ROOM, fields={**ROOM.fields, **USER_ROOM.fields})})
    return reference_markdown(both)


def _gains() -> str:
    from wheelchair_twin.pipeline.sweeps.gains import GAINS_FILE
    from wheelchair_twin.twin.schema import reference_markdown

    return reference_markdown(GAINS_FILE)


def _options() -> str:
    from wheelchair_twin.pipeline.cli.main import build_parser

    parser = build_parser()
    lines = ["| command | option | allowed |", "| --- | --- | --- |"]
    for name, sub in parser._subparsers._group_actions[0].choices.items():
        for a in sub._actions:
            t = getattr(a, "type", None)
            kind = getattr(t, "__name__", "")
            if not a.option_strings and kind not in ("file", "output", "folder"):
                continue
            opt = a.option_strings[-1] if a.option_strings else a.metavar or a.dest
            if kind == "output":
                allowed = "a file to write (checked before the work), or - for stdout"
            elif kind == "folder":
                allowed = "a folder that exists or can be made (checked before the work)"
            elif kind == "file":
                allowed = "an existing, readable file"
            elif kind and kind[0] in "an" and kind.startswith(("a number", "an integer")):
                allowed = kind
            elif a.choices:
                allowed = "one of " + ", ".join(str(c) for c in a.choices)
            else:
                continue
            lines.append(f"| {name} | `{opt}` | {allowed} |")
    return "\n".join(lines)


def fields_markdown() -> str:
    """The whole reference (three tables) as Markdown."""
    return "\n".join([
        "**Scenario files** (`models/scenarios/*.toml`; a `[room]` is generated from its "
        "fields or, with `mjcf`, a user room with a `[door]`):", "", _scenario(), "",
        "**Gains files** (`models/gains/example.toml`):", "", _gains(), "",
        "**Options with a range** (the others are named in each command's `--help`):", "",
        _options(), ""])


if __name__ == "__main__":  # pragma: no cover
    print(fields_markdown())
