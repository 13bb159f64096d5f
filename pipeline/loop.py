"""The closed loop at 0.1 s: twin → scan → features/doorway → SLAM → planner → controller.

:class:`DoorCrossing` is the pipeline as it would run on the chair: it sees the laser scan
and the encoders, nothing else (paper Fig. 1). Its phases:

``search``  no doorway yet: turn slowly in place (up to one turn; up to
            ``search_timeout`` s when people were seen, as one may hide the doorway)
            looking for one, each turn tested with the swept footprint against the
            obstacle memory (kept in a dead-reckoned frame until the SLAM starts; the
            other way round when it is not free; when neither way is, it drives
            straight to make room, forward or, where the laser has looked, back,
            by at most ``SEARCH_SHIFT`` in all, and waits when it cannot). The
            SLAM starts at the first doorway detected, its frame the chair's pose then
            (paper §II-D), and the chair sets off; the doorway must then be *confirmed in
            the SLAM frame* — seen at the same place in 3 scans
            (:mod:`pipeline.perception.door_confirmation`) — within ``confirm_scans``
            scans, or the SLAM is dropped and the search resumes. Confirming first and
            starting after would start every run 0.2 s later; this way a real doorway's
            run is the same as without confirmation, and a doorway invented by one scan
            costs the chair the few millimetres a trajectory starting at rest covers in
            0.4 s;
``track``   a doorway is in the SLAM state; follow the planned trajectory with the
            switching adaptive controller, replanning without stopping each time the
            chair reaches the node nearest to it (paper §II-C). A replan whose only
            effect would be a new spline through free space is skipped: if the rest of
            the current trajectory keeps half the chair's width (+ half the margin) from
            every return of the new scan and the door estimate moved less than 5 cm, the
            path is kept — each new spline restarts the adaptation at Con = 1 and changes
            the curvature, which the chair feels as jerk. Plans and the current
            trajectory (``check_ahead`` s of it, every period) are tested with the
            swept footprint: people on every pose, walls and jambs on the poses the
            chair drives before its next replan and 0.3 m on (room to stop;
            :func:`planning.footprint.static_reach`);
``wait``    the planner reports the doorway blocked (a person in it) or something is
            right in front of the chair: brake (for the look-ahead, the gentlest stop
            that keeps the margins), keep replanning; after ``backoff_after`` s (only
            where no person was ever seen: blind behind, a timed back-off once drove a
            waiting chair into a person who had walked behind it), or at once when a
            person comes towards the chair, back off slowly by
            ``backoff_distance`` (a person may be waiting for the chair to make room, or
            the chair has nosed into a wall or a jamb) — from rest, and no farther than
            the chair drove forward along its heading since it last turned (the space
            behind is known clear only there; at the start, ``start_room_behind``,
            default none). A back-off, once begun, runs to its end
            (or for at most twice its nominal time, should the chair not get back); it
            turns the chair towards
            the doorway's axis (the line through the doorway along its normal), so that
            it sets off again lined up with the doorway, and it turns only when the
            footprint check finds the turning footprint free, and never where a person
            was ever seen (the turn sweeps the chair's sides, which the laser does not
            see) — otherwise it backs straight, never swinging the chair's front or rear
            into what the laser sees (inside a doorway: the jambs). Give up after
            ``blocked_timeout`` s. The blockage clock runs on through short bursts of
            tracking: only ``unblocked_after`` s of uninterrupted tracking reset it (a chair stuck
            against a wall alternates track and wait), and tracking a ``patient`` plan
            (one that a chair which had waited took with less to spare,
            :mod:`planning.around`) resets it not at all;
``done``    the trajectory ended behind the doorway and the chair stopped (or the
            search found no doorway, or the blockage outlasted ``blocked_timeout``).

The phases are :class:`Phase` members: strings with these values, so samples, JSON,
views and sweep rows read them as before.

:func:`wheelchair_twin.pipeline.evaluation.run.run_scenario` runs it against the twin and
judges the run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import StrEnum

import numpy as np

from wheelchair_twin.pipeline.braking import braking_decel, stop_profile
from wheelchair_twin.pipeline.control import AdaptiveController, Gains, J_matrix, Reference
from wheelchair_twin.pipeline.geometry import wrap
from wheelchair_twin.pipeline.perception.door_confirmation import ConfirmParams, DoorConfirmation
from wheelchair_twin.pipeline.perception.doorway import DoorParams, Doorway, detect_all
from wheelchair_twin.pipeline.perception.features import FeatureParams, Features, extract
from wheelchair_twin.pipeline.perception.obstacles import MemoryParams, ObstacleMemory
from wheelchair_twin.pipeline.planning.around import WALKING, SweptPlanner, slow_points
from wheelchair_twin.pipeline.planning.footprint import (
    Body,
    Clearance,
    Conflict,
    Obstacles,
    first_conflict,
    first_conflict_until,
    motion_poses,
    passage_depth,
    static_reach,
    trajectory_poses,
)
from wheelchair_twin.pipeline.planning.frontier import Path, PlannerParams
from wheelchair_twin.pipeline.planning.trajectory import DesiredState, Limits, build_trajectory
from wheelchair_twin.pipeline.slam.odometry import OdometryLocalizer
from wheelchair_twin.twin.observation import Observation, Scan

DT = 0.1
#: s the chair keeps its motion after a braking command, in the stop test
#: (:meth:`DoorCrossing._stop_keeps_margins`)
BRAKE_LAG = 0.2


#: most the search drives straight in all to make room to turn (m), its speed (m/s) and
#: the look-ahead of its footprint test (s): :meth:`DoorCrossing._make_room`
SEARCH_SHIFT = 0.4
SHIFT_SPEED = 0.1
SHIFT_LOOKAHEAD = 1.5


class Phase(StrEnum):
    """The loop's phase (module doc); a ``str`` whose value is its lower-case name."""

    SEARCH = "search"
    TRACK = "track"
    WAIT = "wait"
    DONE = "done"


