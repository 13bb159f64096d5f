"""The wheelchair's physical constants, the MJCF built from them, and the θ they imply.

θ from physics (Martins, Celeste, Carelli, Sarcinelli-Filho & Bastos-Filho 2008, "An
adaptive dynamic controller for autonomous mobile robot trajectory tracking", Control Eng.
Practice 16, eq. 4–5; De La Cruz & Carelli 2008, Robotica 26(3)). For a unicycle whose
centre of mass G lies ``b`` ahead of the wheel-axle centre, each wheel driven by a DC motor
(armature resistance Ra, torque constant ka, back-EMF constant kb, both referred to the
wheel through the gearbox), wheel-axis inertia Ie and viscous friction Be, and a low-level
PD speed servo

    v_u = kPT (u_ref − u) − kDT u̇,     v_ω = kPR (ω_ref − ω) − kDR ω̇,
    v_right = v_u + v_ω,               v_left = v_u − v_ω,

the model u_ref = θ1 u̇ − θ3 ω² + θ4 u, ω_ref = θ2 ω̇ + θ5 u ω + θ6 ω holds with

    θ1 = [Ra/ka (m r² + 2 Ie) + 2 r kDT] / (2 r kPT)
    θ2 = [Ra/ka (Ie d² + 2 r² (Iz + m b²)) + 2 r d kDR] / (2 r d kPR)
    θ3 = Ra/ka · m b r / (2 kPT)
    θ4 = Ra/ka · (ka kb/Ra + Be) / (r kPT) + 1
    θ5 = Ra/ka · m b r / (d kPR)
    θ6 = Ra/ka · (ka kb/Ra + Be) d / (2 r kPR) + 1

with m the total mass, Iz the yaw inertia about G, r the wheel radius and d the distance
between the wheels. (Derived again here: sum and difference of the two wheel equations
Ie φ̈ + Be φ̇ = τ − r F with the body's m(u̇ − bω²) = ΣF and (Iz + m b²) ω̇ + m b u ω =
(d/2)ΔF, τ = ka (v − kb φ̇)/Ra; dividing by 2 ka kPT /(Ra r) and d ka kPR /(Ra r) gives the
rows above. ``tests/test_chair.py`` checks the formulas against the compiled MuJoCo model.)

How the MJCF realises the servo exactly, with MuJoCo's own actuators:

* two fixed tendons, ``u = r/2 (φ̇_R + φ̇_L)`` and ``ω = r/d (φ̇_R − φ̇_L)``;
* on each a ``general`` actuator, force = gain·ctrl + bias·velocity, with ctrl = u_ref or
  ω_ref: F_u = 2ka/(Ra r) [kPT (u_ref − u) − kb u / r] and
  F_ω = d ka/(Ra r) [kPR (ω_ref − ω) − kb d ω /(2 r)]; mapped through the tendons these
  are exactly the two motor torques τ = ka (v − kb φ̇)/Ra;
* the derivative terms act on accelerations, i.e. as an added inertia on the wheel axes:
  with kDR = kDT d/2 that inertia is diagonal, ka r kDT/Ra per wheel, and MuJoCo models it
  exactly as joint ``armature`` (on top of the rotor's reflected inertia);
* the motor current limit bounds each actuator's force (``forcerange``).

What the physics adds to the formulas, measured (step responses at 1 kHz and 10 Hz
excitation fits of noise-free runs, ``tests/identification/test_identify_twin.py``), and what the
MJCF does about it:

* **The servo's update rate.** MuJoCo's ``implicitfast`` integrator treats the servo's
  velocity feedback implicitly in the velocity update but not in the contact solver; the
  wheels then act as if each had h·D_ww more inertia (D_ww ≈ 85 N·m·s from the stiff yaw
  servo), +6 % on θ1 at h = 2 ms (+3 % at 1 ms), independent of kPT and of the mass. The
  chair is therefore stepped with semi-implicit Euler with every velocity force explicit
  (``integrator="Euler"``, ``eulerdamp`` off): the servo is a 500 Hz digital servo that
  reads the velocity at the start of each step h. Over one step each velocity mode
  follows v⁺ = v + h (ref − θ4 v)/θ1, which is the exact zero-order-hold sampling of the
  continuous model with θ1' = −h θ4 / ln(1 − h θ4/θ1) and the other θ unchanged (same
  for θ2', θ6); :func:`theta_from_physics` returns these θ' of the stepped chair
  (θ1 −0.3 %, θ2 −5 % at the defaults; the explicit step needs h θ6/θ2 < 2).
* **Casters.** Swivelling casters with rolling friction drag the chair (θ4 +0.7 %, θ6
  +0.2 % from the roll damping, θ1 +0.4 % from the caster wheels' spin) and their swivel
  and roll joints add a slow yaw mode (θ2 +2 % in 10 Hz fits). The model's casters are
  ideal: frictionless spheres (``condim="1"``) fixed to the chair, which carry weight and
  nothing else, as the unicycle model assumes.
* **Tyre compliance.** The soft friction of MuJoCo's contacts lets the tyres creep under
  load (θ2 +1.6 % in 10 Hz fits); a near-rigid impedance (``solimp`` 0.99–0.999) removes it
  at no cost (``noslip_iterations`` does too, at +20 % a step).
* Wheel-axis and yaw inertia of the compiled model agree with m, b, Iz and Ie to 1e-7
  (``tests/test_chair.py``); the encoder window (20 ms) is the identification's business.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class ChairParameters:
    """Physical constants of the twin's chair (SI units; see models/README.md).

    Geometry is in the chair frame: x forward, y left, z up, origin at the wheel-axle
    centre (which sits ``wheel_radius`` above the floor).
    """

    # geometry
    wheel_radius: float = 0.17  # m, 14-inch drive wheels
    track: float = 0.54  # m, distance between the drive wheels (d)
    width: float = 0.62  # m, overall width
    rear: float = 0.25  # m, footprint behind the axle
    front: float = 0.75  # m, footprint ahead of the axle (footrest)
    control_point: float = 0.70  # m, a (paper §III)
    laser_x: float = 0.62  # m, laser mount ahead of the axle
    laser_z: float = 0.15  # m, laser height above the axle (0.32 m above the floor)
    caster_x: float = 0.50  # m, caster swivel axes ahead of the axle
    caster_y: float = 0.22  # m
    caster_radius: float = 0.05  # m
    caster_trail: float = 0.04  # m
    # masses (kg)
    occupant_mass: float = 55.0
    occupant_x: float = 0.0094  # m, occupant's centre of mass ahead of the axle
    occupant_gyration: float = 0.27  # m, yaw radius of gyration of a seated person
    battery_mass: float = 25.0
    battery_x: float = -0.0154
    frame_mass: float = 30.0
    seat_mass: float = 10.0
    backrest_mass: float = 4.0
    footrest_mass: float = 3.0
    wheel_mass: float = 4.0
    caster_mass: float = 1.0
    # drive (per wheel, referred to the wheel through the gearbox)
    motor_ra: float = 3.0  # Ω armature resistance
    motor_ka: float = 1.0  # N·m/A torque constant × gear ratio
    motor_kb: float = 1.0  # V·s/rad back-EMF constant × gear ratio
    wheel_inertia: float = 0.6513  # kg·m², rotor·N² reflected to the wheel (Ie = this + the wheel body)
    wheel_damping: float = 0.0  # N·m·s/rad viscous friction (Be)
    current_limit: float = 60.0  # A
    # low-level PD speed servo (Martins et al. 2008); kDR = kDT d/2 (see module doc)
    kpt: float = 152.34  # V/(m/s)
    kpr: float = 742.0  # V/(rad/s)
    kdt: float = 5.0018  # V/(m/s²)
    # floor contact
    tyre_friction: float = 1.0

    @property
    def kdr(self) -> float:
        """kDR = kDT·d/2, which makes the servo's acceleration feedback a diagonal inertia."""
        return self.kdt * self.track / 2.0

    def replace(self, **changes) -> ChairParameters:
        return dataclasses.replace(self, **changes)


