"""The door crossing as a dm_control reinforcement-learning environment.

::

    from wheelchair_twin.pipeline.dm_control_env import DoorCrossingEnvironment

    env = DoorCrossingEnvironment("door-middle", seed=0)
    step = env.reset()
    while not step.last():
        step = env.step([0.3, 0.0])  # (u_ref m/s, ω_ref rad/s)
    print(step.discount, env.metrics["result"])

:class:`DoorCrossingEnvironment` is a ``dm_control.rl.control.Environment``: a
:class:`DoorCrossingTask` (``dm_control.rl.control.Task``) on a :class:`TwinPhysics`.
dm_control's ``Environment`` asks only for its abstract ``control.Physics`` (step, time,
timestep, reset), not for a ``dm_control.mujoco.Physics``, so the twin stands behind it
as it is — scene assembly stays with ``mujoco.MjSpec`` (``twin/scene.py``) — and one
physics step of :class:`TwinPhysics` is one control period (0.1 s) of the twin
(:class:`pipeline.evaluation.run.Episode`, the loop ``run_scenario`` uses, with its own 2 ms
MuJoCo steps, servo and sensors inside). It is the gymnasium environment
(:mod:`pipeline.gym_env`) in dm_env's terms; both step a :class:`pipeline.env_common.Rollout`:

* **action**: ``(u_ref, ω_ref)`` (m/s, rad/s), a ``BoundedArray`` of shape (2,), float64, in
  ±(``U_MAX``, ``W_MAX``) = ±(2 m/s, 3 rad/s). A finite action outside the bounds is clipped
  to them (as the gymnasium environment does, and as dm_control's MuJoCo actuators clip
  to their ``ctrlrange``); one that is not two finite numbers is a ``ValueError``.
* **observation**: an ``OrderedDict`` of arrays, what the chair has, never the truth —
  ``ranges`` (beams,) float32 laser ranges in [0, max_range] (no return or a dropout:
  ``max_range``), ``returns`` (beams,) int8 1 where the beam has a return, ``velocity``
  (u, ω) float32 from the wheel encoders, ``ticks`` the two wheels' int64 tick counts,
  ``time`` (1,) float32 s; :meth:`DoorCrossingEnvironment.observation_spec` bounds each.
* **reward**: the gymnasium environment's, from the truth: the progress of the control
  point towards a goal 1 m beyond the doorway's midpoint, ``−STEP_COST`` a step,
  ``+CROSSED_BONUS`` on crossing, ``−COLLISION_COST`` on a contact (``reward=`` for your
  own).
* **end**: ``StepType.LAST`` with discount 0 when the metrics say the chair crossed
  (footprint past the doorway, stopped, no contact) or touched anything — a terminal
  state — and with discount 1 at the scenario's time limit, a truncation (dm_env's
  convention: the value beyond it is not zero). Then :attr:`DoorCrossingEnvironment.
  metrics` is the run's :class:`Metrics` as a dict, as ``run --json`` writes it; dm_env's
  ``TimeStep`` has no room for it. The time limit is the scenario's, checked by the task
  (``control.Environment``'s own ``time_limit`` is left infinite: it counts steps in float
  and would cut a 30 s scenario one period late).
* **seed**: ``seed=`` (an int or a ``numpy.random.RandomState``, dm_control's ``random=``
  of its tasks) draws each episode's twin noise seed; two environments of the same seed
  give the same episodes, reset after reset. ``reset()`` itself takes no seed (dm_env's
  interface).

A :class:`pipeline.policy.Policy` can drive it: ``policy.reset(env.scenario_info)``, then
``env.step(policy.act(env.observation))`` with the twin's own ``Observation``.
"""

from __future__ import annotations

import collections

import numpy as np

# dm_control's reinforcement-learning interface (rl.control) and dm_env's specs: no MuJoCo
# of dm_control's here, the twin's physics stays in twin/ (tests/test_architecture.py)
from dm_control.rl import control
from dm_env import specs

from wheelchair_twin.pipeline.env_common import (
    T_OBS,
    U_MAX,
    V_OBS,
    W_MAX,
    W_OBS,
    Period,
    RewardFn,
    Rollout,
    clip_action,
    observation_arrays,
)
from wheelchair_twin.pipeline.loop import DT

#: the twin's noise seeds are drawn in [0, SEED_HIGH)
SEED_HIGH = 2**63 - 1


