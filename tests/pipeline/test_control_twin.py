"""Adaptive vs fixed on the MuJoCo twin (issue 5): a figure-eight, as in Martins et al.

The controller is fed the true pose of h (a test may read the truth; the pipeline may
not), the encoders' u and ω, and starts from θ̂0 = θ_true / 1.5, θ_true being what the
twin's physics implies (125 kg occupant).
"""

import math

import numpy as np

from wheelchair_twin.pipeline.control import AdaptiveController, Gains, Reference
from wheelchair_twin.twin.chair import ChairParameters, theta_of_parameters
from wheelchair_twin.twin.scenario import load
from wheelchair_twin.twin.sim import Twin

PERIOD = 50.0


def _fig8(t, centre):
    w = 2 * math.pi / PERIOD
    h = centre + np.array([2.0 * math.sin(w * t), 1.0 * math.sin(2 * w * t)])
    dh = np.array([2.0 * w * math.cos(w * t), 2.0 * w * math.cos(2 * w * t)])
    ddh = np.array([-2.0 * w * w * math.sin(w * t), -4.0 * w * w * math.sin(2 * w * t)])
    return Reference(h, dh, ddh)


def _run(adapt: bool):
    theta = theta_of_parameters(ChairParameters(occupant_mass=125.0))
    sc = load("open-room").with_(occupant_mass=125.0)
    tw = Twin(sc, seed=0, laser=False)
    tw.reset()
    truth = tw.truth()
    ref0 = _fig8(0.0, np.zeros(2))
    psi0 = math.atan2(ref0.dh_d[1], ref0.dh_d[0])
    # put the chair on the curve, heading along it
    import mujoco

    tw.data.qpos[3:7] = [math.cos(psi0 / 2), 0, 0, math.sin(psi0 / 2)]
    mujoco.mj_forward(tw.model, tw.data)
    truth = tw.truth()
    centre = truth.h.copy()
    ctrl = AdaptiveController(Gains(theta0=theta / 1.5), a=tw.chair.control_point)
    ctrl.adapt = adapt
    ctrl.new_trajectory()
    obs = tw.observe()
    errs, thetas = [], []
    while tw.time < 2 * PERIOD:
        truth = tw.truth()
        ref = _fig8(tw.time, centre)
        pose = np.array([truth.h[0], truth.h[1], truth.axle[2]])
        u_ref, w_ref = ctrl.command(tw.time, pose, obs.encoders.u, obs.encoders.w, ref, 0.1)
        errs.append(float(np.hypot(*(ref.h_d - truth.h))))
        thetas.append(ctrl.theta_hat.copy())
        obs = tw.step(u_ref, w_ref)
    errs = np.array(errs)
    lap2 = errs[len(errs) // 2:]
    return float(np.sqrt(np.mean(lap2**2))), np.array(thetas), theta


def test_adaptive_beats_fixed_after_the_first_lap_on_the_twin():
    rms_adapt, thetas, theta = _run(adapt=True)
    rms_fixed, _, _ = _run(adapt=False)
    assert rms_adapt <= 0.7 * rms_fixed, (rms_adapt, rms_fixed)
    # θ̂ bounded. θ2 (the ω̇ regressor, barely excited on a slow figure-eight) drifts the
    # most; the others stay within a factor of 2, θ3 and θ5 within ±0.1, and θ̂2's drift
    # slows down: lap 2 adds less than half of what lap 1 added.
    ratio = thetas[:, [0, 3, 5]] / theta[[0, 3, 5]]
    assert np.all((ratio > 0.5) & (ratio < 2.0))
    assert np.all(np.abs(thetas[:, [2, 4]]) < 0.1)
    t2 = thetas[:, 1]
    half = len(t2) // 2
    assert np.all((t2 > 0) & (t2 < 10 * theta[1]))
    assert t2[-1] - t2[half] < 0.5 * (t2[half] - t2[0])