#: Physics timestep of the chair's MJCF (s); the servo acts once per step.
TIMESTEP = 0.002
#: Gravity (m/s²), as MuJoCo's default.
GRAVITY = 9.81


@dataclass(frozen=True)
class MassProperties:
    """Total mass m, centre-of-mass offset b ahead of the axle, yaw inertia Iz about G,
    and the centre of mass's height above the axle (m; for the tipping limit)."""

    mass: float
    b: float
    iz: float
    height: float = 0.0


def stepped_theta(theta: np.ndarray, timestep: float = TIMESTEP) -> np.ndarray:
    """θ of the chair stepped by explicit (semi-implicit) Euler at ``timestep``.

    One step maps v to v + h (ref − θ4 v)/θ1, the exact zero-order-hold sampling of the
    continuous model with θ1' = −h θ4 / ln(1 − h θ4/θ1) and θ4, θ3 unchanged (equal gains);
    likewise θ2' from θ2, θ6 (θ5 u ω changes the decay by O(h θ5 u), neglected). ``nan``
    where the step is unstable (h θ4/θ1 ≥ 1 has no sampled equivalent). 0 returns θ.
    """
    out = np.array(theta, float)
    if timestep <= 0.0:
        return out
    for j, k in ((0, 3), (1, 5)):
        x = timestep * out[k] / out[j]
        out[j] = -timestep * out[k] / np.log1p(-x) if 0.0 < x < 1.0 else (
            out[j] if x <= 0.0 else np.nan)
    return out


