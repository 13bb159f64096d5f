"""A second simulator for the closed loop, independent of MuJoCo and of the twin's rooms.

The twin's pipeline tests run the chair in MuJoCo: the twin's MJCF, its room generator,
its ``mj_ray`` fan, its people (capsules moved by the twin). A pipeline that only ever
met those inputs may depend on their quirks. This world shares none of them:

* **walls** are hand-written line segments (a thick wall is the four sides of a box,
  :func:`pipeline.bench.raycast2d.box`), cast against analytically
  (:func:`pipeline.bench.raycast2d.cast`, the ray caster of the perception tests);
* **people** are 16-gons of their radius, moved along straight legs between timed
  waypoints (:class:`Walker`), in the scan as walls are;
* **the chair** is the ideal 5-state model of the dynamics (paper §II-E 1: eq. 1's
  kinematics of h and the two velocity equations in θ1…θ6), integrated with RK4 by
  :class:`ideal_model.IdealChair` — the model the controller is designed on, but with a
  θ of its own (heavier than the controller's θ̂0, :data:`THETA`), and none of MuJoCo's
  contacts, wheel slip or actuator dynamics;
* **the encoders** are the integrated wheel angles quantised to ticks.

The truth of a run (the footprint's gap to every person and every wall, whether the whole
footprint got past the door wall) is computed here from the same geometry, exactly, and
never handed to the pipeline: it sees :class:`twin.observation.Observation` only. The
gaps are written here again rather than taken from ``pipeline.planning.footprint.gaps``:
a judge that shares the pipeline's own geometry would share its mistakes.
Nothing stops the chair at a wall: a negative gap is a collision the test reports.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from ideal_model import IdealChair

from wheelchair_twin.pipeline.bench.raycast2d import box, cast
from wheelchair_twin.pipeline.loop import DT, DoorCrossing, LoopConfig
from wheelchair_twin.twin.observation import Encoders, Observation
from wheelchair_twin.twin.sim import ChairGeometry

#: the default chair's build, written out (models/wheelchair's custom fields)
CHAIR = ChairGeometry(control_point=0.7, width=0.62, footprint=(-0.25, 0.75), track=0.54,
                      wheel_radius=0.17, laser_mount=(0.62, 0.0))
#: the flat world's chair: θ1 (mass) and θ2 (inertia) 30 % above the controller's θ̂0
#: (the 55 kg chair of Martins et al. 2008), so that the adaptation has work to do
THETA = np.array([0.3759 * 1.3, 0.0188 * 1.3, 0.0128, 1.0027, -0.0015, 0.9808])
TICKS = 65536


@dataclass(frozen=True)
class Walker:
    """A person: a disc of ``radius`` m whose centre moves straight between the timed
    ``waypoints`` (k, 3) = (x, y, t), standing at the first before and at the last after."""

    waypoints: np.ndarray
    radius: float = 0.22

    def at(self, t: float) -> np.ndarray:
        w = np.asarray(self.waypoints, float)
        return np.array([np.interp(t, w[:, 2], w[:, 0]), np.interp(t, w[:, 2], w[:, 1])])

    def outline(self, t: float, sides: int = 16) -> np.ndarray:
        """(sides, 2, 2) segments of the polygon round the disc (its edges' midpoints on
        the circle would leave corners outside it: the vertices are on a circle of
        radius / cos(π/sides), so that the polygon holds the disc)."""
        c = self.at(t)
        r = self.radius / math.cos(math.pi / sides)
        a = 2 * math.pi * np.arange(sides) / sides
        v = c + r * np.column_stack((np.cos(a), np.sin(a)))
        return np.stack((v, np.roll(v, -1, axis=0)), axis=1)


@dataclass(frozen=True)
class World:
    """A room whose door is in the wall at x = ``door_x`` … ``door_x + thickness``, the
    jambs at y = ``door_y`` (low, high); ``walls`` (k, 2, 2) segments."""

    walls: np.ndarray
    door_x: float
    thickness: float
    door_y: tuple[float, float]
    people: tuple[Walker, ...] = ()


def room(depth: float = 5.5, half: float = 2.2, door: tuple[float, float] = (-0.45, 0.45),
         thickness: float = 0.12, beyond: float = 3.0, people: tuple[Walker, ...] = ()) -> World:
    """The room [0, depth] × [−half, half], its door in the front wall between y = door,
    a second room ``beyond`` m deep behind it."""
    th = thickness
    y0, y1 = door
    walls = [box(-th, -half - th, 0.0, half + th), box(-th, -half - th, depth, -half),
             box(-th, half, depth, half + th),
             box(depth, -half - th, depth + th, y0), box(depth, y1, depth + th, half + th),
             box(depth + th, -half - th, depth + th + beyond, -half),
             box(depth + th, half, depth + th + beyond, half + th),
             box(depth + th + beyond, -half - th, depth + 2 * th + beyond, half + th)]
    return World(np.concatenate(walls), depth, th, (y0, y1), tuple(people))


def corners(axle: np.ndarray, chair: ChairGeometry = CHAIR) -> np.ndarray:
    """(4, 2) world corners of the footprint of the chair whose axle pose is ``axle``."""
    x, y, psi = axle
    rear, front = chair.footprint
    hw = chair.width / 2
    local = np.array([[rear, -hw], [front, -hw], [front, hw], [rear, hw]])
    c, s = math.cos(psi), math.sin(psi)
    return np.array([x, y]) + local @ np.array([[c, s], [-s, c]])


def _local(p: np.ndarray, axle: np.ndarray) -> np.ndarray:
    c, s = math.cos(axle[2]), math.sin(axle[2])
    d = np.asarray(p, float) - axle[:2]
    return np.stack((c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]), axis=-1)


def _point_rect(q: np.ndarray, chair: ChairGeometry) -> np.ndarray:
    """Distance of chair-frame points ``q`` (…, 2) from the footprint (0 inside)."""
    rear, front = chair.footprint
    hw = chair.width / 2
    dx = np.maximum(np.maximum(rear - q[..., 0], q[..., 0] - front), 0.0)
    dy = np.maximum(np.abs(q[..., 1]) - hw, 0.0)
    return np.hypot(dx, dy)


def _point_segments(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of the point ``p`` (2,) from each segment a[k]–b[k]."""
    e = b - a
    s = np.clip(np.einsum("kj,kj->k", p - a, e) / np.maximum(np.einsum("kj,kj->k", e, e), 1e-18),
                0.0, 1.0)
    return np.linalg.norm(a + s[:, None] * e - p, axis=1)


