"""``identify(paths) -> IdentificationResult``: logs in, θ1…θ6 with 95 % intervals out.

Steps: read the logs (:mod:`identification.logs`; one experiment per file, segments split
at gaps, commands in continuous time), refuse what cannot identify θ (below), hold out the
last ``holdout`` fraction of each file's time span, estimate on the rest — the
least-squares baseline (:mod:`identification.least_squares`) always, then the
output-error estimator (:mod:`identification.output_error`) started from it unless
``method="ls"`` — and score the estimate on the held-out data by simulating the model
from the commands (the first held-out sample as initial state): the percentage fit
100·(1 − ‖y − ŷ‖/‖y − ȳ‖) of u and ω (1 − NRMSE). With ``holdout=0`` the fit is on the
estimation data and says so (``fit_on``).

The encoder window W and the input delay d: what the caller gives, else what the logs
record (the twin's logs record both, and the physics step of their encoders,
:func:`identification.model.predict`), else W = 0 and d estimated (within
:data:`identification.output_error.DELAY_BOUNDS`). Both are reported with where they
came from.

Refused before any fit (:class:`IdentificationRefused`, issue 16 item 4): the same
experiment twice (identical measurements, whatever the file names), a command that never
changes on a channel, a chair that never moves, and a regressor (the linear form
u_ref = θ1 u̇ − θ3 ω² + θ4 u, ω_ref = θ2 ω̇ + θ5 uω + θ6 ω on the filtered data) whose
unit-scaled columns are linearly dependent (σ_min/σ_max < ``REGRESSOR_RANK_TOL``).
After the fit, ``ok`` is false with ``problems`` and ``hints`` when the solver did not
converge (or ran out of time), when the normal matrix is rank deficient, when an interval
is degenerate (zero width, not finite) or wider than ``MAX_CI_HALF`` of its θ (θ1, θ2,
θ4, θ6), when an estimated delay sits at the end of its range, or when the fit of u or ω
is below ``MIN_FIT`` percent.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from wheelchair_twin.identification import MAX_SECONDS, least_squares, output_error
from wheelchair_twin.identification.logs import Experiment, Segment, read_logs, split_holdout
from wheelchair_twin.identification.model import percentage_fit, predict, shoot, step_length
from wheelchair_twin.twin.errors import InputError

METHODS = ("casadi", "ls")
#: Accepted for ``method``: another name of the output-error estimator.
ALIASES = {"oe": "casadi"}
#: Fewest samples left for estimation after the hold-out split.
MIN_FIT_SAMPLES = 20
#: Longest sample interval inside a segment (s): the model is integrated over each one and
#: the dynamics (θ1/θ4 ≈ 0.4 s, θ2/θ6 ≈ 25 ms) are lost in longer ones.
MAX_INTERVAL = 0.5
#: A fit below this (percent) on either channel fails the identification (issue 12).
MIN_FIT = 90.0
#: Largest 95 % half-width of θ1, θ2, θ4, θ6 relative to the value.
MAX_CI_HALF = 0.25
#: Unit-scaled regressor columns with σ_min/σ_max below this are linearly dependent.
REGRESSOR_RANK_TOL = 1e-6
#: Commands that vary by less than this (m/s, rad/s, standard deviation) are constant;
#: measurements that never exceed it, a parked chair.
STILL = 1e-3

Progress = Callable[[str, dict], None]


class IdentificationRefused(Exception):
    """The logs cannot identify θ (exit code 1): what is wrong and what to log instead."""

    def __init__(self, source: str, reason: str, hint: str) -> None:
        self.source = source
        self.reason = reason
        self.hint = hint
        super().__init__(str(self))

    def __str__(self) -> str:
        return f"{self.source}: {self.reason}; {self.hint}"


@dataclass
class Simulated:
    """A segment with the model's simulated (predicted) measurements."""

    segment: Segment
    t: np.ndarray  # (n,) times of the kept measurements
    y: np.ndarray  # (n, 2) measured u, ω
    y_hat: np.ndarray  # (n, 2) simulated
    held_out: bool

    @property
    def residual(self) -> np.ndarray:
        return self.y - self.y_hat