def theta_from_physics(p: ChairParameters, mp: MassProperties,
                       timestep: float = TIMESTEP) -> np.ndarray:
    """θ1…θ6 implied by the chair's constants (Martins et al. 2008; module docstring),
    for the chair stepped at ``timestep`` (:func:`stepped_theta`; 0: continuous time)."""
    m, b, iz = mp.mass, mp.b, mp.iz
    r, d = p.wheel_radius, p.track
    ra_ka = p.motor_ra / p.motor_ka
    ie, be = p.wheel_inertia, p.wheel_damping
    emf = p.motor_ka * p.motor_kb / p.motor_ra + be
    t1 = (ra_ka * (m * r * r + 2 * ie) + 2 * r * p.kdt) / (2 * r * p.kpt)
    t2 = (ra_ka * (ie * d * d + 2 * r * r * (iz + m * b * b)) + 2 * r * d * p.kdr) / (
        2 * r * d * p.kpr
    )
    t3 = ra_ka * m * b * r / (2 * p.kpt)
    t4 = ra_ka * emf / (r * p.kpt) + 1.0
    t5 = ra_ka * m * b * r / (d * p.kpr)
    t6 = ra_ka * emf * d / (2 * r * p.kpr) + 1.0
    return stepped_theta(np.array([t1, t2, t3, t4, t5, t6]), timestep)


def actuator_coefficients(p: ChairParameters) -> dict[str, float]:
    """Gains, velocity biases and force limits of the two tendon actuators (module doc)."""
    r, d = p.wheel_radius, p.track
    k = p.motor_ka / p.motor_ra
    return {
        "u_gain": 2 * k * p.kpt / r,
        "u_bias": -2 * k / r * (p.kpt + p.motor_kb / r),
        "u_limit": 2 * p.motor_ka * p.current_limit / r,
        "w_gain": d * k * p.kpr / r,
        "w_bias": -d * k / r * (p.kpr + p.motor_kb * d / (2 * r)),
        "w_limit": d * p.motor_ka * p.current_limit / r,
        "armature": p.wheel_inertia + p.motor_ka * r * p.kdt / p.motor_ra,
    }


def _f(x: float) -> str:
    return f"{x:.6g}"


