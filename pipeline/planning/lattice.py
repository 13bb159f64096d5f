"""A search over the chair's own motions, for when no frontier plan keeps the whole chair
clear: a person standing for good on the doorway's axis before or beyond it.

The frontier planner (paper Algorithm 1) and its detours (:mod:`.around`) make paths for
h that end in the straight crossing along the doorway's normal; with a person standing
1–2 m before the door on its axis, or just beyond it, no such path keeps the person
margin, although the chair could come in at a slant and straighten only in the doorway,
or turn aside right after it. This module finds such motions.

**Search.** Hybrid A* (Dolgov, Thrun, Montemerlo & Diebel, 2010) over the axle's pose
(x, y, ψ): from the chair's pose now, motion primitives of the differential drive —
forward arcs of ``step`` m at curvatures ``curvatures`` (1/m) and, before it drives off,
turns in place by ``turn`` rad (one way; mid-path a turn in place would kink h's path:
h swings sideways) — each kept when the chair's rectangle keeps every margin along it (the
swept-footprint kernel of :mod:`.footprint`, on poses ``sample`` m apart, the people at
the times a nominal ``speed`` would bring the chair there), expanded in order of cost
(length, plus ``turn_cost`` per in-place turn, plus ``curve_cost`` per metre of curving,
plus ``near_cost`` per metre driven with less than ``near`` m of slack) plus a heuristic
(the axle's distance to the doorway's centre and on to the goal depth beyond it). A
cell of ``cell`` m and 2π/``headings`` rad keeps the first (cheapest) pose that reached
it. The goal: every corner of the rectangle at least ``depth`` m beyond the door line
(as far as the straight crossing's end puts the rear), the axle within ``lateral`` m of
the doorway's axis. The search looks within ``margin_box`` m of the chair, the doorway
and the goal, for at most ``max_expansions`` poses.

**Only into what the laser sees.** The rooms the memory holds are the walls and people it
saw; free space it never saw is not known to be free (a person standing beside the chair
since the start, behind the laser's line, is in no memory). So along every arc of the
first ``commit`` m driven, the rectangle's front edge (its two corners and its middle)
must stay inside what the current scan sees — nearer than the return of its beam — or
inside the chair's footprint now: the rest of the body follows where the front edge
went. Beyond that the plan may run into space not seen yet (behind the door wall, beyond
a person): the laser sees it before the front edge gets there, and the loop tests the
trajectory against the memory of every new scan and stops or replans, the known-free
prefix and optimistic rest of planners in unknown space (Tordesillas et al., FASTER,
2019). ``commit`` (1.5 m) is well over the stopping distance at the doorway's slow speed.
Turns in place at the start are tested against the memory only, as the loop's own
search turn is, and drive nothing towards ``commit``.

**Into a trajectory.** h = axle + a (cos ψ, sin ψ) along the motions (paper eq. 1; the
heading equation of :mod:`.footprint` gives back the same poses from h's path), taken
every ``node_spacing`` m of h's travel as the nodes of the usual C² spline and time law
(:func:`.trajectory.build_trajectory`). The plan is then tested like every other one.
Reversing is left out: the controller tracks h ahead of the axle, which a chair driving
backwards does not follow stably.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

from wheelchair_twin.pipeline.kernels import kernel
from wheelchair_twin.pipeline.planning.footprint import Body, Obstacles, moves_conflict, prepared


@dataclass(frozen=True)
class LatticeParams:
    """The search's settings (module doc); lengths in m, angles in rad."""

    step: float = 0.25
    curvatures: tuple[float, ...] = (0.0, 1.0, -1.0, 2.0, -2.0)
    turn: float = math.pi / 8
    sample: float = 0.05
    cell: float = 0.1
    headings: int = 32
    speed: float = 0.4
    turn_cost: float = 0.3
    curve_cost: float = 0.2
    near: float = 0.1
    near_cost: float = 2.0
    depth: float = 0.45
    lateral: float = 1.0
    margin_box: float = 2.0
    max_expansions: int = 10000
    node_spacing: float = 0.2
    commit: float = 1.5  # m driven whose front edge must lie in the view (module doc)


def _arc(x: float, y: float, psi: float, kappa: float, length: float,
         n: int) -> np.ndarray:
    """(n, 3) poses along a forward arc of ``length`` at curvature ``kappa`` from (x, y, ψ),
    the first one step in."""
    s = length * np.arange(1, n + 1) / n
    if abs(kappa) < 1e-9:
        return np.column_stack((x + s * math.cos(psi), y + s * math.sin(psi),
                                np.full(n, psi)))
    p = psi + kappa * s
    return np.column_stack((x + (np.sin(p) - math.sin(psi)) / kappa,
                            y - (np.cos(p) - math.cos(psi)) / kappa, p))


