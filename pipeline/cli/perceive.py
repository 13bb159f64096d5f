"""``wheelchair-twin perceive LOG``: lines, corners and doorways of every scan of a real
laser log (CARMEN ``FLASER`` lines, e.g. the Intel lab and ACES logs), with counts and
timings, and pictures of the scans in which doorways were found (paper §II-B).

Each doorway is also looked for again in the other scans, by the log's corrected poses
(:mod:`pipeline.perception.reobservation`): the summary gives the fraction re-observed in
at least 3 other scans and the number seen only once, the pictures mark the one-off
doorways, and ``--json`` lists every scan's doorways in the laser frame with their
re-observations.

``DESCRIPTION`` is the same as plain text for ``--help`` (no reStructuredText marks)."""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from pathlib import Path

from wheelchair_twin.pipeline.cli.options import (
    console,
    input_path,
    number,
    output_file,
    output_folder,
)
from wheelchair_twin.twin.errors import InputError
from wheelchair_twin.twin.schema import Number

DESCRIPTION = ("Lines, corners and doorways of every scan of a real laser log (CARMEN "
               "FLASER lines, e.g. the Intel lab and ACES logs), with counts and timings, "
               "and pictures of the scans in which doorways were found (paper §II-B).")
MAX_PLOTS = Number(lo=0, hi=10_000, integer=True, doc="pictures at most")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("perceive", help="lines, corners and doorways of a CARMEN laser log",
                       description=DESCRIPTION)
    p.add_argument("log", type=input_path("LOG"),
                   help="CARMEN log (.log or .log.gz) with FLASER lines")
    p.add_argument("--plot", metavar="DIR", type=output_folder("--plot"),
                   help="draw scans with doorways (PNG) into DIR")
    p.add_argument("--max-plots", type=number("--max-plots", MAX_PLOTS), default=6,
                   metavar="N", help="at most N pictures, spread over the log (default 6)")
    p.add_argument("--json", metavar="OUT", type=output_file("--json", (".json",)),
                   help="the counts and timings as JSON (- for stdout)")
    p.add_argument("--twin-params", action="store_true",
                   help="the twin's extraction settings (default: those for SICK logs)")
    p.set_defaults(func=cmd_perceive)


def _read(path: Path, read):
    """The scans of ``path``; a damaged file is an :class:`InputError`, not a traceback."""
    import gzip
    import zlib

    try:
        return read(path)
    except (EOFError, gzip.BadGzipFile, zlib.error) as exc:
        raise InputError(path, "", "truncated or not a gzip file "
                         f"({type(exc).__name__}: {exc})") from None
    except UnicodeDecodeError as exc:  # pragma: no cover - read with errors="replace"
        raise InputError(path, "", f"not a text file ({exc})") from None
    except OSError as exc:
        raise InputError(path, "", f"cannot read: {exc.strerror or exc}") from None


def _per_scan(scans, doors, reobs) -> list[dict]:
    """Every scan's doorways (laser frame) with their re-observations, for ``--json``."""
    counts = iter(reobs.count.tolist())
    out = []
    for i, (s, ds) in enumerate(zip(scans, doors, strict=True)):
        rows = []
        for d in ds:
            c = next(counts)
            rows.append({"midpoint": d.midpoint.tolist(), "width": d.width,
                         "jambs": d.jambs.tolist(), "disposition": d.disposition,
                         "reobserved_in": c, "reobserved": c >= reobs.min_scans})
        out.append({"scan": i, "t": s.t, "doorways": rows})
    return out