@dataclass
class LoopConfig:
    """Settings of the whole pipeline (each stage's own dataclass inside).

    The chair's build (control point, width) is not set here: :class:`DoorCrossing`
    reads it from the chair and leaves the config it is given unchanged.
    """

    gains: Gains = field(default_factory=Gains)
    limits: Limits = field(default_factory=Limits)
    planner: PlannerParams = field(default_factory=lambda: PlannerParams(beyond=1.4, approach=1.6))
    features: FeatureParams = field(default_factory=FeatureParams)
    door: DoorParams = field(default_factory=DoorParams)
    confirm: ConfirmParams = field(default_factory=ConfirmParams)
    confirm_scans: int = 5  # scans from the first detection in which it must be confirmed
    localization: str = "slam"  # "slam" (paper §II-D) or "odometry" (encoders only)
    slam_odometry: str = "command"  # SLAM prediction: "command" (paper) or "encoders"
    adapt: bool = True  # adaptation of θ̂ on (paper §II-E 3) or off (fixed θ̂0)
    search_turn_rate: float = 0.35  # rad/s while looking for a doorway
    search_timeout: float = 60.0  # s of search when people were seen (one may hide the door)
    search_lookahead: float = 1.0  # s of the in-place turn the footprint must find free
    blocked_timeout: float = 30.0  # s
    replan_tol: float = 0.1  # m: "reached the closest node" (paper §II-C)
    stop_replanning_within: float = 1.2  # m of the door: the last plan carries it through
    clearance: Clearance = field(default_factory=Clearance)  # margins of the footprint test
    memory: MemoryParams = field(default_factory=MemoryParams)  # obstacle memory, people
    lookahead: float = 0.5  # s of measured motion the footprint must find free
    check_ahead: float = 8.0  # s of the current trajectory tested every period
    stop_decel: float = 0.6  # m/s² of commanded speed while stopping for a blocked door
    emergency_decel: float = 2.5  # m/s² of the stop when no gentler one keeps the margins
    # m/s³: that stop's deceleration changes at most this fast; 30 % under the comfort
    # limit (5) for what the chair does not follow of it (pipeline.braking)
    emergency_jerk: float = 3.5
    backoff_after: float = 3.0  # s blocked before the chair backs off to make room
    backoff_distance: float = 0.4  # m it backs off (once per blockage)
    start_room_behind: float = 0.0  # m behind the chair taken as clear before it drove
    backoff_speed: float = 0.12  # m/s
    backoff_turn_rate: float = 0.3  # rad/s at most, turning towards the door while backing
    backoff_aim: float = 1.0  # m: the back-off faces the doorway's axis this far ahead
    unblocked_after: float = 1.0  # s of uninterrupted tracking that end a blockage
    keep_clear_paths: bool = True  # at a node, keep the current path if still free
    door_moved_tol: float = 0.05  # m: a door estimate moved more than this forces a replan
    approach_backoff: float = 0.2  # m/s: a person closing faster than this makes it back off
    approach_range: float = 1.5  # m from the chair's outline where that applies


@dataclass
class Snapshot:
    """What the pipeline believes after a step (for views, plots and metrics)."""

    t: float
    phase: Phase
    pose: np.ndarray | None  # axle (x, y, ψ), global frame
    pose_cov: np.ndarray | None
    door: np.ndarray | None
    door_cov: np.ndarray | None
    h_d: np.ndarray | None
    mode: int
    theta_hat: np.ndarray
    V: float = math.nan  # V_eT = e_Tᵀ P e_T of the controller's latest command (tracking)
    reason: str = ""  # why the chair waits (phase wait), else ""
    people: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))  # tracked, global


