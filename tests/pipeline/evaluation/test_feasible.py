"""The feasibility oracle of the people sweep (pipeline/evaluation/feasible.py), on rooms
and people placed by hand: it must say "no way" where the geometry or a person leaves
none, "a way" where the chair's rectangle fits, and follow time (a person who leaves
opens the way; one who leaves too late does not)."""

from __future__ import annotations

import numpy as np
import pytest

from wheelchair_twin.pipeline.evaluation.feasible import clear_path_exists, disc_path_exists
from wheelchair_twin.twin.scenario import PersonPath, random_scenario


def _room(seed: int = 0, **kw):
    return random_scenario(seed, people=(0, 0), person_probability=0.0,
                           dispositions=("middle",), **kw)


def _standing(p, until: float = 1e4) -> PersonPath:
    """A person standing at ``p`` until ``until``, then walking 3 m aside within 3 s."""
    p = np.asarray(p, float)
    away = p + np.array([3.0, 0.0])
    return PersonPath(np.array([[*p, 0.0], [*p, until], [*away, until + 3.0],
                                [*away, 1e4]]), 0.22)


@pytest.mark.parametrize("seed", range(3))
def test_an_empty_room_has_a_way(seed):
    assert clear_path_exists(_room(seed))


def test_a_door_narrower_than_the_chair_has_none():
    sc = _room(1, door_width=0.6)  # the chair is 0.62 m wide
    assert not clear_path_exists(sc)
    assert not disc_path_exists(sc)


def test_a_person_standing_in_the_doorway_for_good_leaves_no_way():
    sc = _room(0)
    sc = sc.with_(people=[_standing(sc.door.midpoint)])
    assert not clear_path_exists(sc)


def test_a_person_who_leaves_the_doorway_opens_the_way_in_time_only():
    sc = _room(0)
    leaves_at_30 = sc.with_(people=[_standing(sc.door.midpoint, until=30.0)])
    assert clear_path_exists(leaves_at_30)
    # the same person leaving at 30 s, with a time limit that ends before then (+ settle)
    assert not clear_path_exists(leaves_at_30.with_(time_limit=32.0))


def test_people_pacing_across_the_approach_block_it_while_they_pace():
    sc = _room(2)
    m, n = sc.door.midpoint, sc.door.normal
    side = np.array([-n[1], n[0]])
    a, b = m - 0.8 * n - 1.2 * side, m - 0.8 * n + 1.2 * side

    def pacing(until: float) -> PersonPath:
        rows, t, here = [], 0.0, a
        while t < until:
            rows.append([*here, t])
            here = b if here is a else a
            t += 2.4 / 1.0  # 1 m/s
        rows.append([*here, t])
        rows.append([*(m - 3.0 * n), t + 4.0])  # then walks off to the back of the room
        return PersonPath(np.array(rows), 0.22)

    # four people, a quarter of a lap apart, sweep the approach continuously
    def crowd(until: float):
        out = []
        for k in range(4):
            p = pacing(until)
            w = p.waypoints.copy()
            w[:, 2] += 0.6 * k
            w = np.vstack([[*w[0, :2], 0.0], w])
            out.append(PersonPath(w, 0.22))
        return out

    assert not clear_path_exists(sc.with_(people=crowd(85.0)))
    assert clear_path_exists(sc.with_(people=crowd(40.0)))
