"""The chair's physics and the θ it implies (issue 2 items 3–4)."""

import mujoco
import numpy as np
import pytest

from wheelchair_twin import models
from wheelchair_twin.twin.calibrate import calibrate
from wheelchair_twin.twin.chair import (
    ChairParameters,
    chair_mjcf,
    mass_properties,
    stepped_theta,
    theta_from_physics,
    theta_of_model,
    theta_of_parameters,
    tip_acceleration,
)
from wheelchair_twin.twin.dynamics import THETA_55KG, THETA_125KG


@pytest.mark.parametrize("mass, martins", [(55.0, THETA_55KG), (125.0, THETA_125KG)])
def test_default_chair_matches_martins_wheelchair(mass, martins):
    theta = theta_of_parameters(ChairParameters(occupant_mass=mass))
    rel = np.abs(theta[[0, 1, 3, 5]] / martins[[0, 1, 3, 5]] - 1)
    assert np.all(rel <= 0.10), (theta, rel)
    assert abs(theta[2]) <= 0.02 and abs(theta[4]) <= 0.02


def test_shipped_wheelchair_xml_is_generated_from_the_defaults():
    shipped = models.path("wheelchair", "wheelchair.xml").read_text()
    assert shipped == chair_mjcf(ChairParameters())


def test_mass_properties_from_mujoco_match_hand_computation():
    p = ChairParameters(occupant_mass=80.0)
    mp, spin = mass_properties(mujoco.MjModel.from_xml_string(chair_mjcf(p)))
    parts = (p.battery_mass + p.frame_mass + p.seat_mass + p.backrest_mass + p.footrest_mass
             + 2 * p.wheel_mass + 2 * p.caster_mass + 0.4 + p.occupant_mass)
    assert mp.mass == pytest.approx(parts, rel=1e-9)
    assert spin == pytest.approx(0.4 * p.wheel_mass * p.wheel_radius**2, rel=1e-6)
    assert 0.0 < mp.b < 0.2 and 5.0 < mp.iz < 40.0


def _continuous(p: ChairParameters) -> np.ndarray:
    mp, spin = mass_properties(mujoco.MjModel.from_xml_string(chair_mjcf(p)))
    return theta_from_physics(p.replace(wheel_inertia=p.wheel_inertia + spin), mp, 0.0)


def test_theta_grows_with_servo_derivative_gain_as_the_formula_says():
    p = ChairParameters()
    t0 = _continuous(p)
    t1 = _continuous(p.replace(kdt=p.kdt + 10.0))
    assert t1[0] - t0[0] == pytest.approx(10.0 / p.kpt, rel=1e-9)
    assert t1[1] - t0[1] == pytest.approx(10.0 * p.track / 2 / p.kpr, rel=1e-9)


def test_stepped_theta_is_the_sampled_first_order_model():
    """θ1' = −h θ4 / ln(1 − h θ4/θ1): one explicit step of the model equals its exact
    zero-order-hold sampling with θ1'; θ3…θ6 are unchanged."""
    theta = np.array([0.34, 0.02, 0.014, 1.04, 0.011, 1.002])
    h = 0.002
    st = stepped_theta(theta, h)
    np.testing.assert_array_equal(st[2:], theta[2:])
    for j, k in ((0, 3), (1, 5)):
        euler = 1.0 - h * theta[k] / theta[j]
        assert np.exp(-h * st[k] / st[j]) == pytest.approx(euler, rel=1e-12)
    assert st[1] == pytest.approx(theta[1] - h * theta[5] / 2, rel=2e-3)
    np.testing.assert_array_equal(stepped_theta(theta, 0.0), theta)
    assert np.isnan(stepped_theta(np.array([0.3, 0.001, 0, 1, 0, 1]), h)[1])


def _step_fit(model, ctrl, channel, n_steps, guess):
    """(J, k) of J ẏ + k y = ref fitted to the wheel-speed response of a step from rest."""
    from scipy.optimize import least_squares

    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    mujoco.mj_step(model, data, 500)
    jr, jl = (model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)]
              for n in ("wheel_right", "wheel_left"))
    p = ChairParameters()
    t, y = [], []
    data.ctrl[:] = ctrl
    for k in range(n_steps):
        vr, vl = data.qvel[jr], data.qvel[jl]
        y.append(p.wheel_radius * ((vr + vl) / 2 if channel == 0 else (vr - vl) / p.track))
        t.append(k * model.opt.timestep)
        mujoco.mj_step(model, data)
    t, y, ref = np.array(t), np.array(y), ctrl[channel]
    sol = least_squares(lambda x: y - ref / x[1] * (1 - np.exp(-x[1] * t / x[0])),
                        [guess, 1.0])
    return sol.x


