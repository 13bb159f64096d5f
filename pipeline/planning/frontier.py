"""Frontier-point path planner to a doorway (paper §II-C, Algorithm 1, Fig. 4–5).

Algorithm 1, as implemented here (laser frame = chair frame shifted by ``Scan.mount``):

1. δ = distance from the laser to the first node the frontier search starts from (the
   doorway's middle point, or the start of the straight approach to it, step 3).
2. For ranges ρ_k = δ − kΔd, k = 1, 2, … while ρ_k ≥ r_min (paper: Δd = 0.2 m, last
   node 0.5 m from the chair): the *frontier points* at ρ_k are the points ρ_k·(cos α_i,
   sin α_i) of the beams i whose return lies beyond ρ_k (``inf`` = no return, REP 117),
   here beyond ρ_k + c_r so that the node also keeps a radial clearance c_r.
3. Angle-windowed search (Fig. 4.c): a window of W(ρ) consecutive beams, W a *linear*
   function of ρ, must be all frontier; the node is the mean point of the window
   (Fig. 4.a). Of all windows (sliding by one beam, a finer version of the paper's
   ``for window = 1:WSD:181``) the one whose mean is closest to the previous node wins.
   W(ρ) is the chord of the exact beam count W*(ρ) = 2 atan(w/2ρ)/Δα + 1 that spans the
   chair width w (+ margin) at range ρ, between ρ = r_min and ρ = δ. W* is convex in ρ,
   so the chord lies above it: the window always covers at least the chair's width.
4. Nodes are converted to the global (SLAM) frame with the pose of h.

Beyond the paper (which stopped the control point at the doorway's midpoint):

* the doorway is crossed along its normal n (given, or fitted to the scan points around
  the midpoint): a straight approach of up to ``approach`` metres before the door line and
  an extension ``beyond`` (1.15 m) after it. The chair's footprint runs from 0.25 m behind
  the axle to 0.75 m ahead, h is 0.7 m ahead: the rear is 0.95 m behind h, so h must pass
  ≥ 0.95 m beyond the door line (+ margin) before the whole chair has crossed. When
  something (a person) stands on that extension but not in the doorway, the path leaves
  the doorway straight and then turns aside, deep enough for the turned chair's rear
  (:meth:`FrontierPlanner._exit`);
* ``blocked``: if the doorway corridor (door point, extension or exit, the shortest approach) has
  less than half the chair width (+ margin) of clearance to the scan points (a person in
  the doorway), if no frontier window exists over a stretch longer than ``max_gap``, or
  if the spline comes closer than half the chair width to a scan point, ``plan`` returns
  a ``Path`` with ``blocked=True`` and a reason; the loop waits (stops safely) and
  replans. It never pushes through.

NaN beams (dropouts) take the smaller of their nearest valid neighbours (conservative).
Everything per range is vectorised over the beams (``plan_ms`` of ``wheelchair-twin bench``
times one plan).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from wheelchair_twin.pipeline.planning.trajectory import (
    DesiredState,
    Limits,
    Trajectory,
    build_trajectory,
)
from wheelchair_twin.twin.observation import Scan


@dataclass
class PlannerParams:
    """Parameters of the frontier planner (m unless noted).

    Attributes:
        delta_d: Δd, node spacing along the laser range (paper: 0.2 m).
        r_min: range of the last frontier node (paper: 0.5 m).
        chair_width: overall width of the chair (twin: 0.62 m).
        margin: added to the chair width for the window and the clearance checks.
        approach: straight approach along the door normal before the door line.
        beyond: how far h goes past the door line (footprint rear 0.95 m behind h).
        max_gap: the longest stretch of ranges without a frontier window before the path
            is declared blocked.
        a: control point ahead of the axle (paper §III: 0.7 m).
        door_fit_radius: scan points within this of the midpoint fit the door line.
        rear: the chair's footprint behind the axle (twin: 0.25 m).
        exit_bends: angles (rad) to the door normal at which the path may leave the
            doorway when something stands on the straight extension (:meth:`_exit`).
    """

    delta_d: float = 0.2
    r_min: float = 0.5
    chair_width: float = 0.62
    margin: float = 0.1
    approach: float = 0.8
    beyond: float = 1.15
    max_gap: float = 0.6
    a: float = 0.7
    door_fit_radius: float = 1.0
    rear: float = 0.25
    exit_bends: tuple[float, ...] = (0.35, 0.7, 1.05)

    @property
    def half_width(self) -> float:
        return 0.5 * self.chair_width


@dataclass
class Path:
    """A planned path, global frame.

    Attributes:
        nodes: (k, 2) nodes in travel order: frontier nodes (nearest the chair first),
            approach points, the doorway midpoint (``nodes[door_index]``), the extension.
        door_index: index of the doorway midpoint in ``nodes``.
        door: (2,) doorway midpoint; normal: (2,) unit door normal, pointing through.
        blocked: True when no safe path exists now (the loop must wait / stop).
        reason: why blocked ("" otherwise).
        trajectory: the time-parametrised spline (None when blocked).
        frontier_nodes: (m, 2) the frontier nodes in generation order (from the door back).
        patient: passes the swept-footprint test only without its hysteresis spare, as
            a chair that has waited tests (:mod:`.around`, patience): following it
            does not end the blockage.
    """

    nodes: np.ndarray
    door_index: int
    door: np.ndarray
    normal: np.ndarray
    blocked: bool = False
    reason: str = ""
    trajectory: Trajectory | None = None
    frontier_nodes: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    patient: bool = False

    def reached_first_node(self, h: np.ndarray, tol: float = 0.2) -> bool:
        """True when h is within ``tol`` of the node nearest the chair (replan then)."""
        return bool(len(self.nodes)) and float(np.hypot(*(self.nodes[0] - h))) <= tol


def _rot(psi: float) -> np.ndarray:
    c, s = np.cos(psi), np.sin(psi)
    return np.array([[c, -s], [s, c]])


def _fill_nan(r: np.ndarray) -> np.ndarray:
    """NaN beams take the smaller of the nearest valid neighbours on each side."""
    r = np.asarray(r, float).copy()
    bad = np.isnan(r)
    if not bad.any():
        return r
    if bad.all():
        return np.zeros_like(r)
    idx = np.arange(r.size)
    left = np.maximum.accumulate(np.where(~bad, idx, -1))
    right = np.minimum.accumulate(np.where(~bad, idx, r.size)[::-1])[::-1]
    lv = np.where(left >= 0, r[np.clip(left, 0, None)], np.inf)
    rv = np.where(right < r.size, r[np.clip(right, None, r.size - 1)], np.inf)
    r[bad] = np.minimum(lv, rv)[bad]
    return r


def _clearance(q: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Distance from each query point (k, 2) to the nearest scan point (m, 2)."""
    if len(pts) == 0:
        return np.full(len(q), np.inf)
    d = q[:, None, :] - pts[None, :, :]
    return np.sqrt(np.min(np.einsum("kmi,kmi->km", d, d), axis=1))


