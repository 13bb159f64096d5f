"""Identification runs: drive the chair with a rich excitation inside safe limits, log it.

The excitation is a seeded mix of random steps (held 0.5–3 s) and a few sines on u_ref
and ω_ref, rate-limited so that the drives stay below their current limit, so that the
log excites both time constants and the coupling terms (ω², uω) of the θ model. It
stays within |u_ref| ≤ 1.2 m/s (reverse ≥ −0.3 m/s), |ω_ref| ≤ 1 rad/s and keeps the
chair within ``leash`` metres of its start by steering back when the encoders'
dead-reckoning says it wandered off — as a lab would drive its real chair in a gym. Only
the chair's own sensors are used for that. The log records the encoders' averaging
window (CSV column / MCAP metadata ``encoder_window``), which ``identify`` then models,
its input delay (``input_delay``: none, a command acts from its stamp) and the physics
step at which its wheels move (``encoder_step``, 2 ms): MuJoCo's semi-implicit Euler
advances each wheel angle by h·v_{i+1} a step, so the chair's velocity is a staircase of
the sampled model's states at the step ends, and the encoders' window mean of it is a
right Riemann sum, ∫x/W + h/(2W)·(x(t_k) − x(t_k − W)) (``identification.model.predict``).
Measured on the default chair's 300 s log: modelling the encoders as a continuous
window mean instead, the best fit needs a delay of −h/2 (identify estimated −0.99 ±
0.05 ms) and still leaves θ2 +3 %; a pure semi-implicit-Euler model of the same θ shows
the same +2.3 %, and +0.1 % with the staircase term.

Two limits keep the chair inside the θ model, as a careful lab would drive it:

* the rate limits start from rest (the first command is a step from (0, 0) too), so the
  drives never saturate — one saturated first step alone biased θ2 by +30 % on a stiff
  calibrated chair;
* the commanded forward acceleration stays below ``TIP_MARGIN`` × the acceleration at
  which the chair rocks back onto its anti-tip rollers (:func:`twin.chair.tip_acceleration`,
  g b / H): with u_pred the model's own prediction of u (θ from the chair's MJCF,
  :func:`twin.chair.theta_of_model`), u_ref ≤ θ4 u_pred + θ1 a_max keeps u̇ ≤ a_max over the
  period. Calibrated chairs with the published θ3 have b = 4.5 cm and tip at 0.8 m/s²;
  without this limit their casters were off the floor 15 % of the time and the held-out
  fit of u fell to 95 %.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from wheelchair_twin.twin.chair import theta_of_model, tip_acceleration
from wheelchair_twin.twin.logs import (
    ENCODER_STEP_KEY,
    ENCODER_WINDOW_COLUMN,
    INPUT_DELAY_KEY,
    TRUTH_COLUMNS,
    LogWriter,
)
from wheelchair_twin.twin.scenario import Scenario
from wheelchair_twin.twin.scene import CHAIR_PREFIX
from wheelchair_twin.twin.sim import CHUNK_STEPS, CONTROL_PERIOD, Twin

U_RANGE = (-0.3, 1.2)
W_LIMIT = 1.0
# Largest change of u_ref, ω_ref per 0.1 s (at most; the chair's own current limit may
# ask for less, Twin.linear_step_limits). The default chair's stiff yaw servo asks for
# 257 A per rad/s of ω error: a 0.19 rad/s step stays under 80 % of its 60 A limit, a
# larger one saturates the motors and the chair no longer follows the (linear) θ model.
# A 0.15 m/s step of u_ref starts an acceleration of about 0.15/(θ1/θ4) ≈ 0.45 m/s²:
# with the centre of mass only a few cm ahead of the axle, much more rocks the chair back
# onto its anti-tip rollers (a wheelie), which no θ model describes — nor a safe drive.
DU_MAX = 0.15
DW_MAX = 0.3
#: Fraction of the tipping acceleration that the excitation may ask for.
TIP_MARGIN = 0.5
#: Shortest and longest excitation (s): 10 s is about the shortest that identifies the
#: six parameters; a day is far more than any lab records in one go.
MIN_DURATION = 10.0
MAX_DURATION = 86400.0


def excitation(seed: int, duration: float, dt: float = CONTROL_PERIOD,
               steps: tuple[float, float] = (DU_MAX, DW_MAX)) -> np.ndarray:
    """(n, 2) open-loop excitation (u_ref, ω_ref) at the control period."""
    rng = np.random.default_rng(seed)
    n = int(round(duration / dt))
    t = np.arange(n) * dt
    out = np.zeros((n, 2))
    k = 0
    while k < n:
        hold = int(rng.uniform(0.5, 3.0) / dt)
        out[k:k + hold, 0] = rng.uniform(0.0, 1.0) if rng.random() < 0.85 else \
            rng.uniform(U_RANGE[0], 0.0)
        out[k:k + hold, 1] = rng.uniform(-0.8, 0.8)
        k += hold
    freqs = rng.uniform(0.05, 1.5, size=(2, 3))
    phases = rng.uniform(0, 2 * np.pi, size=(2, 3))
    out[:, 0] += 0.15 * np.sin(2 * np.pi * freqs[0][:, None] * t + phases[0][:, None]).sum(0)
    out[:, 1] += 0.15 * np.sin(2 * np.pi * freqs[1][:, None] * t + phases[1][:, None]).sum(0)
    out[:, 0] = np.clip(out[:, 0], *U_RANGE)
    out[:, 1] = np.clip(out[:, 1], -W_LIMIT, W_LIMIT)
    return rate_limit(out, steps)


def rate_limit(cmds: np.ndarray, steps: tuple[float, float]) -> np.ndarray:
    """Limit the change of each command per control period (keeps the drives linear),
    starting from rest: the first command is at most one step from (0, 0)."""
    out = cmds.copy()
    last = np.zeros(out.shape[1])
    for k in range(len(out)):
        out[k] = last + np.clip(out[k] - last, -np.array(steps), steps)
        last = out[k]
    return out


def run_excitation(
    scenario: Scenario,
    out: str | Path,
    *,
    duration: float = 300.0,
    seed: int = 0,
    leash: float = 4.0,
    progress: Callable[[float], None] | None = None,
    twin: Twin | None = None,
) -> Path:
    """Drive ``scenario`` (normally ``open-room``) for ``duration`` s and write the log."""
    tw = twin or Twin(scenario, seed=seed, laser=Path(out).suffix.lower() == ".mcap")
    obs = tw.reset(seed)
    lu, lw = tw.linear_step_limits()
    du_max, dw_max = min(DU_MAX, lu), min(DW_MAX, lw)
    cmds = excitation(seed, duration, steps=(du_max, dw_max))
    theta = theta_of_model(tw.model, CHAIR_PREFIX)
    a_max = TIP_MARGIN * tip_acceleration(tw.model, CHAIR_PREFIX)
    decay = math.exp(-CONTROL_PERIOD * theta[3] / theta[0])
    u_pred = 0.0  # the θ model's u (first order, ω² neglected) under the applied commands
    x = y = psi = 0.0  # dead reckoning from the encoders, start frame
    back = False
    last = (0.0, 0.0)
    window = CHUNK_STEPS * tw.model.opt.timestep
    # the wheels move in physics steps: the encoders average a staircase (module doc)
    step = float(tw.model.opt.timestep)
    facts = {ENCODER_WINDOW_COLUMN: window, ENCODER_STEP_KEY: step, INPUT_DELAY_KEY: 0.0}
    with LogWriter(out, extra_columns=(*TRUTH_COLUMNS, *facts),
                   metadata={k: repr(v) for k, v in facts.items()}) as log:
        for k, (u_ref, w_ref) in enumerate(cmds):
            dist = math.hypot(x, y)
            back = dist > leash or (back and dist > leash - 1.5)
            if back:  # steer home, gently
                err = math.atan2(-y, -x) - psi
                err = math.atan2(math.sin(err), math.cos(err))
                w_ref = float(np.clip(1.2 * err, -W_LIMIT, W_LIMIT)) + 0.3 * w_ref
                u_ref = 0.5 * max(u_ref, 0.2) * max(0.0, math.cos(err))
            # the leash's commands obey the same rate limits (from rest), and no command
            # accelerates the chair towards tipping back
            u_ref = last[0] + float(np.clip(u_ref - last[0], -du_max, du_max))
            w_ref = last[1] + float(np.clip(w_ref - last[1], -dw_max, dw_max))
            u_ref = min(u_ref, theta[3] * u_pred + theta[0] * a_max)
            last = (u_ref, w_ref)
            steady = u_ref / theta[3]
            u_pred = steady + (u_pred - steady) * decay
            log.write(obs.t, u_ref, w_ref, obs.encoders, obs.scan, tw.truth(), extra=facts)
            obs = tw.step(u_ref, w_ref)
            e = obs.encoders
            psi += e.w * CONTROL_PERIOD
            x += e.u * math.cos(psi) * CONTROL_PERIOD
            y += e.u * math.sin(psi) * CONTROL_PERIOD
            if progress is not None and k % 50 == 0:
                progress((k + 1) / len(cmds))
    if progress is not None:
        progress(1.0)
    return Path(out)
