"""Run the pipeline against the twin and judge the run.

:func:`run_scenario` steps a :class:`wheelchair_twin.twin.sim.Twin` and the pipeline
(:class:`wheelchair_twin.pipeline.loop.DoorCrossing`) in turn every control period,
records what both sides did, and judges the run with
:mod:`wheelchair_twin.pipeline.evaluation.metrics` — the one place that reads the twin's
ground truth. The pipeline itself only ever sees the observation.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from wheelchair_twin.pipeline.evaluation.metrics import Metrics, Sample, compute
from wheelchair_twin.pipeline.loop import DT, DoorCrossing, LoopConfig, Snapshot


@dataclass
class RunResult:
    """A judged run: metrics, the recorded samples and what the pipeline believed."""

    metrics: Metrics
    samples: list[Sample]
    snapshots: list[Snapshot]
    pipeline: DoorCrossing
    frame: np.ndarray | None  # true axle pose at door detection (the SLAM frame)
    scenario: object
    walls: list[np.ndarray]  # true obstacle outlines (world), for plots


def run_scenario(scenario, *, seed: int | None = None, config: LoopConfig | None = None,
                 chair_override=None, log=None, progress: Callable[[float], None] | None = None,
                 on_step: Callable | None = None, settle: float = 1.0) -> RunResult:
    """Run the pipeline against the twin until it is done or the time limit passes.

    Args:
        scenario: a :class:`twin.scenario.Scenario`.
        seed: the twin's noise seed (default: the scenario's).
        config: pipeline settings.
        log: a :class:`twin.logs.LogWriter` to log commands, encoders, scans, truth.
        progress: called with the fraction of the time limit done.
        on_step: called as ``on_step(twin, pipeline, sample)`` after every period
            (the meshcat view and the recorder hook in here).
        settle: seconds to keep simulating (commands 0) after the pipeline is done.
    """
    from wheelchair_twin.twin.sim import Twin

    tw = Twin(scenario, seed=seed)
    pipe = DoorCrossing(tw.chair, config)
    obs = tw.reset()
    samples: list[Sample] = []
    snaps: list[Snapshot] = []
    frame = None
    done_at = None
    limit = scenario.time_limit
    while tw.time < limit - 1e-9:
        u_ref, w_ref = pipe.step(obs)
        truth = tw.truth()
        if frame is None and pipe.detected_at is not None:
            frame = truth.axle.copy()
        snap = pipe.snapshot(obs.t)
        sample = Sample(truth.t, truth.axle, truth.h, truth.u, truth.w, truth.contacts,
                        truth.clearance, pipe.phase, u_ref, w_ref, snap.pose, snap.pose_cov,
                        snap.h_d, snap.mode, truth.person)
        samples.append(sample)
        snaps.append(snap)
        if log is not None:
            log.write(obs.t, u_ref, w_ref, obs.encoders, obs.scan, truth)
        if on_step is not None:
            on_step(tw, pipe, sample)
        if progress is not None and len(samples) % 10 == 0:
            progress(tw.time / limit)
        if pipe.phase == "done":
            done_at = done_at if done_at is not None else tw.time
            if tw.time - done_at >= settle:
                break
        obs = tw.step(u_ref, w_ref)
    result = pipe.result if pipe.result != "running" else "timeout"
    metrics = compute(samples, scenario.door, tw.chair, result=result,
                      theta_hat=pipe.controller.theta_hat, frame=frame, dt=DT,
                      person_radii=[p.radius for p in scenario.people])
    if progress is not None:
        progress(1.0)
    return RunResult(metrics, samples, snaps, pipe, frame, scenario, tw.obstacle_outlines())
