"""The twin's response comes from its physics and follows the θ model (issue 2)."""

import math

import numpy as np
import pytest

from wheelchair_twin.twin.chair import ChairParameters, theta_of_parameters
from wheelchair_twin.twin.dynamics import simulate_velocities
from wheelchair_twin.twin.observation import GroundTruth
from wheelchair_twin.twin.scenario import load
from wheelchair_twin.twin.sim import Twin


def _nrmse(y, yhat):
    return float(np.sqrt(np.mean((y - yhat) ** 2)) / np.ptp(yhat))


def _run(commands):
    tw = Twin(load("open-room"), seed=0, laser=False)
    t, u, w = [0.0], [tw.observe().encoders.u], [tw.observe().encoders.w]
    for ur, wr in commands:
        obs = tw.step(ur, wr)
        t.append(obs.t)
        u.append(obs.encoders.u)
        w.append(obs.encoders.w)
    return tw, np.array(t), np.array(u), np.array(w)


@pytest.mark.parametrize("which", ["u", "w"])
def test_step_response_follows_theta_model(which):
    n = 60
    cmd = np.zeros((n, 2))
    if which == "u":
        cmd[5:, 0] = 0.8
    else:
        cmd[:, 0] = 0.3
        cmd[20:, 1] = 0.6
    _, t, u, w = _run(cmd)
    theta = theta_of_parameters(ChairParameters())
    us, ws = simulate_velocities(theta, t, cmd[:, 0], cmd[:, 1], u[0], w[0])
    assert _nrmse(u, us) <= 0.10
    if which == "w":
        assert _nrmse(w[20:], ws[20:]) <= 0.10


def test_straight_5m_drifts_less_than_2cm():
    tw = Twin(load("open-room"), seed=0, laser=False)
    start = tw.truth().axle
    heading = np.array([math.cos(start[2]), math.sin(start[2])])
    normal = np.array([-heading[1], heading[0]])
    while True:
        tw.step(0.8, 0.0)
        p = tw.truth().axle
        if (p[:2] - start[:2]) @ heading >= 5.0:
            break
    assert abs((p[:2] - start[:2]) @ normal) < 0.02


def test_same_seed_same_run_bit_for_bit():
    def trace(seed):
        tw = Twin(load("door-person"), seed=seed)
        out = []
        for k in range(40):
            obs = tw.step(0.3, 0.05 * math.sin(k / 5))
            out.append(np.concatenate([obs.scan.ranges, [obs.encoders.u, obs.encoders.w],
                                       tw.truth().axle]))
        return np.array(out)

    a, b, c = trace(1), trace(1), trace(2)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_driving_into_a_wall_is_a_contact_and_zero_clearance():
    tw = Twin(load("door-left").with_(start=np.array([2.0, 4.0, math.pi / 2])), seed=0)
    assert tw.truth().clearance > 0.2
    touched = False
    for _ in range(40):
        tw.step(0.5, 0.0)
        truth: GroundTruth = tw.truth()
        touched |= bool(truth.contacts)
    assert touched and "wall_door_right" in truth.contacts
    assert truth.clearance <= 0.005


def test_person_follows_its_path():
    sc = load("door-person")
    tw = Twin(sc, seed=0)
    for _ in range(50):
        tw.step(0.0, 0.0)
    np.testing.assert_allclose(tw.truth().person[0], sc.person.position(tw.time), atol=0.05)
