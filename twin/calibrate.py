"""Twin calibration: physical constants of a chair whose physics implies a given θ.

The centre of mass is kept at least ``MIN_B`` ahead of the axle (else the chair rocks
back onto its anti-tip rollers under acceleration) and the motor's resistance and
constants stay those of the default chair. The servo must stay stable under the twin's
explicit 2 ms step (:func:`twin.chair.stepped_theta`): h θ6/θ2 ≤ ``MAX_STEP_STIFFNESS``
and a wheel off the ground h·D/I ≤ 1 (:func:`twin.chair.wheel_step_stability`).

Inverse of :func:`twin.chair.theta_from_physics`: a bounded nonlinear least-squares fit
(scipy ``least_squares``, trust-region reflective) of the servo gains (kPT, kPR, kDT),
the wheel-axis inertia and friction (Ie, Be) and the occupant's mass, position and yaw
gyration, to the requested θ. The bounds are what a real powered chair can have. Some θ
no physical chair of this structure can have — e.g. θ4 < 1 or θ6 < 1 (the formulas give
1 + a positive back-EMF term), or θ3/θ5 other than d² (θ4−1) / (4 (θ6−1)) — and the
result says which parameter cannot be met and by how much.

Eight constants for six θ leave a family of chairs with the same θ (a stiffer speed
servo's derivative gain kDT trades against the wheel-axis inertia Ie, for one). The fit
picks the member nearest the base chair: each constant adds a residual
``REGULARIZE · (x − x_base) / (upper − lower)``, far below the θ tolerances. Without it
the chosen member depended on the last bits of the arithmetic: numpy's AVX-512 loops
(an AMD Zen 5) gave Ie 0.142 kg·m² and kDT 29.3 where AVX2 gave 0.665 and 20.1 for
the same published θ, two twins whose 300 s excitation identified θ2 3.3 % apart.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.optimize import least_squares

from wheelchair_twin.twin.chair import (
    TIMESTEP,
    ChairParameters,
    MassProperties,
    chair_mjcf,
    mass_properties,
    stepped_theta,
    theta_from_physics,
    theta_of_parameters,
    wheel_step_stability,
)

#: name → (lower, upper) bounds of the calibrated constants (SI units).
BOUNDS: dict[str, tuple[float, float]] = {
    "kpt": (5.0, 5000.0),
    "kpr": (5.0, 20000.0),
    "kdt": (0.0, 2000.0),
    "wheel_inertia": (0.1, 3.0),
    "wheel_damping": (0.0, 5.0),
    "occupant_mass": (40.0, 150.0),
    "occupant_x": (-0.15, 0.30),
    "occupant_gyration": (0.12, 0.40),
}
#: smallest centre-of-mass offset ahead of the axle (m): backward tipping margin.
MIN_B = 0.045
#: largest h θ6/θ2 (and h θ4/θ1) of a calibrated chair under the explicit step h.
MAX_STEP_STIFFNESS = 0.5
#: tolerances for "met": relative for θ1, θ2, θ4, θ6; absolute for θ3, θ5.
REL_TOL = 0.01
ABS_TOL = 0.001
#: weight of the pull towards the base chair's constants, per unit of their bounds' span
#: (module doc): a thousandth of the θ residuals' scale
REGULARIZE = 1e-3


@dataclass(frozen=True)
class CalibrationResult:
    parameters: ChairParameters
    theta_requested: np.ndarray
    theta_achieved: np.ndarray
    unmet: list[str]  # human-readable, one per parameter that cannot be met

    @property
    def ok(self) -> bool:
        return not self.unmet


def _base_mass(p: ChairParameters) -> tuple[MassProperties, float]:
    """Mass properties of the chair without its occupant, from MuJoCo."""
    model = mujoco.MjModel.from_xml_string(chair_mjcf(p.replace(occupant_mass=0.0)))
    return mass_properties(model)


def _with_occupant(base: MassProperties, m: float, x: float, k: float) -> MassProperties:
    """Add the occupant (mass m at x ahead of the axle, yaw gyration k) analytically."""
    total = base.mass + m
    b = (base.mass * base.b + m * x) / total
    iz = base.iz + base.mass * (base.b - b) ** 2 + m * k * k + m * (x - b) ** 2
    return MassProperties(total, b, iz)


def calibrate(theta: np.ndarray, *, base: ChairParameters | None = None,
              occupant_mass: float | None = None) -> CalibrationResult:
    """Chair constants that imply ``theta`` as closely as physics allows."""
    base = base or ChairParameters()
    theta = np.asarray(theta, float)
    names = [n for n in BOUNDS if not (n == "occupant_mass" and occupant_mass is not None)]
    if occupant_mass is not None:
        base = base.replace(occupant_mass=float(occupant_mass))
    base_mp, spin = _base_mass(base)
    lo = np.array([BOUNDS[n][0] for n in names])
    hi = np.array([BOUNDS[n][1] for n in names])
    scale = np.where(np.abs(theta) > 0.05, np.abs(theta), 0.05)  # relative / absolute

    def params(x: np.ndarray) -> ChairParameters:
        return base.replace(**dict(zip(names, map(float, x), strict=True)))

    def continuous(x: np.ndarray) -> np.ndarray:
        p = params(x)
        mp = _with_occupant(base_mp, p.occupant_mass, p.occupant_x, p.occupant_gyration)
        return theta_from_physics(p.replace(wheel_inertia=p.wheel_inertia + spin), mp, 0.0)

    def residual(x: np.ndarray) -> np.ndarray:
        p = params(x)
        mp = _with_occupant(base_mp, p.occupant_mass, p.occupant_x, p.occupant_gyration)
        th = continuous(x)
        stiff = TIMESTEP * max(th[5] / th[1], th[3] / th[0])
        if stiff < MAX_STEP_STIFFNESS:
            th = stepped_theta(th)  # what the stepped twin shows
        # the centre of mass must stay MIN_B ahead of the axle, or the chair rocks back
        # onto its anti-tip rollers when it accelerates (and stops being a unicycle); the
        # servo must stay stable under the explicit step, on the ground and off it
        penalties = 100.0 * np.array([max(0.0, MIN_B - mp.b),
                                      max(0.0, stiff - MAX_STEP_STIFFNESS),
                                      max(0.0, wheel_step_stability(p, spin) - 1.0)])
        return np.concatenate(((th - theta) / scale, penalties,
                               REGULARIZE * (x - x0) / (hi - lo)))

    x0 = np.clip(np.array([getattr(base, n) for n in names]), lo, hi)
    best = None
    for start in (x0, (lo + hi) / 2, lo + 0.1 * (hi - lo)):
        sol = least_squares(residual, start, bounds=(lo, hi), x_scale="jac", xtol=1e-12,
                            ftol=1e-12, gtol=1e-12, max_nfev=4000)
        if best is None or sol.cost < best.cost:
            best = sol
    p = params(best.x)
    achieved = theta_of_parameters(p)  # from the compiled MJCF, not the analytic shortcut
    unmet = []
    for i, (want, got) in enumerate(zip(theta, achieved, strict=True)):
        if i in (2, 4):
            if abs(got - want) > ABS_TOL:
                unmet.append(f"θ{i + 1}: wanted {want:.4g}, the closest physical chair has "
                             f"{got:.4g} (off by {got - want:+.4g})")
        elif abs(got / want - 1) > REL_TOL:
            why = " (θ4, θ6 ≥ 1: the servo's P term adds 1 to the back-EMF term)" \
                if i in (3, 5) and want < 1 else ""
            unmet.append(f"θ{i + 1}: wanted {want:.4g}, the closest physical chair has "
                         f"{got:.4g} (off by {100 * (got / want - 1):+.1f} %){why}")
    return CalibrationResult(p, theta, achieved, unmet)
