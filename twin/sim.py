"""The twin: step a scenario at the chair's 0.1 s control period, observe, keep the truth.

``Twin(scenario, seed)`` assembles the scene (``twin.scene``), compiles it with MuJoCo and
exposes what the real chair has — the laser scan and the wheel encoders — separately
from the ground truth that only metrics and tests may read::

    tw = Twin(load("door-left"), seed=3)
    obs = tw.reset()
    while tw.time < 10:
        obs = tw.step(0.4, 0.0)        # u_ref (m/s), ω_ref (rad/s), held for 0.1 s
    truth = tw.truth()

Physics runs at the model's timestep (2 ms) underneath, in chunks of 10 steps so that the
person's path and contacts are resolved at 20 ms (when there is a person, or an obstacle
within reach of the chair this period; otherwise the period's steps run in two calls),
and the encoders difference the last 20 ms; the low-level PD speed servo lives inside the
MJCF (actuators on the u and ω tendons, ``twin.chair``), so the chair's response comes
from its physics. The laser is cast once per control period with ``mujoco.mj_multiRay``,
not at every physics step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from wheelchair_twin.twin.errors import InputError
from wheelchair_twin.twin.observation import Encoders, GroundTruth, Observation, Scan
from wheelchair_twin.twin.outlines import outlines
from wheelchair_twin.twin.scenario import Scenario
from wheelchair_twin.twin.scene import CHAIR_PREFIX, build, compile_scene

CONTROL_PERIOD = 0.1  # s (paper §III)
CHUNK_STEPS = 10
LASER_GROUPS = np.array([1, 1, 1, 0, 0, 0], dtype=np.uint8)
NOISE_BLOCK = 64  # scans' worth of range noise drawn at a time (the same numbers)
CLEARANCE_RADIUS = 3.0  # m: obstacles farther than this from the chair are not measured
PERSON_YIELD = 0.15  # m: a person does not step closer than this to the chair
PERSON_SPEED = 1.5  # m/s: a person catches up with its path at most this fast


@dataclass(frozen=True)
class ChairGeometry:
    """What the pipeline may know of the chair's build (from its MJCF custom fields)."""

    control_point: float  # a (m)
    width: float  # m
    footprint: tuple[float, float]  # (rear x, front x) in the chair frame (m)
    track: float  # m
    wheel_radius: float  # m
    laser_mount: tuple[float, float]  # (x, y) in the chair frame (m)


