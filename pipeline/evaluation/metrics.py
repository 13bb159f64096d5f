"""Metrics of a closed-loop run, from ground truth (paper §III).

This is the one place in ``pipeline/`` that reads the twin's ground truth — after the
run, to judge it. Nothing here feeds back into the pipeline.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from wheelchair_twin.pipeline.evaluation.consistency import nees, pose_error


@dataclass
class Sample:
    """One control period, as recorded by the runner."""

    t: float
    axle: np.ndarray  # true (x, y, ψ)
    h: np.ndarray  # true h (x, y)
    u: float
    w: float
    contacts: tuple[str, ...]
    clearance: float
    phase: str
    u_ref: float
    w_ref: float
    est_axle: np.ndarray | None = None  # SLAM pose (global frame)
    est_cov: np.ndarray | None = None
    h_d: np.ndarray | None = None  # desired h (global frame)
    mode: int = 0
    person: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    # the world pose of est_axle's global frame: the true axle pose when the SLAM that
    # gave it started (a doorway left unconfirmed drops the SLAM; the next detection
    # starts another, in the chair's frame then)
    slam_frame: np.ndarray | None = None


@dataclass
class Metrics:
    """What ``wheelchair-twin run --json`` reports (SI units)."""

    crossed: bool
    collision: bool
    blocked: bool
    result: str
    min_clearance_m: float
    time_s: float
    rms_tracking_m: float
    peak_accel_mps2: float
    peak_jerk_mps3: float
    peak_yaw_accel_radps2: float
    peak_speed_near_door_mps: float
    theta_hat: list[float]
    slam_error_at_door_m: float
    slam_heading_error_at_door_deg: float
    nees_mean: float
    contacts: list[str]
    doorway_xy: list[float] | None = None
    doorway_width_m: float = math.nan
    doorway_estimate_xy: list[float] | None = None
    doorway_estimate_width_m: float = math.nan
    person_clearance_m: list[float] = field(default_factory=list)  # per person, closest
    min_person_clearance_m: float = math.inf  # the least of those (inf: no people)
    wait_s: float = 0.0  # time spent in the wait phase

    def to_dict(self) -> dict:
        d = asdict(self)
        for k, v in d.items():
            if isinstance(v, float) and not math.isfinite(v):
                d[k] = None
        return d


def footprint_corners(axle: np.ndarray, rear: float, front: float, width: float) -> np.ndarray:
    """(4, 2) world corners of the chair's footprint rectangle."""
    x, y, psi = axle
    c, s = math.cos(psi), math.sin(psi)
    local = np.array([[-rear, -width / 2], [-rear, width / 2], [front, width / 2],
                      [front, -width / 2]])
    return np.array([x, y]) + local @ np.array([[c, s], [-s, c]])


def judged_door(samples: list[Sample], doorways, outlines: dict[str, np.ndarray], chair):
    """The true doorway a run is judged against: of the room's declared ``doorways``
    (``Scenario.doorways()``) the one the chair's footprint ended beyond (else the one
    nearest its end); in a room that declares none, the doorway its path went through as
    the room's geometry (``outlines``, :mod:`pipeline.evaluation.passage`) shows; None
    if there is none."""
    if not samples:
        return doorways[0] if doorways else None
    if not doorways:
        from wheelchair_twin.pipeline.evaluation.passage import doorway_crossed

        path = np.array([s.axle[:2] for s in samples])
        return doorway_crossed(outlines, path, chair.width)
    if len(doorways) == 1:
        return doorways[0]
    rear, front = -chair.footprint[0], chair.footprint[1]
    corners = footprint_corners(samples[-1].axle, rear, front, chair.width)
    end = np.asarray(samples[-1].axle[:2])

    def rank(d):
        past = float(((corners - d.jambs[0]) @ d.normal).min())
        return (past <= 0.0, float(np.hypot(*(end - d.midpoint))))

    return min(doorways, key=rank)


def footprint_gap(axle: np.ndarray, rear: float, front: float, width: float,
                  point: np.ndarray) -> float:
    """Distance from ``point`` to the footprint rectangle at ``axle`` (negative inside)."""
    x, y, psi = (float(v) for v in axle)
    c, s = math.cos(psi), math.sin(psi)
    dx, dy = float(point[0]) - x, float(point[1]) - y
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    ex = abs(lx - 0.5 * (front - rear)) - 0.5 * (front + rear)
    ey = abs(ly) - 0.5 * width
    return math.hypot(ex, ey) if ex > 0 and ey > 0 else max(ex, ey)


def closest_approaches(samples: list[Sample], chair, radii) -> list[tuple[int, float]]:
    """For each person (``radii``: their radii, in the order of ``Sample.person``): the
    index of the sample where the true footprint came closest to them and that clearance
    (m; footprint to the person's outline, ≤ 0 on contact)."""
    rear, front = -chair.footprint[0], chair.footprint[1]
    out = []
    for i, r in enumerate(radii):
        best, at = math.inf, -1
        for k, s in enumerate(samples):
            if len(s.person) > i:
                g = footprint_gap(s.axle, rear, front, chair.width, s.person[i]) - r
                if g < best:
                    best, at = g, k
        out.append((at, best))
    return out


