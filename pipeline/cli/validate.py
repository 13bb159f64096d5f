"""``wheelchair-twin validate GAINS.toml``: Monte Carlo validation of controller gains
(issue 7).

Every gain set of the file runs on the same seeded random scenarios (``[scenarios]``);
each set gets a verdict against ``[criteria]`` (:func:`pipeline.sweeps.verdict.judge`), the
quantiles of every metric, its worst seeds with a scenario file and the command that
replays each, and — with ``--report DIR`` — plots, ``summary.json`` and ``runs.csv``.
All files are written atomically. Exit 0 when every set passes, 1 when one fails,
2 on bad input, 130 after Ctrl-C (the runs finished so far are still written).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import shlex
import sys
from pathlib import Path

from wheelchair_twin.pipeline.cli.options import (
    console,
    input_path,
    number,
    output_file,
    output_folder,
)
from wheelchair_twin.twin.errors import InputError
from wheelchair_twin.twin.schema import SEED, Number

RUNS = Number(lo=1, hi=100_000, integer=True, doc="runs per gain set")
WORKERS = Number(lo=0, hi=1024, integer=True, doc="local worker processes")
CHUNK = Number(lo=1, hi=10_000, integer=True, doc="runs a chunk")
WORST = Number(lo=0, hi=1000, integer=True, doc="worst seeds listed")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "validate", help="validate controller gains over many random scenarios (Monte Carlo)",
        description="Run every gain set of GAINS.toml on the file's randomized scenario "
        "distribution and judge it against the file's criteria: success rate (with a 95 % "
        "Wilson interval), zero collisions, comfort limits in every crossed run. Exit 0 "
        "when every set passes, 1 when one fails, 2 on bad input, 130 on Ctrl-C.")
    p.add_argument("gains", metavar="GAINS.toml", type=input_path("GAINS.toml"),
                   help="gains file (models/gains/example.toml)")
    p.add_argument("--runs", type=number("--runs", RUNS),
                   help="runs per gain set (default: the file's `runs`)")
    p.add_argument("--workers", type=number("--workers", WORKERS),
                   help="local worker processes (default: CPU count; 0 runs in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on a Dask cluster (tcp://host:8786; needs the `cluster` extra)")
    p.add_argument("--chunk", type=number("--chunk", CHUNK),
                   help="runs sent to a worker at a time (default: auto)")
    p.add_argument("--json", metavar="OUT", type=output_file("--json", (".json",)),
                   help="write verdicts and every run as JSON (- for stdout)")
    p.add_argument("--report", metavar="DIR", type=output_folder("--report"),
                   help="write plots, summary.json, runs.csv and replay scenario files here")
    p.add_argument("--seed-offset", type=number("--seed-offset", SEED), default=0,
                   metavar="K", help="use seeds K … K+runs−1 (default 0)")
    p.add_argument("--worst", type=number("--worst", WORST), default=5,
                   help="worst seeds listed per set (default 5)")
    p.add_argument("--policy", metavar="MODULE:CLASS",
                   help="validate your own controller (a class with reset(info) and "
                   "act(observation)) on the file's scenarios and criteria, instead of its "
                   "gain sets")
    p.set_defaults(func=cmd_validate)


# --------------------------------------------------------------------------- outputs

def _clean(v):
    """JSON-safe: non-finite floats → None, tuples → lists, recursively."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    return v


def csv_text(rows: list[dict]) -> str:
    """Every run as CSV (lists joined with spaces, contacts with ``;``)."""
    from wheelchair_twin.pipeline.sweeps.verdict import METRIC_KEYS

    cols = ["gain_set", "seed", "success", "error", "door_width_m", "disposition", "person",
            "occupant_mass_kg", "start_distance_m", "result", "crossed", "collision",
            "blocked", *METRIC_KEYS, "theta_hat", "contacts"]
    extra = sorted({k for r in rows for k in r} - set(cols))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols + extra)
    for r in rows:
        out = []
        for c in cols + extra:
            v = r.get(c)
            if c == "contacts" and isinstance(v, list):
                v = ";".join(v)
            elif isinstance(v, list):
                v = " ".join(repr(x) for x in v)
            out.append("" if v is None else v)
        w.writerow(out)
    return buf.getvalue()