class Twin:
    """A scenario compiled and ready to step. Same seed, same run, bit for bit."""

    def __init__(self, scenario: Scenario, seed: int | None = None, *, laser: bool = True):
        self.scenario = scenario
        self.laser_enabled = laser
        scene = build(scenario)
        obstacles, people = list(scene.obstacles), list(scene.people)
        self.model = compile_scene(scene, scenario.mjcf or scenario.chair_xml
                                   or scenario.source)
        del scene
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._steps_per_period = int(round(CONTROL_PERIOD / m.opt.timestep))
        if self._steps_per_period % CHUNK_STEPS:
            raise InputError(scenario.source, "timestep",
                             "the physics timestep must divide 10 ms evenly")
        name = lambda kind, n: mujoco.mj_name2id(m, kind, CHAIR_PREFIX + n)  # noqa: E731
        self._body = name(mujoco.mjtObj.mjOBJ_BODY, "chair")
        # the free joint that carries the chair (on its root body: the scene's base)
        self._root_dof = int(m.jnt_dofadr[m.body_jntadr[m.body_rootid[max(self._body, 0)]]])
        self._site_h = name(mujoco.mjtObj.mjOBJ_SITE, "h")
        self._site_laser = name(mujoco.mjtObj.mjOBJ_SITE, "laser")
        self._footprint = name(mujoco.mjtObj.mjOBJ_GEOM, "footprint")
        self._wheel_q = [int(m.jnt_qposadr[name(mujoco.mjtObj.mjOBJ_JOINT, f"wheel_{s}")])
                         for s in ("right", "left")]
        self._act = [name(mujoco.mjtObj.mjOBJ_ACTUATOR, "u_ref"),
                     name(mujoco.mjtObj.mjOBJ_ACTUATOR, "w_ref")]
        if min(self._body, self._site_h, self._site_laser, self._footprint, *self._act) < 0:
            raise InputError(scenario.chair_xml or "<chair>", "names",
                             "the chair MJCF lacks body 'chair', sites 'h'/'laser', geom "
                             "'footprint' or actuators 'u_ref'/'w_ref'")
        self.chair = self._geometry()
        rear, front = self.chair.footprint
        # farthest footprint corner from the chair body's origin (a bound for people)
        self._reach_radius = math.hypot(max(abs(rear), abs(front)), self.chair.width / 2)
        chair_bodies = [i for i in range(m.nbody) if _descends(m, i, self._body)]
        self._is_chair_geom = np.isin(m.geom_bodyid, chair_bodies)
        self._obstacles = np.array(
            [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in obstacles],
            dtype=int,
        )
        # per geom: 1 chair, 2 obstacle, 0 else; a contact pair multiplies to 2 when it is
        # chair against obstacle
        self._geom_code = np.where(self._is_chair_geom, 1, 0).astype(np.int8)
        self._geom_code[self._obstacles] = 2
        self._is_obstacle = self._geom_code == 2
        self._boxes_cache: np.ndarray | None = None
        self._rest: mujoco.MjData | None = None
        # obstacles that move (people, mocap bodies): indices into _obstacles, and the
        # half size of their boxes (bounding sphere + footprint radius + 0.5 m)
        self._moving = np.flatnonzero(m.body_mocapid[m.geom_bodyid[self._obstacles]] >= 0)
        self._moving_half = (m.geom_rbound[self._obstacles[self._moving]]
                             + m.geom_rbound[self._footprint] + 0.5)[:, None]
        self._person_mocap = [m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, p)]
                              for p in people]
        nz = scenario.noise
        n = nz.beams
        fov = math.radians(nz.fov_deg)
        self._angles = np.linspace(-fov / 2, fov / 2, n) if n > 1 else np.zeros(1)
        self._angles.setflags(write=False)  # shared by every scan
        self._local_dirs = np.column_stack(
            (np.cos(self._angles), np.sin(self._angles), np.zeros(n))
        )
        self._geomid = np.zeros(n, np.int32)
        self._dist = np.zeros(n)
        self._fromto = np.zeros(6)
        self.reset(seed if seed is not None else scenario.seed)

    # ------------------------------------------------------------------ stepping
    def reset(self, seed: int | None = None) -> Observation:
        """Back to the start pose, the clock at 0, noise streams re-seeded."""
        if seed is not None:
            self.seed = seed
        ss = np.random.SeedSequence(self.seed)
        self._rng_laser, self._rng_drop = (np.random.default_rng(s) for s in ss.spawn(2))
        self._noise = np.zeros((0, self._dist.size))  # drawn ahead from _rng_laser
        self._noise_row = 0
        mujoco.mj_resetData(self.model, self.data)
        self._person_side = [0.0] * len(self._person_mocap)
        self._place_people(0.0)
        mujoco.mj_forward(self.model, self.data)
        # let the chair settle on its wheels before the clock starts
        for _ in range(50):
            mujoco.mj_step(self.model, self.data, CHUNK_STEPS)
        self.data.time = 0.0
        self._q_prev = self._wheel_angles()
        self._touching: set[str] = set()
        self._v_prev = self._body_velocity()
        self._accel = (0.0, 0.0)
        self.commands = (0.0, 0.0)
        return self.observe()

    @property
    def time(self) -> float:
        return float(self.data.time)

    def step(self, u_ref: float, w_ref: float) -> Observation:
        """Hold (u_ref, ω_ref) for one control period (0.1 s) and observe."""
        if not (math.isfinite(u_ref) and math.isfinite(w_ref)):
            raise ValueError(f"commands must be finite, got ({u_ref}, {w_ref})")
        d = self.data
        d.ctrl[self._act[0]] = u_ref
        d.ctrl[self._act[1]] = w_ref
        self.commands = (float(u_ref), float(w_ref))
        touching: set[str] = set()
        chunks = self._steps_per_period // CHUNK_STEPS
        near = self._near_obstacle()
        if near or self.scenario.people:
            for c in range(chunks):
                self._place_people(d.time)
                if c == chunks - 1:
                    self._q_prev = self._wheel_angles()
                mujoco.mj_step(self.model, d, CHUNK_STEPS)
                if near:
                    touching |= self._contacts()
        else:  # nothing to do between the chunks: the same steps in two calls
            mujoco.mj_step(self.model, d, self._steps_per_period - CHUNK_STEPS)
            self._q_prev = self._wheel_angles()
            mujoco.mj_step(self.model, d, CHUNK_STEPS)
        self._touching = touching
        v, (px, py) = self._body_velocity(), self._v_prev
        self._accel = ((float(v[0]) - px) / CONTROL_PERIOD, (float(v[1]) - py) / CONTROL_PERIOD)
        self._v_prev = (float(v[0]), float(v[1]))
        return self.observe()

    def observe(self) -> Observation:
        """The chair's own observation now: encoders, and the scan if the laser is on."""
        return Observation(self.time, self.scan() if self.laser_enabled else None,
                           self.encoders())

    # ------------------------------------------------------------------ sensors
    def scan(self) -> Scan:
        """A laser scan from the laser site, noise and dropouts as the scenario says."""
        m, d = self.model, self.data
        nz = self.scenario.noise
        rot = d.site_xmat[self._site_laser].reshape(3, 3)
        vec = (self._local_dirs @ rot.T).ravel()
        mujoco.mj_multiRay(m, d, d.site_xpos[self._site_laser], vec, LASER_GROUPS, 1, -1,
                           self._geomid, self._dist, None, self._angles.size, nz.max_range)
        # noise for every beam, then no-returns and returns beyond the range set to inf
        if nz.range_sigma > 0:
            r = self._dist + self._range_noise(nz.range_sigma)
        else:
            r = self._dist.copy()
        r[(self._geomid < 0) | (r > nz.max_range)] = np.inf
        if nz.dropout > 0:
            r[self._rng_drop.random(r.size) < nz.dropout] = np.nan
        return Scan(self.time, r, self._angles, nz.max_range, self.chair.laser_mount)

    def encoders(self) -> Encoders:
        """Quantised wheel ticks and the speeds differenced over the last 20 ms chunk."""
        tpr = self.scenario.noise.encoder_ticks
        k = tpr / (2 * math.pi)
        (qr, ql), (pr, pl) = self._wheel_angles(), self._q_prev
        tr, tl = math.floor(qr * k), math.floor(ql * k)
        window = CHUNK_STEPS * self.model.opt.timestep
        dr = (tr - math.floor(pr * k)) / k / window  # wheel rates from the tick counts
        dl = (tl - math.floor(pl * k)) / k / window
        r, dtrack = self.chair.wheel_radius, self.chair.track
        return Encoders(self.time, np.array((tr, tl), np.int64), tpr, r * (dr + dl) / 2,
                        r * (dr - dl) / dtrack, window)

    # ------------------------------------------------------------------ ground truth
    def truth(self) -> GroundTruth:
        """The simulator's truth now. For metrics and tests only."""
        d = self.data
        pos = d.xpos[self._body]
        rot = d.xmat[self._body].reshape(3, 3)
        psi = math.atan2(rot[1, 0], rot[0, 0])
        v = self._body_velocity()
        c, s = math.cos(psi), math.sin(psi)
        u = c * v[0] + s * v[1]
        w = float(d.cvel[self._body][2])
        acc = np.array([c * self._accel[0] + s * self._accel[1],
                        -s * self._accel[0] + c * self._accel[1]])
        people = np.array([d.mocap_pos[i][:2] for i in self._person_mocap]).reshape(-1, 2)
        return GroundTruth(
            t=self.time, axle=np.array([pos[0], pos[1], psi]),
            h=d.site_xpos[self._site_h][:2].copy(), u=float(u), w=w, accel=acc,
            contacts=tuple(sorted(self._touching)), clearance=self.clearance(), person=people,
        )

    def clearance(self) -> float:
        """Closest distance between the chair's footprint and any obstacle (m)."""
        m, d = self.model, self.data
        g = self._footprint
        centre = d.geom_xpos[g]
        best = math.inf
        near = self._obstacles[
            np.linalg.norm(d.geom_xpos[self._obstacles][:, :2] - centre[:2], axis=1)
            - m.geom_rbound[self._obstacles] < CLEARANCE_RADIUS
        ]
        for o in near:
            dist = mujoco.mj_geomDistance(m, d, g, int(o), CLEARANCE_RADIUS, self._fromto)
            best = min(best, dist)
        return best if best < CLEARANCE_RADIUS else math.inf

    def linear_step_limits(self, fraction: float = 0.8) -> tuple[float, float]:
        """Largest steps of (u_ref, ω_ref) that keep the motor current under ``fraction``
        of its limit: the servo asks for (kPT|Δu| + kPR|Δω|)/Ra amperes."""
        m = self.model

        def numeric(n: str) -> np.ndarray:
            i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, CHAIR_PREFIX + n)
            return m.numeric_data[m.numeric_adr[i]: m.numeric_adr[i] + m.numeric_size[i]]

        ra, _ka, _kb, _ie, _be, i_max = numeric("motor")
        kpt, kpr = numeric("servo")[:2]
        amps = fraction * i_max * ra
        return float(amps / kpt), float(amps / kpr)

    def obstacle_outlines(self) -> list[np.ndarray]:
        """(k, 2) world outlines of the static obstacles (walls, furniture, of any room and
        any shape) where the laser's plane cuts them (:func:`twin.outlines.outlines`)."""
        return list(self.obstacle_sections().values())

    def obstacle_sections(self) -> dict[str, np.ndarray]:
        """:meth:`obstacle_outlines` by geom name (for the judgement of runs)."""
        m = self.model
        static = [g for g in self._obstacles if m.body_weldid[m.geom_bodyid[g]] == 0
                  and m.body_mocapid[m.geom_bodyid[g]] < 0]
        return outlines(m, self._data_at_rest(), static, self.laser_height)

    @property
    def laser_height(self) -> float:
        """Height of the laser above the floor with the chair at rest (m)."""
        return float(self._data_at_rest().site_xpos[self._site_laser][2])

    def _data_at_rest(self) -> mujoco.MjData:
        """A data at the model's rest pose (static geoms do not move)."""
        if self._rest is None:
            self._rest = mujoco.MjData(self.model)
            mujoco.mj_kinematics(self.model, self._rest)
        return self._rest

    # ------------------------------------------------------------------ helpers
    def _near_obstacle(self) -> bool:
        """Cheap bound: could the chair touch an obstacle within the next period?

        The footprint's bounding circle against the obstacles' world-aligned bounding
        boxes, with a 0.5 m allowance for 0.1 s of motion of the chair and of people;
        contacts are looked up every 20 ms only when this says they are possible.
        """
        d = self.data
        x, y = d.geom_xpos[self._footprint][:2].tolist()
        # lo < (x, y) < hi as one comparison: (lo, −hi) < (x, y, −x, −y)
        inside = self._obstacle_boxes(d) < np.array((x, y, -x, -y))
        return bool(inside.all(axis=1).any())

    def _obstacle_boxes(self, d: mujoco.MjData) -> np.ndarray:
        """(n, 4) world bounds (lo_x, lo_y, −hi_x, −hi_y) of each obstacle, grown by the
        footprint radius + 0.5 m; computed once, and each period again for the obstacles
        that move (people)."""
        if self._boxes_cache is None:
            lo, hi = self._boxes(d, self._obstacles)
            self._boxes_cache = np.hstack((lo, -hi))
        elif self._moving.size:  # people: their bounding spheres' boxes (cheap, safe)
            centre = d.geom_xpos[self._obstacles[self._moving], :2]
            self._boxes_cache[self._moving, :2] = centre - self._moving_half
            self._boxes_cache[self._moving, 2:] = -(centre + self._moving_half)
        return self._boxes_cache

    def _boxes(self, d: mujoco.MjData, geoms: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        m = self.model
        rot = d.geom_xmat[geoms].reshape(-1, 3, 3)
        centre = d.geom_xpos[geoms] + np.einsum("kij,kj->ki", rot, m.geom_aabb[geoms, :3])
        half = np.einsum("kij,kj->ki", np.abs(rot), m.geom_aabb[geoms, 3:])
        grow = m.geom_rbound[self._footprint] + 0.5
        return centre[:, :2] - half[:, :2] - grow, centre[:, :2] + half[:, :2] + grow

    def _contacts(self) -> set[str]:
        """Names of obstacle geoms in contact with any chair geom now."""
        d = self.data
        if d.ncon == 0:
            return set()
        pairs = d.contact.geom[: d.ncon]
        if not self._is_obstacle[pairs].any():  # the usual case: wheels on the floor
            return set()
        code = self._geom_code[pairs]
        hits = code[:, 0] * code[:, 1] == 2
        if not hits.any():
            return set()
        other = np.where(code[hits][:, 1] == 2, pairs[hits][:, 1], pairs[hits][:, 0])
        return {self.model.geom(int(g)).name for g in other}

    def _range_noise(self, sigma: float) -> np.ndarray:
        """The next scan's N(0, σ²) range noise, one draw per beam from the laser's
        stream; drawn ``NOISE_BLOCK`` scans ahead (one call instead of one a scan: the
        generator fills the block in order, so the numbers are those of one draw per
        scan)."""
        if self._noise_row >= len(self._noise):
            self._noise = self._rng_laser.normal(0.0, sigma, (NOISE_BLOCK, self._dist.size))
            self._noise_row = 0
        self._noise_row += 1
        return self._noise[self._noise_row - 1]

    def _wheel_angles(self) -> tuple[float, float]:
        """(right, left) drive-wheel angles (rad)."""
        q = self.data.qpos
        return float(q[self._wheel_q[0]]), float(q[self._wheel_q[1]])

    def _body_velocity(self) -> np.ndarray:
        """World-frame linear velocity (x, y) of the axle centre."""
        a = self._root_dof
        return self.data.qvel[a:a + 2].copy()

    def _place_people(self, t: float) -> None:
        """Move each person towards where its path says it is at ``t``, at walking pace
        (at most ``PERSON_SPEED``), except that it does not step closer than
        ``PERSON_YIELD`` to the chair's outline: people wait for a wheelchair rather
        than walk into it, and walk around it when their way leads past it (the step turned
        by 30° to 135° to one side, the side kept while they go round), unless where
        they are going is itself beside the chair: then they wait. Its clock runs on while
        it waits, so a pause in its path ends on time and it goes on from where it stood.
        People walk through one another."""
        for i, (person, mocap) in enumerate(zip(self.scenario.people, self._person_mocap,
                                                strict=True)):
            self._place_person(i, person, self.data.mocap_pos[mocap], t)

    def _place_person(self, i: int, person, pos: np.ndarray, t: float) -> None:
        target = person.position(t)
        if t <= 0.0:
            pos[:2] = target
            return
        here = pos[:2].copy()
        step = target - here
        reach = PERSON_SPEED * CHUNK_STEPS * self.model.opt.timestep
        dist = float(np.hypot(*step))
        if dist > reach:
            step *= reach / dist
        nxt = here + step
        centre = self.data.xpos[self._body]
        if math.hypot(nxt[0] - centre[0], nxt[1] - centre[1]) - person.radius \
                > PERSON_YIELD + self._reach_radius:
            pos[:2] = nxt  # far from the chair: no need to yield
            return
        gap_here = self._footprint_distance(here) - person.radius
        gap_next = self._footprint_distance(nxt) - person.radius
        if gap_next >= PERSON_YIELD or gap_next >= gap_here:
            self._person_side[i] = 0.0
            pos[:2] = nxt
            return
        if dist < 1e-9 or self._footprint_distance(target) - person.radius < PERSON_YIELD:
            return  # wait: where it is going is beside the chair
        sides = (self._person_side[i],) if self._person_side[i] else (1.0, -1.0)
        for turn in (math.pi / 6, math.pi / 3, math.pi / 2, 2 * math.pi / 3, 3 * math.pi / 4):
            best = None
            for side in sides:
                c, s_ = math.cos(side * turn), math.sin(side * turn)
                cand = here + np.array([c * step[0] - s_ * step[1], s_ * step[0] + c * step[1]])
                gap = self._footprint_distance(cand) - person.radius
                if gap >= min(PERSON_YIELD, gap_here) - 1e-9 and (best is None or gap > best[0]):
                    best = (gap, side, cand)
            if best is not None:
                self._person_side[i] = best[1]
                pos[:2] = best[2]
                return
        # no way round this instant: wait

    def _footprint_distance(self, p: np.ndarray) -> float:
        """2-D distance from a point to the chair's footprint rectangle."""
        d = self.data
        pos = d.xpos[self._body]
        rot = d.xmat[self._body].reshape(3, 3)
        rel = rot[:2, :2].T @ (np.asarray(p) - pos[:2])
        rear, front = self.chair.footprint
        dx = max(rear - rel[0], 0.0, rel[0] - front)
        dy = max(abs(rel[1]) - self.chair.width / 2, 0.0)
        return math.hypot(dx, dy)

    def _geometry(self) -> ChairGeometry:
        m = self.model

        def numeric(n: str) -> np.ndarray:
            i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, CHAIR_PREFIX + n)
            if i < 0:
                raise InputError(self.scenario.chair_xml or "<chair>", f"custom/numeric {n}",
                                 "missing in the chair MJCF")
            adr, size = m.numeric_adr[i], m.numeric_size[i]
            return m.numeric_data[adr: adr + size]

        laser = m.site_pos[self._site_laser]
        fp = numeric("footprint")
        return ChairGeometry(
            control_point=float(numeric("control_point")[0]),
            width=float(numeric("width")[0]),
            footprint=(float(fp[0]), float(fp[1])),
            track=float(numeric("track")[0]),
            wheel_radius=float(numeric("wheel_radius")[0]),
            laser_mount=(float(laser[0]), float(laser[1])),
        )


def _descends(model: mujoco.MjModel, body: int, root: int) -> bool:
    while body > 0:
        if body == root:
            return True
        body = model.body_parentid[body]
    return False
