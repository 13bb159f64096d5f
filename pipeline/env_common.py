"""What the two reinforcement-learning environments of the twin share: the gymnasium one
(:mod:`wheelchair_twin.pipeline.gym_env`) and the dm_control one
(:mod:`wheelchair_twin.pipeline.dm_control_env`).

:class:`Rollout` steps a :class:`pipeline.evaluation.run.Episode` (the loop of
``run_scenario``) one control period at a time and says, from the metrics
(:mod:`pipeline.evaluation.metrics`, the truth), what the period earned and whether the
episode is over: crossed (footprint past the doorway, stopped, no contact) or a contact
end it, the scenario's time limit cuts it. :func:`observation_arrays` turns the twin's
:class:`twin.observation.Observation` into the arrays both environments hand out; the
bounds here are both environments' action and observation bounds.

Neither gymnasium nor dm_control is imported here: each environment wraps this in its own
library's interface.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from wheelchair_twin.pipeline.evaluation.metrics import Sample, compute
from wheelchair_twin.pipeline.evaluation.run import Episode

#: largest |u_ref| (m/s) and |ω_ref| (rad/s) of the action
U_MAX, W_MAX = 2.0, 3.0
#: bounds of the measured (u, ω) (m/s, rad/s: far beyond a wheelchair) and of the time (s)
V_OBS, W_OBS, T_OBS = 10.0, 20.0, 3600.0
GOAL_BEYOND = 1.0  # m past the doorway's midpoint, along its normal
STEP_COST = 0.01
CROSSED_BONUS = 10.0
COLLISION_COST = 10.0
#: the observation's keys, in the order the dm_control environment's OrderedDict has them
OBSERVATION_KEYS = ("ranges", "returns", "velocity", "ticks", "time")

#: ``reward(before, after, scenario) -> float``: the shaping term of one period
RewardFn = Callable[[Sample, Sample, object], float]


def progress_reward(before: Sample, after: Sample, scenario) -> float:
    """The default reward's shaping term: metres that h came nearer the goal."""
    door = scenario.door
    if door is None:
        return 0.0
    goal = np.asarray(door.midpoint, float) + GOAL_BEYOND * np.asarray(door.normal, float)
    return float(np.hypot(*(before.h - goal)) - np.hypot(*(after.h - goal)))


def scenario_maker(scenario) -> Callable[[int], object]:
    """``seed -> Scenario`` from a :class:`twin.scenario.Scenario` (always that one), a
    preset name or scenario file (loaded once), or a function of a seed (called as is)."""
    from wheelchair_twin.twin.scenario import Scenario, load

    if isinstance(scenario, Scenario):
        return lambda seed: scenario
    if callable(scenario):
        return scenario
    fixed = load(str(scenario))
    return lambda seed: fixed


def clip_action(action) -> tuple[float, float]:
    """``(u_ref, ω_ref)`` as floats, clipped to ±(U_MAX, W_MAX); ``ValueError`` unless the
    action has exactly two numbers. float64 all the way, so that a policy's own command
    reaches the twin unrounded."""
    a = np.asarray(action, float)
    if a.size != 2:
        raise ValueError(f"an action is (u_ref, w_ref), got shape {a.shape}")
    u, w = np.clip(a.reshape(2), (-U_MAX, -W_MAX), (U_MAX, W_MAX)).tolist()
    return u, w


def observation_arrays(obs, max_range: float) -> dict[str, np.ndarray]:
    """The environments' observation of a :class:`twin.observation.Observation` (no truth):
    ``ranges`` (beams,) float32 in [0, max_range], a beam without a return (inf) or a
    dropout (nan) reading ``max_range``; ``returns`` (beams,) int8, 1 where the beam has
    a return; ``velocity`` (u, ω) float32 from the encoders, clipped to ±(V_OBS, W_OBS);
    ``ticks`` the two wheels' int64 tick counts; ``time`` (1,) float32 s."""
    scan, enc = obs.scan, obs.encoders
    fast = np.array([V_OBS, W_OBS], np.float32)
    r = np.asarray(scan.ranges, float)
    hit = np.isfinite(r)
    ranges = np.where(hit, np.clip(r, 0.0, max_range), max_range)
    return {"ranges": ranges.astype(np.float32), "returns": hit.astype(np.int8),
            "velocity": np.clip(np.array([enc.u, enc.w], np.float32), -fast, fast),
            "ticks": np.asarray(enc.ticks, np.int64).copy(),
            "time": np.array([obs.t], np.float32)}


