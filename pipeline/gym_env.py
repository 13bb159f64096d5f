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

The pieces it shares with the dm_control environment
(:mod:`pipeline.dm_control_env`) — the stepping, the end and the reward of a period, the
observation arrays, the bounds — are :mod:`pipeline.env_common`'s.

Without gymnasium the module imports, and :class:`DoorCrossingEnv` raises an
``ImportError`` that names the extra to install.
"""

from __future__ import annotations

import numpy as np

from wheelchair_twin.pipeline.env_common import (  # noqa: F401  (re-exported)
    COLLISION_COST,
    CROSSED_BONUS,
    GOAL_BEYOND,
    STEP_COST,
    T_OBS,
    U_MAX,
    V_OBS,
    W_MAX,
    W_OBS,
    RewardFn,
    Rollout,
    clip_action,
    observation_arrays,
    progress_reward,
)

try:
    import gymnasium as gym
    from gymnasium import spaces
except ImportError:  # the optional extra is not installed: degrade clearly
    gym = None
    spaces = None

INSTALL_HINT = "DoorCrossingEnv needs gymnasium: pip install 'wheelchair-twin[gym]'"

_Base = gym.Env if gym is not None else object


class DoorCrossingEnv(_Base):
    """The twin as a gymnasium environment (module doc).

    Args:
        scenario: a :class:`twin.scenario.Scenario`, a preset name or a scenario file, or
            a function of a seed that returns a Scenario (a new room each episode, e.g.
            ``ScenarioDistribution().scenario``).
        reward: ``reward(before, after, scenario) -> float`` replacing the shaping term.
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario="door-middle", *, reward: RewardFn | None = None) -> None:
        if gym is None:
            raise ImportError(INSTALL_HINT)
        self._rollout = Rollout(scenario, reward=reward)
        self._max_range = self._rollout.max_range
        beams = self._rollout.beams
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
        obs = self._rollout.reset(twin_seed)
        return observation_arrays(obs, self._max_range), self._info()

    def step(self, action):
        if self._rollout.episode is None:
            raise RuntimeError("call reset() before step()")
        period = self._rollout.step(*clip_action(action))
        info = self._info()
        if period.metrics is not None:
            info["metrics"] = period.metrics
        return (observation_arrays(period.observation, self._max_range), period.reward,
                period.terminated, period.truncated, info)

    # ------------------------------------------------------------------ helpers
    @property
    def observation(self):
        """The twin's :class:`twin.observation.Observation` of the last step (no truth)."""
        return self._rollout.observation

    @property
    def scenario_info(self):
        """What a :class:`pipeline.policy.Policy` is told at its ``reset``."""
        return self._rollout.scenario_info

    @property
    def _episode(self):
        """The :class:`pipeline.evaluation.run.Episode` being stepped (for tests)."""
        return self._rollout.episode

    def _info(self) -> dict:
        return {"t": float(self._rollout.observation.t)}
