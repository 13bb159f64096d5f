"""Identification report: a folder with plots (matplotlib, Agg) and the result's JSON.

``report/`` holds
    ``result.json``    :meth:`IdentificationResult.to_json`
    ``fit.png``        measured vs simulated u and ω, segment by segment (held-out shaded)
    ``residuals.png``  residuals y − ŷ of u and ω over time, and their histograms
    ``summary.txt``    the table that the CLI prints

Every file is written atomically (temporary file, then rename).
"""

from __future__ import annotations

import io
import json
import os
from pathlib import Path

import numpy as np

from wheelchair_twin.identification.api import IdentificationResult
from wheelchair_twin.twin.atomic import atomic_write_bytes, atomic_write_text

NAMES = ("θ1", "θ2", "θ3", "θ4", "θ5", "θ6")


def summary_table(res: IdentificationResult) -> str:
    """θ, 95 % intervals, the LS baseline next to it, the fit, the window and delay used,
    and — when a check failed — what went wrong and what to try, as a small table."""
    lines = []
    if not res.ok:
        lines.append("NOT IDENTIFIED — these values are not to be trusted:")
    lines += [f"method: {res.method}   samples: {res.n_samples} (+{res.n_holdout} held out)",
              f"{'':4}{'theta':>11}{'ci95 low':>11}{'ci95 high':>11}"
              + ("" if res.method == "ls" else f"{'LS theta':>11}")]
    for k, name in enumerate(NAMES):
        row = f"{name:4}{res.theta[k]:11.5f}{res.ci95[k, 0]:11.5f}{res.ci95[k, 1]:11.5f}"
        if res.method != "ls":
            row += f"{res.ls_theta[k]:11.5f}"
        lines.append(row)
    lines.append(f"fit ({res.fit_on}): u {res.fit_percent['u']:.1f} %, "
                 f"w {res.fit_percent['w']:.1f} %")
    lines.append(f"residual sd: u {res.sigma[0]:.4g} m/s, w {res.sigma[1]:.4g} rad/s")
    step = (f", wheels moving in {res.encoder_step * 1000:.3g} ms steps"
            if res.encoder_step > 0 else "")
    lines.append(f"encoder window: {res.window * 1000:.3g} ms ({res.window_source}{step})")
    delay = f"input delay: {res.delay * 1000:.4g} ms ({res.delay_source}"
    if res.delay_ci95 is not None:
        delay += f", 95 % {res.delay_ci95[0] * 1000:.4g} … {res.delay_ci95[1] * 1000:.4g} ms"
    lines.append(delay + ")")
    for src, used in res.time_source.items():
        lines.append(f"times: {src}: " + ", ".join(f"{k} {v}" for k, v in used.items()))
    if res.solver:
        lines.append(f"solver: {res.solver.get('status')} "
                     f"({res.solver.get('iterations')} iterations, RK4 step "
                     f"{1000 * res.solver.get('rk4_step_s', 0.0):.3g} ms)")
    lines.append(f"took {res.elapsed:.2f} s (limit {res.max_seconds:g} s, --max-seconds)")
    for prob in res.problems:
        lines.append(f"problem: {prob}")
    for hint in res.hints:
        lines.append(f"try: {hint}")
    return "\n".join(lines)


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def write_report(res: IdentificationResult, directory: str | os.PathLike[str]) -> Path:
    """Write the report folder; returns its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    labels = (("u", "m/s"), ("ω", "rad/s"))
    fig, axes = plt.subplots(2, 1, figsize=(11, 6), sharex=True)
    for sim in res.simulated:
        t = sim.t
        for c, ax in enumerate(axes):
            ax.plot(t, sim.y[:, c], color="0.6", lw=0.8)
            ax.plot(t, sim.y_hat[:, c], color="C1" if sim.held_out else "C0", lw=0.9)
            if sim.held_out:
                ax.axvspan(t[0], t[-1], color="C1", alpha=0.06)
    for c, ax in enumerate(axes):
        ax.set_ylabel(f"{labels[c][0]} ({labels[c][1]})")
    axes[0].set_title(f"{res.method}: measured (grey), simulated (blue: estimation, "
                      f"orange: held out); fit u {res.fit_percent['u']:.1f} %, "
                      f"ω {res.fit_percent['w']:.1f} %", fontsize=9)
    axes[-1].set_xlabel("t (s)")
    fig.tight_layout()
    atomic_write_bytes(out / "fit.png", _png(fig))
    plt.close(fig)

    fig, axes = plt.subplots(2, 2, figsize=(11, 6), gridspec_kw={"width_ratios": [4, 1]})
    for c in range(2):
        allr = []
        for sim in res.simulated:
            r = sim.residual[:, c]
            allr.append(r)
            axes[c, 0].plot(sim.t, r, color="C1" if sim.held_out else "C0", lw=0.6)
        axes[c, 0].set_ylabel(f"{labels[c][0]} − {labels[c][0]}̂ ({labels[c][1]})")
        axes[c, 1].hist(np.concatenate(allr), bins=50, color="C0")
    axes[1, 0].set_xlabel("t (s)")
    fig.tight_layout()
    atomic_write_bytes(out / "residuals.png", _png(fig))
    plt.close(fig)

    atomic_write_text(out / "result.json", json.dumps(res.to_json(), indent=2) + "\n")
    atomic_write_text(out / "summary.txt", summary_table(res) + "\n")
    return out
