"""The loop's braking commands against the dynamic model they are derived from.

``DoorCrossing._model_stop`` inverts the model's velocity equations over one control
period (paper §II-E 1); integrated by RK4 (tests/support/ideal_model.py, not the
closed form the loop uses), the command must bring the chair to the speed it aimed at.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from flat_world import CHAIR
from ideal_model import IdealChair

from wheelchair_twin.pipeline.braking import stop_profile
from wheelchair_twin.pipeline.evaluation.comfort import ComfortLimits
from wheelchair_twin.pipeline.loop import DT, DoorCrossing, LoopConfig
from wheelchair_twin.pipeline.planning.footprint import Obstacles
from wheelchair_twin.twin.scenario import load
from wheelchair_twin.twin.sim import Twin

THETA = np.array([0.52, 0.025, 0.011, 1.1, -0.002, 0.95])  # not the controller's θ̂0


def _loop(theta: np.ndarray = THETA) -> DoorCrossing:
    loop = DoorCrossing(CHAIR, LoopConfig())
    loop.controller.theta_hat = theta.copy()
    return loop


@pytest.mark.parametrize("u0, w0, decel", [(0.7, 0.0, 2.5), (0.1, 0.0, 2.5),
                                           (0.45, 0.3, 1.5), (0.2, -0.4, 2.5),
                                           (0.9, 1.0, 2.5), (0.3, -1.0, 1.5)])
def test_the_emergency_stop_reaches_the_speed_it_aims_at(u0, w0, decel):
    """One period of the command: u goes to u1 = max(u0 − decel·DT, 0) and ω to ω0·u1/u0
    (the same arc), from a chair running steadily at (u0, ω0). On a straight line the
    inversion is exact (1e-7, RK4's error); turning, the coupling terms θ3ω² and θ5uω are
    taken at their means over the period, which the docstring bounds at 1e-3 m/s (rad/s)
    up to 1 rad/s."""
    loop = _loop()
    u_ref, w_ref, u_aim, w_aim = loop._model_stop(u0, w0, decel)
    chair = IdealChair(THETA, a=CHAIR.control_point, state=np.array([0, 0, 0, u0, w0]))
    chair.step(u_ref, w_ref, DT)
    u1 = max(u0 - decel * DT, 0.0)
    tol = 1e-7 if w0 == 0 else 1e-3
    assert chair.state[3] == pytest.approx(u1, abs=tol)
    assert chair.state[4] == pytest.approx(w0 * u1 / u0, abs=tol)
    assert (u_aim, w_aim) == pytest.approx((u1, w0 * u1 / u0))
    assert u_ref < 0.0  # it brakes with the drives: a zero command would coast


def test_a_stop_with_the_drives_grows_its_deceleration_by_the_jerk_limit_and_notes_its_aim():
    """Once begun (``_emergency``) the stop goes on without the margin tests: from steady
    0.7 m/s the deceleration starts at emergency_jerk·DT, then grows by as much a period
    from the one aimed at, the aim given to the model scaled by how much harder than
    aimed the chair braked; the loop notes the speed it aims at (for the gentle stop
    after it and the SLAM's command odometry), not the braking command."""
    loop = _loop()
    step = loop.config.emergency_jerk * DT
    loop._emergency = True
    loop._measured, loop._slowing = (0.7, 0.0), 0.0
    u_ref, w_ref = loop._brake()
    assert loop._last_cmd == pytest.approx((0.7 - step * DT, 0.0))
    assert (u_ref, w_ref) == pytest.approx(loop._model_stop(0.7, 0.0, step)[:2])
    # the chair braked 20 % harder than aimed: the next aim is 2·step, asked of the model
    # as 2·step / 1.1 (the ratio 1.2 averaged with the 1.0 it started from)
    u1 = 0.7 - 1.2 * step * DT
    loop._measured, loop._slowing = (u1, 0.0), 1.2 * step
    u_ref, _ = loop._brake()
    assert loop._last_cmd == pytest.approx((u1 - 2 * step * DT, 0.0))
    assert u_ref == pytest.approx(loop._model_stop(u1, 0.0, 2 * step / 1.1)[0])
    loop._measured, loop._slowing = (0.02, 0.0), 1.0
    assert loop._brake() == (0.0, 0.0) and not loop._emergency  # at rest: over


@pytest.mark.parametrize("speed, previous", [(0.7, 0.0), (0.8, -0.6), (0.45, 0.3),
                                             (0.1, 0.0), (0.03, 0.0), (1.2, 0.0)])
def test_the_stop_profile_changes_its_deceleration_by_at_most_the_jerk_limit(speed, previous):
    """``stop_profile`` (the aims of ``braking_decel``, followed exactly) from speed to
    rest: every change of the deceleration a period — the first from ``previous``, the
    last from the final aim to 0 at rest — is at most J·DT; it never exceeds the most
    deceleration, never asks for more speed to come off than there is, and reaches rest.
    The continuous-time bound a ≤ √(2 J u) it replaces ends each stop with a step of
    0.5–0.9 m/s² (J = 5) to rest: the last check."""
    jerk, most = 3.5, 2.5
    profile = np.array(stop_profile(speed, previous, jerk, most, DT))
    assert len(profile) < 100 and np.all(profile >= 0.0) and np.all(profile <= most)
    steps = np.diff(np.concatenate(([max(previous, 0.0)], profile, [0.0])))
    assert np.all(np.abs(steps) <= jerk * DT + 1e-12)
    assert profile[:-1].sum() * DT < speed <= profile.sum() * DT + 1e-12
    # the old rule's last aim before rest, on the same stop
    u, a, last = speed, max(previous, 0.0), 0.0
    while u > 1e-9:
        a = min(most, a + 5.0 * DT, math.sqrt(2 * 5.0 * u))
        last, u = a, max(0.0, u - a * DT)
    assert last > jerk * DT or speed < 0.05


@pytest.mark.parametrize("occupant", [55.0, 125.0])
def test_a_stop_with_the_drives_on_the_twin_keeps_the_comfort_limits(occupant):
    """On the MuJoCo twin (not the model the command inverts; θ̂ the 55 kg chair's for
    either occupant), driving straight at 0.7 m/s, the stop with the drives brings the
    chair to rest within 0.35 m, its true speed's jerk and deceleration (the metrics'
    central differences at 10 Hz) within the comfort limits, never reversing."""
    loop = DoorCrossing(CHAIR, LoopConfig())
    tw = Twin(load("open-room").with_(occupant_mass=occupant), seed=0, laser=False)
    obs = tw.reset()
    for _ in range(40):  # 4 s to a steady 0.7 m/s
        obs = tw.step(0.7 * float(loop.controller.theta_hat[3]), 0.0)
    loop._measured = (obs.encoders.u, obs.encoders.w)
    loop._emergency = True
    start = tw.truth().axle[:2].copy()
    speeds = [tw.truth().u]
    for _ in range(40):
        enc = obs.encoders
        loop._slowing = (loop._measured[0] - enc.u) / DT
        loop._measured = (enc.u, enc.w)
        obs = tw.step(*loop._brake())
        speeds.append(tw.truth().u)
    speeds = np.array(speeds)
    assert speeds[0] == pytest.approx(0.7, abs=0.03)
    assert not loop._emergency and abs(speeds[-1]) < 0.01 and speeds.min() > -0.01
    assert float(np.hypot(*(tw.truth().axle[:2] - start))) < 0.35
    acc = np.gradient(speeds, DT)
    limits = ComfortLimits()
    assert np.abs(np.gradient(acc, DT)).max() <= limits.peak_jerk_mps3
    assert np.abs(acc).max() <= limits.peak_accel_mps2


@pytest.mark.parametrize("gap, jerk", [(0.40, 3.5), (0.27, 7.0), (0.17, math.inf)])
def test_the_stop_is_jerk_limited_only_where_the_chair_is_at_rest_before_a_person(gap, jerk):
    """``_gentlest_jerk``: from 0.7 m/s straight at a person standing ``gap`` ahead of the
    front edge, the jerk limit is ``emergency_jerk`` (3.5 m/s³: 0.28 m to rest) where
    that stop keeps the moving footprint off them, twice that (0.19 m) where only that
    does, and none (2.5 m/s² at once, 0.10 m) nearer: passive safety before comfort."""
    loop = _loop()
    assert loop.config.emergency_jerk == 3.5
    loop._measured = (0.7, 0.0)
    radius = 0.25
    x = loop.body.front + gap + radius
    loop._known = Obstacles(people=np.array([[x, 0.0, 0.0, 0.0, radius, 0.0]]), t=0.0,
                            growth=0.0)
    assert loop._gentlest_jerk(0.7, 0.0) == jerk
