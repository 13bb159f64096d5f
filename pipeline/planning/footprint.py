"""The chair's swept footprint along a motion, tested against what the chair knows.

The planner's nodes and spline are made for the control point h (paper §II-C); the chair
is a rectangle around its axle, from ``rear`` behind it to ``front`` ahead, ``width``
wide, and the axle follows h the way a trailer follows its hitch. With h on the path
and a the distance of h ahead of the axle (paper Fig. 2, eq. 1), ḣ = J(ψ) ν gives

    ψ̇ = ω = (−sin ψ ẋ_h + cos ψ ẏ_h) / a,        axle = h − a (cos ψ, sin ψ),

so the heading along a path of h is the solution of this first-order equation from the
chair's heading now (:func:`headings`, midpoint steps of at most ``ds`` of h's travel).
A trajectory of h thus fixes the chair's poses, and the *swept footprint* is the union of
the rectangles at those poses.

The test (:func:`first_conflict`) asks, for every pose in time order, whether the
rectangle keeps its margin from

* every static point (walls, furniture, anything the obstacle memory holds, the current
  scan's returns): ``wall`` metres, ``jamb`` in the doorway's passage — its jambs, and
  a side wall it abuts wherever the chair runs beside it lined up with the doorway
  (:func:`passage_depth`): the doorway is the narrowest passage of the run, a 0.62 m
  chair in a 0.8 m door has 9 cm each side;
* every tracked person, predicted at the pose's time along its velocity (for at most
  ``horizon`` seconds, then held), grown with the prediction's age (up to the horizon)
  by the uncertainty of its velocity (its 1-σ, between ``growth`` and twice that:
  replanning every period, not the prediction, answers a person who sets off):
  ``person`` metres from the person's estimated outline.

It returns the first pose that breaks a margin (or −1) and the least slack seen, so the
loop knows where a path stops being free. The loop's look-ahead tests the braking
motion with the same function, the planner every plan and replan.

A plan is not driven to its end: the loop replans at each frontier node while h is
farther than ``stop_replanning_within`` from the door. The planner and the loop's test of
the current trajectory (:func:`first_conflict_until`) therefore hold the *static* points
only to the poses the chair drives before that stretch ends (:func:`static_reach`); a
later plan, made nearer, lined up with the doorway and with the doorway's far side in
view, is tested against them (a plan that starts within ``last_band`` of that stretch's
end — the last one — on all its poses). People are tested on every pose of every plan.
Without this a plan made far away and off the doorway's axis, which the replans at the
nodes would line up, failed at the jambs by millimetres, and a point remembered beyond
the doorway (where a person stood, not yet seen through) blocked the room from afar.

The inner loop is a compiled kernel (``pipeline.kernels``): poses × points, a few
thousand rectangle-point distances a call.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from wheelchair_twin.pipeline.kernels import as_f64, kernel


@dataclass(frozen=True)
class Clearance:
    """Margins of the swept-footprint test (m), and how people are predicted.

    Attributes:
        person: from a person's outline (default 0.2 m).
        wall: from static obstacles away from the doorway (default 0.05 m).
        jamb: from static obstacles in the doorway's passage: within ``jamb_radius`` of
            its axis, from where the chair's rear is when h enters the straight approach
            to where its front is when h stops beyond the door (:func:`passage_depth`):
            its jambs, and a side wall it abuts all along the approach.
        jamb_radius: m from the doorway's axis where ``jamb`` applies; the loop widens
            it to the detected doorway's half width + 0.25 m.
        horizon: s for which a person's velocity is extrapolated.
        growth: m/s by which a predicted person grows with the prediction's age, at
            least (a track's own rate is its velocity's 1-σ, up to twice this).
        spare: m added to every margin when a new plan is tested (hysteresis).
    """

    person: float = 0.2
    wall: float = 0.05
    jamb: float = 0.02
    jamb_radius: float = 0.8
    horizon: float = 2.0
    growth: float = 0.05
    spare: float = 0.05


@dataclass
class Obstacles:
    """What the test avoids, in the SLAM (global) frame.

    Attributes:
        points: (m, 2) static points.
        margins: (m,) each point's margin.
        people: (n, 6) tracked people: centre x, y, velocity x, y, radius, and the rate
            (m/s) at which their predicted outline grows (the velocity's 1-σ), at ``t``.
        t: time of the people's estimates (s).
        person_margin, horizon, growth: as :class:`Clearance`.
    """

    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    margins: np.ndarray = field(default_factory=lambda: np.zeros(0))
    people: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    t: float = 0.0
    person_margin: float = 0.2
    horizon: float = 2.0
    growth: float = 0.05

    def static_margins(self, door: np.ndarray | None, clearance: Clearance,
                       radius: float | None = None, normal: np.ndarray | None = None,
                       depth: float | tuple[float, float] = 1.2) -> None:
        """Set ``margins``: ``jamb`` near the doorway, ``wall`` elsewhere. Near means
        within ``radius`` of ``door``, or, given the door's ``normal`` (pointing
        through), within ``radius`` of the doorway's axis and from ``depth[0]`` before
        the door line to ``depth[1]`` beyond it (one number: both): the passage the
        whole chair is in while it crosses lined up with the doorway, a side wall the
        doorway abuts included (:func:`passage_depth`)."""
        m = np.full(len(self.points), clearance.wall)
        if door is not None and len(self.points):
            r = clearance.jamb_radius if radius is None else radius
            before, after = (depth, depth) if np.isscalar(depth) else depth
            rel = self.points - np.asarray(door, float)
            near = (rel ** 2).sum(axis=1) < r * r
            if normal is not None:
                n = np.asarray(normal, float)
                along, across = rel @ n, rel @ np.array([-n[1], n[0]])
                near |= (along > -before) & (along < after) & (np.abs(across) < r)
            m[near] = clearance.jamb
        self.margins = m


@dataclass(frozen=True)
class Body:
    """The chair's rectangle: ``rear`` (> 0) behind the axle, ``front`` ahead, ``half``
    its half width, and ``a`` the distance of h ahead of the axle (m)."""

    rear: float
    front: float
    half: float
    a: float

    @classmethod
    def of(cls, chair) -> Body:
        """From a :class:`twin.sim.ChairGeometry` (footprint = (rear x, front x))."""
        return cls(-float(chair.footprint[0]), float(chair.footprint[1]),
                   0.5 * float(chair.width), float(chair.control_point))

    @property
    def reach(self) -> float:
        """Farthest point of the rectangle from the axle."""
        return math.hypot(max(self.rear, self.front), self.half)


def passage_depth(body: Body, approach: float, beyond: float,
                  clearance: Clearance) -> tuple[float, float]:
    """(before, after): how far before and beyond the door line the points lie that the
    chair's rectangle comes within a margin of while h is on the straight crossing of
    the doorway (paper §II-C as extended in :mod:`.frontier`: ``approach`` m before the
    door line along its normal, ``beyond`` m after it).

    Along that stretch the chair is lined up with the doorway, its sides at the chair's
    half width from the axis, so whatever stands beside it there — the jambs, and a
    side wall the doorway abuts, which runs beside the whole approach (and, beyond the
    door, a wall in line with the jamb) — is as near as the jambs are and must be held
    to the same ``jamb`` margin: a 0.81 m door leaves a 0.62 m chair 9.5 cm each side,
    less than ``wall`` + ``spare``, so with the wall margin on the abutting wall no plan
    along the doorway's own axis would pass. With h at the start of the approach the
    rear is ``a + rear`` behind h; with h stopped beyond the door the front is
    ``front − a`` ahead of it; a point counts up to the largest margin (+ ``spare``)
    past either end."""
    reach = max(clearance.wall, clearance.jamb) + clearance.spare
    return (approach + body.a + body.rear + reach,
            beyond + max(body.front - body.a, 0.0) + reach)


@kernel
def _headings(hx, hy, psi0, a, ds):
    """ψ at each sample of h's path from ψ0 (module doc), midpoint steps ≤ ``ds``."""
    n = hx.size
    out = np.empty(n)
    if n == 0:
        return out
    psi = psi0
    out[0] = psi
    for k in range(1, n):
        dx, dy = hx[k] - hx[k - 1], hy[k] - hy[k - 1]
        step = math.sqrt(dx * dx + dy * dy)
        m = int(step / ds) + 1
        ex, ey = dx / m, dy / m
        for _ in range(m):
            half = psi + 0.5 * (-math.sin(psi) * ex + math.cos(psi) * ey) / a
            psi = psi + (-math.sin(half) * ex + math.cos(half) * ey) / a
        out[k] = psi
    return out


