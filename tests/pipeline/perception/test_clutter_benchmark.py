"""Doorway detection in cluttered rooms (issue 14): the benchmark of tests/support/clutter2d.py
(rooms, laser and ground truth independent of the twin and of the detector).

The detector and the confirmation were tuned, and these thresholds chosen, on seeds 0–399
(rooms; 5 scans each, 2000 scans a dropout level) and on sequences 0–199; the tests assert
them on other seeds: 10 000–10 399 and sequences 10 000–10 199 (slow), 20 000–20 059 and
sequences 20 000–20 039 (fast).
"""

from __future__ import annotations

import numpy as np
import pytest

from wheelchair_twin.pipeline.bench.clutter2d import (
    Door,
    benchmark,
    clutter_room,
    sample_pose,
    samples,
    sequence,
    sequence_benchmark,
    sick_scan,
    visible_doors,
)
from wheelchair_twin.pipeline.bench.raycast2d import box
from wheelchair_twin.pipeline.perception.door_confirmation import DoorConfirmation
from wheelchair_twin.pipeline.perception.doorway import detect_all
from wheelchair_twin.pipeline.perception.features import extract

DROPOUTS = (0.0, 0.05, 0.10)


def midpoints(scan) -> np.ndarray:
    return np.array([d.midpoint for d in detect_all(scan, extract(scan))]).reshape(-1, 2)


def doorways(scan):
    return detect_all(scan, extract(scan))


# ---------------------------------------------------------------- the benchmark itself


def test_same_seed_same_rooms_and_scans():
    a, b = list(samples(range(3), 0.05)), list(samples(range(3), 0.05))
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x.room.walls, y.room.walls)
        assert np.array_equal(x.scan.ranges, y.scan.ranges, equal_nan=True)
        assert x.visible == y.visible
    assert not np.array_equal(clutter_room(0).walls, clutter_room(1).walls)


def test_rooms_hold_what_wards_and_offices_hold():
    rooms = [clutter_room(s) for s in range(60)]
    doors = [d for r in rooms for d in r.doors]
    kinds = {k for r in rooms for k, _ in r.decoys}
    assert kinds == {"wide", "slot", "recess"}
    assert any(d.flush for d in doors) and any(not d.flush for d in doors)
    assert sum(len(r.doors) == 2 for r in rooms) >= 10 and any(not r.doors for r in rooms)
    assert all(r.furniture for r in rooms) and np.mean([len(r.furniture) for r in rooms]) > 4
    assert min(d.thickness for d in doors) < 0.15 and max(d.thickness for d in doors) > 0.3
    assert all(0.8 <= d.width <= 1.2 for d in doors)
    # walls at any angle: the rooms' first wall directions spread over the circle
    e = np.array([r.inner[1] - r.inner[0] for r in rooms])
    hist, _ = np.histogram(np.arctan2(e[:, 1], e[:, 0]), bins=8, range=(-np.pi, np.pi))
    assert hist.min() >= 2


def test_scans_follow_the_sick_model():
    room = clutter_room(3)
    rng = np.random.default_rng(0)
    pose = sample_pose(rng, room)
    clean = sick_scan(room, pose, rng, sigma=0.0, mixed=0.0)
    r = sick_scan(room, pose, rng, dropout=0.1).ranges
    ok = np.isfinite(r)
    assert np.allclose(r[ok] * 100, np.round(r[ok] * 100))  # 1 cm quantisation
    assert 0.05 < np.isnan(r).mean() < 0.16
    both = ok & np.isfinite(clean.ranges)
    err = r[both] - clean.ranges[both]
    assert np.median(np.abs(err)) < 0.02  # most beams: noise; a few: mixed pixels


def _visible_case():
    for seed in range(50):
        room = clutter_room(seed)
        rng = np.random.default_rng(seed)
        for _ in range(10):
            pose = sample_pose(rng, room)
            vis = visible_doors(room, pose)
            if any(vis):
                return room, pose, vis.index(True)
    raise AssertionError("no fully visible door in 500 poses")


