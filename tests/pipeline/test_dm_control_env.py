"""The dm_control environment (pipeline/dm_control_env.py): dm_env's own conformance tests,
specs that hold for every observation, episodes that end as the metrics say (LAST with
discount 0 on crossing or contact, 1 at the time limit), seeding, the action bounds, and
the paper's pipeline driven through it crossing as it does under run_scenario."""

from __future__ import annotations

import dm_env
import numpy as np
import pytest
from absl.testing import absltest
from dm_env import test_utils
from policies import StraightThenStop

from wheelchair_twin.pipeline import dm_control_env as dce
from wheelchair_twin.pipeline.env_common import COLLISION_COST, CROSSED_BONUS
from wheelchair_twin.pipeline.evaluation.run import run_scenario
from wheelchair_twin.pipeline.policy import DoorCrossingPolicy
from wheelchair_twin.twin.scenario import load

FULL_AHEAD = np.array([2.0, 0.0])  # m/s, rad/s: into the wall beside door-left's doorway


class DmEnvConformanceTest(test_utils.EnvironmentTestMixin, absltest.TestCase):
    """dm_env's checks of the TimeStep contract and the specs; the action sequence runs
    into a wall, so that the end of an episode and the reset after it are checked too."""

    def make_object_under_test(self):
        return dce.DoorCrossingEnvironment(load("door-left").with_(time_limit=4.0), seed=0)

    def make_action_sequence(self):
        for _ in range(45):  # the contact comes before the 4 s limit (40 steps)
            yield FULL_AHEAD

    def test_the_action_sequence_reaches_last(self):
        env = self.environment
        types = [env.reset().step_type] + [env.step(a).step_type
                                           for a in self.make_action_sequence()]
        assert dm_env.StepType.LAST in types
        assert types[types.index(dm_env.StepType.LAST) + 1] is dm_env.StepType.FIRST


def _episode(env, act):
    """Run one episode, validating every observation against the spec; the TimeSteps."""
    spec = env.observation_spec()
    steps = [env.reset()]
    while not steps[-1].last():
        steps.append(env.step(act(env)))
    for step in steps:
        assert list(step.observation) == list(spec)
        for key, value in step.observation.items():
            spec[key].validate(value)  # raises on a wrong shape, dtype or bound
    return steps


def test_straight_at_the_door_crosses_and_ends_with_a_terminal_last():
    env = dce.DoorCrossingEnvironment("door-middle", seed=0)
    policy = StraightThenStop()
    env.reset()
    policy.reset(env.scenario_info)
    steps = _episode(env, lambda e: policy.act(e.observation))
    first, last = steps[0], steps[-1]
    assert first.first() and first.reward is None and first.discount is None
    assert all(s.mid() and s.discount == 1.0 for s in steps[1:-1])
    assert last.last() and last.discount == 0.0  # crossing is terminal
    assert env.metrics["crossed"] and not env.metrics["collision"]
    assert sum(s.reward for s in steps[1:]) > CROSSED_BONUS  # progress and the bonus
    assert env.observation.t == pytest.approx(float(last.observation["time"][0]))
    # the arrays are the twin's own scan and encoders of that step
    scan, enc = env.observation.scan, env.observation.encoders
    hit = np.isfinite(scan.ranges)
    np.testing.assert_array_equal(last.observation["returns"], hit.astype(np.int8))
    np.testing.assert_array_equal(last.observation["ranges"][hit],
                                  scan.ranges[hit].astype(np.float32))
    np.testing.assert_array_equal(last.observation["ticks"], enc.ticks)
    np.testing.assert_array_equal(last.observation["velocity"],
                                  np.array([enc.u, enc.w], np.float32))


def test_a_contact_is_terminal_and_the_time_limit_is_a_truncation():
    env = dce.DoorCrossingEnvironment(load("door-left").with_(time_limit=4.0), seed=0)
    steps = _episode(env, lambda e: FULL_AHEAD)
    assert steps[-1].discount == 0.0 and steps[-1].reward < -COLLISION_COST / 2
    assert env.metrics["collision"] and env.metrics["result"] == "collision"
    assert len(steps) - 1 < 40  # ended by the contact, before the limit
    steps = _episode(env, lambda e: np.zeros(2))  # standing still until the limit
    assert len(steps) - 1 == 40  # 4 s of 0.1 s steps, not one more
    assert steps[-1].discount == 1.0 and env.metrics["result"] == "timeout"
    assert env.physics.time() == pytest.approx(4.0)
    assert env.step(np.zeros(2)).first()  # after LAST, a step starts a new episode