def _crosses(a, b, c, d) -> np.ndarray:
    """Whether segments a[k]–b[k] cross the segment c–d (proper or touching)."""
    def orient(p, q, r):
        return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - \
            (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0])
    o1, o2 = orient(a, b, c), orient(a, b, d)
    o3, o4 = orient(c, d, a), orient(c, d, b)
    return (o1 * o2 <= 0) & (o3 * o4 <= 0)


def wall_gap(walls: np.ndarray, axle: np.ndarray, chair: ChairGeometry = CHAIR) -> float:
    """The least distance between the footprint and the segments; negative when a segment
    enters the footprint (−1: the gap of a collision is not measured further)."""
    q = _local(walls, axle)  # (k, 2, 2) in the chair frame
    a, b = q[:, 0], q[:, 1]
    if np.any(_point_rect(a, chair) == 0.0) or np.any(_point_rect(b, chair) == 0.0):
        return -1.0
    rear, front = chair.footprint
    hw = chair.width / 2
    rc = np.array([[rear, -hw], [front, -hw], [front, hw], [rear, hw]])
    for i in range(4):
        if np.any(_crosses(a, b, rc[i], rc[(i + 1) % 4])):
            return -1.0
    d = min(float(_point_rect(a, chair).min()), float(_point_rect(b, chair).min()))
    for c in rc:
        d = min(d, float(_point_segments(c, a, b).min()))
    return d


