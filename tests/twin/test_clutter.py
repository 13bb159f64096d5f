"""Cluttered random rooms (issue 14, item 4): seeded, each feature where its probability
says, and never in the chair's way — the start is free and the doorway reachable, checked
on the compiled scene with a flood fill of this test's own (not the generator's keep-out
rules). Seeds 0…119 (the generator's sizes were set by eye on seeds 0…11)."""

from __future__ import annotations

import math
import tomllib
from dataclasses import replace

import numpy as np
import pytest
from scipy import ndimage

from wheelchair_twin.pipeline.sweeps.gains import ScenarioDistribution
from wheelchair_twin.pipeline.sweeps.replay import scenario_toml
from wheelchair_twin.twin.clutter import Clutter
from wheelchair_twin.twin.preflight import check_scene
from wheelchair_twin.twin.scenario import Box, from_dict, load, random_scenario
from wheelchair_twin.twin.sim import Twin

ALL = Clutter(furniture=1.0, recess=1.0, wide_opening=1.0, rotate=1.0, thick_walls=1.0,
              second_door=1.0)
HALF = ScenarioDistribution(clutter=0.5, recess=0.5, wide_opening=0.5, rotate=0.5,
                            thick_walls=0.5, second_door=0.5, person_probability=0.5)
SEEDS = range(120)
CHAIR_HALF_WIDTH = 0.31


def test_same_seed_same_cluttered_room():
    a, b = random_scenario(11, clutter=ALL), random_scenario(11, clutter=ALL)
    assert a.room == b.room
    np.testing.assert_array_equal(a.start, b.start)


def test_clutter_leaves_the_rest_of_the_seed_as_it_was():
    for seed in range(30):
        plain = random_scenario(seed)
        c = random_scenario(seed, clutter=ALL)
        r = c.room
        assert (r.width, r.depth, r.door_width, r.disposition, r.beyond) == (
            plain.room.width, plain.room.depth, plain.room.door_width,
            plain.room.disposition, plain.room.beyond)
        # the start, turned back into the room's frame, is the plain room's
        np.testing.assert_allclose(r.to_room(c.start[:2]), plain.start[:2], atol=1e-12)
        heading = math.remainder(c.start[2] - r.rotation - plain.start[2], 2 * math.pi)
        assert abs(heading) < 1e-12
        # the doorway turned with the room
        np.testing.assert_allclose(r.to_room(c.door.jambs), plain.door.jambs, atol=1e-12)


def test_no_clutter_is_the_plain_room():
    for seed in range(10):
        a, b = random_scenario(seed, clutter=Clutter()), random_scenario(seed)
        assert a.room == b.room
        np.testing.assert_array_equal(a.start, b.start)


def test_each_feature_is_drawn_as_its_probability_says():
    rooms = [random_scenario(s, clutter=ALL).room for s in SEEDS]
    furnished = [r for r in rooms if r.furniture]
    assert len(furnished) >= 0.95 * len(rooms)
    pieces = [len(r.furniture) for r in rooms]
    assert max(pieces) <= 6 and np.mean(pieces) >= 2.5
    assert any(b.shape == "cylinder" for r in rooms for b in r.furniture)
    recesses = [o for r in rooms for o in r.openings if o.depth > 0 and o.width < 0.62]
    wide = [o for r in rooms for o in r.openings if o.depth > 0 and o.width > 1.3]
    seconds = [d for r in rooms for d in r.doors()[1:]]
    assert len(recesses) >= 0.9 * len(rooms) and len(wide) >= 0.5 * len(rooms)
    assert len(seconds) >= 0.7 * len(rooms)
    assert all(0.7 <= d.width <= 1.1 for d in seconds)
    assert all(r.rotation != 0.0 for r in rooms)
    assert all(0.2 <= r.wall_thickness <= 0.4 for r in rooms)
    assert sum(r.door_reveal > 0 for r in rooms) >= 0.9 * len(rooms)
    # half the chance: about half of the rooms (binomial, 120 draws: well within 0.3…0.7)
    half = [HALF.scenario(s).room for s in SEEDS]
    for has in (lambda r: bool(r.furniture), lambda r: r.rotation != 0.0,
                lambda r: r.wall_thickness > 0.12, lambda r: len(r.doors()) > 1):
        assert 0.3 <= np.mean([has(r) for r in half]) <= 0.7


def test_furniture_stands_at_walls_and_in_corners():
    against = corners = 0
    for seed in range(40):
        r = random_scenario(seed, clutter=ALL).room
        for b in r.furniture:
            gaps = [b.x - b.sx, r.width - b.x - b.sx, b.y - b.sy, r.depth - b.y - b.sy]
            near = sum(0 <= g <= 0.061 for g in gaps)
            against += near >= 1
            corners += near >= 2
            assert min(gaps) >= -1e-9  # inside the room
    assert corners >= 10 and against >= 80