class TwinPhysics(control.Physics):
    """The twin behind dm_control's ``control.Physics``: a step is one control period.

    The command is the one :meth:`set_control` gave last; :attr:`period` is what the last
    step gave (None after a reset). :meth:`start` begins an episode with a noise seed
    (the task calls it from ``initialize_episode``).
    """

    def __init__(self, rollout: Rollout) -> None:
        self.rollout = rollout
        self._control = (0.0, 0.0)
        self.period: Period | None = None

    def start(self, twin_seed: int) -> None:
        """A new episode of the scenario with that noise seed."""
        self.rollout.reset(twin_seed)
        self._control = (0.0, 0.0)
        self.period = None

    def set_control(self, control: tuple[float, float]) -> None:
        """``(u_ref, ω_ref)``, within the bounds, held from the next step on."""
        self._control = (float(control[0]), float(control[1]))

    def step(self, n_sub_steps: int = 1) -> None:
        """``n_sub_steps`` control periods (the environment asks for one), fewer if the
        episode ends first."""
        for _ in range(n_sub_steps):
            self.period = self.rollout.step(*self._control)
            if self.period.over:
                break

    def time(self) -> float:
        episode = self.rollout.episode
        return 0.0 if episode is None else float(episode.twin.time)

    def timestep(self) -> float:
        """The control period (s): the twin's own 2 ms MuJoCo steps are inside a step."""
        return DT

    def reset(self) -> None:
        """Nothing: the twin restarts in :meth:`start`, which needs the episode's seed."""

    def after_reset(self) -> None:
        """Nothing to recompute: :meth:`start` left the twin observed."""


class DoorCrossingTask(control.Task):
    """Cross the doorway: the task of :class:`DoorCrossingEnvironment` (module doc).

    Args:
        random: an int seed, a ``numpy.random.RandomState`` or None (fresh entropy) that
            draws each episode's twin noise seed.
    """

    def __init__(self, random: int | np.random.RandomState | None = None) -> None:
        self.random = random if isinstance(random, np.random.RandomState) \
            else np.random.RandomState(random)
        self.twin_seed: int | None = None  # the noise seed of the episode running

    def initialize_episode(self, physics: TwinPhysics) -> None:
        self.twin_seed = int(self.random.randint(0, SEED_HIGH, dtype=np.int64))
        physics.start(self.twin_seed)

    def before_step(self, action, physics: TwinPhysics) -> None:
        a = np.asarray(action, float)
        if a.size != 2 or not np.all(np.isfinite(a)):
            raise ValueError(f"an action is two finite numbers (u_ref, w_ref), got {action!r}")
        physics.set_control(clip_action(a))

    def action_spec(self, physics: TwinPhysics) -> specs.BoundedArray:
        return specs.BoundedArray((2,), np.float64, [-U_MAX, -W_MAX], [U_MAX, W_MAX],
                                  name="u_ref_w_ref")

    def observation_spec(self, physics: TwinPhysics) -> collections.OrderedDict:
        beams, max_range = physics.rollout.beams, physics.rollout.max_range
        big = np.iinfo(np.int64)
        fast = np.array([V_OBS, W_OBS], np.float32)
        return collections.OrderedDict(
            ranges=specs.BoundedArray((beams,), np.float32, 0.0, max_range, name="ranges"),
            returns=specs.BoundedArray((beams,), np.int8, 0, 1, name="returns"),
            velocity=specs.BoundedArray((2,), np.float32, -fast, fast, name="velocity"),
            ticks=specs.BoundedArray((2,), np.int64, big.min, big.max, name="ticks"),
            time=specs.BoundedArray((1,), np.float32, 0.0, T_OBS, name="time"),
        )

    def get_observation(self, physics: TwinPhysics) -> collections.OrderedDict:
        arrays = observation_arrays(physics.rollout.observation, physics.rollout.max_range)
        return collections.OrderedDict((k, arrays[k]) for k in self.observation_spec(physics))

    def get_reward(self, physics: TwinPhysics) -> float:
        return 0.0 if physics.period is None else physics.period.reward

    def get_termination(self, physics: TwinPhysics) -> float | None:
        """0 when the chair crossed or touched anything, 1 at the time limit, else None."""
        p = physics.period
        if p is None or not p.over:
            return None
        return 0.0 if p.terminated else 1.0


class DoorCrossingEnvironment(control.Environment):
    """The twin as a dm_control environment (module doc).

    Args:
        scenario: a :class:`twin.scenario.Scenario`, a preset name or a scenario file, or
            a function of a seed that returns a Scenario (a new room each episode).
        seed: draws the episodes' twin noise seeds (:class:`DoorCrossingTask`'s ``random``).
        reward: ``reward(before, after, scenario) -> float`` replacing the shaping term.
    """

    def __init__(self, scenario="door-middle", *, seed: int | np.random.RandomState | None = None,
                 reward: RewardFn | None = None) -> None:
        super().__init__(TwinPhysics(Rollout(scenario, reward=reward)),
                         DoorCrossingTask(random=seed), n_sub_steps=1)

    @property
    def observation(self):
        """The twin's :class:`twin.observation.Observation` of the last step (no truth)."""
        return self.physics.rollout.observation

    @property
    def scenario_info(self):
        """What a :class:`pipeline.policy.Policy` is told at its ``reset``."""
        return self.physics.rollout.scenario_info

    @property
    def episode(self):
        """The :class:`pipeline.evaluation.run.Episode` being stepped (its samples, the
        twin)."""
        return self.physics.rollout.episode

    @property
    def metrics(self) -> dict | None:
        """The run's metrics (``Metrics.to_dict()``) once an episode ended, else None."""
        p = self.physics.period
        return None if p is None else p.metrics
