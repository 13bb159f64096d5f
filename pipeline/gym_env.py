"""A gymnasium environment of the door crossing (``pip install 'wheelchair-twin[gym]'``).

::

    from wheelchair_twin.pipeline.gym_env import DoorCrossingEnv

    env = DoorCrossingEnv("door-middle")
    obs, info = env.reset(seed=0)
    while True:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        if terminated or truncated:
            break
    print(info["metrics"]["crossed"])

One step is one control period (0.1 s) of the twin (:class:`pipeline.evaluation.run.
Episode`, the loop ``run_scenario`` uses). The action is ``(u_ref, ω_ref)`` (m/s, rad/s),
clipped to :attr:`action_space`. The observation is what the chair has — never the truth:

* ``ranges``: (beams,) float32 laser ranges in [0, max_range], a beam without a return (or
  a dropout) reads ``max_range``; ``returns``: (beams,) 1 where the beam has a return;
* ``velocity``: (u, ω) from the wheel encoders; ``ticks``: the two wheels' tick counts;
* ``time``: s since the start.

:attr:`DoorCrossingEnv.observation` is the twin's own :class:`twin.observation.Observation`
of the last step, so that a :class:`pipeline.policy.Policy` can drive the environment
(``policy.act(env.observation)``; :attr:`DoorCrossingEnv.scenario_info` is what its
``reset`` wants). The action space is in physical units; wrap the environment in
``gymnasium.wrappers.RescaleAction`` for [-1, 1].

Episodes end as the metrics (:mod:`pipeline.evaluation.metrics`, from the truth) say:
``terminated`` when the chair has crossed (footprint past the doorway, stopped, no
contact) or touched anything; ``truncated`` at the scenario's time limit. Then
``info["metrics"]`` is the run's :class:`Metrics` as a dict, as ``run --json`` writes it.
The reward (the judge's, from the truth) is the progress of the control point h towards
a goal ``GOAL_BEYOND`` m beyond the doorway's midpoint (m), ``−STEP_COST`` a step,
``+CROSSED_BONUS`` on crossing and ``−COLLISION_COST`` on a contact; pass ``reward=`` (a
function of the previous and the new :class:`Sample` and the scenario) for your own.

Without gymnasium the module imports, and :class:`DoorCrossingEnv` raises an
``ImportError`` that names the extra to install.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from wheelchair_twin.pipeline.evaluation.metrics import Sample, compute
from wheelchair_twin.pipeline.evaluation.run import Episode

try:
    import gymnasium as gym
    from gymnasium import spaces
except ImportError:  # the optional extra is not installed: degrade clearly
    gym = None
    spaces = None

#: largest |u_ref| (m/s) and |ω_ref| (rad/s) of the action space
U_MAX, W_MAX = 2.0, 3.0
#: bounds of the measured (u, ω) (m/s, rad/s: far beyond a wheelchair) and of the time (s)
V_OBS, W_OBS, T_OBS = 10.0, 20.0, 3600.0
GOAL_BEYOND = 1.0  # m past the doorway's midpoint, along its normal
STEP_COST = 0.01
CROSSED_BONUS = 10.0
COLLISION_COST = 10.0
INSTALL_HINT = "DoorCrossingEnv needs gymnasium: pip install 'wheelchair-twin[gym]'"

_Base = gym.Env if gym is not None else object


def progress_reward(before: Sample, after: Sample, scenario) -> float:
    """The default reward's shaping term: metres that h came nearer the goal."""
    door = scenario.door
    if door is None:
        return 0.0
    goal = np.asarray(door.midpoint, float) + GOAL_BEYOND * np.asarray(door.normal, float)
    return float(np.hypot(*(before.h - goal)) - np.hypot(*(after.h - goal)))