@dataclass
class IdentificationResult:
    """What :func:`identify` found.

    Attributes:
        theta: (6,) θ1…θ6.
        ci95: (6, 2) 95 % confidence intervals (lower, upper).
        method: ``"casadi"`` (output error) or ``"ls"`` (least squares).
        fit_percent: ``{"u": …, "w": …}`` percentage fit on ``fit_on`` data.
        fit_on: ``"held-out"`` or ``"estimation"`` (when nothing was held out).
        n_samples: samples used for estimation.
        n_holdout: samples held out.
        segments: one dict per segment (source, index, t_start, t_end, n, held_out).
        sigma: (2,) residual standard deviation of u and ω on the estimation data.
        ls_theta, ls_ci95: the least-squares baseline, side by side.
        solver: solver status, iterations, RK4 step, degrees of freedom.
        window, window_source: the encoder window used (s) and where it came from.
        encoder_step: the physics step of a simulated chair's encoders (s; 0: real).
        delay, delay_source, delay_ci95: the input delay used (s), its origin and, when
            estimated, its 95 % interval.
        time_source: per log, the time stamps used for each topic (bags).
        ok: false when a check failed; ``problems`` says which, ``hints`` what to try.
        elapsed: seconds the identification took; ``max_seconds`` its limit.
        simulated: per segment, measured vs simulated, for plots and residuals.
    """

    theta: np.ndarray
    ci95: np.ndarray
    method: str
    fit_percent: dict[str, float]
    fit_on: str
    n_samples: int
    n_holdout: int
    segments: list[dict]
    sigma: np.ndarray
    ls_theta: np.ndarray
    ls_ci95: np.ndarray
    solver: dict = field(default_factory=dict)
    window: float = 0.0
    window_source: str = "argument"
    encoder_step: float = 0.0
    delay: float = 0.0
    delay_source: str = "argument"
    delay_ci95: tuple[float, float] | None = None
    time_source: dict = field(default_factory=dict)
    ok: bool = True
    problems: list[str] = field(default_factory=list)
    hints: list[str] = field(default_factory=list)
    elapsed: float = 0.0
    max_seconds: float = MAX_SECONDS
    simulated: list[Simulated] = field(default_factory=list)

    def to_json(self) -> dict:
        """JSON-ready dict (keys ``theta``, ``ci95``, ``method``, ``fit_percent``, …)."""
        return {
            "ok": self.ok,
            "theta": [float(v) for v in self.theta],
            "ci95": [[float(a), float(b)] for a, b in self.ci95],
            "method": self.method,
            "fit_percent": {k: float(v) for k, v in self.fit_percent.items()},
            "fit_on": self.fit_on,
            "n_samples": self.n_samples,
            "n_holdout": self.n_holdout,
            "sigma": {"u": float(self.sigma[0]), "w": float(self.sigma[1])},
            "encoder_window": {"seconds": float(self.window), "source": self.window_source,
                               "step": float(self.encoder_step)},
            "delay": {"seconds": float(self.delay), "source": self.delay_source,
                      "ci95": None if self.delay_ci95 is None
                      else [float(v) for v in self.delay_ci95]},
            "time_source": self.time_source,
            "ls_theta": [float(v) for v in self.ls_theta],
            "ls_ci95": [[float(a), float(b)] for a, b in self.ls_ci95],
            "solver": self.solver,
            "problems": self.problems,
            "hints": self.hints,
            "elapsed_s": float(self.elapsed),
            "max_seconds": float(self.max_seconds),
            "segments": self.segments,
        }