def person_gap(person: Walker, t: float, axle: np.ndarray, chair: ChairGeometry = CHAIR) -> float:
    """The footprint's gap to the person's disc at time ``t`` (negative: overlap)."""
    return float(_point_rect(_local(person.at(t), axle), chair)) - person.radius


@dataclass
class FlatRun:
    """The truth of one run in the flat world, and what the pipeline said."""

    t: list[float] = field(default_factory=list)
    axle: list[np.ndarray] = field(default_factory=list)
    speed: list[float] = field(default_factory=list)
    person_gap: list[float] = field(default_factory=list)  # least over the people
    wall_gap: list[float] = field(default_factory=list)
    phase: list[str] = field(default_factory=list)
    reason: list[str] = field(default_factory=list)
    result: str = "timeout"
    crossed: bool = False

    @property
    def min_person_gap(self) -> float:
        return min(self.person_gap, default=math.inf)

    @property
    def min_wall_gap(self) -> float:
        return min(self.wall_gap)


def run(world: World, start: tuple[float, float, float], *, config: LoopConfig | None = None,
        time_limit: float = 60.0, seed: int = 0, sigma: float = 0.01,
        theta: np.ndarray = THETA, chair: ChairGeometry = CHAIR) -> FlatRun:
    """Drive the pipeline (:class:`pipeline.loop.DoorCrossing`) from the axle pose
    ``start`` (x, y, ψ) in ``world`` until it is done (and 1 s more) or ``time_limit``."""
    rng = np.random.default_rng(seed)
    a = chair.control_point
    x, y, psi = start
    sim = IdealChair(theta, a=a, state=np.array([x + a * math.cos(psi), y + a * math.sin(psi),
                                                 psi, 0.0, 0.0]))
    pipe = DoorCrossing(chair, config)
    wheel = np.zeros(2)  # right, left wheel angles (rad)
    out = FlatRun()
    done_at = None
    r, d = chair.wheel_radius, chair.track
    for k in range(int(round(time_limit / DT)) + 1):
        t = k * DT
        hx, hy, psi, u, w = sim.state
        axle = np.array([hx - a * math.cos(psi), hy - a * math.sin(psi), psi])
        segs = [world.walls] + [p.outline(t) for p in world.people]
        scan = cast(np.concatenate(segs), axle, mount=chair.laser_mount, sigma=sigma, rng=rng,
                    t=t)
        ticks = np.floor(wheel / (2 * math.pi) * TICKS).astype(np.int64)
        enc = Encoders(t=t, ticks=ticks, ticks_per_rev=TICKS, u=float(u), w=float(w),
                       window=0.02)
        u_ref, w_ref = pipe.step(Observation(t=t, scan=scan, encoders=enc))
        out.t.append(t)
        out.axle.append(axle)
        out.speed.append(float(u))
        out.person_gap.append(min((person_gap(p, t, axle, chair) for p in world.people),
                                  default=math.inf))
        out.wall_gap.append(wall_gap(world.walls, axle, chair))
        out.phase.append(str(pipe.phase))
        out.reason.append(pipe.reason)
        if min(out.wall_gap[-1], out.person_gap[-1]) < 0:
            break  # a collision: the flat world has no contacts to stop the chair
        behind = corners(axle, chair)[:, 0] > world.door_x + world.thickness
        out.crossed |= bool(np.all(behind))
        if pipe.phase == "done":
            done_at = t if done_at is None else done_at
            if t - done_at >= 1.0:
                break
        u0, psi0 = u, psi
        sim.step(u_ref, w_ref, DT)
        # wheel angles over the period: the arc length by the trapezoid rule, the turn exact
        ds = 0.5 * (u0 + sim.state[3]) * DT
        dpsi = sim.state[2] - psi0
        wheel += np.array([ds + dpsi * d / 2, ds - dpsi * d / 2]) / r
    out.result = pipe.result if pipe.phase == "done" else "timeout"
    return out
