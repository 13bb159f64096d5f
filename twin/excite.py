"""Identification runs: drive the chair with a rich excitation inside safe limits, log it.

The excitation is a seeded mix of random steps (held 0.5–3 s) and a few sines on u_ref
and ω_ref, rate-limited so that the drives stay below their current limit, so that the
log excites both time constants and the coupling terms (ω², uω) of the θ model. It
stays within |u_ref| ≤ 1.2 m/s (reverse ≥ −0.3 m/s), |ω_ref| ≤ 1 rad/s and keeps the
chair within ``leash`` metres of its start by steering back when the encoders'
dead-reckoning says it wandered off — as a lab would drive its real chair in a gym. Only
the chair's own sensors are used for that. The log records the encoders' averaging
window (CSV column / MCAP metadata ``encoder_window``), which ``identify`` then models.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
from wheelchair_twin.twin.logs import ENCODER_WINDOW_COLUMN, TRUTH_COLUMNS, LogWriter
from wheelchair_twin.twin.scenario import Scenario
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
    """Limit the change of each command per control period (keeps the drives linear)."""
    out = cmds.copy()
    for k in range(1, len(out)):
        out[k] = out[k - 1] + np.clip(out[k] - out[k - 1], -np.array(steps), steps)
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
    x = y = psi = 0.0  # dead reckoning from the encoders, start frame
    back = False
    last = (0.0, 0.0)
    window = CHUNK_STEPS * tw.model.opt.timestep
    with LogWriter(out, extra_columns=(*TRUTH_COLUMNS, ENCODER_WINDOW_COLUMN),
                   metadata={ENCODER_WINDOW_COLUMN: repr(window)}) as log:
        for k, (u_ref, w_ref) in enumerate(cmds):
            dist = math.hypot(x, y)
            back = dist > leash or (back and dist > leash - 1.5)
            if back:  # steer home, gently
                err = math.atan2(-y, -x) - psi
                err = math.atan2(math.sin(err), math.cos(err))
                w_ref = float(np.clip(1.2 * err, -W_LIMIT, W_LIMIT)) + 0.3 * w_ref
                u_ref = 0.5 * max(u_ref, 0.2) * max(0.0, math.cos(err))
            if k:  # the leash's commands obey the same rate limits
                u_ref = last[0] + float(np.clip(u_ref - last[0], -du_max, du_max))
                w_ref = last[1] + float(np.clip(w_ref - last[1], -dw_max, dw_max))
            last = (u_ref, w_ref)
            log.write(obs.t, u_ref, w_ref, obs.encoders, obs.scan, tw.truth(),
                      extra={ENCODER_WINDOW_COLUMN: window})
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