def simulate_segments(theta: np.ndarray, segments: list[Segment], held_out: bool,
                      window: float = 0.0, delay: float = 0.0,
                      h: float | None = None, encoder_step: float = 0.0) -> list[Simulated]:
    """Simulate θ over each segment from its first kept measurement (as the state at the
    segment's first node)."""
    from wheelchair_twin.identification.grid import build_grid

    out = []
    for s in segments:
        grid = build_grid([s], window, delay, encoder_step=encoder_step)
        if grid.n_meas == 0:
            continue
        shot = shoot(theta, grid, grid.Y[0], h=h if h is not None else step_length(theta))
        y_hat = predict(grid, shot)
        k0 = grid.kept[0]
        out.append(Simulated(s, np.asarray(s.t[k0:], float), grid.Y.copy(), y_hat, held_out))
    return out


def fit_percent(sims: list[Simulated]) -> dict[str, float]:
    """Percentage fit of u and ω over the concatenated segments."""
    y = np.vstack([s.y for s in sims])
    y_hat = np.vstack([s.y_hat for s in sims])
    return {"u": percentage_fit(y[:, 0], y_hat[:, 0]),
            "w": percentage_fit(y[:, 1], y_hat[:, 1])}


def _describe(seg: Segment, held_out: bool) -> dict:
    return {"source": seg.source, "index": seg.index, "t_start": float(seg.t[0]),
            "t_end": float(seg.t[-1]), "n": len(seg), "held_out": held_out}


def check_excitation(segments: list[Segment], delay: float, source: str) -> None:
    """Refuse logs that cannot identify θ, before any fit (issue 16 item 4)."""
    from wheelchair_twin.identification.grid import command_at

    u = np.concatenate([s.u for s in segments])
    w = np.concatenate([s.w for s in segments])
    ur, wr = [], []
    for s in segments:
        a, b, c = s.commands()
        cu, cw, ok = command_at(a, b, c, np.asarray(s.t, float) - delay)
        ur.append(np.where(ok, cu, s.u_ref))
        wr.append(np.where(ok, cw, s.w_ref))
    ur = np.concatenate(ur)
    wr = np.concatenate(wr)
    if max(np.abs(u).max(), np.abs(w).max()) < STILL * 10:
        raise IdentificationRefused(
            source, f"the chair never moved (|u| ≤ {np.abs(u).max():.2g} m/s, |ω| ≤ "
            f"{np.abs(w).max():.2g} rad/s)",
            "log a drive in which the chair accelerates, brakes and turns (e.g. "
            "`wheelchair-twin excite` on the twin; on a real chair the same excitation "
            "by hand or from a script)")
    for name, c, what in (("u_ref", ur, "forward"), ("w_ref", wr, "turning")):
        if float(np.std(c)) < STILL:
            raise IdentificationRefused(
                source, f"the command {name} never changes (it stays at {float(c.mean()):.3g})",
                f"log commands that step and vary in {what} speed (steps held 0.3–3 s, "
                "both directions, both channels at once)")
    phis = []
    for s in segments:
        if len(s) < least_squares.SG_ORDER + 2:
            continue
        f = least_squares.filtered(s, delay=delay)
        phis.append(np.column_stack((f["du"], -f["w"] ** 2, f["u"], f["dw"], f["u"] * f["w"],
                                     f["w"])))
    if not phis:
        return
    phi = np.vstack(phis)
    labels = (("θ1 (u̇)", "θ3 (ω²)", "θ4 (u)"), ("θ2 (ω̇)", "θ5 (uω)", "θ6 (ω)"))
    order = (0, 3, 1, 4, 2, 5)  # θ1…θ6
    norms = np.linalg.norm(phi, axis=0)
    names = labels[0] + labels[1]
    bad = [names[i] for i in sorted(range(6), key=order.index) if not norms[i] > 0]
    if bad or not np.all(np.isfinite(phi)):
        raise IdentificationRefused(
            source, f"the regressor has no signal for {', '.join(bad) or 'θ'}",
            "log a drive that excites every term: accelerating, turning, and turning "
            "while driving")
    for cols, names in ((slice(0, 3), labels[0]), (slice(3, 6), labels[1])):
        A = phi[:, cols]
        norms = np.linalg.norm(A, axis=0)
        sv = np.linalg.svd(A / norms, compute_uv=False)
        if sv[-1] < REGRESSOR_RANK_TOL * sv[0]:
            _, _, vt = np.linalg.svd(A / norms)
            weak = [names[i] for i in np.flatnonzero(np.abs(vt[-1]) > 0.3)]
            raise IdentificationRefused(
                source, f"too little excitation: {', '.join(weak)} cannot be told apart "
                f"(regressor condition {sv[0] / max(sv[-1], 1e-300):.2g})",
                "log commands that vary independently in both channels, with turns at "
                "several forward speeds")