def chair_mjcf(p: ChairParameters = ChairParameters(), name: str = "wheelchair") -> str:
    """The chair as an MJCF document (string), Menagerie style: defaults, one root body.

    Collision bits: ``contype/conaffinity`` 1 for wheels, casters and anti-tip rollers
    (they meet the floor and obstacles), 2 for the chair's footprint box (it meets
    obstacles, bit 2, but not the floor, bit 1). Obstacles use 3. Every chair geom is in
    geom group 3, so the laser (which casts rays against groups 0–2 only) never sees the
    chair itself.
    """
    r, d = p.wheel_radius, p.track
    a = actuator_coefficients(p)
    half_len = (p.front + p.rear) / 2
    cx = (p.front - p.rear) / 2
    occ_z = 0.55
    k2 = p.occupant_gyration**2
    occ_i = (  # roll and pitch inertia do not enter θ; sized to satisfy A + B ≥ C
        p.occupant_mass * (0.02 + 0.6 * k2),
        p.occupant_mass * (0.03 + 0.6 * k2),
        p.occupant_mass * k2,
    )
    ground = -r  # floor height in the chair frame
    cz = ground + p.caster_radius  # caster wheel centre
    fy = p.caster_y
    casters = []
    for side, y in (("left", fy), ("right", -fy)):
        casters.append(f"""
      <body name="caster_{side}" pos="{_f(p.caster_x)} {_f(y)} {_f(cz + 0.08)}">
        <geom class="visual" type="cylinder" size="0.012 0.04" pos="0 0 0.04" rgba="0.3 0.3 0.3 1"/>
        <inertial pos="-0.01 0 0" mass="{_f(p.caster_mass * 0.5)}" diaginertia="1e-4 1e-4 1e-4"/>
        <body name="caster_{side}_wheel" pos="{_f(-p.caster_trail)} 0 -0.08">
          <geom class="caster" type="sphere" size="{_f(p.caster_radius)}" mass="{_f(p.caster_mass * 0.5)}"/>
          <geom class="visual" type="cylinder" size="{_f(p.caster_radius)} 0.015" zaxis="0 1 0" rgba="0.15 0.15 0.15 1"/>
        </body>
      </body>""")
    wheels = []
    for side, y, rgba in (("right", -d / 2, "0.1 0.1 0.1 1"), ("left", d / 2, "0.1 0.1 0.1 1")):
        wheels.append(f"""
      <body name="wheel_{side}" pos="0 {_f(y)} 0">
        <joint name="wheel_{side}" class="drive"/>
        <geom class="tyre" type="ellipsoid" size="{_f(r)} 0.03 {_f(r)}" mass="{_f(p.wheel_mass)}"/>
        <geom class="visual" type="cylinder" size="{_f(r)} 0.03" zaxis="0 1 0" rgba="{rgba}"/>
        <geom class="visual" type="cylinder" size="{_f(r * 0.55)} 0.032" zaxis="0 1 0" rgba="0.7 0.7 0.72 1"/>
      </body>""")
    return f"""<mujoco model="{name}">
  <!-- Generated by twin.chair.chair_mjcf from twin.chair.ChairParameters; constants,
       units and sources in models/README.md. θ implied: twin.chair.theta_of_model. -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{_f(TIMESTEP)}" integrator="Euler">
    <flag eulerdamp="disable"/>
  </option>
  <custom>
    <numeric name="wheel_radius" data="{_f(r)}"/>
    <numeric name="track" data="{_f(d)}"/>
    <numeric name="control_point" data="{_f(p.control_point)}"/>
    <numeric name="width" data="{_f(p.width)}"/>
    <numeric name="footprint" data="{_f(-p.rear)} {_f(p.front)}"/>
    <numeric name="motor" data="{_f(p.motor_ra)} {_f(p.motor_ka)} {_f(p.motor_kb)} {_f(p.wheel_inertia)} {_f(p.wheel_damping)} {_f(p.current_limit)}"/>
    <numeric name="servo" data="{_f(p.kpt)} {_f(p.kpr)} {_f(p.kdt)} {_f(p.kdr)}"/>
  </custom>
  <default>
    <default class="{name}">
      <geom group="3" contype="0" conaffinity="0" friction="{_f(p.tyre_friction)} 0.005 0.0001"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" mass="0" group="3"/>
      </default>
      <default class="tyre">
        <geom contype="1" conaffinity="1" condim="3" priority="1" solref="0.004 1" solimp="0.99 0.999 0.001" rgba="0.1 0.1 0.1 0.0"/>
        <default class="caster">
          <geom condim="1"/>
        </default>
      </default>
      <default class="footprint">
        <geom type="box" contype="2" conaffinity="2" mass="0" rgba="0.2 0.4 0.8 0.0"/>
      </default>
      <default class="drive">
        <joint type="hinge" axis="0 1 0" armature="{_f(a['armature'])}" damping="{_f(p.wheel_damping)}"/>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="chair" pos="0 0 {_f(r)}" childclass="{name}">
      <freejoint name="chair_root"/>
      <site name="axle" pos="0 0 0" size="0.02" group="3"/>
      <site name="h" pos="{_f(p.control_point)} 0 0" size="0.025" rgba="1 0.2 0.2 1" group="3"/>
      <site name="laser" pos="{_f(p.laser_x)} 0 {_f(p.laser_z)}" size="0.03" rgba="1 0.8 0 1" group="3"/>
      <geom name="footprint" class="footprint" size="{_f(half_len)} {_f(p.width / 2)} 0.2" pos="{_f(cx)} 0 0.18"/>
      <geom name="battery" type="box" size="0.15 0.2 0.1" pos="{_f(p.battery_x)} 0 0.0" mass="{_f(p.battery_mass)}" rgba="0.15 0.15 0.18 1"/>
      <geom name="frame" type="box" size="0.45 0.28 0.03" pos="0.2 0 -0.0" mass="{_f(p.frame_mass)}" rgba="0.25 0.25 0.3 1"/>
      <geom name="seat" type="box" size="0.22 0.24 0.05" pos="0.05 0 0.35" mass="{_f(p.seat_mass)}" rgba="0.1 0.25 0.55 1"/>
      <geom name="backrest" type="box" size="0.04 0.24 0.25" pos="-0.2 0 0.65" mass="{_f(p.backrest_mass)}" rgba="0.1 0.25 0.55 1"/>
      <geom name="footrest" type="box" size="0.08 0.2 0.02" pos="0.65 0 -0.08" mass="{_f(p.footrest_mass)}" rgba="0.25 0.25 0.3 1"/>
      <geom name="antitip_left" class="tyre" type="sphere" size="0.03" pos="{_f(-p.rear + 0.02)} 0.2 {_f(ground + 0.05)}" mass="0.2" friction="0.3 0.005 0.0001"/>
      <geom name="antitip_right" class="tyre" type="sphere" size="0.03" pos="{_f(-p.rear + 0.02)} -0.2 {_f(ground + 0.05)}" mass="0.2" friction="0.3 0.005 0.0001"/>
      <body name="occupant" pos="{_f(p.occupant_x)} 0 {_f(occ_z)}">
        <inertial pos="0 0 0" mass="{_f(p.occupant_mass)}" diaginertia="{_f(occ_i[0])} {_f(occ_i[1])} {_f(occ_i[2])}"/>
        <geom class="visual" type="capsule" size="0.16 0.22" pos="-0.1 0 0.3" rgba="0.85 0.65 0.5 1"/>
        <geom class="visual" type="capsule" size="0.08 0.2" pos="0.15 0.1 0" zaxis="1 0 0" rgba="0.3 0.3 0.5 1"/>
        <geom class="visual" type="capsule" size="0.08 0.2" pos="0.15 -0.1 0" zaxis="1 0 0" rgba="0.3 0.3 0.5 1"/>
        <geom class="visual" type="sphere" size="0.11" pos="-0.08 0 0.72" rgba="0.85 0.65 0.5 1"/>
      </body>{''.join(wheels)}{''.join(casters)}
    </body>
  </worldbody>
  <tendon>
    <fixed name="u">
      <joint joint="wheel_right" coef="{_f(r / 2)}"/>
      <joint joint="wheel_left" coef="{_f(r / 2)}"/>
    </fixed>
    <fixed name="w">
      <joint joint="wheel_right" coef="{_f(r / d)}"/>
      <joint joint="wheel_left" coef="{_f(-r / d)}"/>
    </fixed>
  </tendon>
  <actuator>
    <general name="u_ref" tendon="u" gainprm="{_f(a['u_gain'])}" biastype="affine" biasprm="0 0 {_f(a['u_bias'])}" forcerange="{_f(-a['u_limit'])} {_f(a['u_limit'])}" ctrlrange="-2 2"/>
    <general name="w_ref" tendon="w" gainprm="{_f(a['w_gain'])}" biastype="affine" biasprm="0 0 {_f(a['w_bias'])}" forcerange="{_f(-a['w_limit'])} {_f(a['w_limit'])}" ctrlrange="-3 3"/>
  </actuator>
</mujoco>
"""