@dataclass(frozen=True)
class Period:
    """What one control period of a :class:`Rollout` gave."""

    observation: object  # the twin's Observation at the end of the period
    reward: float
    crossed: bool  # the metrics say crossed, and nothing was ever touched
    collided: bool  # a contact in this or an earlier period
    truncated: bool  # the time limit passed, neither of the above
    metrics: dict | None  # the run's Metrics.to_dict() once the episode is over

    @property
    def terminated(self) -> bool:
        """The episode ended on its own (crossed or collided), not by the time limit."""
        return self.crossed or self.collided

    @property
    def over(self) -> bool:
        return self.terminated or self.truncated


class Rollout:
    """A scenario's :class:`Episode` stepped as an environment (module doc).

    Args:
        scenario: a :class:`twin.scenario.Scenario`, a preset name or a scenario file, or
            a function of a seed that returns a Scenario (a new room each episode).
        reward: ``reward(before, after, scenario)`` replacing :func:`progress_reward`.

    The scenario of seed 0 fixes the laser's beams and range (:attr:`beams`,
    :attr:`max_range`), and so the observation's shape.
    """

    def __init__(self, scenario="door-middle", *, reward: RewardFn | None = None) -> None:
        self._make = scenario_maker(scenario)
        self._reward = reward or progress_reward
        self.episode: Episode | None = None
        self.scenario = self._make(0)
        noise = self.scenario.noise
        self.max_range = float(noise.max_range)
        self.beams = int(noise.beams)
        self.observation = None  # the twin's Observation of the last reset or step
        self.last: Period | None = None  # the last step's Period (None after a reset)

    def reset(self, twin_seed: int):
        """Start an episode of the scenario of ``twin_seed`` with that noise seed; the
        first Observation. The twin is built again only when the scenario changed."""
        scenario = self._make(twin_seed)
        if (self.episode is None or scenario is not self.episode.scenario
                or scenario.noise != self.scenario.noise):
            self.episode = Episode(scenario, seed=twin_seed)
        self.scenario = scenario
        self.observation = self.episode.reset(None, seed=twin_seed)
        self._before = self.episode.probe()
        self.last = None
        return self.observation

    def step(self, u_ref: float, w_ref: float) -> Period:
        """Hold the command (already within bounds) for one period and judge it."""
        ep = self.episode
        if ep is None or self.observation is None:
            raise RuntimeError("call reset() before step()")
        ep.record(self.observation, u_ref, w_ref)
        self.observation = ep.step(u_ref, w_ref)
        after = ep.probe()
        m = compute([after], self.scenario.door, ep.twin.chair, result="running",
                    theta_hat=np.zeros(0), frame=None)
        collided = bool(after.contacts) or any(s.contacts for s in ep.samples)
        crossed = m.crossed and not collided
        truncated = not (crossed or collided) and \
            ep.twin.time >= self.scenario.time_limit - 1e-9
        reward = self._reward(self._before, after, self.scenario) - STEP_COST
        reward += CROSSED_BONUS if crossed else 0.0
        reward -= COLLISION_COST if collided else 0.0
        self._before = after
        metrics = None
        if crossed or collided or truncated:
            ep.samples.append(after)  # the final state, judged like run_scenario's last
            result = "crossed" if crossed else "collision" if collided else "timeout"
            metrics = ep.judge(result).to_dict()
        self.last = Period(self.observation, float(reward), crossed, collided, truncated,
                           metrics)
        return self.last

    @property
    def scenario_info(self):
        """What a :class:`pipeline.policy.Policy` is told at its ``reset``."""
        return self.episode.info
