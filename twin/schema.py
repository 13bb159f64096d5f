"""One schema layer for every value a user hands over: TOML fields and command-line options.

A field is declared once, with its type, physical range, unit, default and a line of
documentation (:class:`Number`, :class:`Flag`, :class:`Choice`, :class:`Text`,
:class:`Vector`, :class:`Span`, :class:`Rows`, :class:`FilePath`, :class:`Choices`,
:class:`OneOf`), and documents are trees of :class:`Table`, :class:`TableList` and
:class:`Named`. The same declaration

* checks a parsed TOML document (:meth:`Table.check`): every problem is
  :class:`twin.errors.InputError` naming the file and the dotted field and saying what is
  allowed — ``door.toml: room.width: must be a number in [1.5, 50] m, got 0``;
* checks a command-line option (:meth:`Number.arg`, an ``argparse`` type): ``--seed: must
  be an integer in [0, 9223372036854775807], got -1``;
* writes the README's reference of fields (:func:`reference_markdown`).

Scenarios (:mod:`twin.scenario`) and gains files (:mod:`pipeline.sweeps.gains`) declare
their documents with it; the fields both use (seed, occupant mass, θ) are here.
Why a small module of our own rather than pydantic or cattrs: the messages must be one
line in the ``file: field: allowed range, got value`` shape, the same field objects must
serve ``argparse`` and the README, and the documents are small — about 250 lines do all
three with no compiled dependency, where pydantic's errors would be translated back into
that shape and the options would still need a second layer.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from wheelchair_twin.twin.errors import InputError

#: ``default=REQUIRED``: the field must be given
REQUIRED: Any = type("Required", (), {"__repr__": lambda self: "REQUIRED"})()


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "…"


def _num(x: float) -> str:
    if isinstance(x, int) or float(x).is_integer() and abs(x) < 1e15:
        return str(int(x))
    return f"{x:g}"


@dataclass(frozen=True)
class Spec:
    """A field: its documentation and default (``REQUIRED``, or None for "optional, no
    default")."""

    doc: str = ""
    default: Any = None

    def allowed(self) -> str:  # pragma: no cover - every kind overrides it
        raise NotImplementedError

    def check(self, value: Any, src: str | Path, where: str) -> Any:  # pragma: no cover
        raise NotImplementedError

    def fail(self, src, where: str, value: Any) -> InputError:
        return InputError(src, where, f"must be {self.allowed()}, got {_show(value)}")

    def default_text(self) -> str:
        if self.default is REQUIRED:
            return "required"
        if self.default is None:
            return "—"
        if isinstance(self.default, bool):
            return str(self.default).lower()
        if isinstance(self.default, str):
            return f'"{self.default}"'
        if isinstance(self.default, (tuple, list)):
            return "[" + ", ".join(_num(v) if isinstance(v, (int, float)) else f'"{v}"'
                                   for v in self.default) + "]"
        return _num(self.default) if isinstance(self.default, (int, float)) else \
            str(self.default)


@dataclass(frozen=True)
class Number(Spec):
    """A finite number (``integer``: a whole one) in ``[lo, hi]`` (``lo_open``/``hi_open``
    make that end open), in ``unit``."""

    lo: float | None = None
    hi: float | None = None
    unit: str = ""
    integer: bool = False
    lo_open: bool = False
    hi_open: bool = False

    def allowed(self) -> str:
        kind = "an integer" if self.integer else "a number"
        if self.lo is None and self.hi is None:
            rng = "" if self.integer else " (finite)"
        elif self.hi is None:
            rng = f" {'>' if self.lo_open else '≥'} {_num(self.lo)}"
        elif self.lo is None:
            rng = f" {'<' if self.hi_open else '≤'} {_num(self.hi)}"
        else:
            rng = (f" in {'(' if self.lo_open else '['}{_num(self.lo)}, {_num(self.hi)}"
                   f"{')' if self.hi_open else ']'}")
        return kind + rng + (f" {self.unit}" if self.unit and rng else "")

    def ok(self, x: float | int) -> bool:
        """Whether the (already numeric) ``x`` lies in the range (ints compared exactly)."""
        if isinstance(x, float) and not math.isfinite(x):
            return False
        if self.lo is not None and (x <= self.lo if self.lo_open else x < self.lo):
            return False
        return not (self.hi is not None and (x >= self.hi if self.hi_open else x > self.hi))

    def check(self, value: Any, src, where: str) -> float | int:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(src, where, value)
        if self.integer:
            if not isinstance(value, int) or not self.ok(value):
                raise self.fail(src, where, value)
            return value
        x = _f(value)
        if not self.ok(x):
            raise self.fail(src, where, value)
        return x

    def arg(self, flag: str) -> Callable[[str], float | int]:
        """An ``argparse`` ``type=``: parses the option's text and checks the range; a bad
        value raises :class:`InputError` (``<argument>``, ``flag``), which passes through
        ``argparse`` to the CLI's one-line error."""

        def parse(text: str) -> float | int:
            try:
                x = int(text, 10) if self.integer else float(text)
            except ValueError:
                x = None
            if x is None or not self.ok(x):
                raise InputError("<argument>", flag, f"must be {self.allowed()}, got {text!r}")
            return x

        parse.__name__ = self.allowed()
        return parse


@dataclass(frozen=True)
class Flag(Spec):
    """``true`` or ``false``."""

    def allowed(self) -> str:
        return "true or false"

    def check(self, value, src, where):
        if not isinstance(value, bool):
            raise self.fail(src, where, value)
        return value


@dataclass(frozen=True)
class Choice(Spec):
    """One string of ``options``."""

    options: tuple[str, ...] = ()

    def allowed(self) -> str:
        return "one of " + ", ".join(f'"{o}"' for o in self.options)

    def check(self, value, src, where):
        if not isinstance(value, str) or value not in self.options:
            raise self.fail(src, where, value)
        return value


@dataclass(frozen=True)
class Choices(Spec):
    """A non-empty list of strings, each one of ``options``."""

    options: tuple[str, ...] = ()

    def allowed(self) -> str:
        return "a non-empty list drawn from " + ", ".join(f'"{o}"' for o in self.options)

    def check(self, value, src, where):
        if (not isinstance(value, list) or not value
                or any(not isinstance(x, str) or x not in self.options for x in value)):
            raise self.fail(src, where, value)
        return tuple(value)


@dataclass(frozen=True)
class Text(Spec):
    """A string of 1 … ``max_len`` characters."""

    max_len: int = 200

    def allowed(self) -> str:
        return f"a string of 1 to {self.max_len} characters"

    def check(self, value, src, where):
        if not isinstance(value, str) or not 0 < len(value) <= self.max_len:
            raise self.fail(src, where, value)
        return value


@dataclass(frozen=True)
class FilePath(Spec):
    """The path of an existing file; a relative one is relative to the document's folder."""

    what: str = "file"

    def allowed(self) -> str:
        return f"the path of a {self.what} (relative to this file's folder)"

    def check(self, value, src, where):
        from wheelchair_twin.twin.errors import input_file

        if not isinstance(value, str) or not value:
            raise self.fail(src, where, value)
        p = Path(value)
        if not p.is_absolute():
            p = Path(src).parent / p
        p = p.resolve()
        try:
            return input_file(p)
        except InputError as exc:
            raise InputError(src, where, f"{exc.message}: {p}") from None


@dataclass(frozen=True)
class Vector(Spec):
    """A list of exactly ``n`` numbers, each as ``item`` says (``items``: one per place)."""

    item: Number = field(default_factory=Number)
    n: int = 2
    items: tuple[Number, ...] = ()

    def allowed(self) -> str:
        if self.items:
            return f"{self.n} numbers: " + "; ".join(
                f"[{i}] {s.allowed()}" for i, s in enumerate(self.items))
        return f"a list of {self.n} numbers, each {self.item.allowed()}"

    def check(self, value, src, where):
        if not isinstance(value, list) or len(value) != self.n:
            raise self.fail(src, where, value)
        out = []
        for i, x in enumerate(value):
            spec = self.items[i] if self.items else self.item
            try:
                out.append(spec.check(x, src, f"{where}[{i}]"))
            except InputError:
                raise InputError(src, f"{where}[{i}]",
                                 f"must be {spec.allowed()}, got {_show(x)}") from None
        return tuple(out)


@dataclass(frozen=True)
class Span(Spec):
    """One number, or ``[low, high]`` with low ≤ high, each as ``item`` says; checked into
    a ``(low, high)`` tuple (one number ``x`` gives ``(x, x)``)."""

    item: Number = field(default_factory=Number)

    def allowed(self) -> str:
        return f"a number or [low, high] (low ≤ high), each {self.item.allowed()}"

    def check(self, value, src, where):
        if isinstance(value, list) and len(value) != 2:
            raise self.fail(src, where, value)
        try:
            a, b = (self.item.check(x, src, where)
                    for x in (value if isinstance(value, list) else [value, value]))
        except InputError:
            raise self.fail(src, where, value) from None
        if a > b:
            raise self.fail(src, where, value)
        return (a, b)


def _f(x: Any) -> float:
    """``x`` as a float for a range test (nan for what is not a number)."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return math.nan
    try:
        return float(x)
    except OverflowError:
        return math.inf


@dataclass(frozen=True)
class OneOf(Spec):
    """Any of ``choices`` (tried in order): e.g. one number or a list of six."""

    choices: tuple[Spec, ...] = ()

    def allowed(self) -> str:
        return ", or ".join(c.allowed() for c in self.choices)

    def check(self, value, src, where):
        for c in self.choices:
            try:
                return c.check(value, src, where)
            except InputError:
                continue
        raise self.fail(src, where, value)


@dataclass(frozen=True)
class Rows(Spec):
    """An array of ``min_rows`` … ``max_rows`` rows, each a list of ``len(cols)`` numbers,
    column ``j`` as ``cols[j]`` says; checked into a list of tuples."""

    cols: tuple[Number, ...] = ()
    names: str = ""  # what a row is, for the message: "[x, y, t]"
    min_rows: int = 1
    max_rows: int = 1000

    def allowed(self) -> str:
        n = (f"{self.min_rows}" if self.min_rows == self.max_rows
             else f"{self.min_rows} to {self.max_rows}")
        return f"{n} rows {self.names or len(self.cols)}"

    def check(self, value, src, where):
        if not isinstance(value, list) or not self.min_rows <= len(value) <= self.max_rows:
            raise self.fail(src, where, value)
        out = []
        for i, row in enumerate(value):
            if not isinstance(row, list) or len(row) != len(self.cols):
                raise InputError(src, f"{where}[{i}]",
                                 f"must be a row {self.names}, got {_show(row)}")
            out.append(tuple(c.check(x, src, f"{where}[{i}][{j}]")
                             for j, (c, x) in enumerate(zip(self.cols, row, strict=True))))
        return out


@dataclass(frozen=True)
class Table(Spec):
    """A TOML table with the fields ``fields`` (name → spec; nested tables allowed).

    :meth:`check` returns a dict of every field: the checked value, the default where the
    field is absent, None for an optional field without default. An unknown key is an
    error (a typo is never silently ignored)."""

    fields: Mapping[str, Spec] = field(default_factory=dict)

    def allowed(self) -> str:
        return "a table"

    def check(self, value: Any, src, where: str = "") -> dict[str, Any]:
        if not isinstance(value, dict):
            raise InputError(src, where, f"must be a table, got {_show(value)}")
        for key in value:
            if key not in self.fields:
                name = f"{where}.{key}" if where else key
                raise InputError(src, name, "unknown field; expected one of "
                                 + ", ".join(self.fields))
        out: dict[str, Any] = {}
        for key, spec in self.fields.items():
            name = f"{where}.{key}" if where else key
            if key in value:
                out[key] = spec.check(value[key], src, name)
            elif spec.default is REQUIRED:
                raise InputError(src, name, f"missing; expected {_what(spec)}")
            elif isinstance(spec, Table) and spec.default is not None:
                out[key] = spec.check({}, src, name)
            else:
                out[key] = spec.default
        return out


def _what(spec: Spec) -> str:
    return "a [table]" if isinstance(spec, Table) else spec.allowed()


@dataclass(frozen=True)
class TableList(Spec):
    """An array of tables (``[[room.furniture]]`` or ``furniture = [{…}, …]``)."""

    table: Table = field(default_factory=Table)
    max_items: int = 100

    def allowed(self) -> str:
        return f"an array of at most {self.max_items} tables"

    def check(self, value, src, where):
        if not isinstance(value, list) or len(value) > self.max_items:
            raise self.fail(src, where, value)
        return [self.table.check(v, src, f"{where}[{i}]") for i, v in enumerate(value)]


@dataclass(frozen=True)
class Named(Spec):
    """Tables by name (``[gains.NAME]``): at least ``min_items``, each as ``table``."""

    table: Table = field(default_factory=Table)
    min_items: int = 1

    def allowed(self) -> str:
        return f"at least {self.min_items} [{{name}}] table(s)"

    def check(self, value, src, where):
        if not isinstance(value, dict) or len(value) < self.min_items:
            raise InputError(src, where, f"need at least {self.min_items} [{where}.NAME] "
                             "table")
        return {k: self.table.check(v, src, f"{where}.{k}") for k, v in value.items()}


# --------------------------------------------------------------------------- shared fields

#: seeds: what numpy's SeedSequence takes and a TOML integer holds
SEED = Number(lo=0, hi=2**63 - 1, integer=True, default=0,
              doc="seed of the noise streams (and of the random room)")
#: occupant of the default chair (0: an empty chair)
OCCUPANT_MASS = Number(lo=0.0, hi=200.0, unit="kg", default=55.0,
                       doc="occupant mass of the default chair")
#: θ1…θ6 of the dynamic model (paper §II-E): generous physical bounds, which a real
#: chair's θ lies well inside (the 55 kg chair: 0.38 s, 0.019 s, 0.013, 1.0, −0.0015, 0.98)
THETA_ITEMS = (
    Number(lo=0.0, hi=100.0, lo_open=True, unit="s", doc="θ1"),
    Number(lo=0.0, hi=100.0, lo_open=True, unit="s", doc="θ2"),
    Number(lo=-10.0, hi=10.0, unit="s·m/rad²", doc="θ3"),
    Number(lo=0.0, hi=100.0, lo_open=True, doc="θ4"),
    Number(lo=-10.0, hi=10.0, unit="s/m", doc="θ5"),
    Number(lo=0.0, hi=100.0, lo_open=True, doc="θ6"),
)
THETA = Vector(n=6, items=THETA_ITEMS, doc="θ1…θ6")


def load_theta_json(path: str | Path) -> tuple[float, ...]:
    """θ1…θ6 from a JSON file with key ``theta`` (as ``identify --json`` writes it),
    every value in :data:`THETA`'s ranges; else :class:`InputError` naming file and field.
    """
    import json

    from wheelchair_twin.twin.errors import read_text

    p = Path(path)
    text = read_text(p)
    try:
        doc = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise InputError(p, "", f"not valid JSON ({exc})") from None
    if not isinstance(doc, dict) or "theta" not in doc:
        raise InputError(p, "theta", f"missing; expected {THETA.allowed()}")
    if doc.get("ok") is False:  # identify --json of a fit that failed its checks
        why = "; ".join(str(x) for x in doc.get("problems", [])) or "it says so"
        raise InputError(p, "ok", f"the identification failed ({why}); a twin calibrated "
                         "to it would not be the chair: identify again")
    return THETA.check(doc["theta"], p, "theta")


# --------------------------------------------------------------------------- reference

def reference(spec: Table, prefix: str = "") -> list[tuple[str, str, str, str]]:
    """Rows ``(field, allowed, default, doc)`` of every field of ``spec``, nested tables
    flattened with dotted names."""
    rows = []
    for key, s in spec.fields.items():
        name = f"{prefix}.{key}" if prefix else key
        if isinstance(s, Table):
            rows += reference(s, name)
        elif isinstance(s, TableList):
            rows += reference(s.table, f"{name}[]")
        elif isinstance(s, Named):
            rows += reference(s.table, f"{name}.NAME")
        else:
            rows.append((name, s.allowed(), s.default_text(), s.doc))
    return rows


def reference_markdown(spec: Table, prefix: str = "",
                       extra: Sequence[tuple[str, str, str, str]] = ()) -> str:
    """:func:`reference` as a Markdown table."""
    lines = ["| field | allowed | default | meaning |", "| --- | --- | --- | --- |"]
    for name, allowed, default, doc in [*reference(spec, prefix), *extra]:
        lines.append(f"| `{name}` | {allowed} | {default} | {doc} |")
    return "\n".join(lines)