def write_chair_xml(p: ChairParameters, path: str | Path) -> None:
    """Write the chair MJCF atomically."""
    from wheelchair_twin.twin.atomic import atomic_write_text

    atomic_write_text(path, chair_mjcf(p))


def mass_properties(model, body: str = "chair") -> tuple[MassProperties, float]:
    """Mass properties of the chair subtree of a compiled MuJoCo model at rest.

    Returns the :class:`MassProperties` in the chair frame (b along the chair's x axis,
    Iz about the vertical through G, height above the axle) and the drive wheel's own spin
    inertia (kg·m²). ``body`` may carry a prefix (``"wheelchair/chair"`` in a scene).
    """
    import mujoco

    prefix = body[: -len("chair")] if body.endswith("chair") else ""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
    ids = [i for i in range(model.nbody) if _descends(model, i, root)]
    mass = model.body_mass[ids]
    com = (mass[:, None] * data.xipos[ids]).sum(0) / mass.sum()
    rot0 = data.xmat[root].reshape(3, 3)
    origin = data.xpos[root]
    iz = 0.0
    for i, mi in zip(ids, mass, strict=True):
        rot = data.ximat[i].reshape(3, 3)
        inertia_world = rot @ np.diag(model.body_inertia[i]) @ rot.T
        dx, dy = (data.xipos[i] - com)[:2]
        iz += inertia_world[2, 2] + mi * (dx * dx + dy * dy)
    b = float(rot0[:, 0] @ (com - origin))
    height = float(rot0[:, 2] @ (com - origin))
    wheel = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, prefix + "wheel_right")
    spin = float(model.body_inertia[wheel][np.argmax(np.abs(_wheel_axis_in_inertial(model, data, wheel)))])
    return MassProperties(float(mass.sum()), b, float(iz), height), spin