def test_stepped_twin_responds_with_its_theta():
    """Step responses of the compiled chair on a floor (within the current limit) have the
    θ1/θ4 and θ2/θ6 that :func:`theta_of_parameters` implies: the physics is the model."""
    p = ChairParameters()
    xml = chair_mjcf(p).replace(
        "<worldbody>", '<worldbody>\n<geom type="plane" size="0 0 0.05"/>', 1)
    model = mujoco.MjModel.from_xml_string(xml)
    theta = theta_of_parameters(p)
    j, k = _step_fit(model, (0.3, 0.0), 0, 1500, theta[0])
    assert j == pytest.approx(theta[0], rel=0.002) and k == pytest.approx(theta[3], rel=5e-4)
    j, k = _step_fit(model, (0.0, 0.1), 1, 200, theta[1])
    assert j == pytest.approx(theta[1], rel=0.01) and k == pytest.approx(theta[5], rel=5e-4)


def test_calibrate_reaches_a_physical_theta():
    target = theta_of_parameters(ChairParameters(occupant_mass=90.0, kpt=200.0, kdt=20.0))
    res = calibrate(target)
    assert res.ok, res.unmet
    np.testing.assert_allclose(res.theta_achieved[[0, 1, 3, 5]], target[[0, 1, 3, 5]],
                               rtol=0.01)


@pytest.mark.parametrize("published", [THETA_55KG, THETA_125KG], ids=["55 kg", "125 kg"])
def test_calibrate_picks_one_chair_not_whichever_the_last_bits_give(published):
    """Eight constants for six θ leave a family of chairs with the same θ; calibrate
    returns the member nearest the base chair (``REGULARIZE``), so that θ changed in its
    tenth digit gives the same chair. Without the pull the fit jumped between members
    (Ie 0.14 and 0.65 kg·m², kDT 29 and 20 for the 55 kg θ and a 1e-10 change; numpy's
    AVX-512 and AVX2 loops did the same to the round trip's chair)."""
    ref = calibrate(published).parameters
    for eps in (1e-10, -1e-10, 1e-8, -1e-8):
        p = calibrate(published * (1 + eps)).parameters
        for name in ("kpt", "kpr", "kdt", "wheel_inertia", "occupant_mass", "occupant_x",
                     "occupant_gyration"):
            assert getattr(p, name) == pytest.approx(getattr(ref, name), rel=0.01), \
                (eps, name)


def test_calibrate_says_which_theta_no_chair_can_have():
    res = calibrate(THETA_125KG)  # θ4 = 0.9883 < 1: impossible with a P servo
    assert any(line.startswith("θ4") for line in res.unmet)
    # what can be met, is: θ1 and θ6 within 5 %
    rel = np.abs(res.theta_achieved / THETA_125KG - 1)
    assert rel[0] < 0.05 and rel[5] < 0.05


def test_theta_formula_is_the_model_physics_not_a_tautology():
    # changing only the motor's back-EMF moves θ4 and θ6 and nothing else
    p = ChairParameters()
    base = _continuous(p)
    more = _continuous(p.replace(motor_kb=2.0))
    changed = np.abs(more - base) > 1e-12
    assert list(changed) == [False, False, False, True, False, True]


def test_theta_of_model_reads_a_chair_inside_a_scene():
    """The θ and the tipping acceleration of the chair inside the twin's scene (prefixed
    names) are those of its parameters."""
    from wheelchair_twin.twin.scenario import load
    from wheelchair_twin.twin.scene import CHAIR_PREFIX
    from wheelchair_twin.twin.sim import Twin

    tw = Twin(load("open-room"), laser=False)
    p = ChairParameters(occupant_mass=tw.scenario.occupant_mass)
    np.testing.assert_allclose(theta_of_model(tw.model, CHAIR_PREFIX),
                               theta_of_parameters(p), rtol=1e-9)
    alone = mujoco.MjModel.from_xml_string(chair_mjcf(p))
    mp, _ = mass_properties(alone)
    assert tip_acceleration(tw.model, CHAIR_PREFIX) == pytest.approx(
        9.81 * mp.b / (mp.height + p.wheel_radius), rel=1e-9)
    assert 0.5 < tip_acceleration(alone) < 3.0