def _spin(x: float, y: float, psi: float, dpsi: float, n: int) -> np.ndarray:
    """(n, 3) poses of a turn in place by ``dpsi``."""
    p = psi + dpsi * np.arange(1, n + 1) / n
    return np.column_stack((np.full(n, x), np.full(n, y), p))


def search(pose: np.ndarray, door: np.ndarray, normal: np.ndarray, body: Body,
           obstacles: Obstacles, t0: float, spare: float = 0.0,
           params: LatticeParams = LatticeParams(),
           view: View | None = None, turn_first: bool = True) -> np.ndarray | None:
    """Axle poses (k, 3), ``params.sample`` m apart, from ``pose`` (axle x, y, ψ) to a
    goal pose beyond the doorway (module doc), every one keeping the margins of
    ``obstacles`` (+ ``spare``) and, given the scan's ``view``, driving only into what
    it sees; None when the search finds none. ``turn_first`` False: no turn in place at
    all (a chair that is moving cannot start with one: h would have to stop and swing
    sideways, and the controller answers with a reverse command)."""
    p = params
    x0, y0, psi0 = (float(v) for v in pose)
    door = np.asarray(door, float)
    n = np.asarray(normal, float) / math.hypot(*normal)
    side = np.array([-n[1], n[0]])
    goal_axle = door + (p.depth + body.rear) * n  # the nearest axle position of a goal
    pts = np.array([[x0, y0], door - 0.5 * n, goal_axle + p.lateral * side,
                    goal_axle - p.lateral * side, goal_axle + 0.5 * n])
    lo = pts.min(axis=0) - p.margin_box
    hi = pts.max(axis=0) + p.margin_box
    region = np.array([[lo[0], lo[1], 0.0], [hi[0], hi[1], 0.0]])
    inputs = prepared(np.array([[x0, y0, psi0]]), np.array([t0]), body, obstacles,
                      spare=spare, region=region)
    rel, lengths, costs, spins = _moves(body, p)
    if not turn_first:
        arcs = spins == 0.0
        rel, lengths, costs, spins = (np.ascontiguousarray(v[arcs])
                                      for v in (rel, lengths, costs, spins))
    travel = np.where(spins != 0.0, p.turn * body.a, lengths)  # m, for the people's times
    px, py, pm, q = inputs
    if view is None:  # nothing to stay inside of: everything counts as seen
        view = View(x0, y0, psi0, -math.pi, 2.0 * math.pi, np.full(2, np.inf))
    goal, parent, move, xs, ys, ps = _astar(
        x0, y0, psi0, door, n, side, p.depth, p.lateral, body.rear, body.front, body.half,
        lo, hi, p.cell, p.headings, rel, costs, spins, travel, p.speed, p.near,
        p.near_cost * np.maximum(lengths, p.sample), px, py, pm, q, float(t0),
        float(obstacles.t), float(obstacles.horizon), float(obstacles.growth),
        p.max_expansions, float(p.commit), float(view.x), float(view.y), float(view.psi),
        float(view.first), float(view.step),
        np.ascontiguousarray(np.nan_to_num(view.ranges, nan=0.0)))
    if goal < 0:
        return None
    chain = []
    i = goal
    while i > 0:
        chain.append(i)
        i = parent[i]
    parts = [np.array([[x0, y0, psi0]])]
    for i in chain[::-1]:
        x, y, psi = xs[parent[i]], ys[parent[i]], ps[parent[i]]
        c, s = math.cos(psi), math.sin(psi)
        r = rel[move[i]]
        parts.append(np.column_stack((x + c * r[:, 0] - s * r[:, 1],
                                      y + s * r[:, 0] + c * r[:, 1], psi + r[:, 2])))
    poses = np.vstack(parts)
    keep = np.concatenate(([True], np.any(np.abs(np.diff(poses, axis=0)) > 1e-12, axis=1)))
    return poses[keep]