def cmd_perceive(args: argparse.Namespace) -> int:
    from wheelchair_twin.pipeline.perception.carmen import REAL_PARAMS, read_log
    from wheelchair_twin.pipeline.perception.doorway import detect_all
    from wheelchair_twin.pipeline.perception.features import FeatureParams, extract
    from wheelchair_twin.pipeline.perception.reobservation import reobservation
    from wheelchair_twin.pipeline.warmup import warm_up
    from wheelchair_twin.twin.progress import Progress

    path = Path(args.log)
    say = console(args)
    scans, poses = _read(path, read_log)
    if not scans:
        raise InputError(path, "FLASER", "no laser scans in the file")
    import numpy as np

    if not any(np.isfinite(s.ranges).any() for s in scans):
        raise InputError(path, "FLASER", "no range below the 79.9 m no-return limit in any "
                         "scan: are the ranges in millimetres? CARMEN logs give metres")
    params = FeatureParams() if args.twin_params else REAL_PARAMS
    warm_up()
    lines = corners = 0
    kinds: Counter[str] = Counter()
    with_doors = []
    every: list[list] = []
    t_extract = t_detect = 0.0
    bar = Progress(f"perceive {len(scans)} scans")
    for i, s in enumerate(scans):
        if i % 50 == 0:
            bar(i / len(scans))
        t0 = time.perf_counter()
        f = extract(s, params)
        t1 = time.perf_counter()
        doors = detect_all(s, f)
        t_detect += time.perf_counter() - t1
        t_extract += t1 - t0
        lines += f.n_lines
        corners += f.n_corners
        kinds.update(d.disposition for d in doors)
        every.append(doors)
        if doors:
            with_doors.append((i, f, doors))
    bar.close()
    n = len(scans)
    reobs = reobservation(every, poses)
    per_scan = _per_scan(scans, every, reobs)
    doc = {
        "log": str(path), "scans": n, "beams": int(scans[0].ranges.size),
        "lines_per_scan": lines / n, "corners_per_scan": corners / n,
        "doors": sum(kinds.values()), "scans_with_doors": len(with_doors),
        "doors_by_disposition": dict(sorted(kinds.items())),
        "extract_ms_per_scan": 1e3 * t_extract / n, "detect_ms_per_scan": 1e3 * t_detect / n,
        "reobserved_fraction": reobs.fraction_reobserved, "seen_once": reobs.seen_once,
        "reobservation": {"radius_m": reobs.radius, "min_scans": reobs.min_scans,
                          "poses": "the log's (corrected) FLASER poses"},
        "per_scan": per_scan,
    }
    print(f"{path.name}: {n} scans of {doc['beams']} beams", file=say)
    print(f"  lines    {doc['lines_per_scan']:.1f} a scan, corners "
          f"{doc['corners_per_scan']:.1f}", file=say)
    by = ", ".join(f"{k} {v}" for k, v in doc["doors_by_disposition"].items()) or "none"
    print(f"  doorways {doc['doors']} in {len(with_doors)} scans ({by})", file=say)
    print(f"  seen again {100 * reobs.fraction_reobserved:.0f} % in ≥ {reobs.min_scans} other "
          f"scans (within {reobs.radius:.2f} m, by the log's poses), {reobs.seen_once} only "
          "once", file=say)
    print(f"  time     extraction {doc['extract_ms_per_scan']:.3f} ms, doorways "
          f"{doc['detect_ms_per_scan']:.3f} ms a scan", file=say)
    if args.plot and with_doors and args.max_plots:
        from wheelchair_twin.pipeline.view.plot_scan import plot_scan

        k = min(args.max_plots, len(with_doors))
        picks = [with_doors[round(j * (len(with_doors) - 1) / max(k - 1, 1))] for j in range(k)]
        out = Path(args.plot)
        for i, f, doors in picks:
            once = [d["reobserved_in"] == 0 for d in per_scan[i]["doorways"]]
            plot_scan(scans[i], f, doors, out / f"scan-{i:05d}.png",
                      title=f"{path.name}, scan {i}: {len(doors)} doorway(s), "
                            f"{sum(once)} seen only once", once=once)
        print(f"  pictures {k} in {out}/", file=say)
    if args.json:
        args.json.write_text(json.dumps(doc, indent=2) + "\n")
    return 0
