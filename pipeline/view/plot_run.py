"""The run drawn from above, as the paper's Fig. 5–7 (matplotlib, Agg backend).

The room (grey): every static obstacle of the compiled model — walls, furniture, of a
generated room or a user's file, of any shape — as the laser's plane cuts it
(``RunResult.walls``, from ``twin.outlines``), with the jambs of the doorway the run was
judged on; the SLAM's map in the world frame — walls from the secondary map of segment
endpoints, corners, the doorway with its 2-σ covariance ellipse — the planned nodes and
spline of every plan (the last one bold), the estimated and the true path of the axle
centre, each person's track, and for each person the chair's true footprint at its
closest approach to them with the person where they stood at that instant (with the
clearance). Beside it, the time series a control paper prints: the tracking error
‖h_d − ĥ‖, the speed u, the switching mode Con, V_eT = e_Tᵀ P e_T and θ̂1…θ̂6 (each over
its initial value). The SLAM's global frame is placed in the world with the true pose at
the instant the door was detected (as the frames are defined, paper §II-D; each estimate
in the frame of its own SLAM, since a doorway left unconfirmed drops the SLAM and the next
detection starts another); nothing here feeds back into the run.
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

    fig = plt.figure(figsize=(14, 8), dpi=110)
    grid = fig.add_gridspec(5, 2, width_ratios=(1.25, 1.0), hspace=0.35, wspace=0.18)
    ax = fig.add_subplot(grid[:, 0])
    _series(result, [fig.add_subplot(grid[i, 1]) for i in range(5)])
    for poly in result.walls:
        ax.fill(poly[:, 0], poly[:, 1], color="0.75", zorder=1)
    true_xy = np.array([s.axle[:2] for s in result.samples])
    ax.plot(true_xy[:, 0], true_xy[:, 1], color="tab:green", lw=2, label="true path", zorder=4)
    frame = result.frame
    pipe = result.pipeline
    if frame is not None:
        est = np.array([points_to_parent(s.slam_frame if s.slam_frame is not None else frame,
                                         [s.est_axle[:2]])[0]
                        for s in result.samples if s.est_axle is not None]).reshape(-1, 2)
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
    _people(ax, result)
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


def _people(ax, result) -> None:
    """Each person's track, and the footprint at the chair's closest approach to them."""
    from wheelchair_twin.pipeline.evaluation.metrics import closest_approaches, footprint_corners

    sc, samples = result.scenario, result.samples
    chair = _chair(result)
    radii = [p.radius for p in sc.people]
    rear, front = -chair.footprint[0], chair.footprint[1]
    for i, (k, gap) in enumerate(closest_approaches(samples, chair, radii)):
        track = np.array([s.person[i] for s in samples if len(s.person) > i])
        if not len(track) or k < 0:
            continue
        ax.plot(track[:, 0], track[:, 1], ":", color="tab:orange", lw=2, zorder=4,
                label="people" if i == 0 else None)
        fp = footprint_corners(samples[k].axle, rear, front, chair.width)
        ax.fill(fp[:, 0], fp[:, 1], color="tab:green", alpha=0.25, zorder=5)
        ax.plot(*np.vstack([fp, fp[:1]]).T, color="tab:green", lw=1.2, zorder=5,
                label="footprint at closest approach" if i == 0 else None)
        p = samples[k].person[i]
        a = np.linspace(0, 2 * np.pi, 48)
        ax.fill(p[0] + radii[i] * np.cos(a), p[1] + radii[i] * np.sin(a),
                color="tab:orange", alpha=0.6, zorder=5)
        ax.annotate(f"{gap:.2f} m, t = {samples[k].t:.1f} s", p, xytext=(6, 6),
                    textcoords="offset points", fontsize=7, color="tab:orange")


def _chair(result):
    """The chair of the run: the twin's (its true build), else the pipeline's."""
    chair = getattr(result, "chair", None)
    return chair if chair is not None else result.pipeline.chair


def _series(result, axes) -> None:
    """Tracking error, speed, Con, V_eT and θ̂ / θ̂0 over time (module doc); a policy
    without snapshots has no V_eT or θ̂ (their panels stay empty)."""
    samples = result.samples
    snaps = [sn for sn in result.snapshots if sn is not None]
    t = np.array([s.t for s in samples])
    a = (result.pipeline.chair if result.pipeline is not None else _chair(result)).control_point
    err = np.full(len(samples), np.nan)
    for k, s in enumerate(samples):
        if s.h_d is not None and s.est_axle is not None:
            x, y, psi = s.est_axle
            err[k] = math.hypot(s.h_d[0] - x - a * math.cos(psi), s.h_d[1] - y - a * math.sin(psi))
    V = np.array([sn.V if sn is not None else np.nan for sn in result.snapshots])
    rows = [(err, "‖h_d − ĥ‖ (m)"), (np.array([s.u for s in samples]), "u (m/s)"),
            (np.array([s.mode if s.phase == "track" else np.nan for s in samples]), "Con"),
            (V, "V_eT")]
    for axis, (y, label) in zip(axes[:4], rows, strict=True):
        axis.plot(t, y, lw=1.0, drawstyle="steps-post" if label == "Con" else "default")
        axis.set_ylabel(label, fontsize=8)
        axis.grid(alpha=0.3)
        axis.tick_params(labelsize=7, labelbottom=False)
    axes[2].set_yticks([1, 2, 3])
    if np.isfinite(V).any() and np.nanmax(V) > 0:
        axes[3].set_yscale("log")
    if snaps:
        ts = np.array([s.t for s, sn in zip(samples, result.snapshots, strict=True)
                       if sn is not None])
        theta = np.array([sn.theta_hat for sn in snaps])
        base = np.where(np.abs(theta[0]) > 1e-12, theta[0], 1.0)
        for i in range(theta.shape[1]):
            axes[4].plot(ts, theta[:, i] / base[i], lw=1.0, label=f"θ̂{i + 1}")
        axes[4].legend(fontsize=6, ncol=6, loc="upper left")
    axes[4].set_ylabel("θ̂ / θ̂0", fontsize=8)
    axes[4].set_xlabel("t (s)", fontsize=8)
    axes[4].grid(alpha=0.3)
    axes[4].tick_params(labelsize=7)
