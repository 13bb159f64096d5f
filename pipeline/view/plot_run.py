"""The run drawn from above, as the paper's Fig. 5–7 (matplotlib, Agg backend).

The room (grey): every static obstacle of the compiled model — walls, furniture, of a
generated room or a user's file, of any shape — as the laser's plane cuts it
(``RunResult.walls``, from ``twin.outlines``), with the jambs of the doorway the run was
judged on; the SLAM's map in the world frame — walls from the secondary map of segment
endpoints, corners, the doorway with its 2-σ covariance ellipse — the planned nodes and
spline of every plan (the last one bold), the estimated and the true path of the axle
centre, and the person's track. The SLAM's global frame is placed in the world with the
true pose at the instant the door was first detected (as the frames are defined, paper
§II-D); nothing here feeds back into the run.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from wheelchair_twin.pipeline.geometry import points_to_parent


def ellipse(mean: np.ndarray, cov: np.ndarray, k: float = 2.0, n: int = 60) -> np.ndarray:
    """(n, 2) outline of the k-σ ellipse of a 2-D Gaussian (mean, cov)."""
    vals, vecs = np.linalg.eigh(0.5 * (cov + cov.T))
    a = np.linspace(0, 2 * np.pi, n)
    circle = np.column_stack((np.cos(a), np.sin(a))) * (k * np.sqrt(np.maximum(vals, 0)))
    return mean + circle @ vecs.T


def plot_run(result, path: str | Path) -> Path:
    """Write the top view of ``result`` (a :class:`pipeline.evaluation.run.RunResult`) as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from wheelchair_twin.twin.atomic import atomic_write

    fig, ax = plt.subplots(figsize=(8, 8), dpi=110)
    for poly in result.walls:
        ax.fill(poly[:, 0], poly[:, 1], color="0.75", zorder=1)
    true_xy = np.array([s.axle[:2] for s in result.samples])
    ax.plot(true_xy[:, 0], true_xy[:, 1], color="tab:green", lw=2, label="true path", zorder=4)
    frame = result.frame
    pipe = result.pipeline
    if frame is not None:
        est = points_to_parent(frame, [s.est_axle[:2] for s in result.samples
                                if s.est_axle is not None])
        if len(est):
            ax.plot(est[:, 0], est[:, 1], "--", color="tab:red", lw=1.5,
                    label="estimated path", zorder=5)
        for i, plan in enumerate(pipe.plans):
            last = i == len(pipe.plans) - 1
            if plan.trajectory is not None and (last or i % 5 == 0):
                ss = np.linspace(0, plan.trajectory.spline.x[-1], 200)
                spl = points_to_parent(frame, plan.trajectory.spline(ss))
                ax.plot(spl[:, 0], spl[:, 1], color="tab:blue", lw=1.8 if last else 0.5,
                        alpha=1.0 if last else 0.35, zorder=3,
                        label="planned spline" if last else None)
            if last and len(plan.nodes):
                nodes = points_to_parent(frame, plan.nodes)
                ax.plot(nodes[:, 0], nodes[:, 1], "o", ms=3, color="tab:blue",
                        label="planner nodes", zorder=3)
        loc = pipe.localizer
        segs = getattr(loc, "segments", None)
        if segs is not None and len(segs):
            pieces = [np.asarray(g, float).reshape(-1, 2, 2) for g in segs if len(g)]
            flat = np.concatenate(pieces) if pieces else np.zeros((0, 2, 2))
            for k, seg in enumerate(flat):
                w = points_to_parent(frame, seg)
                ax.plot(w[:, 0], w[:, 1], color="k", lw=2, zorder=6,
                        label="SLAM walls (secondary map)" if k == 0 else None)
                ax.plot(w[:, 0], w[:, 1], "x", color="k", ms=6, zorder=6)
        corners = getattr(loc, "corners", None)
        if corners is not None and len(corners):
            cw = points_to_parent(frame, np.asarray(corners, float).reshape(-1, 2))
            ax.plot(cw[:, 0], cw[:, 1], "o", mfc="none", mec="k", ms=8, zorder=6,
                    label="SLAM corners")
        door = np.asarray(loc.door, float)
        c, s = math.cos(frame[2]), math.sin(frame[2])
        R = np.array([[c, -s], [s, c]])
        dw = points_to_parent(frame, door)[0]
        ell = ellipse(dw, R @ np.asarray(loc.door_cov, float) @ R.T)
        ax.plot(ell[:, 0], ell[:, 1], color="tab:purple", lw=1.5, zorder=7)
        ax.plot(*dw, "*", color="tab:purple", ms=12, zorder=7,
                label="doorway (2σ)")
    people = np.array([s.person[0] for s in result.samples if len(s.person)])
    if len(people):
        ax.plot(people[:, 0], people[:, 1], ":", color="tab:orange", lw=2,
                label="person", zorder=4)
    sc = result.scenario
    door = getattr(result, "door", None) or sc.door  # the doorway the run was judged on
    if door is not None:
        j = door.jambs
        ax.plot(j[:, 0], j[:, 1], "|", color="tab:purple", ms=14, mew=2, zorder=7)
    m = result.metrics
    ax.set_title(f"{sc.name}: {m.result}, collision {m.collision}, "
                 f"min clearance {m.min_clearance_m:.2f} m, {m.time_s:.1f} s")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, format="png", bbox_inches="tight")
    plt.close(fig)
    return Path(path)
