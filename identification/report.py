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
    """θ, 95 % intervals, the LS baseline next to it, and the fit, as a small table."""
    lines = [f"method: {res.method}   samples: {res.n_samples} (+{res.n_holdout} held out)",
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
    if res.solver:
        lines.append(f"solver: {res.solver.get('status')} "
                     f"({res.solver.get('iterations')} iterations)")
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
        t = sim.segment.t
        meas = (sim.segment.u, sim.segment.w)
        for c, ax in enumerate(axes):
            ax.plot(t, meas[c], color="0.6", lw=0.8)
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
            axes[c, 0].plot(sim.segment.t, r, color="C1" if sim.held_out else "C0", lw=0.6)
        axes[c, 0].set_ylabel(f"{labels[c][0]} − {labels[c][0]}̂ ({labels[c][1]})")
        axes[c, 1].hist(np.concatenate(allr), bins=50, color="C0")
    axes[1, 0].set_xlabel("t (s)")
    fig.tight_layout()
    atomic_write_bytes(out / "residuals.png", _png(fig))
    plt.close(fig)

    atomic_write_text(out / "result.json", json.dumps(res.to_json(), indent=2) + "\n")
    atomic_write_text(out / "summary.txt", summary_table(res) + "\n")
    return out