def _free_cells(tw: Twin, grow: float, cell: float = 0.04):
    """Free space of the compiled room for a disc of radius ``grow`` (the chair's half
    width): cells whose centre is farther than that from every obstacle outline."""
    polys = list(tw.obstacle_sections().values())
    pts = np.vstack(polys)
    lo = pts.min(axis=0) - 1.0
    n = np.ceil((pts.max(axis=0) + 1.0 - lo) / cell).astype(int)
    xs = lo[0] + cell * np.arange(n[0])
    ys = lo[1] + cell * np.arange(n[1])
    grid = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1)
    blocked = np.zeros(tuple(n), bool)
    for p in polys:
        (i0, j0), (i1, j1) = (np.clip(np.floor((f(p, axis=0) + s * grow - lo) / cell) + k,
                                      0, n).astype(int)
                              for f, s, k in ((np.min, -1, -1), (np.max, 1, 2)))
        sub = grid[i0:i1, j0:j1].reshape(-1, 2)
        blocked[i0:i1, j0:j1] |= (_distance(sub, p) <= grow).reshape(i1 - i0, j1 - j0)
    return ~blocked, lo, cell


def _distance(q: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance from points to a convex polygon (0 inside)."""
    a, b = poly, np.roll(poly, -1, axis=0)
    e = b - a
    t = np.clip(np.einsum("qki,ki->qk", q[:, None, :] - a[None], e) / np.einsum("ki,ki->k", e, e),
                0, 1)
    c = a[None] + t[..., None] * e[None]
    d = np.hypot(*(q[:, None, :] - c).transpose(2, 0, 1)).min(axis=1)
    cross = e[None, :, 0] * (q[:, None, 1] - a[None, :, 1]) - e[None, :, 1] * (
        q[:, None, 0] - a[None, :, 0])
    inside = (cross >= 0).all(axis=1) | (cross <= 0).all(axis=1)
    return np.where(inside, 0.0, d)


def _reachable(tw: Twin, start, goal) -> bool:
    free, lo, cell = _free_cells(tw, CHAIR_HALF_WIDTH + 0.02)
    labels, _ = ndimage.label(free)
    i = tuple(np.floor((np.asarray(start) - lo) / cell + 0.5).astype(int))
    j = tuple(np.floor((np.asarray(goal) - lo) / cell + 0.5).astype(int))
    return bool(labels[i] and labels[i] == labels[j])


@pytest.mark.slow
@pytest.mark.parametrize("block", range(4))
def test_the_start_is_free_and_every_doorway_reachable(block):
    for seed in range(block * 30, block * 30 + 30):
        sc = random_scenario(seed, clutter=ALL)
        check_scene(sc)  # the start pose clear of everything (compiled scene)
        tw = Twin(sc, seed=0)
        for d in sc.doorways():
            beyond = d.midpoint + (d.wall_thickness + 0.5) * d.normal
            assert _reachable(tw, sc.start[:2], beyond), (seed, d)


def test_the_start_is_free_and_the_doorway_reachable_a_few_seeds():
    for seed in (0, 3, 7, 12, 19):
        sc = random_scenario(seed, clutter=ALL)
        check_scene(sc)
        tw = Twin(sc, seed=0)
        d = sc.door
        assert _reachable(tw, sc.start[:2], d.midpoint + (d.wall_thickness + 0.5) * d.normal)


def test_the_reachability_check_finds_a_blocked_doorway():
    sc = load("door-middle")
    d = sc.door
    goal = d.midpoint + 0.7 * d.normal
    cabinet = Box(float(d.midpoint[0]), float(d.midpoint[1]) - 0.4, 0.5, 0.2)
    blocked = sc.with_(room=replace(sc.room, furniture=(cabinet,)))
    assert not _reachable(Twin(blocked, seed=0), sc.start[:2], goal)
    assert _reachable(Twin(sc, seed=0), sc.start[:2], goal)


def test_a_cluttered_room_written_back_is_the_same_room():
    for seed in SEEDS:
        sc = HALF.scenario(seed)
        back = from_dict(tomllib.loads(scenario_toml(sc)), "replay.toml")
        assert back.room == sc.room, seed
        np.testing.assert_array_equal(back.start[:2], sc.start[:2])
        if sc.room.rotation:  # turned headings are drawn to be exact in degrees
            assert back.start[2] == sc.start[2]
        else:  # (a heading's degrees cannot always be written exactly: within an ulp)
            assert abs(back.start[2] - sc.start[2]) <= 4.5e-16
        if sc.person is not None:
            np.testing.assert_array_equal(back.person.waypoints, sc.person.waypoints)