def check_duplicates(experiments: list[Experiment]) -> None:
    """Refuse the same experiment given twice (the intervals would narrow by √2)."""
    seen: dict[tuple, str] = {}
    for exp in experiments:
        if not exp.segments:
            continue
        y = np.concatenate([np.column_stack((s.u, s.w)) for s in exp.segments])
        key = (y.shape, y[: min(50, len(y))].tobytes(), float(np.sum(y * y)))
        if key in seen:
            other = seen[key]
            same = "is given twice" if other == exp.source else f"holds the same data as {other}"
            raise IdentificationRefused(
                exp.source, f"{same}: a duplicated experiment would narrow the intervals "
                "as if it were new evidence",
                "give each recording once; record another run for more data")
        seen[key] = exp.source


def _check_result(res: IdentificationResult, est: output_error.OutputErrorResult | None,
                  source: str) -> None:
    """Fill ``ok``, ``problems``, ``hints`` from the fit (issue 12 item 3, 16 item 4)."""
    p, h = res.problems, res.hints
    if est is not None and not est.converged:
        p.append(f"the estimator did not converge ({est.status} after {est.iterations} "
                 "iterations)")
        h.append("a longer or richer excitation; --max-seconds for more time")
    if est is not None and est.degenerate:
        p.append("the data cannot determine " + ", ".join(est.degenerate)
                 + " (the normal matrix is singular)")
        h.append("log a drive that excites every term (accelerate, brake, turn at several "
                 "speeds); give --delay if it is known")
    if est is not None and est.delay_ci95 is not None:
        lo, hi = output_error.DELAY_BOUNDS
        if min(est.delay - lo, hi - est.delay) < 0.02 * (hi - lo):
            p.append(f"the estimated delay ({est.delay * 1000:.0f} ms) sits at the end of "
                     f"its range ({lo * 1000:.0f}…{hi * 1000:.0f} ms)")
            h.append("give the delay with --delay if it is known; check the clocks of the "
                     "topics (--time-source)")
    half = (res.ci95[:, 1] - res.ci95[:, 0]) / 2
    for i in range(6):
        if not np.isfinite(half[i]) or half[i] <= 0:
            p.append(f"θ{i + 1}: the 95 % interval is degenerate ({res.ci95[i, 0]:.4g} … "
                     f"{res.ci95[i, 1]:.4g})")
            h.append("noise-free or constant data carry no uncertainty estimate: log a real "
                     "drive with its sensor noise")
            break
    for i in (0, 1, 3, 5):
        if np.isfinite(half[i]) and half[i] > MAX_CI_HALF * abs(res.theta[i]):
            p.append(f"θ{i + 1} is poorly determined (±{100 * half[i] / abs(res.theta[i]):.0f} "
                     "% at 95 %)")
            h.append("a longer or richer excitation")
    for ch, name in (("u", "u"), ("w", "ω")):
        v = res.fit_percent.get(ch, float("nan"))
        if not v >= MIN_FIT:
            p.append(f"the {res.fit_on} fit of {name} is {v:.1f} % (below {MIN_FIT:g} %)")
            h.append("check the encoder window (--window), the input delay (--delay) and "
                     "the topics; a longer or richer excitation")
    res.hints = list(dict.fromkeys(h))
    res.ok = not p