def _trajectory(env, n=15):
    step = env.reset()
    out = [step.observation]
    for k in range(n):
        out.append(env.step([0.4, 0.5 * np.sin(k / 3)]).observation)
    return out, env.task.twin_seed


def _same(a, b) -> bool:
    return all(np.array_equal(x[k], y[k]) for x, y in zip(a, b, strict=True) for k in x)


def test_the_same_seed_gives_the_same_episodes():
    sc = load("door-middle")
    a, b = dce.DoorCrossingEnvironment(sc, seed=7), dce.DoorCrossingEnvironment(sc, seed=7)
    (ta, sa), (tb, sb) = _trajectory(a), _trajectory(b)
    assert sa == sb and _same(ta, tb)
    (ta2, sa2), (tb2, sb2) = _trajectory(a), _trajectory(b)  # the second resets agree too
    assert sa2 == sb2 and _same(ta2, tb2)
    assert sa2 != sa and not _same(ta, ta2)  # ... and are new episodes (new noise)
    tc, sc_seed = _trajectory(dce.DoorCrossingEnvironment(sc, seed=8))
    assert sc_seed != sa and not _same(ta, tc)


def test_actions_outside_the_bounds_are_clipped_and_malformed_ones_refused():
    env = dce.DoorCrossingEnvironment("door-middle", seed=0)
    spec = env.action_spec()
    assert spec.shape == (2,) and spec.dtype == np.float64
    np.testing.assert_array_equal(spec.minimum, [-dce.U_MAX, -dce.W_MAX])
    np.testing.assert_array_equal(spec.maximum, [dce.U_MAX, dce.W_MAX])
    env.reset()
    env.step([5.0, -7.0])
    env.step(np.array([0.25, 0.5], np.float32))
    first, second = env.episode.samples[-2:]
    assert (first.u_ref, first.w_ref) == (dce.U_MAX, -dce.W_MAX)  # clipped to the bounds
    assert (second.u_ref, second.w_ref) == (0.25, 0.5)  # within them: as given
    for bad in ([np.nan, 0.0], [0.1, np.inf], [0.1, 0.2, 0.3], [0.1]):
        with pytest.raises(ValueError, match="two finite numbers"):
            env.step(bad)
    assert len(env.episode.samples) == 2  # a refused action does not step the twin


def test_the_paper_pipeline_crosses_through_the_environment_as_under_run_scenario():
    sc = load("door-middle")
    env = dce.DoorCrossingEnvironment(sc, seed=0)
    policy = DoorCrossingPolicy()
    env.reset()
    policy.reset(env.scenario_info)
    steps = _episode(env, lambda e: policy.act(e.observation))
    m = env.metrics
    assert steps[-1].discount == 0.0 and m["crossed"] and not m["collision"]
    ref = run_scenario(sc, seed=env.task.twin_seed, policy=DoorCrossingPolicy())
    r = ref.metrics.to_dict()
    assert r["crossed"] and not r["collision"]
    # the same chair motion, period by period, up to where the environment ended
    n = len(steps) - 1
    ours = np.array([s.axle for s in env.episode.samples[:n]])
    np.testing.assert_array_equal(ours, np.array([s.axle for s in ref.samples[:n]]))
    # judged against the same doorway, with the same closest approach and door speed;
    # the environment ends at the crossing, run_scenario once the policy is done, later
    for key in ("doorway_xy", "doorway_width_m", "min_clearance_m", "peak_speed_near_door_mps"):
        assert m[key] == pytest.approx(r[key]), key
    assert m["time_s"] <= r["time_s"]


def test_no_returns_and_dropouts_read_max_range_and_fit_the_spec():
    from types import SimpleNamespace

    from wheelchair_twin.pipeline.env_common import observation_arrays

    env = dce.DoorCrossingEnvironment("door-middle", seed=0)
    spec = env.observation_spec()
    beams, max_range = spec["ranges"].shape[0], float(spec["ranges"].maximum)
    ranges = np.full(beams, 2.5)
    ranges[:3] = [np.inf, np.nan, max_range + 4.0]  # no return, dropout, beyond the sensor
    obs = SimpleNamespace(t=1.5, scan=SimpleNamespace(ranges=ranges),
                          encoders=SimpleNamespace(u=50.0, w=-0.2, ticks=np.array([3, -4])))
    arrays = observation_arrays(obs, max_range)
    np.testing.assert_array_equal(arrays["ranges"][:4], [max_range, max_range, max_range, 2.5])
    np.testing.assert_array_equal(arrays["returns"][:4], [0, 0, 1, 1])
    np.testing.assert_array_equal(arrays["velocity"], np.array([dce.V_OBS, -0.2], np.float32))
    for key, value in arrays.items():
        spec[key].validate(value)