def headings(h: np.ndarray, psi0: float, a: float, ds: float = 0.05) -> np.ndarray:
    """(k,) headings of the chair with h at each of the (k, 2) points ``h``, starting
    with heading ``psi0`` at ``h[0]`` (module doc)."""
    h = as_f64(h).reshape(-1, 2)
    return _headings(np.ascontiguousarray(h[:, 0]), np.ascontiguousarray(h[:, 1]),
                     float(psi0), float(a), float(ds))


@kernel
def _rect_gap(c, s, ax, ay, rear, front, half, px, py):
    """Distance from the point (px, py) to the rectangle at the axle (ax, ay) with
    heading cos = c, sin = s (negative inside: minus the depth)."""
    rx, ry = px - ax, py - ay
    lx = c * rx + s * ry
    ly = -s * rx + c * ry
    ex = abs(lx - 0.5 * (front - rear)) - 0.5 * (front + rear)
    ey = abs(ly) - half
    if ex > 0.0 and ey > 0.0:
        return math.sqrt(ex * ex + ey * ey)
    return ex if ex > ey else ey


@kernel
def _pose_slack(c, s, ax, ay, rear, front, half, px, py, pm, near, n_near, q, tau):
    """(least static slack, least person slack) of the rectangle at the axle (ax, ay),
    heading cos = c, sin = s: the static points ``near[:n_near]`` of ``px, py`` less
    their margins ``pm``; each person of ``q`` (rows x, y, vx, vy, radius, growth,
    margin) predicted ``tau`` s along their velocity, their radius grown by growth·τ,
    less their margin. The one inner loop of :func:`_first_conflict` and
    :func:`moves_conflict`."""
    static = 1e9
    for jj in range(n_near):
        j = near[jj]
        slack = _rect_gap(c, s, ax, ay, rear, front, half, px[j], py[j]) - pm[j]
        if slack < static:
            static = slack
    person = 1e9
    for i in range(q.shape[0]):
        gap = _rect_gap(c, s, ax, ay, rear, front, half, q[i, 0] + q[i, 2] * tau,
                        q[i, 1] + q[i, 3] * tau)
        slack = gap - q[i, 4] - q[i, 5] * tau - q[i, 6]
        if slack < person:
            person = slack
    return static, person


