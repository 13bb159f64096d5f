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

from wheelchair_twin.pipeline.loop import BRAKE_LAG, DT, DoorCrossing, LoopConfig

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


def test_a_zero_command_coasts_as_the_coast_profile_says():
    """``_coast_speeds``: after BRAKE_LAG at u0, the speeds of the chair given u_ref = 0,
    period by period (θ3 ω² = 0 on a straight line)."""
    loop = _loop()
    profile = loop._coast_speeds(0.7)
    lag = int(round(BRAKE_LAG / DT))
    assert np.all(profile[:lag] == 0.7)
    chair = IdealChair(THETA, a=CHAIR.control_point, state=np.array([0, 0, 0, 0.7, 0.0]))
    for expected in profile[lag:-1]:
        chair.step(0.0, 0.0, DT)
        assert chair.state[3] == pytest.approx(expected, rel=1e-5)
    assert profile[-2] <= 0.01 and profile[-1] == 0.0
    tau = THETA[0] / THETA[3]
    assert len(profile) - lag - 1 == math.ceil(math.log(0.01 / 0.7) / (-DT / tau))


def test_a_stop_with_the_drives_grows_its_deceleration_by_the_jerk_limit_and_notes_its_aim():
    """Once begun (``_emergency``) the stop goes on without the margin tests: from steady
    0.7 m/s the deceleration starts at emergency_jerk·DT = 0.5 m/s², then grows by 0.5 a
    period with what the encoders measure; the loop notes the speed it aims at (for the
    gentle stop after it and the SLAM's command odometry), not the braking command."""
    loop = _loop()
    loop._emergency = True
    loop._measured, loop._slowing = (0.7, 0.0), 0.0
    u_ref, w_ref = loop._brake()
    assert loop._last_cmd == pytest.approx((0.65, 0.0))
    assert (u_ref, w_ref) == pytest.approx(loop._model_stop(0.7, 0.0, 0.5)[:2])
    loop._measured, loop._slowing = (0.65, 0.0), 0.5
    loop._brake()
    assert loop._last_cmd == pytest.approx((0.55, 0.0))  # 1.0 m/s²
    loop._measured, loop._slowing = (0.02, 0.0), 1.0
    assert loop._brake() == (0.0, 0.0) and not loop._emergency  # at rest: over