def identify_segments(fit: list[Segment], held: list[Segment] | None = None, *,
                      method: str = "casadi", window: float = 0.0,
                      delay: float | None = 0.0, source: str = "<segments>",
                      max_seconds: float = MAX_SECONDS, progress: Progress | None = None,
                      checks: bool = True, substeps: int | None = None,
                      encoder_step: float = 0.0) -> IdentificationResult:
    """Identify θ from segments already read (``held`` scores the fit, if given).

    ``delay``: seconds, or ``None`` to estimate it. ``substeps``: RK4 steps per 0.1 s
    (default: a step of ``identification.model.H_MAX``). ``encoder_step``: see
    :func:`identification.model.predict`.
    """
    t_start = time.monotonic()
    method = ALIASES.get(method, method)
    if method not in METHODS:
        raise InputError("<argument>", "method", f"{method!r}; expected one of {METHODS}")
    if not max_seconds > 0:
        raise InputError("<argument>", "--max-seconds", f"{max_seconds}; expected > 0")
    held = held or []
    n_fit = sum(len(s) for s in fit)
    if n_fit < MIN_FIT_SAMPLES:
        raise InputError(source, "", f"only {n_fit} samples left for estimation after the "
                         f"hold-out; at least {MIN_FIT_SAMPLES} are needed")
    for seg in fit:
        dt = float(np.max(np.diff(seg.t)))
        if dt > MAX_INTERVAL:
            raise InputError(seg.source, "t", f"sample interval of {dt:.3g} s in segment "
                             f"{seg.index}; at most {MAX_INTERVAL} s can identify the model")
    d0 = 0.0 if delay is None else float(delay)
    if checks:
        check_excitation(fit, d0, source)
    if progress:
        progress("least squares", {})
    ls = least_squares.estimate(fit, delay=d0)
    if not (np.all(np.isfinite(ls.theta))):
        raise IdentificationRefused(source, "the least-squares start is not finite",
                                    "check the log's values and units")
    h_max = None if substeps is None else 0.1 / substeps
    solver: dict = {}
    est = None
    d_used = d0
    d_ci = None
    if method == "ls":
        theta, ci = ls.theta, ls.ci95
        sims = simulate_segments(theta, fit, False, window, d0, encoder_step=encoder_step)
        r = np.vstack([s.residual for s in sims])
        sigma = np.sqrt(np.mean(r**2, axis=0))
    else:
        deadline = t_start + max_seconds

        def on_iter(i: int, cost: float) -> None:
            if progress:
                progress("output error", {"iteration": i, "cost": cost})

        est = output_error.estimate(fit, ls.theta, window=window, delay=d0,
                                    estimate_delay=delay is None, h_max=h_max,
                                    deadline=deadline, progress=on_iter,
                                    encoder_step=encoder_step)
        theta, ci, sigma = est.theta, est.ci95, est.sigma
        d_used, d_ci = est.delay, est.delay_ci95
        solver = {"status": est.status, "iterations": est.iterations,
                  "rk4_step_s": est.step, "dof": est.dof, "simulations": est.simulations}
        sims = simulate_segments(theta, fit, False, window, d_used, est.step, encoder_step)
    if progress:
        progress("scoring", {})
    if held:
        sims_held = simulate_segments(theta, held, True, window, d_used,
                                      solver.get("rk4_step_s"), encoder_step)
        fp, fit_on = fit_percent(sims_held), "held-out"
    else:
        sims_held = []
        fp, fit_on = fit_percent(sims), "estimation"
    res = IdentificationResult(
        theta=np.asarray(theta, float), ci95=np.asarray(ci, float), method=method,
        fit_percent=fp, fit_on=fit_on, n_samples=n_fit,
        n_holdout=sum(len(s) for s in held),
        segments=[_describe(s, False) for s in fit] + [_describe(s, True) for s in held],
        sigma=np.asarray(sigma, float), ls_theta=ls.theta, ls_ci95=ls.ci95, solver=solver,
        window=float(window), encoder_step=float(encoder_step), delay=float(d_used),
        delay_source=("argument" if delay is not None else "estimated" if method == "casadi"
                      else "0: least squares does not estimate it"), delay_ci95=d_ci,
        max_seconds=float(max_seconds), simulated=sims + sims_held)
    if checks:
        _check_result(res, est, source)
    res.elapsed = time.monotonic() - t_start
    return res