def _save_fig(fig, path: Path) -> None:
    from wheelchair_twin.twin.atomic import atomic_write_bytes

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    atomic_write_bytes(path, buf.getvalue())


def disposition_rates(rows: list[dict], gain_set: str, success_over: str,
                      dispositions=("left", "middle", "right")) -> list[float]:
    """Success (%) of ``gain_set`` per door disposition, over the runs its verdict's rate
    counts: all, or with ``success_over`` "feasible" those whose room has a
    footprint-clear way (a row without ``feasible`` counts); 0 where none."""
    rates = []
    for d in dispositions:
        sel = [r for r in rows if r["gain_set"] == gain_set and r.get("disposition") == d
               and (success_over != "feasible" or r.get("feasible", True))]
        rates.append(100 * sum(bool(r["success"]) for r in sel) / len(sel) if sel else 0.0)
    return rates


def plot_report(rows: list[dict], verdicts: list, outdir: Path) -> list[Path]:
    """Histograms of the metrics, metrics against door width, success by disposition."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    names = [v.gain_set for v in verdicts]
    colors = {n: f"C{i}" for i, n in enumerate(names)}
    keys = ("peak_accel_mps2", "peak_jerk_mps3", "min_clearance_m", "time_s",
            "rms_tracking_m", "peak_speed_near_door_mps")
    c = verdicts[0].limits if verdicts else None
    limits = {} if c is None else {
        "peak_accel_mps2": c.peak_accel_mps2, "peak_jerk_mps3": c.peak_jerk_mps3,
        "min_clearance_m": c.min_clearance_m,
        "peak_speed_near_door_mps": c.max_speed_near_door_mps}

    def values(name, key):
        return np.array([r[key] for r in rows if r["gain_set"] == name
                         and isinstance(r.get(key), (int, float)) and r.get(key) is not None
                         and math.isfinite(r[key])], float)

    out = []
    fig, axes = plt.subplots(2, 3, figsize=(13, 7))
    for ax, key in zip(axes.flat, keys, strict=True):
        allv = np.concatenate([values(n, key) for n in names]) if names else np.zeros(0)
        bins = np.linspace(allv.min(), allv.max(), 25) if allv.size and np.ptp(allv) > 0 \
            else 10
        for n in names:
            ax.hist(values(n, key), bins=bins, alpha=0.5, color=colors[n], label=n)
        if limits.get(key) is not None:
            ax.axvline(limits[key], color="k", ls="--", lw=1, label="limit")
        ax.set_xlabel(key)
        ax.set_ylabel("runs")
    axes.flat[0].legend(fontsize=8)
    fig.suptitle("metric distributions per gain set")
    fig.tight_layout()
    out.append(outdir / "histograms.png")
    _save_fig(fig, out[-1])
    plt.close(fig)

    fig, axes = plt.subplots(1, 4, figsize=(16, 4))
    for ax, key in zip(axes, ("min_clearance_m", "peak_accel_mps2", "peak_jerk_mps3",
                              "time_s"), strict=True):
        for n in names:
            sel = [r for r in rows if r["gain_set"] == n and r.get(key) is not None
                   and r.get("door_width_m") is not None]
            ok = [r for r in sel if r["success"]]
            bad = [r for r in sel if not r["success"]]
            ax.scatter([r["door_width_m"] for r in ok], [r[key] for r in ok], s=12,
                       color=colors[n], label=f"{n}")
            ax.scatter([r["door_width_m"] for r in bad], [r[key] for r in bad], s=30,
                       color=colors[n], marker="x", label=f"{n} (failed)")
        if limits.get(key) is not None:
            ax.axhline(limits[key], color="k", ls="--", lw=1)
        ax.set_xlabel("door width (m)")
        ax.set_ylabel(key)
    axes[0].legend(fontsize=7)
    fig.suptitle("metrics against door width (x: run failed)")
    fig.tight_layout()
    out.append(outdir / "vs_door_width.png")
    _save_fig(fig, out[-1])
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 4))
    disps = ("left", "middle", "right")
    width = 0.8 / max(1, len(names))
    over = {v.gain_set: v.success_over for v in verdicts}
    for i, n in enumerate(names):
        rates = disposition_rates(rows, n, over[n], disps)
        ax.bar(np.arange(3) + i * width - 0.4 + width / 2, rates, width, color=colors[n],
               label=n)
    ax.set_xticks(range(3), disps)
    ax.set_ylabel("success (%)")
    ax.set_ylim(0, 105)
    ax.legend(fontsize=8)
    ax.set_title("success by door disposition"
                 + (" (runs with a footprint-clear way)" if "feasible" in over.values() else ""))
    fig.tight_layout()
    out.append(outdir / "by_disposition.png")
    _save_fig(fig, out[-1])
    plt.close(fig)
    return out


def replay_command(scenario_file: str | Path, gains: str | Path, gain_set: str,
                   localization: str, policy: str | None = None) -> str:
    """The ``wheelchair-twin run`` command that replays a sweep run exactly."""
    if policy is not None:
        return shlex.join(["wheelchair-twin", "run", str(scenario_file), "--policy", policy])
    cmd = ["wheelchair-twin", "run", str(scenario_file), "--gains", str(gains),
           "--gain-set", gain_set]
    if localization != "slam":
        cmd += ["--localization", localization]
    return shlex.join(cmd)


def summary_text(gf, verdicts: list, res, runs: int, seed_offset: int) -> str:
    lines = [f"gains file {gf.path}: {len(gf.sets)} gain set(s), {runs} runs each "
             f"(seeds {seed_offset}…{seed_offset + runs - 1}), {res.backend} with "
             f"{res.workers} worker(s), {res.wall_s:.1f} s"]
    if res.interrupted:
        lines.append(f"INTERRUPTED: {len(res.rows)} of {res.total} runs finished; "
                     "verdicts below cover those only")
    for v in verdicts:
        lo, hi = v.ci95
        lines.append("")
        over = (f" of the runs with a footprint-clear way ({v.counted} of {v.runs})"
                if v.success_over == "feasible" else "")
        lines.append(f"[{'PASS' if v.passed else 'FAIL'}] {v.gain_set}: success "
                     f"{v.successes}/{v.counted if v.counted is not None else v.runs}"
                     f" = {100 * v.success_rate:.1f} %{over} "
                     f"(95 % CI {100 * lo:.1f}–{100 * hi:.1f} %, need ≥ "
                     f"{100 * v.required_rate:.1f} %), collisions {v.collisions}, "
                     f"comfort violations {v.comfort_violations}, errors {v.errors}")
        for why in v.reasons:
            lines.append(f"    fails: {why}")
        q = v.quantiles
        for key in ("peak_accel_mps2", "peak_jerk_mps3", "min_clearance_m", "time_s"):
            d = q.get(key) or {}
            if d.get("n"):
                lines.append(f"    {key:24s} p5 {d['p5']:.3f}  median {d['p50']:.3f}  "
                             f"p95 {d['p95']:.3f}  max {d['max']:.3f}")
        for w in v.worst:
            lines.append(f"    worst seed {w['seed']}: {w['why']}")
            if w.get("replay"):
                lines.append(f"        replay: {w['replay']}")
    return "\n".join(lines)


def cmd_validate(args: argparse.Namespace) -> int:
    from wheelchair_twin.pipeline.sweeps.gains import GainSet, load_gains
    from wheelchair_twin.pipeline.sweeps.replay import scenario_toml
    from wheelchair_twin.pipeline.sweeps.runner import make_tasks, run_sweep
    from wheelchair_twin.pipeline.sweeps.verdict import judge
    from wheelchair_twin.twin import interrupts
    from wheelchair_twin.twin.atomic import atomic_write_text
    from wheelchair_twin.twin.progress import Progress

    gf = load_gains(args.gains, "GAINS.toml")
    if args.policy is not None:
        import dataclasses

        from wheelchair_twin.pipeline.loop import LoopConfig
        from wheelchair_twin.pipeline.policy import absolute_spec, policy_class

        spec = absolute_spec(args.policy)
        policy_class(spec, "--policy")
        gf = dataclasses.replace(gf, sets=[GainSet(args.policy, LoopConfig(), spec)])
    runs = gf.runs if args.runs is None else args.runs
    if args.seed_offset + runs - 1 > SEED.hi:
        raise InputError("<argument>", "--seed-offset", f"the seeds K … K+runs−1 must stay "
                         f"≤ {SEED.hi}")
    tasks = make_tasks(gf.sets, gf.scenarios, runs, seed_offset=args.seed_offset,
                       oracle=gf.criteria.success_over == "feasible")
    say = console(args)

    def on_row(row: dict) -> None:
        if row.get("error"):
            print(f"\nrun failed: gain set {row['gain_set']}, seed {row['seed']}: "
                  f"{row['error']}", file=sys.stderr)

    if args.scheduler is None:
        from wheelchair_twin.pipeline.warmup import warm_up

        warm_up()  # compile here once, so that the pool's workers load the cache
    interrupts.raise_if_pending()  # a signal in the warm-up: no sweep, no output
    with Progress(f"validate {len(tasks)} runs") as bar:
        res = run_sweep(tasks, workers=args.workers, scheduler=args.scheduler,
                        chunk=args.chunk, progress=bar, on_row=on_row)
    # the sweep stopped on a signal and kept its rows: the outputs below describe those
    # (the README's promise); a second signal while they are written stops that too
    signum = interrupts.acknowledge() if res.interrupted else None
    verdicts = [judge(s.name, [r for r in res.rows if r["gain_set"] == s.name], gf.criteria,
                      worst=args.worst) for s in gf.sets]
    loc = {s.name: s.config.localization for s in gf.sets}
    pol = {s.name: s.policy for s in gf.sets}
    report = Path(args.report) if args.report else None
    for v in verdicts:
        for w in v.worst:
            if report is not None:
                f = report / "replay" / f"{v.gain_set}-seed{w['seed']}.toml"
                atomic_write_text(f, scenario_toml(gf.scenarios.scenario(w["seed"])),
                                  field="--report")
                w["scenario_file"] = str(f)
                w["replay"] = replay_command(f, gf.path, v.gain_set, loc[v.gain_set],
                                             pol[v.gain_set])
            else:
                w["replay"] = None
    text = summary_text(gf, verdicts, res, runs, args.seed_offset)
    if report is None and any(v.worst for v in verdicts):
        text += "\n\n(pass --report DIR to write each worst seed's scenario file and its " \
            "replay command)"
    print(text, file=say)
    doc = _clean({
        "gains_file": str(gf.path), "runs_per_set": runs, "seed_offset": args.seed_offset,
        "backend": res.backend, "workers": res.workers, "wall_s": res.wall_s,
        "interrupted": res.interrupted, "finished": len(res.rows), "total": res.total,
        "passed": all(v.passed for v in verdicts) and not res.interrupted,
        "sets": [v.to_dict() for v in verdicts], "runs": res.rows,
    })
    body = json.dumps(doc, indent=2, allow_nan=False) + "\n"
    if args.json:
        args.json.write_text(body)
    if report is not None:
        atomic_write_text(report / "summary.json", body, field="--report")
        atomic_write_text(report / "runs.csv", csv_text(res.rows), field="--report")
        atomic_write_text(report / "summary.txt", text + "\n", field="--report")
        if res.rows:
            plot_report(res.rows, verdicts, report)
        print(f"report in {report}/ (summary.json, runs.csv, histograms.png, "
              "vs_door_width.png, by_disposition.png, replay/)", file=say)
    if res.interrupted:
        return interrupts.exit_code(signum or 2)
    return 0 if all(v.passed for v in verdicts) else 1