class DoorCrossingEnv(_Base):
    """The twin as a gymnasium environment (module doc).

    Args:
        scenario: a :class:`twin.scenario.Scenario`, a preset name or a scenario file, or
            a function of a seed that returns a Scenario (a new room each episode, e.g.
            ``ScenarioDistribution().scenario``).
        reward: ``reward(before, after, scenario) -> float`` replacing the shaping term.
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario="door-middle", *,
                 reward: Callable[[Sample, Sample, object], float] | None = None) -> None:
        if gym is None:
            raise ImportError(INSTALL_HINT)
        from wheelchair_twin.twin.scenario import Scenario, load

        if isinstance(scenario, Scenario):
            self._make = lambda seed: scenario
        elif callable(scenario):
            self._make = scenario
        else:
            fixed = load(str(scenario))
            self._make = lambda seed: fixed
        self._reward = reward or progress_reward
        self._episode: Episode | None = None
        self._scenario = self._make(0)
        n = self._scenario.noise
        self._max_range = float(n.max_range)
        beams = int(n.beams)
        self.action_space = spaces.Box(np.array([-U_MAX, -W_MAX], np.float32),
                                       np.array([U_MAX, W_MAX], np.float32), dtype=np.float32)
        big = np.iinfo(np.int64)
        fast = np.array([V_OBS, W_OBS], np.float32)
        self.observation_space = spaces.Dict({
            "ranges": spaces.Box(0.0, self._max_range, (beams,), np.float32),
            "returns": spaces.MultiBinary(beams),
            "velocity": spaces.Box(-fast, fast, (2,), np.float32),
            "ticks": spaces.Box(big.min, big.max, (2,), np.int64),
            "time": spaces.Box(0.0, T_OBS, (1,), np.float32),
        })

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        twin_seed = int(self.np_random.integers(0, 2**63 - 1))
        scenario = self._make(twin_seed)
        if (self._episode is None or scenario is not self._episode.scenario
                or scenario.noise != self._scenario.noise):
            self._episode = Episode(scenario, seed=twin_seed)
        self._scenario = scenario
        self._obs = self._episode.reset(None, seed=twin_seed)
        self._before = self._episode.probe()
        return self._observation(self._obs), self._info()

    def step(self, action):
        if self._episode is None:
            raise RuntimeError("call reset() before step()")
        u, w = np.clip(np.asarray(action, float).reshape(2), self.action_space.low,
                       self.action_space.high).tolist()
        ep = self._episode
        ep.record(self._obs, u, w)
        self._obs = ep.step(u, w)
        after = ep.probe()
        m = compute([after], self._scenario.door, ep.twin.chair, result="running",
                    theta_hat=np.zeros(0), frame=None)
        collided = bool(after.contacts) or any(s.contacts for s in ep.samples)
        crossed = m.crossed and not collided
        terminated = crossed or collided
        truncated = not terminated and ep.twin.time >= self._scenario.time_limit - 1e-9
        reward = self._reward(self._before, after, self._scenario) - STEP_COST
        reward += CROSSED_BONUS if crossed else 0.0
        reward -= COLLISION_COST if collided else 0.0
        self._before = after
        info = self._info()
        if terminated or truncated:
            ep.samples.append(after)  # the final state, judged like run_scenario's last
            result = "crossed" if crossed else "collision" if collided else "timeout"
            info["metrics"] = ep.judge(result).to_dict()
        return self._observation(self._obs), float(reward), terminated, truncated, info

    # ------------------------------------------------------------------ helpers
    @property
    def observation(self):
        """The twin's :class:`twin.observation.Observation` of the last step (no truth)."""
        return self._obs

    @property
    def scenario_info(self):
        """What a :class:`pipeline.policy.Policy` is told at its ``reset``."""
        return self._episode.info

    def _info(self) -> dict:
        return {"t": float(self._obs.t)}

    def _observation(self, obs) -> dict:
        scan, enc = obs.scan, obs.encoders
        fast = np.array([V_OBS, W_OBS], np.float32)
        r = np.asarray(scan.ranges, float)
        hit = np.isfinite(r)
        ranges = np.where(hit, np.clip(r, 0.0, self._max_range), self._max_range)
        return {"ranges": ranges.astype(np.float32), "returns": hit.astype(np.int8),
                "velocity": np.clip(np.array([enc.u, enc.w], np.float32), -fast, fast),
                "ticks": np.asarray(enc.ticks, np.int64).copy(),
                "time": np.array([obs.t], np.float32)}
