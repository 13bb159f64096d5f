"""One laser scan drawn in the laser frame with what perception made of it (matplotlib,
Agg backend): the returns, the extracted segments, the corners (concave ○, convex △) and
the doorways — jambs, middle point and its 2-σ ellipse, labelled with the disposition and
width (paper §II-B, Fig. 3); doorways no other scan re-detects (``once``) dashed, in
orange."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from wheelchair_twin.pipeline.perception.doorway import Doorway
from wheelchair_twin.pipeline.perception.features import Features
from wheelchair_twin.pipeline.view.plot_run import ellipse
from wheelchair_twin.twin.atomic import atomic_write
from wheelchair_twin.twin.observation import Scan


def plot_scan(scan: Scan, f: Features, doors: Sequence[Doorway], path: str | Path,
              title: str = "", within: float = 8.0,
              once: Sequence[bool] | None = None) -> Path:
    """Write the picture of ``scan`` as PNG (returns farther than ``within`` m left out);
    ``once[k]`` marks doorway ``k`` as seen in this scan only."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    o = np.asarray(scan.mount, float)
    fig, ax = plt.subplots(figsize=(7, 6))
    p = scan.points()
    p = p[np.hypot(p[:, 0], p[:, 1]) <= within]
    ax.plot(p[:, 0], p[:, 1], ".", color="0.55", ms=3, label="returns")
    for k, (a, b) in enumerate(f.endpoints - o):
        ax.plot([a[0], b[0]], [a[1], b[1]], "-", color="tab:blue", lw=2,
                label="segments" if k == 0 else None)
    c = f.corners - o
    if len(c):
        ax.plot(c[~f.convex, 0], c[~f.convex, 1], "o", mfc="none", color="k", ms=8,
                label="concave corner")
        ax.plot(c[f.convex, 0], c[f.convex, 1], "^", mfc="none", color="k", ms=8,
                label="convex corner")
    once = list(once) if once is not None else [False] * len(doors)
    labelled: set[bool] = set()
    for d, single in zip(doors, once, strict=True):
        j = d.jambs - o
        m = d.midpoint - o
        color = "tab:orange" if single else "tab:red"
        label = None if single in labelled else ("doorway seen once" if single else "doorway")
        labelled.add(single)
        ax.plot(j[:, 0], j[:, 1], "--" if single else "-", color=color, lw=3, label=label)
        ax.plot(*m, "*", color=color, ms=12)
        e = ellipse(m, d.covariance)
        ax.plot(e[:, 0], e[:, 1], "-", color=color, lw=1)
        ax.annotate(f"{d.disposition} {d.width:.2f} m" + (" (once)" if single else ""), m,
                    textcoords="offset points", xytext=(6, 6), color=color, fontsize=9)
    ax.plot(0, 0, ">", color="tab:green", ms=10, label="laser")
    ax.set_title(title)
    ax.set_aspect("equal")
    ax.set_xlabel("x forward (m)")
    ax.set_ylabel("y left (m)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, format="png", bbox_inches="tight")
    plt.close(fig)
    return Path(path)