def identify(paths: Sequence[str | os.PathLike[str]], method: str = "casadi", *,
             holdout: float = 0.2, cmd_topic: str = "/cmd_vel", odom_topic: str = "/odom",
             gap_factor: float = 3.0, window: float | None = None,
             delay: float | str | None = "auto", time_source: str = "auto",
             max_seconds: float = MAX_SECONDS, progress: Progress | None = None,
             substeps: int | None = None) -> IdentificationResult:
    """Identify θ1…θ6 from log files (CSV or ROS bags; several files = several experiments).

    Args:
        paths: log files or rosbag2 folders.
        method: ``"casadi"`` (the output-error estimator, default; ``"oe"`` is another
            name of it) or ``"ls"`` (least squares).
        holdout: fraction of each file's time span, at its end, kept for scoring.
        cmd_topic, odom_topic: bag topics of the commands and the odometry.
        gap_factor: a time step above this × the median step splits a segment.
        window: encoder averaging window (s) of the measurement model; ``None``: what the
            logs record (the twin's do), else 0 (instantaneous).
        delay: input delay (s); ``"auto"``: what the logs record, else estimated;
            ``None``: estimated.
        time_source: ``"auto"``, ``"header"`` or ``"log"`` (:mod:`identification.logs`).
        max_seconds: time limit of the estimation (s).
        progress: called with (stage, details) while it runs.
        substeps: RK4 steps per 0.1 s (default: steps of at most 10 ms).
    """
    t_start = time.monotonic()
    if not paths:
        raise InputError("<argument>", "LOG", "no log files given")
    method = ALIASES.get(method, method)
    if method not in METHODS:
        raise InputError("<argument>", "method", f"{method!r}; expected one of {METHODS}")
    if not gap_factor > 1.0:
        raise InputError("<argument>", "gap_factor", f"{gap_factor}; expected > 1")
    experiments: list[Experiment] = []
    for p in paths:
        if progress:
            progress("reading", {"file": str(p)})
        experiments += read_logs([p], cmd_topic=cmd_topic, odom_topic=odom_topic,
                                 gap_factor=gap_factor, time_source=time_source)
    source = str(paths[0]) if len(paths) == 1 else ", ".join(map(str, paths))
    check_duplicates(experiments)
    fit, held = split_holdout(experiments, holdout)
    window_source = "argument"
    encoder_step = 0.0
    if window is None:
        found = {e.window for e in experiments}
        if len(found) == 1 and None not in found:
            window, window_source = float(found.pop()), "log"
            steps = {e.encoder_step for e in experiments}
            if len(steps) == 1 and None not in steps:
                encoder_step = float(steps.pop())
        else:
            window, window_source = 0.0, "assumed (the logs record none)"
    delay_source = None
    if delay == "auto":
        found = {e.delay for e in experiments}
        if len(found) == 1 and None not in found:
            delay, delay_source = float(found.pop()), "log"
        else:
            delay = None
    remaining = max_seconds - (time.monotonic() - t_start)
    res = identify_segments(fit, held, method=method, window=window, delay=delay,
                            source=source, max_seconds=max(remaining, 1e-3),
                            progress=progress, substeps=substeps, encoder_step=encoder_step)
    res.window_source = window_source
    if delay_source is not None:
        res.delay_source = delay_source
    res.time_source = {e.source: e.time_source for e in experiments if e.time_source}
    res.max_seconds = float(max_seconds)
    res.elapsed = time.monotonic() - t_start
    return res
