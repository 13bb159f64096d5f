"""Run a policy against the twin and judge the run.

:func:`run_scenario` steps a :class:`wheelchair_twin.twin.sim.Twin` and a policy — by
default the paper's pipeline (:class:`wheelchair_twin.pipeline.policy.DoorCrossingPolicy`
around :class:`wheelchair_twin.pipeline.loop.DoorCrossing`), or any object that follows
:class:`wheelchair_twin.pipeline.policy.Policy` — in turn every control period, records
what both sides did (:class:`Episode`), and judges the run with
:mod:`wheelchair_twin.pipeline.evaluation.metrics` — the one place that reads the twin's
ground truth. The policy itself only ever sees the observation.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from wheelchair_twin.pipeline.evaluation.consistency import SlamFrame
from wheelchair_twin.pipeline.evaluation.metrics import Metrics, Sample, compute, judged_door
from wheelchair_twin.pipeline.loop import DT, DoorCrossing, LoopConfig, Snapshot
from wheelchair_twin.pipeline.policy import DoorCrossingPolicy, Policy, ScenarioInfo
from wheelchair_twin.twin.observation import Observation


@dataclass
class RunResult:
    """A judged run: metrics, the recorded samples and what the pipeline believed."""

    metrics: Metrics
    samples: list[Sample]
    snapshots: list[Snapshot | None]  # None for a policy without snapshot()
    pipeline: DoorCrossing | None  # the paper's pipeline (None for another policy)
    frame: np.ndarray | None  # true axle pose at the last SLAM start (its frame)
    scenario: object
    walls: list[np.ndarray]  # true obstacle outlines (world) at the laser's height
    policy: object = None  # the policy that drove
    door: object = None  # the true doorway the run was judged against (twin.scenario.Door)
    chair: object = None  # the twin's chair (twin.sim.ChairGeometry): the true footprint


class Episode:
    """One run of a scenario against the twin, period by period, for any policy: the
    loop of :func:`run_scenario` and of the gymnasium and dm_control environments
    (:mod:`wheelchair_twin.pipeline.gym_env`, :mod:`wheelchair_twin.pipeline.dm_control_env`,
    through :class:`wheelchair_twin.pipeline.env_common.Rollout`).

    :meth:`reset` starts it, :meth:`record` keeps what happened in a period (a metrics
    :class:`Sample` from the truth, the policy's snapshot, a log entry), :meth:`step`
    applies the command, :meth:`judge` gives the metrics of the periods recorded.
    """

    def __init__(self, scenario, *, seed: int | None = None, log=None) -> None:
        from wheelchair_twin.twin.sim import Twin

        self.scenario = scenario
        self.twin = Twin(scenario, seed=seed)
        self.log = log
        self.samples: list[Sample] = []
        self.snapshots: list[Snapshot | None] = []
        self._slam = SlamFrame()

    @property
    def frame(self) -> np.ndarray | None:
        """The running SLAM's frame in the world (the true axle pose at its start)."""
        return self._slam.frame

    @property
    def info(self) -> ScenarioInfo:
        """What the policy is told at the start (no truth)."""
        return ScenarioInfo.of(self.scenario, self.twin.chair)

    def reset(self, policy: Policy | None = None, seed: int | None = None) -> Observation:
        """The first observation; ``policy.reset(info)`` is called, the log started.
        ``seed``: new noise streams (default: the twin's seed again)."""
        tw = self.twin
        obs = tw.reset(seed)
        self.samples, self.snapshots, self._slam = [], [], SlamFrame()
        if policy is not None:
            policy.reset(self.info)
        if self.log is not None and hasattr(self.log, "start"):
            self._start_log()
        return obs

    def _start_log(self) -> None:
        from wheelchair_twin.twin.chair import theta_of_model
        from wheelchair_twin.twin.logs import Rig
        from wheelchair_twin.twin.scene import CHAIR_PREFIX

        tw, sc = self.twin, self.scenario
        facts = {"seed": tw.seed, "scenario_source": sc.source,
                 "chair_theta": " ".join(repr(float(v))
                                         for v in theta_of_model(tw.model, CHAIR_PREFIX))}
        src = Path(sc.source)
        if src.suffix == ".toml" and src.is_file():
            facts["scenario"] = src.read_text(encoding="utf-8")
        self.log.add_metadata(facts)
        self.log.start(Rig.of(tw), walls=tw.obstacle_outlines())

    def record(self, obs: Observation, u_ref: float, w_ref: float,
               policy: Policy | None = None) -> Sample:
        """Keep the period that starts at ``obs``: the truth now, the command chosen."""
        truth = self.twin.truth()
        started = bool(getattr(policy, "started", False))
        self._slam.update(started, truth.axle)
        snapshot = getattr(policy, "snapshot", None)
        snap = snapshot(obs.t) if snapshot is not None else None
        sample = self._sample(truth, u_ref, w_ref, getattr(policy, "phase", "run"), snap,
                              self.frame if started else None)
        self.samples.append(sample)
        self.snapshots.append(snap)
        if self.log is not None:
            beliefs = getattr(policy, "beliefs", None)
            mcap = getattr(self.log, "format", None) == "mcap"
            if mcap and beliefs is not None:  # the map only when the log draws it
                beliefs = beliefs(full=self.log.map_due(obs.t))
            else:
                beliefs = None
            self.log.write(obs.t, u_ref, w_ref, obs.encoders, obs.scan, truth,
                           beliefs=beliefs, map_in_world=self.frame)
        return sample

    @staticmethod
    def _sample(truth, u_ref: float, w_ref: float, phase: str, snap,
                frame: np.ndarray | None = None) -> Sample:
        pose, pose_cov, h_d, mode = (snap.pose, snap.pose_cov, snap.h_d, snap.mode) \
            if snap is not None else (None, None, None, 0)
        return Sample(truth.t, truth.axle, truth.h, truth.u, truth.w, truth.contacts,
                      truth.clearance, phase, u_ref, w_ref, pose, pose_cov, h_d, mode,
                      truth.person, None if pose is None else frame)

    def probe(self) -> Sample:
        """A sample of the truth now, not recorded (e.g. to end an episode on it)."""
        return self._sample(self.twin.truth(), 0.0, 0.0, "probe", None)

    def step(self, u_ref: float, w_ref: float) -> Observation:
        """Hold the command for one control period; the next observation."""
        return self.twin.step(u_ref, w_ref)

    def judged_door(self):
        """The true doorway the periods recorded are judged against: the scenario's, or in
        a room that declares none the one the path went through
        (:func:`~wheelchair_twin.pipeline.evaluation.metrics.judged_door`)."""
        return judged_door(self.samples, self.scenario.doorways(),
                           self.twin.obstacle_sections(), self.twin.chair)

    def judge(self, result: str, theta_hat=(), estimate=None, door=None) -> Metrics:
        """The metrics of the periods recorded so far (from the truth); ``estimate``: the
        policy's doorway (middle in the world, width), ``door``: the judged doorway
        (default :meth:`judged_door`)."""
        door = self.judged_door() if door is None else door
        return compute(self.samples, door, self.twin.chair, result=result,
                       theta_hat=np.asarray(theta_hat, float), frame=self.frame, dt=DT,
                       estimate=estimate,
                       person_radii=[p.radius for p in self.scenario.people])


def run_scenario(scenario, *, seed: int | None = None, config: LoopConfig | None = None,
                 policy: Policy | None = None, chair_override=None, log=None,
                 progress: Callable[[float], None] | None = None,
                 on_step: Callable | None = None, settle: float = 1.0) -> RunResult:
    """Run a policy against the twin until it is done or the time limit passes.

    Args:
        scenario: a :class:`twin.scenario.Scenario`.
        seed: the twin's noise seed (default: the scenario's).
        config: settings of the paper's pipeline (the default policy).
        policy: any :class:`pipeline.policy.Policy` instead of the paper's pipeline
            (then ``config`` must be None); it is ``reset`` here.
        log: a :class:`twin.logs.LogWriter` to log commands, encoders, scans, truth and
            what the policy believes (:meth:`DoorCrossingPolicy.beliefs`).
        progress: called with the fraction of the time limit done.
        on_step: called as ``on_step(twin, pipeline, sample)`` after every period
            (the meshcat view and the recorder hook in here; ``pipeline`` is the
            paper's :class:`DoorCrossing`, or the policy itself for another one).
        settle: seconds to keep simulating (commands 0) after the policy is done.
    """
    if policy is not None and config is not None:
        raise ValueError("config sets up the paper's pipeline; with a policy, pass None "
                         "(or DoorCrossingPolicy(config) as the policy)")
    pol = policy if policy is not None else DoorCrossingPolicy(config)
    ep = Episode(scenario, seed=seed, log=log)
    tw = ep.twin
    obs = ep.reset(pol)
    done_at = None
    limit = scenario.time_limit
    while tw.time < limit - 1e-9:
        u_ref, w_ref = pol.act(obs)
        u_ref, w_ref = float(u_ref), float(w_ref)
        sample = ep.record(obs, u_ref, w_ref, pol)
        if on_step is not None:
            on_step(tw, getattr(pol, "pipeline", pol), sample)
        if progress is not None and len(ep.samples) % 10 == 0:
            progress(tw.time / limit)
        if getattr(pol, "done", False):
            done_at = done_at if done_at is not None else tw.time
            if tw.time - done_at >= settle:
                break
        obs = ep.step(u_ref, w_ref)
    result = getattr(pol, "result", None) or ("done" if done_at is not None else "timeout")
    if result == "running":
        result = "timeout"
    pipe = getattr(pol, "pipeline", None)
    estimate = (np.asarray(pipe.localizer.door, float), pipe.door_width) \
        if pipe is not None and pipe.started and pipe.door_width is not None else None
    door = ep.judged_door()
    metrics = ep.judge(result, getattr(pol, "theta_hat", ()), estimate=estimate, door=door)
    if progress is not None:
        progress(1.0)
    return RunResult(metrics, ep.samples, ep.snapshots, pipe, ep.frame, scenario,
                     list(tw.obstacle_sections().values()), pol, door, tw.chair)