@kernel
def _first_conflict(ax, ay, ps, ts, rear, front, half, px, py, pm, q, t0, horizon, growth):
    """(first pose breaking a margin or −1, least slack, 0 static / 1 person): see
    :func:`first_conflict`. ``q`` rows: x, y, vx, vy, radius, growth, margin of each
    person."""
    least = 1e9
    every = np.arange(px.size)
    for k in range(ax.size):
        dt = ts[k] - t0
        if dt < 0.0:
            dt = 0.0
        tau = dt if dt < horizon else horizon
        static, person = _pose_slack(math.cos(ps[k]), math.sin(ps[k]), ax[k], ay[k], rear,
                                     front, half, px, py, pm, every, px.size, q, tau)
        least = min(least, static, person)
        if person < 0.0:
            return k, least, 1
        if static < 0.0:
            return k, least, 0
    return -1, least, -1


@kernel
def moves_conflict(x, y, psi, rel, dts, t, rear, front, half, px, py, pm, q, t0, horizon,
                   growth):
    """The test of short motions from the axle pose (x, y, ψ), for a search that expands
    many: for each move m (its poses ``rel[m]`` = dx, dy, dψ in the frame of that pose,
    at time ``t + dts[m]``), whether a pose of it breaks a margin (1, else 0) and its
    least slack (m). ``px, py, pm, q``: the static points, their margins and the people's
    rows as :func:`prepared` makes them; ``t0, horizon, growth``: as :class:`Obstacles`.
    Only the points within reach of the moves are looked at."""
    c0, s0 = math.cos(psi), math.sin(psi)
    n_moves, n_poses = rel.shape[0], rel.shape[1]
    # the points that any pose of any move can come within its margin of
    reach = 0.0
    for m in range(n_moves):
        for k in range(n_poses):
            d = math.sqrt(rel[m, k, 0] ** 2 + rel[m, k, 1] ** 2)
            if d > reach:
                reach = d
    reach += math.sqrt(max(rear, front) ** 2 + half * half)
    near = np.empty(px.size, np.int64)
    n_near = 0
    for j in range(px.size):
        r2 = (reach + pm[j]) ** 2
        if (px[j] - x) ** 2 + (py[j] - y) ** 2 <= r2:
            near[n_near] = j
            n_near += 1
    hit = np.zeros(n_moves, np.int64)
    least = np.full(n_moves, 1e9)
    for m in range(n_moves):
        dt = t + dts[m] - t0
        if dt < 0.0:
            dt = 0.0
        tau = dt if dt < horizon else horizon
        for k in range(n_poses):
            ax = x + c0 * rel[m, k, 0] - s0 * rel[m, k, 1]
            ay = y + s0 * rel[m, k, 0] + c0 * rel[m, k, 1]
            static, person = _pose_slack(math.cos(psi + rel[m, k, 2]),
                                         math.sin(psi + rel[m, k, 2]), ax, ay, rear, front,
                                         half, px, py, pm, near, n_near, q, tau)
            least[m] = min(least[m], static, person)
            if least[m] < 0.0:
                hit[m] = 1
                break
    return hit, least


