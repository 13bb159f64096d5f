"""The gymnasium environment (pipeline/gym_env.py): gymnasium's own checker, a user policy
driving it through env.observation as run_scenario would, episodes that end as the
metrics say, and a clear error without the extra."""

from __future__ import annotations

import importlib
import sys

import numpy as np
import pytest
from policies import StraightThenStop

gym = pytest.importorskip("gymnasium")

from wheelchair_twin.pipeline import gym_env  # noqa: E402
from wheelchair_twin.pipeline.evaluation.run import run_scenario  # noqa: E402
from wheelchair_twin.twin.scenario import load  # noqa: E402


@pytest.mark.filterwarnings("ignore:.*symmetric and normalized space")  # physical units
def test_gymnasium_checker_passes():
    from gymnasium.utils.env_checker import check_env

    env = gym_env.DoorCrossingEnv(load("door-middle").with_(time_limit=3.0))
    check_env(env, skip_render_check=True)
    obs, info = env.reset(seed=1)
    assert env.observation_space.contains(obs) and obs["ranges"].shape == (181,)
    assert set(info) == {"t"} and env.observation.t == 0.0


def test_a_policy_drives_the_env_as_it_drives_run_scenario():
    sc = load("door-middle")
    env = gym_env.DoorCrossingEnv(sc)
    policy = StraightThenStop()
    obs, info = env.reset(seed=0)
    seed = env._episode.twin.seed
    policy.reset(env.scenario_info)
    total, steps = 0.0, 0
    while True:
        action = np.array(policy.act(env.observation))  # float64: the very same command
        obs, reward, terminated, truncated, info = env.step(action)
        total += reward
        steps += 1
        if terminated or truncated:
            break
    assert terminated and not truncated
    m = info["metrics"]
    assert m["crossed"] and not m["collision"] and m["result"] == "crossed"
    assert total > gym_env.CROSSED_BONUS  # progress to the goal and the bonus
    # the same chair motion as run_scenario's with that policy and seed
    ref = run_scenario(sc, seed=seed, policy=StraightThenStop())
    ours = np.array([s.axle for s in env._episode.samples[:steps]])
    theirs = np.array([s.axle for s in ref.samples[:steps]])
    np.testing.assert_array_equal(ours, theirs)


def test_collisions_terminate_and_the_time_limit_truncates():
    env = gym_env.DoorCrossingEnv(load("door-left").with_(time_limit=4.0))
    env.reset(seed=0)
    while True:  # full speed ahead into the wall beside the doorway
        _, reward, terminated, truncated, info = env.step(np.array([2.0, 0.0], np.float32))
        if terminated or truncated:
            break
    assert terminated and info["metrics"]["collision"] and reward < -5
    env.reset(seed=0)
    for _ in range(40):
        _, _, terminated, truncated, info = env.step(np.zeros(2, np.float32))
    assert truncated and not terminated and info["metrics"]["result"] == "timeout"


def test_without_gymnasium_the_module_imports_and_says_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "gymnasium", None)
    monkeypatch.setitem(sys.modules, "gymnasium.spaces", None)
    try:
        mod = importlib.reload(gym_env)
        with pytest.raises(ImportError, match=r"pip install 'wheelchair-twin\[gym\]'"):
            mod.DoorCrossingEnv("door-middle")
    finally:
        monkeypatch.undo()
        importlib.reload(gym_env)