@kernel
def _astar(x0, y0, psi0, door, n, side, depth, lateral, rear, front, half, lo, hi, cell,
           headings, rel, costs, spins, travel, speed, near, near_cost, px, py, pm, q, t0, t_obs,
           horizon, growth, max_expansions, commit, vx, vy, vpsi, a0, da, ranges):
    """The search of :func:`search` (module doc) on arrays: returns the goal node (−1:
    none), each node's parent and move, and the nodes' poses. A move m from node i takes
    place ``(travel so far + travel[m]) / speed`` s after ``t0`` (the people's
    predictions)."""
    n_moves = rel.shape[0]
    nxc = int((hi[0] - lo[0]) / cell) + 1
    nyc = int((hi[1] - lo[1]) / cell) + 1
    closed = np.zeros((nxc, nyc, headings), np.bool_)
    cap = max_expansions * n_moves + 1
    xs, ys, ps, gs, ls = np.empty(cap), np.empty(cap), np.empty(cap), np.empty(cap), \
        np.empty(cap)
    parent = np.full(cap, -1, np.int64)
    move = np.full(cap, -1, np.int64)
    last = np.zeros(cap)
    driven = np.zeros(cap)  # m the axle drove (arcs; turns in place drive none)
    xs[0], ys[0], ps[0], gs[0], ls[0] = x0, y0, psi0, 0.0, 0.0
    count = 1
    cx = np.array([-rear, -rear, front, front])
    cy = np.array([-half, half, -half, half])
    two_pi = 2.0 * math.pi
    heap = [(_to_goal(x0, y0, door, n, depth + rear), 0)]
    expansions = 0
    while len(heap) > 0 and expansions < max_expansions:
        _, i = heapq.heappop(heap)
        x, y, psi = xs[i], ys[i], ps[i]
        ix, iy = int((x - lo[0]) / cell), int((y - lo[1]) / cell)
        ik = int(round((psi % two_pi) / two_pi * headings)) % headings
        if closed[ix, iy, ik]:
            continue
        closed[ix, iy, ik] = True
        expansions += 1
        c, s = math.cos(psi), math.sin(psi)
        deepest = 1e9
        for k in range(4):
            wx = x + c * cx[k] - s * cy[k]
            wy = y + s * cx[k] + c * cy[k]
            along = (wx - door[0]) * n[0] + (wy - door[1]) * n[1]
            if along < deepest:
                deepest = along
        if deepest >= depth and abs((x - door[0]) * side[0] + (y - door[1]) * side[1]) \
                <= lateral:
            return i, parent[:count], move[:count], xs[:count], ys[:count], ps[:count]
        hit, slack = moves_conflict(x, y, psi, rel, (ls[i] + travel) / speed,
                                    t0, rear, front, half, px, py, pm, q, t_obs, horizon,
                                    growth)
        for m in range(n_moves):
            if hit[m] == 1:
                continue
            if spins[m] == 0.0 and driven[i] < commit and not _leads_into_view(
                    x, y, psi, rel[m], rear, front, half, x0, y0, psi0, vx, vy, vpsi, a0,
                    da, ranges):
                continue
            # turns in place only before the chair drives off, and never back
            if spins[m] != 0.0 and (last[i] * spins[m] < 0.0 or (i > 0 and last[i] == 0.0)):
                continue
            dx, dy, dpsi = rel[m, -1, 0], rel[m, -1, 1], rel[m, -1, 2]
            nx_, ny_, npsi = x + c * dx - s * dy, y + s * dx + c * dy, psi + dpsi
            if not (lo[0] <= nx_ < hi[0] and lo[1] <= ny_ < hi[1]):
                continue
            jx, jy = int((nx_ - lo[0]) / cell), int((ny_ - lo[1]) / cell)
            jk = int(round((npsi % two_pi) / two_pi * headings)) % headings
            if closed[jx, jy, jk]:
                continue
            cost = costs[m]
            if slack[m] < near:
                cost += near_cost[m] * (near - slack[m])
            xs[count], ys[count], ps[count], gs[count] = nx_, ny_, npsi, gs[i] + cost
            ls[count] = ls[i] + travel[m]
            driven[count] = driven[i] + (travel[m] if spins[m] == 0.0 else 0.0)
            parent[count], move[count], last[count] = i, m, spins[m]
            heapq.heappush(heap, (gs[count] + _to_goal(nx_, ny_, door, n, depth + rear),
                                  count))
            count += 1
    return -1, parent[:count], move[:count], xs[:count], ys[:count], ps[:count]


