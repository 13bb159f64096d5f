"""Doorways confirmed over several scans in a fixed frame (issue 14)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_doorway import MOUNT, to_chair, wall_room

from wheelchair_twin.pipeline.bench.raycast2d import cast
from wheelchair_twin.pipeline.perception.door_confirmation import (
    ConfirmParams,
    DoorConfirmation,
)
from wheelchair_twin.pipeline.perception.doorway import Doorway, detect_all
from wheelchair_twin.pipeline.perception.features import extract

DOOR = np.array([[1.5, 5.0], [2.4, 5.0]])  # wall_room((1.5, 2.4)): world frame


def _doorway(pose, jambs=DOOR, sigma=0.01, rng=None) -> Doorway:
    """The doorway ``jambs`` (world) as a detector at ``pose`` would report it."""
    j = to_chair(pose, jambs)
    if rng is not None:
        j = j + sigma * rng.standard_normal(j.shape)
    m = j.mean(axis=0)
    t = (j[1] - j[0]) / np.linalg.norm(j[1] - j[0])
    n = np.array([t[1], -t[0]])
    n = n if n @ m > 0 else -n
    return Doorway(m, float(np.linalg.norm(j[1] - j[0])), sigma**2 * np.eye(2), "middle",
                   j, n)


def _poses(k=8):
    """The chair driving towards the door, turning a little (world frame)."""
    return [np.array([2.0 + 0.05 * i, 1.0 + 0.2 * i, math.pi / 2 - 0.03 * i]) for i in range(k)]


def test_confirmed_after_three_scans_at_the_right_place():
    conf = DoorConfirmation()
    rng = np.random.default_rng(0)
    for i, pose in enumerate(_poses()):
        (c,) = conf.update(0.1 * i, pose, [_doorway(pose, rng=rng)])
        assert c.ident == 0 and c.hits == i + 1
        assert c.confirmed == (i >= 2)
        assert conf.confirmed == ([c] if i >= 2 else [])
    assert np.linalg.norm(c.midpoint - DOOR.mean(axis=0)) < 0.01
    # eight observations fused, each 1 cm plus the 3 cm pose allowance
    assert np.allclose(c.covariance, (0.01**2 + 0.03**2) / 8 * np.eye(2))
    assert abs(c.width - 0.9) < 0.05 and c.normal @ np.array([0.0, 1.0]) > 0.99
    back = c.in_chair_frame(pose)
    assert np.allclose(back.midpoint, to_chair(pose, c.midpoint[None])[0])
    assert np.allclose(back.jambs, to_chair(pose, c.jambs))


def test_a_doorway_seen_once_or_flickering_is_not_confirmed():
    conf = DoorConfirmation()
    poses = _poses(9)
    for i, pose in enumerate(poses):
        # seen in scans 0, 3, 6 only: missed twice in a row in between, while in view
        conf.update(0.1 * i, pose, [_doorway(pose)] if i % 3 == 0 else [])
        assert conf.confirmed == []
    assert len(conf.candidates) <= 1
    # out of view (behind the chair), misses do not count
    conf = DoorConfirmation()
    conf.update(0.0, poses[0], [_doorway(poses[0])])
    away = poses[0] + np.array([0.0, 0.0, math.pi])
    for i in range(5):
        conf.update(0.1 * (i + 1), away, [])
    assert len(conf.candidates) == 1 and conf.candidates[0].misses == 0


def test_two_doorways_two_candidates_and_the_gate():
    other = np.array([[3.0, 5.0], [3.8, 5.0]])
    conf = DoorConfirmation()
    for i, pose in enumerate(_poses(4)):
        out = conf.update(0.1 * i, pose, [_doorway(pose), _doorway(pose, other)])
        assert [c.ident for c in out] == [0, 1]
    assert len(conf.confirmed) == 2
    # a doorway 0.4 m off is a new candidate (gate 0.25 m), so is one of another width
    pose = _poses(5)[-1]
    shifted = _doorway(pose, DOOR + np.array([0.4, 0.0]))
    (c,) = conf.update(1.0, pose, [shifted])
    assert c.ident == 2 and not c.confirmed


def test_pose_error_within_the_gate():
    """Dead reckoning that drifts 2 cm a scan still confirms one doorway."""
    conf = DoorConfirmation()
    for i, pose in enumerate(_poses()):
        drift = pose + np.array([0.02 * i, -0.01 * i, 0.002 * i])
        conf.update(0.1 * i, drift, [_doorway(pose)])
    assert len(conf.candidates) == 1 and conf.candidates[0].confirmed


def test_confirmation_on_ray_cast_scans():
    """Scans of the twin's room from the ray caster, a chair driving towards the door:
    one candidate, confirmed at the third scan, within 2 cm of the door."""
    walls = wall_room((1.5, 2.4))
    rng = np.random.default_rng(4)
    conf = DoorConfirmation()
    for i, pose in enumerate(_poses()):
        sc = cast(walls, pose, mount=MOUNT, rng=rng, dropout=0.05)
        conf.update(0.1 * i, pose, detect_all(sc, extract(sc)))
        assert (len(conf.confirmed) == 1) == (i >= 2)
    (c,) = conf.confirmed
    assert np.linalg.norm(c.midpoint - DOOR.mean(axis=0)) < 0.02


@pytest.mark.parametrize("hits", [2, 5])
def test_confirm_hits_parameter(hits):
    conf = DoorConfirmation(ConfirmParams(confirm_hits=hits))
    for i, pose in enumerate(_poses(hits)):
        conf.update(0.1 * i, pose, [_doorway(pose)])
        assert bool(conf.confirmed) == (i == hits - 1)


def _pipeline_with(monkeypatch, seen):
    """The loop in the twin's door-middle room, its detector replaced: ``seen(k)`` says
    whether the k-th scan shows an invented doorway 2.5 m ahead (and nothing else)."""
    from wheelchair_twin.pipeline import loop
    from wheelchair_twin.twin.scenario import load
    from wheelchair_twin.twin.sim import Twin

    fake = Doorway(np.array([2.5, 0.3]), 0.9, 1e-4 * np.eye(2), "middle",
                   np.array([[2.5, 0.75], [2.5, -0.15]]), np.array([1.0, 0.0]))
    calls = []

    def detect_all_fake(scan, f, params=None):
        calls.append(1)
        return [fake] if seen(len(calls) - 1) else []

    monkeypatch.setattr(loop, "detect_all", detect_all_fake)
    tw = Twin(load("door-middle"), seed=0)
    return tw, loop.DoorCrossing(tw.chair, loop.LoopConfig())


def test_loop_drops_a_doorway_one_scan_invented(monkeypatch):
    """Seen in the first scan only: the SLAM starts, the doorway is not confirmed within
    confirm_scans scans, the SLAM is dropped and the chair searches again."""
    tw, pipe = _pipeline_with(monkeypatch, lambda k: k == 0)
    obs = tw.reset()
    phases = []
    for _ in range(8):
        obs = tw.step(*pipe.step(obs))
        phases.append((pipe.phase, pipe.started))
    assert phases[0][1] and all(started for _, started in phases[:4])
    assert phases[4:] == [("search", False)] * 4
    assert pipe.confirmation is None


def test_loop_acts_on_a_confirmed_doorway(monkeypatch):
    """Seen in every scan: confirmed at the third, the chair tracks on."""
    tw, pipe = _pipeline_with(monkeypatch, lambda k: True)
    obs = tw.reset()
    for k in range(6):
        obs = tw.step(*pipe.step(obs))
        assert pipe.started and pipe.phase in ("track", "wait")
        assert (pipe.confirmation is None) == (k >= 2)