@dataclass(frozen=True)
class Conflict:
    """Result of a swept-footprint test: ``index`` of the first pose that breaks a margin
    (−1: none), its time ``t`` (inf: none), the least slack over the poses tested (m) and
    whether a person's margin was broken there (``person``)."""

    index: int
    t: float
    slack: float
    person: bool = False

    @property
    def clear(self) -> bool:
        return self.index < 0


def gaps(pose: np.ndarray, points: np.ndarray, body: Body) -> np.ndarray:
    """Distance of each point (m, 2) to the rectangle at the axle pose (x, y, ψ) (negative
    inside), vectorised as :func:`_rect_gap`."""
    x, y, psi = (float(v) for v in pose)
    c, s = math.cos(psi), math.sin(psi)
    pts = np.asarray(points, float).reshape(-1, 2)
    rx, ry = pts[:, 0] - x, pts[:, 1] - y
    lx, ly = c * rx + s * ry, -s * rx + c * ry
    ex = np.abs(lx - 0.5 * (body.front - body.rear)) - 0.5 * (body.front + body.rear)
    ey = np.abs(ly) - body.half
    out = np.maximum(ex, ey)
    both = (ex > 0) & (ey > 0)
    out[both] = np.hypot(ex[both], ey[both])
    return out


def prepared(poses: np.ndarray, times: np.ndarray, body: Body, obstacles: Obstacles,
             relax: bool = True, spare: float = 0.0, region: np.ndarray | None = None):
    """The kernel's inputs for a test of motions from ``poses[0]`` at ``times[0]``: x and
    y of the static points within reach of the poses (or of the box of ``region``, rows
    of poses), their margins + ``spare``, and the people's rows (x, y, vx, vy, radius,
    growth, margin) — the margins relaxed at the first pose as :func:`first_conflict`
    says."""
    poses = as_f64(poses).reshape(-1, 3)
    times = as_f64(times).reshape(-1)
    box = poses if region is None else np.vstack([poses, as_f64(region).reshape(-1, 3)])
    pts, marg = obstacles.points, obstacles.margins
    if len(pts) and len(box):
        grow = body.reach + (float(marg.max()) if len(marg) else 0.0) + 1e-6
        lo, hi = box[:, :2].min(axis=0) - grow, box[:, :2].max(axis=0) + grow
        near = (pts[:, 0] > lo[0]) & (pts[:, 0] < hi[0]) & (pts[:, 1] > lo[1]) & \
            (pts[:, 1] < hi[1])
        pts, marg = pts[near], marg[near]
    pts = as_f64(pts).reshape(-1, 2)
    marg = as_f64(marg) + spare
    people = as_f64(obstacles.people).reshape(-1, 6)
    q = np.column_stack((people, np.full(len(people), obstacles.person_margin + spare)))
    q[:, 5] = np.clip(q[:, 5], obstacles.growth, 2.0 * obstacles.growth)
    if relax and len(poses):
        if len(pts):
            marg = np.minimum(marg, np.maximum(gaps(poses[0], pts, body) - 1e-3, -1.0))
        if len(q):
            dt = max(float(times[0]) - obstacles.t, 0.0)
            tau = min(dt, obstacles.horizon)
            centre = q[:, :2] + q[:, 2:4] * tau
            room = np.maximum(gaps(poses[0], centre, body) - q[:, 4] - q[:, 5] * tau - 1e-3,
                              -1.0)
            near = room < q[:, 6]
            # a person already nearer than the margin: no nearer to where they are
            # predicted to be (their outline's growth left out, else a chair at rest
            # beside someone standing could never leave but faster than it grows)
            q[near, 6] = room[near] + q[near, 5] * tau
            q[near, 5] = 0.0
    return (np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1]),
            np.ascontiguousarray(marg), np.ascontiguousarray(q))