def window_size(rho: np.ndarray, r_lo: float, r_hi: float, width: float, dalpha: float):
    """Linear beam-count W(ρ): the chord of W*(ρ) = 2 atan(width/2ρ)/Δα + 1 on [r_lo, r_hi]."""
    def exact(r):
        return 2 * np.arctan(width / (2 * r)) / dalpha + 1

    if r_hi - r_lo < 1e-9:
        w = exact(np.asarray(rho, float))
    else:
        w0, w1 = exact(r_lo), exact(r_hi)
        w = w0 + (w1 - w0) * (np.asarray(rho, float) - r_lo) / (r_hi - r_lo)
    return np.ceil(w - 1e-9).astype(int)


class FrontierPlanner:
    """Frontier-point planner (Algorithm 1) with a door crossing and a C² trajectory.

    Args:
        params: ``PlannerParams``.
        limits: ``pipeline.planning.trajectory.Limits`` for the time law.
    """

    def __init__(self, params: PlannerParams | None = None, limits: Limits | None = None):
        self.params = params or PlannerParams()
        self.limits = limits or Limits()

    def plan(
        self,
        scan: Scan,
        pose_h: np.ndarray,
        door: np.ndarray,
        door_normal: np.ndarray | None = None,
        start: DesiredState | None = None,
        t0: float = 0.0,
        slow_points: np.ndarray | None = None,
    ) -> Path:
        """Plan from the chair to and through the doorway.

        Args:
            scan: the laser scan (chair-frame fan shifted by ``scan.mount``).
            pose_h: (x, y, ψ) of the control point h, global (SLAM) frame.
            door: (2,) doorway midpoint, global frame.
            door_normal: (2,) door-line normal, global; fitted to the scan when None.
            start: desired state to continue from (replanning without stopping); the
                trajectory starts at h at rest when None.
            t0: absolute start time of the trajectory (s).
            slow_points: (m, 2) more points (people, global) around which, as around the
                doorway, the trajectory keeps to ``limits.v_slow``.
        """
        p = self.params
        x, y, psi = (float(v) for v in pose_h)
        R = _rot(psi)
        axle = np.array([x, y]) - p.a * np.array([np.cos(psi), np.sin(psi)])
        origin = axle + R @ np.asarray(scan.mount, float)  # laser origin, global

        def to_local(g):
            return (np.asarray(g, float) - origin) @ R

        def to_global(q):
            return origin + np.asarray(q, float) @ R.T

        ranges = _fill_nan(scan.ranges)
        ang = np.asarray(scan.angles, float)
        finite = np.isfinite(ranges)
        pts = np.column_stack((ranges[finite] * np.cos(ang[finite]),
                               ranges[finite] * np.sin(ang[finite])))
        D = to_local(door)
        n = self._normal(D, pts, None if door_normal is None else np.asarray(door_normal) @ R)
        hw = p.half_width + 0.5 * p.margin
        path = Path(np.zeros((0, 2)), 0, np.asarray(door, float), n @ R.T)

        # doorway corridor: the door point and the extension beyond it
        ext = self._exit(D, n, pts, hw)
        if ext is None:
            path.blocked, path.reason = True, "doorway not traversable (clearance)"
            return path
        # straight approach, as long as it is clear, ahead of r_min and ahead of h along
        # the normal (an approach that starts behind h would fold the path back on
        # itself: a cusp the time law can only take by reversing)
        h_local = to_local(np.array([x, y]) if start is None else start.h)
        approach = np.zeros((0, 2))
        for length in np.arange(p.approach, -1e-9, -p.delta_d):
            k = int(round(length / p.delta_d))
            cand = D - np.outer(np.arange(k, 0, -1) * p.delta_d, n)  # far → near the door
            if k == 0:
                approach = cand
                break
            if (np.hypot(*cand[0]) >= p.r_min + p.delta_d
                    and (cand[0] - h_local) @ n >= p.delta_d
                    and np.all(_clearance(cand, pts) >= hw)):
                approach = cand
                break
        first = approach[0] if len(approach) else D

        frontier, reason = self._frontier(first, ranges, ang, hw)
        if reason:
            path.blocked, path.reason = True, reason
            return path
        local = np.vstack([frontier[::-1], approach, D, ext])
        path.nodes = to_global(local)
        path.door_index = len(frontier) + len(approach)
        path.frontier_nodes = to_global(frontier) if len(frontier) else np.zeros((0, 2))

        h0 = np.array([x, y]) if start is None else np.asarray(start.h, float)
        traj = build_trajectory(
            np.vstack([h0, path.nodes]),
            self.limits,
            t0=t0,
            start=start,
            heading=psi,
            slow_points=np.vstack([np.asarray(door, float)[None, :],
                                   np.zeros((0, 2)) if slow_points is None
                                   else np.asarray(slow_points, float).reshape(-1, 2)]),
        )
        # the spline itself must keep half the chair width from every scan point
        ss = np.linspace(0.0, traj.spline.x[-1], max(10, int(traj.length / 0.05)))
        if np.any(_clearance(to_local(traj.spline(ss)), pts) < p.half_width):
            path.blocked, path.reason = True, "no clear path (spline clearance)"
            return path
        path.trajectory = traj
        return path

    # ---- pieces ------------------------------------------------------------------------
    def _exit(self, D: np.ndarray, n: np.ndarray, pts: np.ndarray,
              hw: float) -> np.ndarray | None:
        """The nodes after the door point (laser frame), or None when the doorway is not
        traversable: the straight extension of ``beyond`` along n when its nodes (and the
        door point) keep ``hw`` from every scan point; else an exit that turns aside.

        A person standing just beyond the doorway, near its axis, blocks the straight
        extension though the chair could turn aside once through. The exit keeps the
        straight nodes that are clear (at least one), then heads off at an angle β of
        ``exit_bends`` to n (the gentlest first, each on the side away from what blocks
        the straight way first), until h is deep enough that the chair's rear, turned
        by β, is as far past the door line as the straight crossing puts it:
        depth(h) ≥ (beyond − a − rear) + (a + rear) cos β + (w/2) sin β. The first exit
        whose nodes keep ``hw`` is taken; the swept-footprint test of every plan
        (:mod:`.around`) decides whether the whole chair clears the jambs in the turn."""
        p = self.params
        k = int(round(p.beyond / p.delta_d))
        straight = D + np.outer(np.arange(1, k + 1) * p.delta_d, n)
        straight[-1] = D + p.beyond * n
        ok = _clearance(np.vstack([D, straight]), pts) >= hw
        if ok.all():
            return straight
        clear = int(np.argmin(ok)) - 1  # straight nodes clear before the first blocked one
        if clear < 1:
            return None
        side = np.array([-n[1], n[0]])
        first_blocked = straight[clear]
        culprit = pts[int(np.argmin(np.hypot(*(pts - first_blocked).T)))]
        away = -1.0 if (culprit - D) @ side > 0.0 else 1.0
        tail = p.a + p.rear
        rear_depth = p.beyond - tail  # the straight crossing's rear past the door line
        for beta in p.exit_bends:
            need = rear_depth + tail * math.cos(beta) + p.half_width * math.sin(beta)
            for sign in (away, -away):
                d = math.cos(beta) * n + sign * math.sin(beta) * side
                for m in range(clear, 0, -1):  # the longest straight part first
                    run = (need - m * p.delta_d) / math.cos(beta)
                    if run <= 0.0:
                        continue
                    j = np.arange(1, int(math.ceil(run / p.delta_d)) + 1) * p.delta_d
                    j[-1] = run
                    cand = np.vstack([straight[:m], straight[m - 1] + np.outer(j, d)])
                    if np.all(_clearance(cand, pts) >= hw):
                        return cand
        return None

    def _normal(self, D: np.ndarray, pts: np.ndarray, given: np.ndarray | None) -> np.ndarray:
        """Unit door normal in the laser frame, pointing away from the laser."""
        if given is not None:
            n = given / np.hypot(*given)
        else:
            near = pts[np.hypot(*(pts - D).T) <= self.params.door_fit_radius]
            if len(near) >= 3:
                c = near - near.mean(axis=0)
                _, _, vt = np.linalg.svd(c, full_matrices=False)
                n = np.array([-vt[0, 1], vt[0, 0]])  # perpendicular to the door line
            else:
                n = D / max(np.hypot(*D), 1e-9)
        return n if n @ D >= 0 else -n

    def _frontier(self, first, ranges, ang, hw):
        """Frontier nodes from ``first`` back to r_min (Algorithm 1, ii–ix)."""
        p = self.params
        delta = float(np.hypot(*first))
        rhos = delta - p.delta_d * np.arange(1, int(np.floor((delta - p.r_min) / p.delta_d)) + 1)
        if rhos.size == 0:
            return np.zeros((0, 2)), ""
        dalpha = float(np.mean(np.diff(ang)))
        W = window_size(rhos, p.r_min, delta, p.chair_width + p.margin, dalpha)
        free_all = ranges[None, :] > (rhos[:, None] + hw)  # (k, n) frontier masks
        c, s = np.cos(ang), np.sin(ang)
        cs = np.concatenate([[0.0], np.cumsum(c)])
        ss = np.concatenate([[0.0], np.cumsum(s)])
        nodes, prev, gap = [], np.asarray(first, float), 0.0
        nb = ang.size
        for rho, w, free in zip(rhos, W, free_all, strict=True):
            w = int(min(max(w, 1), nb))
            cf = np.concatenate([[0], np.cumsum(free)])
            ok = (cf[w:] - cf[:-w]) == w  # window starting at beam i all frontier
            if not ok.any():
                gap += p.delta_d
                if gap > p.max_gap:
                    return np.zeros((0, 2)), f"no frontier window at range {rho:.2f} m"
                continue
            gap = 0.0
            i = np.nonzero(ok)[0]
            mean = rho * np.column_stack(((cs[i + w] - cs[i]) / w, (ss[i + w] - ss[i]) / w))
            best = mean[np.argmin(np.hypot(*(mean - prev).T))]
            nodes.append(best)
            prev = best
        return (np.array(nodes) if nodes else np.zeros((0, 2))), ""