@kernel
def _leads_into_view(x, y, psi, rel, rear, front, half, x0, y0, psi0, vx, vy, vpsi, a0,
                     da, ranges):
    """Does the front edge of the rectangle (its corners and middle) stay, at every pose
    of the move ``rel`` from the axle pose (x, y, ψ), inside what the laser sees from (vx, vy)
    with heading ``vpsi`` (beams from ``a0`` every ``da``; a point counts as seen when it is
    nearer than its beam's return, 2 cm to spare) or inside the chair's start
    footprint (grown by 5 cm)?"""
    c0, s0 = math.cos(psi0), math.sin(psi0)
    c, s = math.cos(psi), math.sin(psi)
    n = ranges.size
    for k in range(rel.shape[0]):
        ax = x + c * rel[k, 0] - s * rel[k, 1]
        ay = y + s * rel[k, 0] + c * rel[k, 1]
        cp, sp = math.cos(psi + rel[k, 2]), math.sin(psi + rel[k, 2])
        for side in (-1.0, 0.0, 1.0):
            px = ax + cp * front - sp * side * half
            py = ay + sp * front + cp * side * half
            lx = c0 * (px - x0) + s0 * (py - y0)
            ly = -s0 * (px - x0) + c0 * (py - y0)
            if -rear - 0.05 <= lx <= front + 0.05 and abs(ly) <= half + 0.05:
                continue
            dx, dy = px - vx, py - vy
            b = math.atan2(dy, dx) - vpsi
            b = (b + math.pi) % (2.0 * math.pi) - math.pi
            i = int(round((b - a0) / da))
            if i < 0 or i >= n:
                return False
            if math.sqrt(dx * dx + dy * dy) >= ranges[i] - 0.02:
                return False
    return True


@kernel
def _to_goal(x, y, door, n, reach):
    """The heuristic: the axle's way to the doorway's centre, then on to ``reach`` past
    the door line (0 once there)."""
    along = (x - door[0]) * n[0] + (y - door[1]) * n[1]
    if along < 0.0:
        return math.sqrt((x - door[0]) ** 2 + (y - door[1]) ** 2) + reach
    return max(0.0, reach - along)


@dataclass(frozen=True)
class View:
    """What the laser sees now: its origin (x, y) and heading ψ in the search's frame, its
    beams from ``first`` every ``step`` rad, and their ``ranges`` (inf: free out to the
    laser's range; nan, a dropout: nothing along that beam counts as seen)."""

    x: float
    y: float
    psi: float
    first: float
    step: float
    ranges: np.ndarray

    @classmethod
    def of(cls, scan, axle: np.ndarray) -> View:
        """The view of ``scan`` taken with the axle at ``axle`` (x, y, ψ)."""
        x, y, psi = (float(v) for v in axle)
        c, s = math.cos(psi), math.sin(psi)
        mx, my = (float(v) for v in scan.mount)
        ang = np.asarray(scan.angles, float)
        return cls(x + c * mx - s * my, y + s * mx + c * my, psi, float(ang[0]),
                   float((ang[-1] - ang[0]) / max(len(ang) - 1, 1)),
                   np.asarray(scan.ranges, float))


def _moves(body: Body, p: LatticeParams):
    """The motion primitives in the frame of the pose they start from: poses (moves,
    samples, 3), path lengths, costs and turn-in-place signs (module doc)."""
    n_arc = max(1, int(round(p.step / p.sample)))
    n_spin = max(1, int(math.ceil(p.turn * body.reach / p.sample)))
    n = max(n_arc, n_spin)
    rel, lengths, costs, spins = [], [], [], []
    for kappa in p.curvatures:
        a = _arc(0.0, 0.0, 0.0, kappa, p.step, n_arc)
        rel.append(np.vstack([a, np.repeat(a[-1:], n - n_arc, axis=0)]))
        lengths.append(p.step)
        costs.append(p.step * (1.0 + p.curve_cost * abs(kappa)))
        spins.append(0.0)
    for sign in (1.0, -1.0):
        a = _spin(0.0, 0.0, 0.0, sign * p.turn, n_spin)
        rel.append(np.vstack([a, np.repeat(a[-1:], n - n_spin, axis=0)]))
        lengths.append(0.0)
        costs.append(p.turn_cost)
        spins.append(sign)
    return (np.ascontiguousarray(np.array(rel)), np.array(lengths), np.array(costs),
            np.array(spins))


def h_nodes(poses: np.ndarray, a: float, spacing: float) -> np.ndarray:
    """Points of h (paper eq. 1: axle + a (cos ψ, sin ψ)) along ``poses``, every
    ``spacing`` m of h's travel after the first, the last one included."""
    h = poses[:, :2] + a * np.column_stack((np.cos(poses[:, 2]), np.sin(poses[:, 2])))
    s = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(h, axis=0).T))))
    if s[-1] < 1e-6:
        return h[-1:]
    marks = np.arange(spacing, s[-1], spacing)
    if not len(marks) or s[-1] - marks[-1] > 0.5 * spacing:
        marks = np.append(marks, s[-1])
    else:
        marks[-1] = s[-1]
    return np.column_stack((np.interp(marks, s, h[:, 0]), np.interp(marks, s, h[:, 1])))