def parameters_of_model(model, prefix: str = "") -> ChairParameters:
    """The drive constants a compiled chair MJCF records (its ``custom/numeric`` fields),
    on :class:`ChairParameters` (the other fields are the defaults; masses come from
    :func:`mass_properties`)."""
    import mujoco

    def numeric(n: str) -> np.ndarray:
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, prefix + n)
        if i < 0:
            raise KeyError(f"custom/numeric {prefix + n}")
        return model.numeric_data[model.numeric_adr[i]: model.numeric_adr[i] + model.numeric_size[i]]

    ra, ka, kb, ie, be, i_max = (float(v) for v in numeric("motor"))
    kpt, kpr, kdt = (float(v) for v in numeric("servo")[:3])
    return ChairParameters(wheel_radius=float(numeric("wheel_radius")[0]),
                           track=float(numeric("track")[0]), motor_ra=ra, motor_ka=ka,
                           motor_kb=kb, wheel_inertia=ie, wheel_damping=be, current_limit=i_max,
                           kpt=kpt, kpr=kpr, kdt=kdt)


def theta_of_model(model, prefix: str = "") -> np.ndarray:
    """θ implied by a compiled model holding a chair from :func:`chair_mjcf` (e.g. inside
    a scene, ``prefix="wheelchair/"``): its recorded constants, m, b, Iz from its bodies,
    stepped at the model's own timestep when it uses the explicit Euler step."""
    import mujoco

    p = parameters_of_model(model, prefix)
    mp, spin = mass_properties(model, prefix + "chair")
    explicit = (model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
                and model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_EULERDAMP)
    h = float(model.opt.timestep) if explicit else 0.0
    return theta_from_physics(p.replace(wheel_inertia=p.wheel_inertia + spin), mp, h)


def tip_acceleration(model, prefix: str = "") -> float:
    """Forward acceleration (m/s²) at which the chair starts to rock back onto its rear
    anti-tip rollers: the casters unload when m a H > m g b about the drive wheels' contact
    line, a = g b / H, with H the centre of mass's height above the floor."""
    mp, _ = mass_properties(model, prefix + "chair")
    r = parameters_of_model(model, prefix).wheel_radius
    return GRAVITY * max(mp.b, 0.0) / (mp.height + r)


def _wheel_axis_in_inertial(model, data, wheel: int) -> np.ndarray:
    rot = data.ximat[wheel].reshape(3, 3)
    axis_world = data.xmat[wheel].reshape(3, 3) @ np.array([0.0, 1.0, 0.0])
    return rot.T @ axis_world


def _descends(model, body: int, root: int) -> bool:
    while body > 0:
        if body == root:
            return True
        body = model.body_parentid[body]
    return root == 0


def theta_of_parameters(p: ChairParameters) -> np.ndarray:
    """θ implied by ``p``, with m, b, Iz and the wheels' spin inertia from MuJoCo itself."""
    import mujoco

    model = mujoco.MjModel.from_xml_string(chair_mjcf(p))
    mp, spin = mass_properties(model)
    return theta_from_physics(p.replace(wheel_inertia=p.wheel_inertia + spin), mp,
                              float(model.opt.timestep))


def wheel_step_stability(p: ChairParameters, spin: float, timestep: float = TIMESTEP) -> float:
    """h·D/I of a drive wheel off the ground: its servo damping D (the actuators' velocity
    bias on the wheel joint) against its own inertia I (armature + spin). The explicit step
    is stable below 2; :func:`twin.calibrate.calibrate` keeps it below 1."""
    a = actuator_coefficients(p)
    r, d = p.wheel_radius, p.track
    damping = -(a["u_bias"] * (r / 2) ** 2 + a["w_bias"] * (r / d) ** 2)
    return timestep * damping / (a["armature"] + spin)


def main() -> None:  # pragma: no cover - maintenance entry point
    """Regenerate ``models/wheelchair/wheelchair.xml`` from the default constants."""
    from wheelchair_twin import models

    write_chair_xml(ChairParameters(), models.path("wheelchair", "wheelchair.xml"))


if __name__ == "__main__":  # pragma: no cover
    main()
