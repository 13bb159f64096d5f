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
    theta_from_physics,
    theta_of_parameters,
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


def test_theta_grows_with_servo_derivative_gain_as_the_formula_says():
    p = ChairParameters()
    t0 = theta_of_parameters(p)
    t1 = theta_of_parameters(p.replace(kdt=p.kdt + 10.0))
    assert t1[0] - t0[0] == pytest.approx(10.0 / p.kpt, rel=1e-9)
    assert t1[1] - t0[1] == pytest.approx(10.0 * p.track / 2 / p.kpr, rel=1e-9)


def test_calibrate_reaches_a_physical_theta():
    target = theta_of_parameters(ChairParameters(occupant_mass=90.0, kpt=200.0, kdt=20.0))
    res = calibrate(target)
    assert res.ok, res.unmet
    np.testing.assert_allclose(res.theta_achieved[[0, 1, 3, 5]], target[[0, 1, 3, 5]],
                               rtol=0.01)


def test_calibrate_says_which_theta_no_chair_can_have():
    res = calibrate(THETA_125KG)  # θ4 = 0.9883 < 1: impossible with a P servo
    assert any(line.startswith("θ4") for line in res.unmet)
    # what can be met, is: θ1 and θ6 within 5 %
    rel = np.abs(res.theta_achieved / THETA_125KG - 1)
    assert rel[0] < 0.05 and rel[5] < 0.05


def test_theta_formula_is_the_model_physics_not_a_tautology():
    # changing only the motor's back-EMF moves θ4 and θ6 and nothing else
    p = ChairParameters()
    mp, spin = mass_properties(mujoco.MjModel.from_xml_string(chair_mjcf(p)))
    base = theta_from_physics(p.replace(wheel_inertia=p.wheel_inertia + spin), mp)
    more = theta_from_physics(p.replace(wheel_inertia=p.wheel_inertia + spin, motor_kb=2.0), mp)
    changed = np.abs(more - base) > 1e-12
    assert list(changed) == [False, False, False, True, False, True]