def first_conflict(poses: np.ndarray, times: np.ndarray, body: Body,
                   obstacles: Obstacles, relax: bool = True, spare: float = 0.0) -> Conflict:
    """Test the chair's rectangle at each axle pose (k, 3) = (x, y, ψ), at ``times`` (k,),
    against ``obstacles`` (module doc). Static points beyond the reach of every pose
    (bounding box grown by the rectangle's reach and the largest margin) are left out.

    With ``relax`` a margin that the first pose already breaks is lowered to the gap at
    that pose: a motion may then leave a wall or a person it is too close to, but never
    come closer (the chair is not stuck where a person walked up to it); such a
    person's outline does not grow with the prediction's age. ``spare`` is
    added to every margin first (a new plan must clear by more than the current one
    has to keep clear: without that hysteresis a plan that barely passes fails the
    next period's test and the chair stops and starts)."""
    poses = as_f64(poses).reshape(-1, 3)
    times = as_f64(times).reshape(-1)
    px, py, marg, q = prepared(poses, times, body, obstacles, relax, spare)
    k, slack, kind = _first_conflict(
        np.ascontiguousarray(poses[:, 0]), np.ascontiguousarray(poses[:, 1]),
        np.ascontiguousarray(poses[:, 2]), times, body.rear, body.front, body.half,
        px, py, marg, q, float(obstacles.t), float(obstacles.horizon),
        float(obstacles.growth))
    return Conflict(int(k), float(times[k]) if k >= 0 else math.inf, float(slack),
                    kind == 1)


#: deceleration (m/s²) and latency (s) of the stop a chair must have room for after a
#: replan that finds no way (:func:`static_reach`): the middle profile of the loop's
#: gentlest braking test, one control period to notice
STOP_DECEL = 1.0
STOP_LATENCY = 0.1


def stopping_distance(speed: float, decel: float = STOP_DECEL,
                      latency: float = STOP_LATENCY) -> float:
    """Travel (m) from ``speed`` to rest: ``speed``·``latency`` + ``speed``²/(2 ``decel``)."""
    v = abs(float(speed))
    return v * latency + v * v / (2.0 * decel)


def static_reach(poses: np.ndarray, body: Body, door: np.ndarray | None,
                 replan_beyond: float | None, last_band: float,
                 times: np.ndarray | None = None, stop_room: float | None = None) -> int:
    """How many of ``poses`` (axle poses along a trajectory of h, the first now, at
    ``times``) the *static* points must be tested on: all of them, unless the chair will
    replan before it drives the rest. The loop replans at each frontier node while h is
    farther than ``replan_beyond`` from the ``door``, so a plan that starts farther than
    ``replan_beyond + last_band`` away (``last_band``: the reach of the first node) is
    followed only up to where h comes within ``replan_beyond``; beyond that a later plan,
    made from nearer and lined up with the doorway, is tested against the walls and jambs
    then in view (and the last one, from within ``replan_beyond + last_band``, on all of
    its poses), and the room to stop past that point: the replan there may find no way,
    and the chair must then stop on poses the test has passed (a plan tested only up to
    the replan point drove a chair into a wall). That room is ``stop_room`` m of h's
    travel, by default :func:`stopping_distance` at h's planned speed there (0.39 m from
    0.8 m/s; from the ``times``, else at the 0.8 m/s cruise). People are always tested
    on every pose (:func:`first_conflict_until`)."""
    poses = np.asarray(poses, float).reshape(-1, 3)
    if door is None or replan_beyond is None or not len(poses):
        return len(poses)
    door = np.asarray(door, float)
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    h = poses[:, :2] + body.a * np.column_stack((c, s))
    d = np.hypot(*(h - door).T)
    if d[0] <= replan_beyond + last_band:
        return len(poses)
    inside = np.flatnonzero(d <= replan_beyond)
    if not len(inside):
        return len(poses)
    travel = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(h, axis=0).T))))
    k = int(inside[0])
    if stop_room is None:
        speed = 0.8
        if times is not None and len(poses) > 1:
            j = min(max(k, 1), len(poses) - 1)
            dt = float(times[j] - times[j - 1])
            speed = (travel[j] - travel[j - 1]) / dt if dt > 0 else 0.0
        stop_room = stopping_distance(speed)
    return int(np.flatnonzero(travel <= travel[k] + stop_room + 1e-9)[-1]) + 1


