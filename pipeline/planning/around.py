"""Plans that keep the whole chair clear: paper Fig. 6 with margins.

The frontier planner (Algorithm 1, :mod:`.frontier`) finds a path for h on the current
scan; the paper's dynamic replanning then avoids "a moving agent [that] partially blocks
the doorway" (§III-A). Here every plan is also tested with the chair's swept footprint
(:mod:`.footprint`) against the obstacle memory (what the laser saw before, including
what is now beside or behind the chair) and the tracked people predicted along their
velocities, with the margins of :class:`.footprint.Clearance`. Candidates, in order,
until one passes:

1. the scan with every tracked person drawn in as a disc grown by the person margin
   (the beams that would hit the grown disc end on it), so that Algorithm 1's windows and
   clearance checks keep the person margin; the planner's own margin as configured;
2. the same with the planner's margin (its windows' width and the clearance of nodes and
   spline) larger by 0.3 m, then 0.6 m: paths that give everything a wider berth;
3. the scan without the returns of people who walk (they will be elsewhere by the time
   the chair gets there): a direct path whose safety rests on the people's predictions,
   which the swept-footprint test checks at each pose's time;
4. detours: for each person near the straight line from h to the doorway, two via
   points beside them (0.3 m before and 0.5 m after them along that line, on either
   side, 0.25 m or 0.5 m beyond the sum of their radius, the person margin and the
   chair's half width), then the straight approach through the doorway (as configured,
   or a shorter 0.6 m one). h is holonomic (J(ψ) is invertible, paper eq. 1): from rest
   the spline may leave in any direction, towards the via point; the swept-footprint
   test decides.
5. the chair's own motions (:mod:`.lattice`): a hybrid-A* search over its arcs and turns
   in place that keeps every margin, turned into nodes of h (after a search that found
   nothing, the next one ``LATTICE_EVERY`` s later: it takes up to tens of ms). From
   rest only its first 1.5 m driven need lie in what the laser sees, from a moving
   start all of it (:mod:`.lattice`).

**Patience.** Every test adds the hysteresis margin ``Clearance.spare`` (5 cm) to the
margins, so that a fresh plan does not fail the next period's test (the loop's own tests
of the trajectory it tracks add none). A person standing for good near the doorway's
axis can leave a way in that keeps the margins with less than that to spare; a chair in
motion does not take it (a replan that fails the next test is a stop). A chair that has
waited ``PATIENCE`` s at rest (:meth:`SweptPlanner.spare`; the loop counts the wait
only while every tracked person stands in view, ``DoorCrossing._waited``) tests every
candidate without the spare, the margins to walls and people kept, and candidate 5
searches ten times as many poses, every ``PATIENT_EVERY`` s. A plan that passes so and
fails with the spare is marked ``patient``: the loop's clock of the blockage runs on
while the chair follows it (a marginal way that leads to another stop is the same
blockage, and ``blocked_timeout`` still ends it); one that passes with the spare too
ends the blockage as every plan does.

Each test holds the people to every pose of the trajectory and the static points to the
poses the chair drives before its next replan (:func:`.footprint.static_reach`), and
refuses a plan whose h accelerates by more than 1.5 m/s², or changes its acceleration
faster than 5 m/s³, in its first 3 s (the comfort limits of the criteria,
``Limits.kink_*``; :func:`kinked`: a replan from a moving state into nodes that fold
back, turn sharply or zigzag close ahead) and one that drives the chair backwards by
more than 5 cm (:func:`reverse_travel`: the laser sees only ahead).

Every candidate's time law keeps to ``Limits.v_slow`` near the doorway and near every
tracked person (:func:`slow_points`): a person beside the path may step into it, and the
stop that then keeps the margins is gentler from a slower pass.

When none passes, the path is ``blocked`` with a reason that says whether a person or a
wall is in the way; the loop then waits (paper: "a person temporarily blocking the
doorway") and replans every period.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from wheelchair_twin.pipeline.planning.footprint import (
    Body,
    Clearance,
    Conflict,
    Obstacles,
    first_conflict_until,
    static_reach,
    trajectory_poses,
)
from wheelchair_twin.pipeline.planning.frontier import FrontierPlanner, Path, PlannerParams
from wheelchair_twin.pipeline.planning.lattice import LatticeParams, View, h_nodes, search
from wheelchair_twin.pipeline.planning.trajectory import DesiredState, Limits, build_trajectory
from wheelchair_twin.twin.observation import Scan

#: extra planner margins of candidates 2 (module doc)
WIDER = (0.3, 0.6)
#: speed above which a tracked person counts as walking (m/s)
WALKING = 0.25
#: added to the person margin when a person is drawn into the scan (m): the chair's body
#: cuts inside the curves of h's path
GROW = 0.05
#: s at the start of a plan in which h's acceleration and its rate of change are held to
#: ``Limits.kink_accel`` and ``Limits.kink_jerk``, the comfort limits on the chair's
#: (:func:`kinked`): a replan from the desired state into nodes that fold back or turn
#: sharply makes a kink the time law cannot slow for (17 m/s² seen), and the controller
#: answers it with a reverse command (9 m/s³ of jerk; a 63° turn within 0.4 m at 0.4 m/s
#: asked 1.9 m/s² and drew 6.7 m/s³); a replan starts on the acceleration it leaves, but
#: not on its rate of change, and nodes that zigzag close ahead swing the acceleration at
#: once (0.8 m/s² in 0.1 s at 0.42 m/s, and the controller drew 5.2–6 m/s³ from it); the
#: time law's caps cannot slow a start
KINK_WINDOW = 3.0
#: s between two searches of the chair's motions (candidate 5) after one found nothing
LATTICE_EVERY = 1.0
#: s a chair at rest has waited, blocked, before its plans are tested without
#: ``Clearance.spare`` and candidate 5 searches ``PATIENT_EXPANSIONS`` poses instead of
#: ``LatticeParams.max_expansions``, at most once every ``PATIENT_EVERY`` s (module doc)
PATIENCE = 10.0
PATIENT_EXPANSIONS = 100_000
PATIENT_EVERY = 3.0
#: most travel of the axle backwards along its heading in a plan (m): the laser sees only
#: ahead, and a detour whose lane starts behind the chair drove one back 1 m blind
REVERSE_LIMIT = 0.05


def kinked(traj, t0: float, limits: Limits) -> bool:
    """Does h accelerate by more than ``limits.kink_accel``, or its acceleration change
    faster than ``limits.kink_jerk``, in the first :data:`KINK_WINDOW` s of ``traj``
    (sampled every 0.05 s, the jerk as the difference of neighbouring samples)? Such a
    plan is not taken."""
    step = 0.05
    ts = np.arange(t0, min(t0 + KINK_WINDOW, traj.t0 + traj.duration) + 1e-9, step)
    ddh = np.array([traj.state(float(t)).ddh for t in ts]).reshape(-1, 2)
    if np.hypot(*ddh.T).max(initial=0.0) > limits.kink_accel:
        return True
    return bool(np.hypot(*np.diff(ddh, axis=0).T).max(initial=0.0) > limits.kink_jerk * step)


def _moving(start: DesiredState | None) -> bool:
    """Is the desired state a replan starts from in motion (faster than 5 cm/s)?"""
    return start is not None and float(np.hypot(*start.dh)) > 0.05


def patient(start: DesiredState | None, waited: float) -> bool:
    """Has the chair waited ``PATIENCE`` s (``waited``, as the loop counts it) at rest
    (module doc: patience)?"""
    return not _moving(start) and waited >= PATIENCE


def slow_points(door: np.ndarray, people: np.ndarray) -> np.ndarray:
    """The doorway and every tracked person (rows x, y, …): the points around which a
    trajectory keeps to ``Limits.v_slow`` (within ``slow_radius``). Near a person the
    chair passes slowly: a person standing beside the path who steps into it then needs
    a stop from 0.45 m/s, not from cruise (an instant one from 0.7 m/s is 7–8 m/s³ of
    jerk, over the comfort limit)."""
    pts = [np.asarray(door, float).reshape(1, 2)]
    people = np.asarray(people, float)
    if people.size:
        pts.append(people.reshape(len(people), -1)[:, :2])
    return np.vstack(pts)


def reverse_travel(poses: np.ndarray) -> float:
    """How far (m) the axle moves backwards along its own heading over the axle poses
    ``poses`` (k, 3): the sum of the steps' negative components along ψ. From h's path the
    chair reverses where h moves more than 90° off its heading (u = ψ̂ · ḣ < 0, paper eq. 1)."""
    poses = np.asarray(poses, float)
    if len(poses) < 2:
        return 0.0
    step = np.diff(poses[:, :2], axis=0)
    along = step[:, 0] * np.cos(poses[:-1, 2]) + step[:, 1] * np.sin(poses[:-1, 2])
    return float(-np.minimum(along, 0.0).sum())


def with_people(scan: Scan, origin: np.ndarray, psi: float, people: np.ndarray,
                grow: float) -> Scan:
    """``scan`` with each person (rows x, y, vx, vy, radius; global) drawn in as a disc of
    radius + ``grow``: a beam that meets the disc before its own return ends on it. The
    laser is at ``origin`` (global) with heading ``psi``. A person whose grown disc
    holds the laser is left out (it would end every beam at the laser)."""
    r = np.array(scan.ranges, float)
    a = np.asarray(scan.angles, float)
    for x, y, _vx, _vy, rad, _g in np.asarray(people, float).reshape(-1, 6).tolist():
        R = rad + grow
        dx, dy = x - origin[0], y - origin[1]
        d = math.hypot(dx, dy)
        if d <= R + 1e-3:
            continue
        rel = (a - (math.atan2(dy, dx) - psi) + np.pi) % (2 * np.pi) - np.pi
        hit = np.abs(rel) < math.asin(R / d)
        if not hit.any():
            continue
        sin = np.sin(rel[hit])
        rng = d * np.cos(rel[hit]) - np.sqrt(np.maximum(R * R - d * d * sin * sin, 0.0))
        cur = r[hit]
        r[hit] = np.where(np.isnan(cur) | (rng < cur), rng, cur)
    return replace(scan, ranges=r)


def without_walkers(scan: Scan, walkers: list[tuple[int, int]]) -> Scan:
    """``scan`` with the beams ``first…last`` of each walking person's blob as no
    return (inf)."""
    r = np.array(scan.ranges, float)
    for a, b in walkers:
        r[a:b + 1] = np.inf
    return replace(scan, ranges=r)


@dataclass(frozen=True)
class Attempt:
    """One candidate of :meth:`SweptPlanner.plan`: its name, the path and its test."""

    name: str
    path: Path
    conflict: Conflict | None


class SweptPlanner:
    """Frontier plans tested with the swept footprint (module doc).

    Args:
        params: the frontier planner's parameters (with the chair's build).
        limits: the trajectory's time law.
        body: the chair's rectangle.
        clearance: the margins.
        replan_beyond: the loop replans at each node while h is farther than this from
            the door (None: it never replans, every plan is tested on all its poses).
        last_band: how much farther a plan must start to be followed only up to there
            (:func:`.footprint.static_reach`).
    """

    def __init__(self, params: PlannerParams, limits: Limits, body: Body,
                 clearance: Clearance, replan_beyond: float | None = None,
                 last_band: float = 0.3) -> None:
        self.params = params
        self.replan_beyond = replan_beyond
        self.last_band = last_band
        self.body = body
        self.clearance = clearance
        self.limits = limits
        self.planners = [FrontierPlanner(params, limits)] + [
            FrontierPlanner(replace(params, margin=params.margin + m), limits) for m in WIDER]
        self.attempts: list[Attempt] = []  # of the latest plan, for views and tests
        self.lattice = LatticeParams(node_spacing=params.delta_d)
        self._lattice_at = -math.inf

    def test(self, path: Path, t0: float, psi: float, obstacles: Obstacles,
             spare: float | None = None) -> Conflict:
        """The swept-footprint test of ``path``'s whole trajectory from ``t0``, the chair's
        heading then being ``psi``, with the margins grown by ``spare`` (default
        ``clearance.spare``): people
        on every pose, static points on the poses the chair drives before it replans
        (:func:`.footprint.static_reach`; all of them with ``replan_beyond`` None). A
        kinked plan or one that reverses (module doc) fails at its first pose."""
        traj = path.trajectory
        if kinked(traj, t0, self.limits):
            return Conflict(0, t0, -math.inf)
        poses, ts = trajectory_poses(traj, t0, traj.t0 + traj.duration, psi, self.body)
        if reverse_travel(poses) > REVERSE_LIMIT:
            return Conflict(0, t0, -math.inf)
        reach = static_reach(poses, self.body, path.door, self.replan_beyond, self.last_band, ts)
        return first_conflict_until(poses, ts, self.body, obstacles, reach,
                                    spare=self.clearance.spare if spare is None else spare)

    def spare(self, start: DesiredState | None, waited: float) -> float:
        """The margin added to every margin when a plan from ``start`` is tested:
        ``clearance.spare``, or none once the chair is :func:`patient` (module doc)."""
        return 0.0 if patient(start, waited) else self.clearance.spare

    def mark_patient(self, path: Path, t0: float, psi: float, obstacles: Obstacles,
                     spare: float) -> Path:
        """``path`` (which passed the test with ``spare``), marked ``patient`` when it
        passed without the hysteresis spare and fails with it (module doc)."""
        path.patient = spare < self.clearance.spare and not self.test(path, t0, psi,
                                                                      obstacles).clear
        return path

    def plan(self, scan: Scan, pose_h: np.ndarray, door: np.ndarray,
             door_normal: np.ndarray | None, start: DesiredState | None, t0: float,
             obstacles: Obstacles, walkers: list[tuple[int, int]], waited: float = 0.0) -> Path:
        """The first candidate (module doc) whose trajectory passes the test, or a
        blocked path. ``walkers``: beam spans of the blobs of walking people; ``waited``:
        s the chair has been blocked (patience, module doc)."""
        x, y, psi = (float(v) for v in pose_h)
        a = self.body.a
        c, s = math.cos(psi), math.sin(psi)
        mx, my = (float(v) for v in scan.mount)
        origin = np.array([x - a * c + c * mx - s * my, y - a * s + s * mx + c * my])
        people = obstacles.people
        grown = with_people(scan, origin, psi, people, self.clearance.person + GROW) \
            if len(people) else scan
        candidates = [("people grown", self.planners[0], grown)]
        candidates += [(f"wider {m:g} m", p, grown)
                       for m, p in zip(WIDER, self.planners[1:], strict=True)]
        if walkers:
            candidates.insert(2, ("walkers left out", self.planners[0],
                                  without_walkers(scan, walkers)))
        self.attempts = []
        blocked: Path | None = None
        person = False
        spare = self.spare(start, waited)
        for name, planner, sc in candidates:
            path = planner.plan(sc, pose_h, door, door_normal=door_normal, start=start, t0=t0,
                                slow_points=slow_points(door, people)[1:])
            if path.blocked or path.trajectory is None:
                self.attempts.append(Attempt(name, path, None))
                blocked = blocked or path
                continue
            conflict = self.test(path, t0, psi, obstacles, spare)
            self.attempts.append(Attempt(name, path, conflict))
            if conflict.clear:
                return self.mark_patient(path, t0, psi, obstacles, spare)
            person = person or conflict.person
            blocked = blocked or path
        for name, path in self._detours(pose_h, door, door_normal, start, t0, obstacles,
                                        blocked):
            conflict = self.test(path, t0, psi, obstacles, spare)
            self.attempts.append(Attempt(name, path, conflict))
            if conflict.clear:
                return self.mark_patient(path, t0, psi, obstacles, spare)
            person = person or conflict.person
        path = self.motions(scan, pose_h, door, door_normal if door_normal is not None
                            else blocked.normal, start, t0, obstacles, waited)
        if path is not None:
            return path
        out = Path(blocked.nodes, blocked.door_index, blocked.door, blocked.normal,
                   frontier_nodes=blocked.frontier_nodes)
        out.blocked = True
        if person:
            out.reason = (f"a person in the way: no path keeps {self.clearance.person:g} m "
                          "from them")
        elif all(t.conflict is None for t in self.attempts):
            out.reason = blocked.reason
        else:
            out.reason = "no path keeps the whole chair clear (swept footprint)"
        return out

    def motions(self, scan: Scan, pose_h: np.ndarray, door: np.ndarray, normal: np.ndarray,
                start: DesiredState | None, t0: float, obstacles: Obstacles,
                waited: float = 0.0) -> Path | None:
        """Candidate 5 (module doc): a path of h from the chair's own motions that passes
        the test, or None (none found, or searched less than ``LATTICE_EVERY`` s ago,
        ``PATIENT_EVERY`` s once the chair has ``waited`` ``PATIENCE`` s at rest)."""
        moving = _moving(start)
        waiting = patient(start, waited)
        if t0 - self._lattice_at < (PATIENT_EVERY if waiting else LATTICE_EVERY):
            return None
        a = self.body.a
        x, y, psi = (float(v) for v in pose_h)
        axle = np.array([x - a * math.cos(psi), y - a * math.sin(psi), psi])
        door = np.asarray(door, float)
        n = np.asarray(normal, float) / math.hypot(*normal)
        # a chair in motion keeps the whole way in view (``commit`` inf): replans from a
        # moving start into motions that ran on where the laser had not looked swung
        # the commanded speed by 0.5 m/s from one period to the next
        params = replace(self.lattice, commit=math.inf) if moving else self.lattice
        spare = self.spare(start, waited)
        if waiting:
            params = replace(params, max_expansions=PATIENT_EXPANSIONS)
        poses = search(axle, door, n, self.body, obstacles, t0, spare,
                       params, View.of(scan, axle), turn_first=not moving)
        if poses is None or len(poses) < 2:
            self._lattice_at = t0
            self.attempts.append(Attempt("own motions", Path(np.zeros((0, 2)), 0, door.copy(),
                                                             n), None))
            return None
        nodes = h_nodes(poses, a, self.lattice.node_spacing)
        h0 = np.array([x, y]) if start is None else np.asarray(start.h, float)
        # from rest h leaves the way the first motion moves it (sideways in a turn in
        # place), not along the chair's heading
        first = h_nodes(poses, a, 0.05)[0] - h0
        traj = build_trajectory(np.vstack([h0, nodes]), self.limits, t0=t0, start=start,
                                heading=float(math.atan2(first[1], first[0])),
                                slow_points=slow_points(door, obstacles.people))
        path = Path(nodes, int(np.argmin(np.hypot(*(nodes - door).T))), door.copy(), n,
                    trajectory=traj)
        conflict = self.test(path, t0, psi, obstacles, spare)
        self.attempts.append(Attempt("own motions, patient" if waiting else "own motions",
                                     path, conflict))
        if conflict.clear:
            return self.mark_patient(path, t0, psi, obstacles, spare)
        self._lattice_at = t0
        return None

    def _detours(self, pose_h, door, door_normal, start, t0, obstacles: Obstacles,
                 template: Path):
        """Candidates 4 (module doc): (name, path) of each detour around a person."""
        p = self.params
        people = np.asarray(obstacles.people, float).reshape(-1, 6)
        if not len(people):
            return
        door = np.asarray(door, float)
        n = np.asarray(template.normal if door_normal is None else door_normal, float)
        n = n / np.hypot(*n)
        h0 = np.asarray(pose_h[:2], float) if start is None else np.asarray(start.h, float)
        lane = door - p.approach * n  # where the straight approach starts
        ahead = lane - h0
        length = float(np.hypot(*ahead))
        if length < 0.3:
            return
        u = ahead / length
        side = np.array([-u[1], u[0]])
        def tail(approach: float) -> np.ndarray:
            k = int(round(approach / p.delta_d))
            return np.array([door - j * p.delta_d * n for j in range(k, 0, -1)] + [door]
                            + [door + j * p.delta_d * n
                               for j in range(1, int(round(p.beyond / p.delta_d)))]
                            + [door + p.beyond * n]), k

        for x, y, _vx, _vy, rad, _g in people.tolist():
            c = np.array([x, y])
            along = float((c - h0) @ u)
            off = float((c - h0) @ side)
            need = rad + self.clearance.person + p.half_width
            if not (0.0 < along < length + 1.0) or abs(off) > need + 0.5:
                continue
            for extra, approach in ((0.25, p.approach), (0.25, 0.6), (0.5, 0.6)):
                end, k = tail(approach)
                for sgn in (-1.0, 1.0) if off >= 0 else (1.0, -1.0):
                    beside = c + sgn * (need + extra) * side
                    via = np.array([beside - 0.3 * u, beside + 0.5 * u])
                    via = via[(via - h0) @ u > 0.2]
                    via = via[(via - door) @ n < -approach - 0.1]
                    if not len(via):
                        continue
                    heading = pose_h[2] if start is not None else \
                        float(np.arctan2(*(via[0] - h0)[::-1]))
                    pts = np.vstack([h0, via, end])
                    traj = build_trajectory(pts, self.limits, t0=t0, start=start,
                                            heading=heading,
                                            slow_points=slow_points(door, obstacles.people))
                    path = Path(np.vstack([via, end]), len(via) + k, door.copy(), n,
                                trajectory=traj)
                    yield (f"detour {'left' if sgn > 0 else 'right'} +{extra:g} m, "
                           f"approach {approach:g} m"), path
