"""A top-down picture of a ``run --log`` bag's topics, drawn with matplotlib from the
messages as ``rosbags`` decodes them — a preview of what Foxglove's 3D panel shows with
``models/foxglove/wheelchair-twin.json``, for where Foxglove cannot be run. It is not a
Foxglove screenshot and says so on the picture.

``python -m wheelchair_twin.pipeline.view.bag_preview RUN.mcap OUT.png [T]`` draws the
bag in the ``world`` frame at time ``T`` (s from the start; default: the end).
"""

from __future__ import annotations

import math
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np


def _yaw(q) -> float:
    return 2.0 * math.atan2(q.z, q.w)


def _apply(pose: tuple[float, float, float], pts: np.ndarray) -> np.ndarray:
    x, y, psi = pose
    c, s = math.cos(psi), math.sin(psi)
    pts = np.asarray(pts, float).reshape(-1, 2)
    return np.column_stack((x + c * pts[:, 0] - s * pts[:, 1], y + s * pts[:, 0] + c * pts[:, 1]))


def _compose(a: tuple[float, float, float], b: tuple[float, float, float]):
    (x, y), psi = _apply(a, [b[:2]])[0], a[2] + b[2]
    return float(x), float(y), psi


def read(path: str | Path) -> dict[str, list]:
    """Every message of the bag: {topic: [(log_time_ns, message)]}, in time order."""
    from rosbags.highlevel import AnyReader

    out: dict[str, list] = defaultdict(list)
    with AnyReader([Path(path)]) as reader:
        for conn, t, raw in reader.messages():
            out[conn.topic].append((t, reader.deserialize(raw, conn.msgtype)))
    return out


def render(bag: str | Path, out: str | Path, at: float | None = None) -> Path:
    """Draw ``bag`` at ``at`` s (default: its last scan) into the PNG ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    msgs = read(bag)
    t0 = msgs["/cmd_vel"][0][0]
    scans = msgs["/scan"]
    t_at = scans[-1][0] if at is None else t0 + int(round(at * 1e9))
    statics = {tf.child_frame_id: (tf.header.frame_id, (tf.transform.translation.x,
                                                       tf.transform.translation.y,
                                                       _yaw(tf.transform.rotation)))
               for _, m in msgs["/tf_static"] for tf in m.transforms}
    fig, ax = plt.subplots(figsize=(8, 8), dpi=110)
    for _, m in msgs["/ground_truth/walls"]:
        pts = np.array([(p.x, p.y) for p in m.markers[0].points]).reshape(-1, 2, 2)
        for seg in pts:
            ax.plot(seg[:, 0], seg[:, 1], color="0.6", lw=3, zorder=1)
    truth = np.array([(m.pose.pose.position.x, m.pose.pose.position.y)
                      for t, m in msgs["/ground_truth/odom"] if t <= t_at])
    ax.plot(truth[:, 0], truth[:, 1], color="tab:green", lw=2, label="truth/base_link",
            zorder=3)
    if "map" in statics:
        world_map = statics["map"][1]
        poses = [(t, (m.pose.pose.position.x, m.pose.pose.position.y,
                      _yaw(m.pose.pose.orientation))) for t, m in msgs["/slam/pose"]
                 if t <= t_at]
        est = _apply(world_map, [p[1][:2] for p in poses])
        ax.plot(est[:, 0], est[:, 1], "--", color="tab:red", lw=1.5,
                label="/slam/pose (base_link in map)", zorder=4)

        def latest(topic):
            items = [m for t, m in msgs[topic] if t <= t_at]
            return items[-1] if items else None

        smap = latest("/slam/map")
        styles = {"walls": ("k", "-", 2.0), "corner_ellipses": ("tab:purple", "-", 0.8)}
        for mk in (smap.markers if smap is not None else []):
            pts = np.array([(p.x, p.y) for p in mk.points]).reshape(-1, 2)
            if not len(pts):
                continue
            w = _apply(world_map, pts)
            if mk.ns in styles:
                color, ls, lw = styles[mk.ns]
                for seg in w.reshape(-1, 2, 2):
                    ax.plot(seg[:, 0], seg[:, 1], ls, color=color, lw=lw, zorder=5)
            else:
                ax.plot(w[:, 0], w[:, 1], "o", color="tab:cyan", ms=5, zorder=5)
        door = latest("/doorway")
        for mk in (door.markers if door is not None else []):
            if mk.ns == "door":
                d = _apply(world_map, [(mk.pose.position.x, mk.pose.position.y)])[0]
                ax.plot(*d, "*", color="tab:purple", ms=14, zorder=6, label="/doorway")
            elif mk.ns == "door_ellipse":
                w = _apply(world_map, [(p.x, p.y) for p in mk.points])
                for seg in w.reshape(-1, 2, 2):
                    ax.plot(seg[:, 0], seg[:, 1], color="tab:purple", lw=1.2, zorder=6)
        plan = latest("/plan")
        if plan is not None and plan.poses:
            w = _apply(world_map, [(p.pose.position.x, p.pose.position.y) for p in plan.poses])
            ax.plot(w[:, 0], w[:, 1], color="tab:blue", lw=1.5, label="/plan", zorder=5)
        if poses:
            base = _compose(world_map, poses[-1][1])
            laser = _compose(base, statics["laser"][1])
            scan = next(m for t, m in reversed(scans) if t <= t_at)
            r = np.asarray(scan.ranges, float)
            a = scan.angle_min + scan.angle_increment * np.arange(r.size)
            ok = np.isfinite(r)
            hits = _apply(laser, np.column_stack((r[ok] * np.cos(a[ok]), r[ok] * np.sin(a[ok]))))
            ax.plot(hits[:, 0], hits[:, 1], ".", color="#e02020", ms=3, label="/scan", zorder=7)
            for k, color in ((0, "r"), (1, "g")):
                tip = _apply(base, [(0.4 * (k == 0), 0.4 * (k == 1))])[0]
                ax.plot([base[0], tip[0]], [base[1], tip[1]], color=color, lw=2, zorder=8)
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_xlabel("world x (m)")
    ax.set_ylabel("world y (m)")
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(f"{Path(bag).name} at t = {(t_at - t0) / 1e9:.1f} s — a preview drawn with "
                 "matplotlib\nfrom the bag's messages, NOT a Foxglove screenshot", fontsize=10)
    from wheelchair_twin.twin.atomic import atomic_write

    with atomic_write(out, "wb") as fh:
        fig.savefig(fh, format="png", bbox_inches="tight")
    plt.close(fig)
    return Path(out)


def main(argv: list[str] | None = None) -> int:  # pragma: no cover - a maintenance tool
    args = sys.argv[1:] if argv is None else argv
    if len(args) not in (2, 3):
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        return 2
    render(args[0], args[1], float(args[2]) if len(args) == 3 else None)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
