"""``identify(paths) -> IdentificationResult``: logs in, θ1…θ6 with 95 % intervals out.

Steps: read the logs (:mod:`identification.logs`; one experiment per file, segments split
at gaps), hold out the last ``holdout`` fraction of each file's time span, estimate on the
rest — the least-squares baseline (:mod:`identification.least_squares`) always, then the
casadi output-error estimator (:mod:`identification.output_error`) started from it unless
``method="ls"`` — and score the estimate on the held-out data by simulating the model
from the commands (first held-out sample as initial state) and computing the percentage
fit 100·(1 − ‖y − ŷ‖/‖y − ȳ‖) of u and ω (1 − NRMSE). With ``holdout=0`` the fit is on
the estimation data and says so (``fit_on``).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from wheelchair_twin.identification import least_squares, output_error
from wheelchair_twin.identification.logs import Experiment, Segment, read_logs, split_holdout
from wheelchair_twin.identification.model import SUBSTEPS, percentage_fit, simulate
from wheelchair_twin.twin.errors import InputError

METHODS = ("casadi", "ls")
#: Fewest samples left for estimation after the hold-out split.
MIN_FIT_SAMPLES = 20
#: Longest sample interval inside a segment (s): the model is integrated over each one and
#: the dynamics (θ1/θ4 ≈ 0.4 s, θ2/θ6 ≈ 25 ms) are lost in longer ones.
MAX_INTERVAL = 0.5


@dataclass
class Simulated:
    """A segment with the model's simulated (predicted) measurements."""

    segment: Segment
    y_hat: np.ndarray  # (n, 2): u, ω
    held_out: bool

    @property
    def residual(self) -> np.ndarray:
        return np.column_stack((self.segment.u, self.segment.w)) - self.y_hat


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
        solver: solver status and iterations (casadi only).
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
    simulated: list[Simulated] = field(default_factory=list)

    def to_json(self) -> dict:
        """JSON-ready dict (keys ``theta``, ``ci95``, ``method``, ``fit_percent``, …)."""
        return {
            "theta": [float(v) for v in self.theta],
            "ci95": [[float(a), float(b)] for a, b in self.ci95],
            "method": self.method,
            "fit_percent": {k: float(v) for k, v in self.fit_percent.items()},
            "fit_on": self.fit_on,
            "n_samples": self.n_samples,
            "n_holdout": self.n_holdout,
            "sigma": {"u": float(self.sigma[0]), "w": float(self.sigma[1])},
            "ls_theta": [float(v) for v in self.ls_theta],
            "ls_ci95": [[float(a), float(b)] for a, b in self.ls_ci95],
            "solver": self.solver,
            "segments": self.segments,
        }


def _describe(seg: Segment, held_out: bool) -> dict:
    return {"source": seg.source, "index": seg.index, "t_start": float(seg.t[0]),
            "t_end": float(seg.t[-1]), "n": len(seg), "held_out": held_out}


def simulate_segments(theta: np.ndarray, segments: list[Segment], held_out: bool,
                      window: float = 0.0, substeps: int = SUBSTEPS) -> list[Simulated]:
    """Simulate θ over each segment from its first measured sample."""
    out = []
    for s in segments:
        _, y = simulate(theta, s.t, s.u_ref, s.w_ref, (s.u[0], s.w[0]), substeps=substeps,
                        window=window)
        out.append(Simulated(s, y, held_out))
    return out


def fit_percent(sims: list[Simulated]) -> dict[str, float]:
    """Percentage fit of u and ω over the concatenated segments."""
    y = np.vstack([np.column_stack((s.segment.u, s.segment.w)) for s in sims])
    y_hat = np.vstack([s.y_hat for s in sims])
    return {"u": percentage_fit(y[:, 0], y_hat[:, 0]),
            "w": percentage_fit(y[:, 1], y_hat[:, 1])}


def identify_segments(fit: list[Segment], held: list[Segment] | None = None, *,
                      method: str = "casadi", window: float = 0.0,
                      substeps: int = SUBSTEPS, source: str = "<segments>"
                      ) -> IdentificationResult:
    """Identify θ from segments already read (``held`` scores the fit, if given)."""
    if method not in METHODS:
        raise InputError("<argument>", "method", f"{method!r}; expected one of {METHODS}")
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
    ls = least_squares.estimate(fit)
    solver: dict = {}
    if method == "ls":
        theta, ci = ls.theta, ls.ci95
        sims = simulate_segments(theta, fit, False, window, substeps)
        r = np.vstack([s.residual for s in sims])
        sigma = np.sqrt(np.mean(r**2, axis=0))
    else:
        oe = output_error.estimate(fit, ls.theta, substeps=substeps, window=window)
        theta, ci, sigma = oe.theta, oe.ci95, oe.sigma
        solver = {"status": oe.solver_status, "iterations": oe.iterations,
                  "substeps": oe.substeps, "dof": oe.dof}
        sims = simulate_segments(theta, fit, False, window, oe.substeps)
    if held:
        sims_held = simulate_segments(theta, held, True, window, solver.get("substeps",
                                                                             substeps))
        fp, fit_on = fit_percent(sims_held), "held-out"
    else:
        sims_held = []
        fp, fit_on = fit_percent(sims), "estimation"
    return IdentificationResult(
        theta=np.asarray(theta, float), ci95=np.asarray(ci, float), method=method,
        fit_percent=fp, fit_on=fit_on, n_samples=n_fit,
        n_holdout=sum(len(s) for s in held),
        segments=[_describe(s, False) for s in fit] + [_describe(s, True) for s in held],
        sigma=np.asarray(sigma, float), ls_theta=ls.theta, ls_ci95=ls.ci95, solver=solver,
        simulated=sims + sims_held)


def identify(paths: Sequence[str | os.PathLike[str]], method: str = "casadi", *,
             holdout: float = 0.2, cmd_topic: str = "/cmd_vel", odom_topic: str = "/odom",
             gap_factor: float = 3.0, window: float | None = None,
             substeps: int = SUBSTEPS) -> IdentificationResult:
    """Identify θ1…θ6 from log files (CSV or MCAP; several files = several experiments).

    Args:
        paths: log files.
        method: ``"casadi"`` (output error, default) or ``"ls"`` (least squares).
        holdout: fraction of each file's time span, at its end, kept for scoring.
        cmd_topic, odom_topic: MCAP topics of the commands and the odometry.
        gap_factor: a time step above this × the median step splits a segment.
        window: encoder averaging window (s) of the measurement model; 0 = instantaneous;
            ``None``: what the logs record (the twin's do), else 0.
        substeps: RK4 substeps per sample (raised automatically if θ2/θ6 needs it).
    """
    if not paths:
        raise InputError("<argument>", "LOG", "no log files given")
    if method not in METHODS:
        raise InputError("<argument>", "method", f"{method!r}; expected one of {METHODS}")
    if not gap_factor > 1.0:
        raise InputError("<argument>", "gap_factor", f"{gap_factor}; expected > 1")
    experiments: list[Experiment] = read_logs(paths, cmd_topic=cmd_topic,
                                              odom_topic=odom_topic, gap_factor=gap_factor)
    fit, held = split_holdout(experiments, holdout)
    source = str(paths[0]) if len(paths) == 1 else ", ".join(map(str, paths))
    if window is None:
        from wheelchair_twin.identification.logs import recorded_encoder_window

        found = {recorded_encoder_window(p) for p in paths} - {None}
        window = found.pop() if len(found) == 1 else 0.0
    return identify_segments(fit, held, method=method, window=window, substeps=substeps,
                             source=source)