class DoorCrossing:
    """The autonomy pipeline of the paper, stepped once per control period."""

    def __init__(self, chair, config: LoopConfig | None = None) -> None:
        self.chair = chair
        self.config = cfg = config or LoopConfig()
        # the stages' parameters completed with this chair's build (copies: the caller's
        # config is left as it was, and may be shared between runs)
        self.body = Body.of(chair)
        self.planner_params = replace(cfg.planner, a=chair.control_point,
                                      chair_width=chair.width, rear=self.body.rear)
        self.door_params = replace(cfg.door, chair_width=chair.width)
        # where the jamb margin holds along the doorway's axis: the chair's extent on the
        # straight crossing (approach before the door line, beyond after it)
        self._passage = passage_depth(self.body, self.planner_params.approach,
                                      self.planner_params.beyond, cfg.clearance)
        self.planner = SweptPlanner(self.planner_params, cfg.limits, self.body, cfg.clearance,
                                    replan_beyond=cfg.stop_replanning_within)
        self.controller = AdaptiveController(cfg.gains, a=chair.control_point)
        self.controller.adapt = cfg.adapt
        self.localizer = self._make_localizer()
        self.memory = ObstacleMemory(cfg.memory)
        self.confirmation: DoorConfirmation | None = None  # until the doorway is confirmed
        self.phase = Phase.SEARCH
        self.path: Path | None = None
        self.plans: list[Path] = []
        self.features: Features | None = None
        self.doorway: Doorway | None = None
        self.detected_at: float | None = None
        self.blocked_since: float | None = None
        self.result = "running"
        self.reason = ""  # why the chair waits now ("" while it tracks)
        self._searched = 0.0  # rad turned while searching
        self._search_time = 0.0  # s spent searching
        self._search_dir = 1.0  # the search turns left (+1) or right (−1)
        self._people_seen = False  # a person (a confirmed track) was seen while searching
        self._shifted = 0.0  # m driven straight while searching, to make room to turn
        self._turned = np.zeros(3)  # rad: the search's heading from its start, its least, most
        self._met_people = False  # a person (a confirmed track) was seen at all
        self._dr = np.zeros(3)  # dead-reckoned axle pose (encoders): the search's frame
        # dead-reckoned pose where the heading was last set; at the start only
        # ``start_room_behind`` behind the chair counts as clear: the laser has never seen
        # behind it (a random room put the rear 0.42 m from a wall, and a back-off into
        # the 0.4 m it used to take as clear ended 4 mm from it)
        self._drive_ref = np.array([-cfg.start_room_behind - 0.05, 0.0, 0.0])
        self._last_cmd = (0.0, 0.0)
        self._measured = (0.0, 0.0)  # (u, ω) of the encoders, this period
        self._slowing = 0.0  # m/s² by which u fell over the last period
        self._emergency = False  # braking with the drives (_brake), to rest once begun
        self._brake_decel = 0.0  # m/s², that stop's deceleration aimed at last period
        self._brake_gain = 1.0  # the chair's deceleration over the model's, that stop
        self._brake_jerk = cfg.emergency_jerk  # m/s³, that stop's limit (_gentlest_jerk)
        self._door_normal: np.ndarray | None = None
        self._door_radius = cfg.clearance.jamb_radius
        self._door_width = 0.9  # m, from the latest doorway detection
        self._ticks: list[int] | None = None
        self._planned_door: np.ndarray | None = None
        self._kept = 0
        self._backed = 0.0
        self._backoff_since: float | None = None  # start of the back-off under way
        self._backoff_room = 0.0  # how far (total _backed) the back-off under way may go
        self._tracking_since = 0.0
        self._ref: tuple | None = None  # (trajectory, t, its state at t), see _desired
        self._known = Obstacles()
        self._walkers: list[tuple[int, int]] = []
        self._widths: list[float] = []  # widths of the detections of the doorway tracked

    def _make_localizer(self):
        if self.config.localization == "odometry":
            return OdometryLocalizer()
        from wheelchair_twin.pipeline.slam.ekf import Slam, SlamParams

        return Slam(SlamParams(odometry=self.config.slam_odometry))

    # ------------------------------------------------------------------ helpers
    @property
    def started(self) -> bool:
        return self.detected_at is not None

    def pose_h(self) -> np.ndarray:
        """(x, y, ψ) of the control point h, ``a`` ahead of the estimated axle pose."""
        x, y, psi = np.asarray(self.localizer.pose, float).tolist()
        a = self.chair.control_point
        return np.array([x + a * math.cos(psi), y + a * math.sin(psi), psi])

    def snapshot(self, t: float) -> Snapshot:
        started = self.started
        traj = self.path.trajectory if self.path is not None else None
        tracking = traj is not None and self.phase == Phase.TRACK
        return Snapshot(
            t, self.phase,
            self.localizer.pose.copy() if started else None,
            np.asarray(self.localizer.pose_cov).copy() if started else None,
            np.asarray(self.localizer.door).copy() if started else None,
            np.asarray(self.localizer.door_cov).copy() if started else None,
            self._desired(traj, t).h if tracking else None,
            self.controller.mode, self.controller.theta_hat.copy(),
            float(self.controller.last_V) if tracking else math.nan,
            self.reason if self.phase in (Phase.WAIT, Phase.SEARCH) else "",
            self._known.people.copy(),
        )

    # ------------------------------------------------------------------ the step
    def step(self, obs: Observation) -> tuple[float, float]:
        """Commands (u_ref, ω_ref) for the next period from this observation."""
        t = obs.t
        enc = obs.encoders
        self._slowing = (self._measured[0] - enc.u) / DT  # m/s², the measured deceleration
        self._measured = (enc.u, enc.w)
        scan = obs.scan
        cfg = self.config
        period_uw = self._period_velocity(enc)
        self._dr = motion_poses(self._dr, [period_uw[0]], [period_uw[1]], DT)[-1]
        if abs(wrap(float(self._dr[2] - self._drive_ref[2]))) > 0.35:
            self._drive_ref = self._dr.copy()  # turned: what lies behind is unknown again
        if self.started:
            uses_commands = cfg.localization == "slam" and cfg.slam_odometry == "command"
            self.localizer.predict(*(self._last_cmd if uses_commands else period_uw), DT)
        feats = extract(scan, cfg.features) if scan is not None else None
        doors = detect_all(scan, feats, self.door_params) if feats is not None else []
        door = doors[0] if doors else None
        self.features, self.doorway = feats, door
        if not self.started:
            if door is None:
                if scan is not None:
                    self._perceive(scan, t)
                return self._search()
            self.localizer.start(feats, door)
            self.memory.moved(self._dr, self.localizer.pose)  # into the SLAM frame
            self.detected_at = t
            self._door_normal = np.asarray(door.normal, float)
            self.phase = Phase.TRACK
            self.confirmation = DoorConfirmation(cfg.confirm)
        else:
            self.localizer.update(feats, door)
        if self.confirmation is not None and not self._confirmed(t, doors):
            return self._abandon()
        if door is not None:
            self._note_width(door)
        if self.phase == Phase.DONE:
            return self._command(0.0, 0.0)
        if door is not None:
            width = float(np.hypot(*np.subtract(*np.asarray(door.jambs, float)[:2])))
            self._door_width = width
            self._door_radius = max(cfg.clearance.jamb_radius, 0.5 * width + 0.25)
        if scan is not None:
            self._perceive(scan, t)
        pose_h = self.pose_h()
        door_g = np.asarray(self.localizer.door, float)
        normal_g = self._door_normal  # the global frame is the chair frame at detection
        (hx, hy, _), (gx, gy), (nx, ny) = pose_h.tolist(), door_g.tolist(), normal_g.tolist()
        to_door = (hx - gx) * nx + (hy - gy) * ny  # < 0 before the door line
        dist = math.hypot(hx - gx, hy - gy)

        if self._backoff_since is not None:  # a back-off runs to its end (module doc)
            return self._wait(t, "backing off", scan)
        # at rest there is nothing to brake: planning (which may move away) takes over
        moving = abs(enc.u) >= 0.03 or abs(enc.w) >= 0.05
        # a stop with the drives, once begun, runs to rest (_brake): the look-ahead of a
        # chair braking hard clears before it stops, and easing out from there is a jerk
        obstacle = moving and (self._emergency or self._path_obstructed(enc.u, enc.w))
        need_plan = self.path is None or self.path.blocked or self.path.trajectory is None
        if not need_plan and dist > cfg.stop_replanning_within and to_door < 0:
            need_plan = self.path.reached_first_node(pose_h[:2], cfg.replan_tol)
        if not need_plan and self.phase == Phase.TRACK and not obstacle:
            # the rest of the trajectory must stay footprint-clear: replan at once if not
            ahead = self._trajectory_conflict(self.path.trajectory, t, cfg.check_ahead)
            if not ahead.clear:
                need_plan = True
                if dist <= cfg.stop_replanning_within or to_door >= 0:
                    # no frontier search this near: stop, then the final approach
                    self.path.blocked = True
                    self.path.reason = ("a person in the doorway's way" if ahead.person
                                        else "the way through is not clear")
        # after a stop, plan again only once the chair is (nearly) at rest, so that the
        # new trajectory never starts against the chair's own motion (e.g. backing off)
        at_rest = (abs(enc.u) < 0.03 and abs(enc.w) < 0.05 and abs(self._last_cmd[0]) < 0.02
                   and abs(self._last_cmd[1]) < 0.05)
        settled = (self.phase == Phase.TRACK and self.path is not None
                   and not self.path.blocked) or at_rest
        if need_plan and scan is not None and settled and (
                dist > cfg.stop_replanning_within or self.path is None or self.path.blocked):
            self._plan(scan, pose_h, door_g, normal_g, t)
        if self.path is None and not obstacle and not settled:
            # e.g. the door was found while turning in place: come to rest first
            return self._command(*self._ease_to_rest())
        if obstacle or self.path is None or self.path.blocked:
            reason = "obstacle ahead" if obstacle else (
                self.path.reason if self.path is not None else "stopping")
            return self._wait(t, reason, scan)
        if self.phase != Phase.TRACK:
            self._tracking_since = t
        if t - self._tracking_since >= cfg.unblocked_after and not self.path.patient:
            # tracked long enough: the blockage is over (brief bursts of tracking between
            # stops, e.g. nosing into a corner again and again, do not reset the clock;
            # nor does a patient plan: planning.around)
            self.blocked_since = None
            self._backed = 0.0
        self.phase = Phase.TRACK
        self.reason = ""
        self._emergency = False
        traj = self.path.trajectory
        ref = self._desired(traj, t)
        if traj.done(t) and abs(enc.u) < 0.03 and to_door > 0:
            self.phase = Phase.DONE
            self.result = "crossed"
            return self._command(0.0, 0.0)
        u_ref, w_ref = self.controller.command(t, pose_h, enc.u, enc.w,
                                               Reference(ref.h, ref.dh, ref.ddh), DT)
        return self._command(u_ref, w_ref)

    def _perceive(self, scan: Scan, t: float) -> None:
        """Fold the scan into the obstacle memory and gather what the footprint test
        avoids this period: the memory's points (margins by place: ``jamb`` within the
        doorway's passage, from the chair's rear at the start of the straight approach
        to its front at the end of the crossing, :func:`footprint.passage_depth`;
        ``wall`` elsewhere) and the people."""
        cfg = self.config
        cl = cfg.clearance
        if not self.started:  # searching: the dead-reckoned frame, no doorway yet
            self.memory.update(scan, self._dr)
            known = Obstacles(self.memory.points(), people=self.memory.people(), t=t,
                              person_margin=cl.person, horizon=cl.horizon, growth=cl.growth)
            known.static_margins(None, cl)
            self._known = known
            return
        door = np.asarray(self.localizer.door, float)
        n = self._door_normal
        along = np.array([-n[1], n[0]]) * 0.5 * self._door_width
        jambs = [(*(door + sgn * along).tolist(), 0.2) for sgn in (-1.0, 1.0)]
        self.memory.update(scan, self.localizer.pose, jambs)
        known = Obstacles(self.memory.points(), people=self.memory.people(), t=t,
                          person_margin=cl.person, horizon=cl.horizon, growth=cl.growth)
        known.static_margins(door, cl, self._door_radius, n, self._passage)
        self._known = known
        self._walkers = [(a, b) for tr, (a, b) in self.memory.assigned
                         if tr.hits >= cfg.memory.confirm and tr.speed > WALKING]
        self._met_people |= len(known.people) > 0

    def _desired(self, traj, t: float) -> DesiredState:
        """``traj.state(t)``, kept for the snapshot of the same step."""
        if self._ref is None or self._ref[0] is not traj or self._ref[1] != t:
            self._ref = (traj, t, traj.state(t))
        return self._ref[2]

    def _period_velocity(self, enc) -> tuple[float, float]:
        """(u, ω) averaged over the last control period, from the change of the ticks.

        The encoders' own ``u``, ``w`` are differenced over a short window (the
        controller wants them fresh); dead reckoning over 0.1 s wants the average.
        """
        prev, self._ticks = self._ticks, np.asarray(enc.ticks).tolist()
        if prev is None:
            return enc.u, enc.w
        k = 2 * math.pi / enc.ticks_per_rev
        dr, dl = (self._ticks[0] - prev[0]) * k, (self._ticks[1] - prev[1]) * k
        r, d = self.chair.wheel_radius, self.chair.track
        return r * (dr + dl) / (2 * DT), r * (dr - dl) / (d * DT)

    def _plan(self, scan: Scan, pose_h, door_g, normal_g, t: float) -> None:
        moving = self.path is not None and self.path.trajectory is not None and \
            not self.path.blocked and self.phase == Phase.TRACK
        if moving:
            start = self.path.trajectory.state(t)
        elif self._measured[0] > 0.05:  # after a stop: as the chair moves now
            start = DesiredState(t, pose_h[:2].copy(), J_matrix(pose_h[2], self.chair.control_point)
                                 @ np.array(self._measured), np.zeros(2))
        else:  # at rest (or creeping back): start at rest, along the heading
            start = None
        if moving and self._still_clear(t, door_g):
            self._kept += 1  # the current path is still free: keep it (module doc)
            self._planned_door = door_g.copy()
            return
        near = float(np.hypot(*(pose_h[:2] - door_g))) <= self.config.stop_replanning_within
        if near:
            path = self._final_approach(scan, pose_h, door_g, normal_g, start, t)
        else:
            path = self.planner.plan(scan, pose_h, door_g, normal_g, start, t, self._known,
                                     self._walkers, self._waited(t))
        self.path = path
        self.plans.append(path)
        self._planned_door = door_g.copy()
        if not path.blocked:
            self.controller.new_trajectory()

    def _final_approach(self, scan: Scan, pose_h, door_g, normal_g, start, t: float) -> Path:
        """Within ``stop_replanning_within`` of the door (e.g. after waiting for a person
        in it): no frontier search, the rest is straight through the doorway along its
        normal to ``beyond`` past it, tested with the swept footprint like every plan."""
        cfg = self.config
        h = pose_h[:2]
        n = np.asarray(normal_g, float)
        beyond = self.planner_params.beyond
        pts = [door_g + k * n for k in (-0.4, -0.2, 0.0, 0.4, 0.8, beyond)]
        pts = [p for p in pts if (p - h) @ n > 0.15] or [h + 0.3 * n]
        nodes = np.array(pts)
        path = Path(nodes, int(np.argmin(np.hypot(*(nodes - door_g).T))), door_g.copy(), n)
        traj = build_trajectory(np.vstack([h, nodes]), cfg.limits, t0=t, start=start,
                                heading=pose_h[2],
                                slow_points=slow_points(door_g, self._known.people))
        path.trajectory = traj
        waited = self._waited(t)
        spare = self.planner.spare(start, waited)
        conflict = self.planner.test(path, t, pose_h[2], self._known, spare)
        if conflict.clear:
            self.planner.mark_patient(path, t, pose_h[2], self._known, spare)
        else:
            self.planner.attempts = []
            moves = self.planner.motions(scan, pose_h, door_g, n, start, t, self._known,
                                         waited)
            if moves is not None:
                return moves
            path.trajectory = None
            path.blocked = True
            path.reason = ("a person in the doorway's way (final approach)" if conflict.person
                           else "doorway not clear (final approach)")
        return path

    def _waited(self, t: float) -> float:
        """s since the current blockage began, as patience counts it
        (:meth:`SweptPlanner.spare`): 0 when there is none, and while a tracked person
        walks or was not seen in this scan. Patience is for people who stay, in view: a
        remembered person may have walked out of it (door-middle with a person pausing in
        the way, ``test_faults_for_20_seeds[pause]``: a patient plan around one who had
        left the fan ended facing a wall, and 13 of 20 seeds gave up)."""
        if self.blocked_since is None:
            return 0.0
        confirm = self.config.memory.confirm
        seen = {id(tr) for tr, _ in self.memory.assigned}
        if any(tr.hits >= confirm and (id(tr) not in seen or tr.speed > WALKING)
               for tr in self.memory.tracks):
            return 0.0
        return t - self.blocked_since

    def _trajectory_conflict(self, traj, t: float, horizon: float) -> Conflict:
        """The swept-footprint test of ``traj`` from now for ``horizon`` seconds, from the
        chair's estimated heading: people on every pose, the static points on those the
        chair drives before its next replan, as the planner tests its plans
        (:func:`footprint.static_reach`)."""
        psi = float(self.localizer.pose[2])
        poses, ts = trajectory_poses(traj, t, t + horizon, psi, self.body)
        reach = static_reach(poses, self.body, self.localizer.door, self.planner.replan_beyond,
                             self.planner.last_band, ts)
        return first_conflict_until(poses, ts, self.body, self._known, reach)

    def _still_clear(self, t: float, door_g: np.ndarray) -> bool:
        """Is the rest of the current trajectory still footprint-clear, and the door where
        it was planned to? Then replanning would only change a good path."""
        cfg = self.config
        if not cfg.keep_clear_paths or self._planned_door is None:
            return False
        if np.hypot(*(door_g - self._planned_door)) > cfg.door_moved_tol:
            return False
        traj = self.path.trajectory
        return self._trajectory_conflict(traj, t, traj.t0 + traj.duration - t).clear

    def _path_obstructed(self, u: float, w: float, seconds: float | None = None) -> bool:
        """The look-ahead: would the footprint, moved along (u, ω) for ``seconds``
        (default ``lookahead``; 0.1 s steps) from the chair's pose in the memory's frame
        (the SLAM estimate; dead reckoning while searching), break a margin of the
        swept-footprint test (walls and jambs from the memory, people predicted)? Then
        brake: the trajectory was tested when planned and every period since, but the
        chair is where it is, not where it was meant to be, and people move."""
        n = max(1, int(round((self.config.lookahead if seconds is None else seconds) / DT)))
        pose = self.localizer.pose if self.started else self._dr
        poses = motion_poses(pose, np.full(n, u), np.full(n, w), DT)
        return not first_conflict(poses, self._known.t + DT * np.arange(n + 1), self.body,
                                  self._known).clear

    def _approaching(self) -> bool:
        """Is a tracked person within ``approach_range`` of the chair and coming closer
        faster than ``approach_backoff``?"""
        cfg = self.config
        x, y, _ = (float(v) for v in self.localizer.pose)
        for px, py, vx, vy, r, _g in self._known.people.tolist():
            dx, dy = x - px, y - py
            d = math.hypot(dx, dy)
            if d - r - self.body.reach > cfg.approach_range or d < 1e-6:
                continue
            if (vx * dx + vy * dy) / d > cfg.approach_backoff:
                return True
        return False

    def _confirmed(self, t: float, doors: list[Doorway]) -> bool:
        """Feed this scan's doorways to the confirmation (SLAM frame); ``False`` once the
        SLAM's doorway has gone ``confirm_scans`` scans unconfirmed (module docstring)."""
        conf = self.confirmation
        conf.update(t, self.localizer.pose, doors)
        door_g = np.asarray(self.localizer.door, float)
        if any(float(np.hypot(*(c.midpoint - door_g))) <= conf.params.gate
               for c in conf.confirmed):
            self.confirmation = None  # confirmed: the pipeline acts on it
            return True
        return round((t - self.detected_at) / DT) + 1 < self.config.confirm_scans

    def _abandon(self) -> tuple[float, float]:
        """The doorway was not confirmed: drop the SLAM and its plans, search again (come
        gently to rest first). The obstacle memory goes back to the dead-reckoned frame."""
        self.memory.moved(self.localizer.pose, self._dr)
        self.localizer = self._make_localizer()
        self.confirmation = None
        self.detected_at = None
        self.path = None
        self._door_normal = self._planned_door = None
        self._widths = []
        self._known = Obstacles()
        self._walkers = []
        self.phase = Phase.SEARCH
        return self._command(*self._ease_to_rest())

    def _search(self) -> tuple[float, float]:
        """Turn in place looking for a doorway (module doc). The turn is tested with the
        swept footprint for ``search_lookahead`` s against the obstacle memory (in the
        dead-reckoned frame: the laser sees only ahead, a person who walked up beside the
        chair is behind the fan when its front corner sweeps there); if it is not free the
        chair turns the other way, and if neither is, it waits. One full turn without a
        doorway ends the run as "no door" — unless people were seen: one may stand in
        the doorway and hide it, so the search goes on up to ``search_timeout`` s."""
        cfg = self.config
        self.phase = Phase.SEARCH
        self._search_time += DT
        h = self._turned[0] + self._measured[1] * DT
        self._turned = np.array([h, min(self._turned[1], h), max(self._turned[2], h)])
        self._people_seen |= any(tr.hits >= cfg.memory.confirm for tr in self.memory.tracks)
        if self._searched > 2 * math.pi and (
                not self._people_seen or self._search_time > cfg.search_timeout):
            self.result = "no door"
            self.phase = Phase.DONE
            return self._command(0.0, 0.0)
        w = cfg.search_turn_rate * self._search_dir
        ahead = cfg.search_lookahead
        if self._path_obstructed(0.0, w, ahead):
            if self._path_obstructed(0.0, -w, ahead):
                return self._make_room()
            self._search_dir, w = -self._search_dir, -w
        if abs(self._last_cmd[0]) > 0.02:  # it made room: come to rest, then turn
            return self._command(*self._ease_to_rest())
        self.reason = ""
        self._searched += abs(w) * DT
        return self._command(0.0, w)

    def _make_room(self) -> tuple[float, float]:
        """Neither turn of the search is free (someone stands within the reach of the
        chair's corners): drive straight at ``SHIFT_SPEED`` while the footprint test of
        ``SHIFT_LOOKAHEAD`` s of it passes, forward (into what the laser sees) or else
        back, the latter only where the laser has looked: when the heading is a quarter
        turn from either end of the headings the search turned through, the fan (±90°)
        has pointed straight behind the chair, and the memory holds what is there
        (but for the ring within the laser's 0.62 m of the axle, which no heading
        shows), by at most ``SEARCH_SHIFT`` in all; the speed changes by
        ``stop_decel``·DT a period. If neither is free, or the shift is used up, wait."""
        u_last = self._last_cmd[0]
        du = self.config.stop_decel * DT
        self._shifted += abs(self._measured[0]) * DT
        if self._shifted < SEARCH_SHIFT:
            h, lo, hi = self._turned.tolist()
            looked = h - lo >= 0.5 * math.pi or hi - h >= 0.5 * math.pi
            ways = (SHIFT_SPEED, -SHIFT_SPEED) if looked else (SHIFT_SPEED,)
            for u in ways:
                if not self._path_obstructed(u, 0.0, SHIFT_LOOKAHEAD):
                    self.reason = "someone beside the chair: making room to turn"
                    return self._command(min(max(u, u_last - du), u_last + du), 0.0)
        self.reason = "someone beside the chair: waiting to turn"
        return self._command(*self._ease_to_rest())

    def _wait(self, t: float, reason: str, scan: Scan | None) -> tuple[float, float]:
        """Stop and wait: gently (:meth:`_ease_to_rest`) for a blocked path, with the
        gentlest braking that keeps the margins (:meth:`_brake`) for an obstacle in the
        look-ahead; back off after ``backoff_after`` s where nobody was seen, or at once
        when a person comes towards the chair (module doc)."""
        self.phase = Phase.WAIT
        if reason != "backing off":
            self.reason = reason
        urgent = reason == "obstacle ahead"
        if urgent:
            self.path = None
        if self.blocked_since is None:
            self.blocked_since = t
        if t - self.blocked_since > self.config.blocked_timeout:
            self.result = "blocked"
            self.phase = Phase.DONE
        cfg = self.config
        waited = t - self.blocked_since
        du = cfg.stop_decel * DT
        u_last = self._last_cmd[0]
        room = min(cfg.backoff_distance, self._room_behind())
        # the timed back-off only where no one was seen: it is blind behind, and one
        # backed a waiting chair into a person who had walked behind it unseen
        if self._backoff_since is None and self._backed < room - 0.1 and \
                abs(self._measured[0]) < 0.05 and (
                (waited > cfg.backoff_after and not self._met_people) or self._approaching()):
            # make room: someone may be waiting for the chair as it waits for them
            self._backoff_since = t
            self._backoff_room = self._backed + room
            self.reason = f"{self.reason}; backing off" if self.reason else "backing off"
        if self._backoff_since is not None:
            longest = 2.0 * cfg.backoff_distance / cfg.backoff_speed
            if self._backed < min(self._backoff_room, cfg.backoff_distance) and \
                    t - self._backoff_since < longest:
                self._backed += abs(self._measured[0]) * DT
                u = max(-cfg.backoff_speed, u_last - du)
                if self._path_obstructed(min(u, -0.05), 0.0):
                    # the memory says something is behind: the back-off ends here
                    self._backed = cfg.backoff_distance
                else:
                    return self._command(u, self._backoff_turn(u))
            self._backoff_since = None  # backed off: come to rest (below), then replan
            self._backed = max(self._backed, cfg.backoff_distance)
        if urgent:
            return self._brake()
        return self._command(*self._ease_to_rest())

    def _ease_to_rest(self) -> tuple[float, float]:
        """The next command of a gentle stop from the last one: the speed towards 0 by
        ``stop_decel``·DT, on the arc it was driving (ω scaled with u: straightening it
        ran a chair coasting off a curve into the wall it was leaving; the same arc
        :meth:`_brake` tests), or, turning in place, the yaw rate down by twice that.
        Ending a back-off it eases out of it the same way."""
        u_last, w_last = self._last_cmd
        du = self.config.stop_decel * DT
        u = math.copysign(max(0.0, abs(u_last) - du), u_last)
        if abs(u_last) > 0.02:
            return u, w_last * u / u_last
        return u, math.copysign(max(0.0, abs(w_last) - 2 * du), w_last)

    def _brake(self) -> tuple[float, float]:
        """The command of the gentlest stop that keeps the margins: the look-ahead found the
        motion as it is breaking one. Braking at ``stop_decel``, then 1.0 and 1.4 m/s² (the
        yaw rate scaled with the speed, so the chair stays on its arc) is tested with the
        swept footprint to rest, every margin grown by ``clearance.spare`` (the chair
        does not follow a braking command exactly; without it two gentle stops ended
        against a wall); the first that passes is taken. If none does, the margins are
        lost: the chair brakes with the drives (:meth:`_model_stop`) to rest — once begun,
        the stop runs to its end, the look-ahead clear or not — along a jerk-limited
        profile (:func:`pipeline.braking.braking_decel`): its deceleration grows by
        ``emergency_jerk``·DT a period from what the encoders measured when it began, up
        to ``emergency_decel``, and falls back to 0 at that rate as the speed does, so
        that the comfort limit of the jerk bounds the start and the end of the stop
        alike — unless only a harder stop has the chair at rest before it would touch a
        wall or a person (:meth:`_gentlest_jerk`). The model with θ̂ is not the chair:
        the aim given to the model is divided by the ratio of the deceleration the
        encoders measured over the last period to the one aimed at (averaged with the
        ratio before; chairs braked 15–27 % harder than θ̂ said in the sweeps' stops,
        and the profile's jerk with them). That stop is as short as letting the chair
        coast down with a zero command (0.28 m from 0.7 m/s, the drives' lag aside), and
        coasting starts at its full deceleration, a jerk above the comfort limit.
        An instant stop from 0.7 m/s is a jerk above the comfort limit at the control
        period; most stops need not be one. Returns the command (and notes what it
        expects the chair to do, :meth:`_command`)."""
        u0, w0 = (float(v) for v in self._measured)
        if abs(u0) < 0.03:
            self._emergency = False
            return self._command(0.0, 0.0)
        if not self._emergency:
            for decel in (self.config.stop_decel, 1.0, 1.4):
                if self._stop_keeps_margins(decel):
                    u = math.copysign(max(0.0, abs(u0) - decel * DT), u0)
                    return self._command(u, w0 * u / u0)
            self._emergency = True
            # from the deceleration measured now, or from 0 if the chair was speeding up
            # (a stop the margins call for does not spend periods easing off a speed-up)
            self._brake_decel = max(0.0, self._slowing * math.copysign(1.0, u0))
            self._brake_gain = 1.0
            self._brake_jerk = self._gentlest_jerk(u0, self._brake_decel)
        elif self._brake_decel >= 0.2:
            # the chair's deceleration over the last period against the one aimed at: θ̂
            # is not the chair (an occupant heavier or lighter than θ̂ says), and the
            # next aim is scaled by it, or the realised profile would overshoot the jerk
            slowing = self._slowing * math.copysign(1.0, u0)
            ratio = min(max(slowing / self._brake_decel, 0.5), 2.0)
            self._brake_gain = 0.5 * (self._brake_gain + ratio)  # one period is noisy
        cfg = self.config
        decel = braking_decel(abs(u0), self._brake_decel, self._brake_jerk,
                              cfg.emergency_decel, DT)
        self._brake_decel = decel
        u_ref, w_ref, _, _ = self._model_stop(u0, w0, decel / self._brake_gain)
        u1 = math.copysign(max(0.0, abs(u0) - decel * DT), u0)
        w1 = w0 * u1 / u0
        # the gentle stop after this one and the SLAM's prediction (slam_odometry
        # "command") take the speed the chair is brought to, not the braking command
        self._command(u1, w1)
        return u_ref, w_ref

    def _gentlest_jerk(self, u0: float, decel: float) -> float:
        """The jerk limit of a stop with the drives from the measured motion (deceleration
        ``decel`` now): ``emergency_jerk`` if the footprint, braked so to rest, touches
        no wall and no person as predicted (every margin 0) while it still moves
        (> 0.02 m/s), else twice that if that does, else none (``emergency_decel`` at
        once). The comfort limit yields to *passive safety* (Fraichard 2007: if a
        person meets the chair, it is at rest): a walker who crosses 0.7 m ahead of a
        chair at 0.74 m/s met it still moving at 0.05 m/s under 3.5 m/s³ alone; with
        this choice the chair is at rest a period before (tests/pipeline/
        test_flat_world.py). Once a stop, not every period."""
        cfg = self.config
        known = self._known
        touch = replace(known, margins=np.zeros(len(known.margins)), person_margin=0.0)
        sign = math.copysign(1.0, u0)
        for jerk in (cfg.emergency_jerk, 2.0 * cfg.emergency_jerk):
            decels = np.array(stop_profile(abs(u0), decel, jerk, cfg.emergency_decel, DT))
            us = abs(u0) - np.cumsum(decels) * DT
            moving = np.concatenate(([abs(u0)], us[us > 0.02])) * sign
            if self._speeds_keep_margins(moving, touch, spare=0.0):
                return jerk
        return math.inf

    def _model_stop(self, u0: float, w0: float,
                    decel: float) -> tuple[float, float, float, float]:
        """(u_ref, ω_ref, u1, ω1): the command that brings the measured (u0, ω0) to
        (u1, ω1 = ω0·u1/u0), u1 = |u0| − ``decel``·DT towards 0, by the end of the
        period, by the dynamic model with θ̂
        (paper §II-E 1). Held for the period, the model's velocity equations are linear
        and first order: u̇ = (u_ref + θ3ω² − θ4u)/θ1 relaxes u to u_∞ = (u_ref + θ3ω²)/θ4
        with time constant θ1/θ4, so u1 = u_∞ + (u0 − u_∞)E, E = exp(−θ4 DT/θ1), gives
        u_ref = θ4 (u1 − u0 E)/(1 − E) − θ3ω̄², ω̄² the mean of ω² over the period were ω
        linear in time; ω likewise with ω_∞ = ω_ref/(θ5ū + θ6) and time constant
        θ2/(θ5ū + θ6), ū the mean of u0 and u1 (the equations couple through θ3ω² and
        θ5uω; up to 1 rad/s the chair lands within 1e-3 m/s of (u1, ω1):
        tests/pipeline/test_braking.py). A braking command of 0 leaves the chair to coast
        down with that time constant — θ1/θ4 ≈ 0.4 s, 0.3 m from 0.7 m/s for the 55 kg
        chair, more for a heavier one; this one brakes with the drives (a negative
        u_ref while u > 0), as hard as ``decel``, never into reverse."""
        t1, t2, t3, t4, t5, t6 = (float(v) for v in self.controller.theta_hat)
        u1 = math.copysign(max(0.0, abs(u0) - decel * DT), u0)
        w1 = w0 * u1 / u0 if abs(u0) > 1e-9 else 0.0
        e = math.exp(-t4 * DT / t1)
        w2 = (w0 * w0 + w0 * w1 + w1 * w1) / 3.0  # ω² over the period, ω taken linear
        u_ref = t4 * (u1 - u0 * e) / (1.0 - e) - t3 * w2
        kw = t5 * 0.5 * (u0 + u1) + t6  # u likewise, in ω's equation
        ew = math.exp(-kw * DT / t2) if kw > 1e-6 else 1.0
        w_ref = kw * (w1 - w0 * ew) / (1.0 - ew) if ew < 1.0 else w1
        return u_ref, w_ref, u1, w1

    def _stop_keeps_margins(self, decel: float) -> bool:
        """Does a stop from the measured motion at ``decel`` m/s², on its arc, keep every
        margin grown by ``clearance.spare`` (the swept-footprint test to rest)? The chair
        answers a command ``BRAKE_LAG`` s late (its drives' response; a loaded chair
        stopping from 0.6 m/s kept its speed for 0.2 s), so the stop is tested after
        that long at the present motion."""
        u0 = float(self._measured[0])
        if abs(u0) < 0.03:
            return True
        lag = int(round(BRAKE_LAG / DT))
        n = int(math.ceil(abs(u0) / (decel * DT)))
        us = np.array([u0] * lag + [math.copysign(max(0.0, abs(u0) - decel * DT * (k + 1)), u0)
                                    for k in range(n)])
        return self._speeds_keep_margins(us, self._known, self.config.clearance.spare)

    def _speeds_keep_margins(self, us: np.ndarray, obstacles: Obstacles, spare: float) -> bool:
        """Does the measured motion, its speed going through ``us`` (one a period) and its
        yaw rate scaled with it (the same arc), keep the margins of ``obstacles`` + ``spare``?"""
        u0, w0 = (float(v) for v in self._measured)
        ws = w0 * us / u0 if abs(u0) > 1e-9 else np.zeros_like(us)
        poses = motion_poses(self.localizer.pose, us, ws, DT)
        return first_conflict(poses, obstacles.t + DT * np.arange(len(us) + 1), self.body,
                              obstacles, spare=spare).clear

    def _room_behind(self) -> float:
        """How far the chair may back off into space it knows is clear: the distance it
        has driven forward along its present heading since it last turned (its body was
        there; the laser sees only ahead, so what lies behind a chair that turned in place
        is unknown). At the start it takes ``start_room_behind`` behind it as clear."""
        x, y, psi = (float(v) for v in self._dr)
        rx, ry, _ = (float(v) for v in self._drive_ref)
        return max(0.0, (x - rx) * math.cos(psi) + (y - ry) * math.sin(psi) - 0.05)

    def _backoff_turn(self, u: float) -> float:
        """Yaw rate while backing off at ``u``: towards the doorway's axis.

        The aim is the point of the axis (SLAM estimates of the doorway and its normal)
        ``backoff_aim`` ahead of the axle's foot on it; turning to face it lines the
        chair up with the doorway — far before the doorway that is facing the doorway,
        inside it, keeping straight. The turn is taken only if the footprint, moved
        along (u, ω) for ``lookahead`` s, passes the swept-footprint test; else 0. Where a
        person was ever seen it is 0: a turn sweeps the chair's sides, which the laser
        does not see, and a person who walked up beside the chair and stopped there is
        in no memory once their track has faded (held-out run 80164: the turn swung the
        front corner into one at 0.1 m/s); backing straight sweeps only what is behind.
        """
        if not self.started or self._met_people:
            return 0.0
        x, y, psi = (float(v) for v in self.localizer.pose)
        door = np.asarray(self.localizer.door, float)
        n = self._door_normal
        along = float((np.array([x, y]) - door) @ n)
        aim = door + (along + self.config.backoff_aim) * n
        err = wrap(math.atan2(aim[1] - y, aim[0] - x) - psi)
        rate = self.config.backoff_turn_rate
        w = min(max(err, -rate), rate)
        if w != 0.0 and self._path_obstructed(u, w):
            return 0.0
        return w

    @property
    def door_width(self) -> float | None:
        """The width of the doorway the chair is crossing, as the pipeline sees it: the
        median width of the detections that fell within 0.3 m of its doorway estimate
        (None before the first)."""
        return float(np.median(self._widths)) if self._widths else None

    def _note_width(self, door: Doorway) -> None:
        (mx, my), (x, y, psi) = door.midpoint.tolist(), self.localizer.pose.tolist()
        gx, gy = (float(v) for v in self.localizer.door)
        c, s = math.cos(psi), math.sin(psi)
        if math.hypot(x + c * mx - s * my - gx, y + s * mx + c * my - gy) < 0.3:
            self._widths.append(float(door.width))

    def _command(self, u_ref: float, w_ref: float) -> tuple[float, float]:
        self._last_cmd = (float(u_ref), float(w_ref))
        return self._last_cmd