def test_a_door_hidden_by_a_box_is_not_fully_visible():
    room, pose, k = _visible_case()
    door: Door = room.doors[k]
    # a 0.3 m box half way along the sight line to the midpoint
    c = 0.5 * (pose[:2] + door.midpoint)
    hidden = type(room)(np.concatenate((room.walls, box(*(c - 0.15), *(c + 0.15)))),
                        room.doors, room.inner, room.furniture, room.decoys, room.seed)
    assert visible_doors(hidden, pose)[k] is False
    # and turned away from it, neither
    away = pose + np.array([0.0, 0.0, np.pi])
    assert visible_doors(room, away)[k] is False


# ---------------------------------------------------------------- the detector


def _check(score, recall, false_per_scan):
    assert score.recall >= recall, (score.recall, score.found, score.visible)
    assert score.false_per_scan <= false_per_scan, (score.invented, score.scans)
    assert np.median(score.errors) < 0.03


# One scan (the tuning seeds 0-399, 2000 scans a level, 0 / 5 / 10 % dropouts): recall
# 93.1 / 92.7 / 91.6 %, one invented doorway in 32 / 43 / 41 scans. Issue 14 asks for 99 %
# and one in 500: one scan does not reach it (module docstring of doorway.py); the
# pipeline acts on doorways confirmed over several scans, below.


@pytest.mark.parametrize("dropout", DROPOUTS)
def test_detector_on_cluttered_rooms_quick(dropout):
    """300 scans a dropout level (seeds 20 000–20 059)."""
    _check(benchmark(midpoints, range(20000, 20060), dropout), 0.85, 1 / 20)


@pytest.mark.slow
@pytest.mark.parametrize("dropout", DROPOUTS)
def test_detector_on_cluttered_rooms(dropout):
    """2000 scans a dropout level (seeds 10 000–10 399)."""
    _check(benchmark(midpoints, range(10000, 10400), dropout), 0.88, 1 / 25)


# Confirmed over sequences (tuning sequences 0-199, 6000 scans a level): doors fully
# visible in at least 5 scans confirmed 96.3 / 98.1 / 96.7 %, one confirmed doorway that
# matches no door in 429 / 429 / 375 scans.


@pytest.mark.parametrize("dropout", DROPOUTS)
def test_confirmed_doorways_on_sequences_quick(dropout):
    """40 sequences of 30 scans (seeds 20 000–20 039): a door fully visible in at least 5
    scans is confirmed; confirmed doorways that match no door stay rare."""
    s = sequence_benchmark(doorways, DoorConfirmation, range(20000, 20040), dropout)
    assert s.recall >= 0.9, (s.found, s.doors)
    assert s.invented <= 6, (s.invented, s.scans)


@pytest.mark.slow
@pytest.mark.parametrize("dropout", DROPOUTS)
def test_confirmed_doorways_on_sequences(dropout):
    """200 sequences of 30 scans (seeds 10 000–10 199)."""
    s = sequence_benchmark(doorways, DoorConfirmation, range(10000, 10200), dropout)
    assert s.recall >= 0.94, (s.found, s.doors)
    assert s.false_per_scan <= 1 / 300, (s.invented, s.scans)


def test_bench_rows():
    """``wheelchair-twin bench --only perception``'s door rows, on a few rooms."""
    from wheelchair_twin.pipeline.bench.perception import bench_doors

    rows = bench_doors(range(20000, 20006), range(20000, 20003))
    assert set(rows) == {"door_recall", "door_false_per_scan", "door_confirmed_recall",
                         "door_confirmed_false_per_scan"}
    for v in rows.values():
        assert set(v) == {"0%", "5%", "10%"}
        assert all(0.0 <= x <= 1.0 for x in v.values())
    one = benchmark(midpoints, range(20000, 20006), 0.05)
    assert rows["door_recall"]["5%"] == one.recall
    assert rows["door_false_per_scan"]["5%"] == one.false_per_scan


def test_sequences_move_and_dead_reckon():
    seq = sequence(5, 0.0)
    step = np.hypot(*np.diff(seq.poses[:, :2], axis=0).T)
    turn = np.abs(np.diff(np.unwrap(seq.poses[:, 2])))
    assert np.all((step > 0.01) | (turn > 0.02))  # it moves or turns every period
    # dead reckoning: in the first pose's frame, drifting little over 3 s
    rel = seq.poses[:, :2] - seq.poses[0, :2]
    c, s = np.cos(seq.poses[0, 2]), np.sin(seq.poses[0, 2])
    local = np.column_stack((c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]))
    assert np.all(np.hypot(*(local - seq.odometry[:, :2]).T) < 0.1)