def first_conflict_until(poses: np.ndarray, times: np.ndarray, body: Body,
                         obstacles: Obstacles, static_poses: int, relax: bool = True,
                         spare: float = 0.0) -> Conflict:
    """:func:`first_conflict` with the static points tested on the first
    ``static_poses`` poses only (:func:`static_reach`) and the people on all."""
    poses = np.asarray(poses, float).reshape(-1, 3)
    times = np.asarray(times, float).reshape(-1)
    if static_poses >= len(poses):
        return first_conflict(poses, times, body, obstacles, relax=relax, spare=spare)
    k = max(int(static_poses), 1)
    if not len(obstacles.people):  # walls only: on the poses they are tested on
        return first_conflict(poses[:k], times[:k], body, obstacles, relax=relax, spare=spare)
    walls = first_conflict(poses[:k], times[:k], body, Obstacles(
        obstacles.points, obstacles.margins, np.zeros((0, 6)), obstacles.t,
        obstacles.person_margin, obstacles.horizon, obstacles.growth),
        relax=relax, spare=spare)
    people = first_conflict(poses, times, body, Obstacles(
        np.zeros((0, 2)), np.zeros(0), obstacles.people, obstacles.t,
        obstacles.person_margin, obstacles.horizon, obstacles.growth),
        relax=relax, spare=spare)
    slack = min(walls.slack, people.slack)
    if walls.clear and people.clear:
        return Conflict(-1, math.inf, slack)
    first = walls if people.clear or (not walls.clear and walls.index <= people.index) \
        else people
    return Conflict(first.index, first.t, slack, first.person)


def trajectory_poses(traj, t_from: float, t_to: float, psi0: float, body: Body,
                     ds: float = 0.05, dt: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """Axle poses (k, 3) and times (k,) of the chair following ``traj`` (a
    :class:`pipeline.planning.trajectory.Trajectory` of h) from ``t_from`` to ``t_to``,
    with heading ``psi0`` at ``t_from``: h sampled every ``dt`` s of time and every
    ``ds`` of travel (whichever is denser), headings by :func:`headings`."""
    t_end = min(t_to, traj.t0 + traj.duration)
    if t_end <= t_from:
        ts = np.array([t_from])
    else:
        ts = np.arange(t_from, t_end + 1e-9, dt)
        if ts[-1] < t_end - 1e-9:
            ts = np.append(ts, t_end)
    h = traj.positions(ts)
    # denser in space where the chair is fast: add samples so that steps are ≤ 4 ds
    step = np.hypot(*np.diff(h, axis=0).T) if len(h) > 1 else np.zeros(0)
    if step.size and step.max() > 4 * ds:
        reps = np.maximum(1, np.ceil(step / (4 * ds)).astype(int))
        fine = np.concatenate([ts[i] + (ts[i + 1] - ts[i]) * np.arange(r) / r
                               for i, r in enumerate(reps)] + [ts[-1:]])
        ts = fine
        h = traj.positions(ts)
    psi = headings(h, psi0, body.a, ds)
    axle = h - body.a * np.column_stack((np.cos(psi), np.sin(psi)))
    return np.column_stack((axle, psi)), ts


def motion_poses(pose: np.ndarray, speeds: np.ndarray, rates: np.ndarray,
                 dt: float) -> np.ndarray:
    """Axle poses (k+1, 3) from ``pose`` under the unicycle commands (u_i, ω_i) held for
    ``dt`` each (exact arcs)."""
    x, y, psi = (float(v) for v in pose)
    out = [(x, y, psi)]
    for u, w in zip(np.asarray(speeds, float).tolist(), np.asarray(rates, float).tolist(),
                    strict=True):
        if abs(w) > 1e-9:
            x += u / w * (math.sin(psi + w * dt) - math.sin(psi))
            y -= u / w * (math.cos(psi + w * dt) - math.cos(psi))
        else:
            x += u * dt * math.cos(psi)
            y += u * dt * math.sin(psi)
        psi += w * dt
        out.append((x, y, psi))
    return np.array(out)