def compute(samples: list[Sample], door, chair, *, result: str, theta_hat: np.ndarray,
            frame: np.ndarray | None, dt: float = 0.1, beyond_limit: float = 1.5,
            estimate: tuple[np.ndarray, float] | None = None, person_radii=()) -> Metrics:
    """Judge a run. ``door`` is the true doorway it is judged against (:func:`judged_door`;
    metrics only), ``chair`` the :class:`twin.sim.ChairGeometry`, ``frame`` the true axle
    pose at the latest SLAM start (the frame of a sample without its own
    ``slam_frame``), ``estimate`` the pipeline's doorway (midpoint in its global frame,
    width) that ``frame`` places in the world for the report, ``person_radii`` the
    radii of the scenario's people. Each sample's SLAM error is taken in that sample's
    own SLAM frame: a pipeline that drops its SLAM (a doorway left unconfirmed) starts
    the next in another frame."""
    t = np.array([s.t for s in samples])
    contacts = sorted({c for s in samples for c in s.contacts})
    clearance = min((s.clearance for s in samples), default=math.inf)
    rear, front = -chair.footprint[0], chair.footprint[1]
    crossed = False
    time_s = float(t[-1]) if len(t) else 0.0
    if door is not None and samples:
        last = samples[-1]
        corners = footprint_corners(last.axle, rear, front, chair.width)
        past = (corners - door.jambs[0]) @ door.normal
        stopped = abs(last.u) < 0.05 and abs(last.w) < 0.1
        crossed = bool(past.min() > door.wall_thickness and past.min() <= door.wall_thickness
                       + beyond_limit and stopped)
    # true kinematics at the control period: linear (forward) acceleration and jerk from
    # the true forward speed, central differences on the 10 Hz grid
    vel = np.array([[s.u, s.w] for s in samples]) if samples else np.zeros((0, 2))
    if len(vel) >= 3:
        acc = np.gradient(vel[:, 0], dt)
        jerk = np.gradient(acc, dt)
        peak_acc = float(np.max(np.abs(acc)))
        peak_jerk = float(np.max(np.abs(jerk)))
        peak_yaw = float(np.max(np.abs(np.gradient(vel[:, 1], dt))))
    else:
        peak_acc = peak_jerk = peak_yaw = 0.0
    near = [abs(s.u) for s in samples if door is not None
            and np.hypot(*(s.h - door.midpoint)) < 1.0]
    # tracking (what the controller achieves on its own estimate) and SLAM errors
    track = [np.hypot(*(s.h_d - _h(s.est_axle, chair.control_point)))
             for s in samples if s.h_d is not None and s.est_axle is not None]
    err_at_door = head_at_door = math.nan
    nees_values = []
    for s in samples:
        at = s.slam_frame if s.slam_frame is not None else frame
        if s.est_axle is None or at is None:
            continue
        # the error in the sample's own SLAM frame: its length, its heading and its NEES
        # are those of the world frame (a rotation of e and P changes none of them)
        e = pose_error(at, s.axle, s.est_axle)
        cov = s.est_cov
        if cov is not None and np.all(np.isfinite(cov)) and np.linalg.det(cov) > 0:
            nees_values.append(nees(e, cov))
        if door is not None and math.isnan(err_at_door):
            if (s.h - door.jambs[0]) @ door.normal >= 0.0:
                err_at_door = float(np.hypot(*e[:2]))
                head_at_door = math.degrees(abs(e[2]))
    near_people = [g for _, g in closest_approaches(samples, chair, person_radii)]
    return Metrics(
        crossed=crossed and not contacts, collision=bool(contacts),
        blocked=result == "blocked", result=result,
        min_clearance_m=float(clearance), time_s=time_s,
        rms_tracking_m=float(np.sqrt(np.mean(np.square(track)))) if track else math.nan,
        peak_accel_mps2=peak_acc, peak_jerk_mps3=peak_jerk, peak_yaw_accel_radps2=peak_yaw,
        peak_speed_near_door_mps=float(max(near, default=0.0)),
        theta_hat=[float(v) for v in theta_hat],
        slam_error_at_door_m=err_at_door, slam_heading_error_at_door_deg=head_at_door,
        nees_mean=float(np.mean(nees_values)) if nees_values else math.nan,
        contacts=contacts,
        doorway_xy=[float(v) for v in door.midpoint] if door is not None else None,
        doorway_width_m=door.width if door is not None else math.nan,
        doorway_estimate_xy=_in_world(frame, estimate[0]) if (
            estimate is not None and frame is not None) else None,
        doorway_estimate_width_m=float(estimate[1]) if estimate is not None else math.nan,
        person_clearance_m=[float(g) for g in near_people],
        min_person_clearance_m=float(min(near_people, default=math.inf)),
        wait_s=float(dt * sum(1 for s in samples if s.phase == "wait")),
    )


def _in_world(frame: np.ndarray, point: np.ndarray) -> list[float]:
    """A point of the SLAM's global frame in the world (the frame: the true axle pose at
    the detection that started the SLAM running at the end)."""
    x, y, psi = (float(v) for v in frame)
    px, py = (float(v) for v in point)
    c, s = math.cos(psi), math.sin(psi)
    return [x + c * px - s * py, y + s * px + c * py]


def _h(axle: np.ndarray, a: float) -> np.ndarray:
    return np.asarray(axle[:2]) + a * np.array([math.cos(axle[2]), math.sin(axle[2])])
