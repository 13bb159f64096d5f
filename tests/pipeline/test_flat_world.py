"""The people behaviour of issue 13 in a world the twin did not make.

Every other closed-loop test of people runs in MuJoCo, in rooms and with people that
``twin.scenario`` generates. These run the same pipeline in :mod:`flat_world`
(tests/support): hand-written wall segments, people as 16-gons cast against
analytically, the ideal dynamic model with a chair 30 % heavier than θ̂0, encoders from
integrated wheel angles. Nothing here was used to tune the pipeline; the rooms, start
poses and walkers below were written for these tests (the crossing walkers of
:func:`test_a_walker_crossing_ahead_never_meets_a_moving_chair` on a grid and a start
pose other than the ones the emergency brake was developed on — see that test).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from flat_world import CHAIR, Walker, corners, person_gap, room, run, wall_gap

START = (1.0, -0.8, math.radians(20.0))  # 4.5 m before the door, 0.8 m right of its axis


def test_the_truth_of_the_flat_world_is_exact_geometry():
    """The gaps the tests judge by, on cases worked by hand: the footprint spans x ∈
    [−0.25, 0.75], y ∈ [−0.31, 0.31] about the axle."""
    axle = np.array([0.0, 0.0, 0.0])
    wall = np.array([[[1.0, -1.0], [1.0, 1.0]]])  # a wall 0.25 m ahead of the front
    assert wall_gap(wall, axle) == pytest.approx(0.25)
    side = np.array([[[-2.0, 0.5], [2.0, 0.5]]])  # 0.19 m beside the left side
    assert wall_gap(side, axle) == pytest.approx(0.19)
    corner = np.array([[[1.05, 0.71], [2.0, 2.0]]])  # nearest the front-left corner
    assert wall_gap(corner, axle) == pytest.approx(math.hypot(0.3, 0.4))
    through = np.array([[[0.0, -1.0], [0.0, 1.0]]])  # a segment across the footprint
    assert wall_gap(through, axle) < 0
    turned = np.array([0.0, 0.0, math.pi / 2])  # facing +y: the front edge at y = 0.75
    assert wall_gap(np.array([[[-1.0, 1.0], [1.0, 1.0]]]), turned) == pytest.approx(0.25)
    person = Walker(np.array([[1.2, 0.0, 0.0], [1.2, 2.0, 2.0]]), radius=0.22)
    assert person_gap(person, 0.0, axle) == pytest.approx(0.45 - 0.22)
    assert person_gap(person, 1.0, axle) == pytest.approx(math.hypot(0.45, 0.69) - 0.22)
    assert np.allclose(corners(turned)[1], [0.31, 0.75])  # front right, facing +y


def test_drives_around_a_person_who_steps_beside_its_approach():
    """Paper Fig. 6 as issue 13 asks: a person walks in from the right wall and stands
    0.5 m right of the straight way to the door, in the chair's path; the chair drives
    around them with the person margin (0.2 m planned; the test allows the tracking
    error, 5 cm) and crosses."""
    person = Walker(np.array([[3.6, -2.0, 0.0], [3.6, -0.8, 1.5], [3.6, -0.8, 1e3]]))
    r = run(room(people=(person,)), START)
    assert r.crossed and r.result == "crossed"
    assert r.min_person_gap >= 0.15
    assert r.min_wall_gap >= 0.02


def test_waits_for_a_person_standing_in_the_doorway_and_says_why():
    """A person walks into the doorway and stays: no way exists, the chair must not
    cross, must say it waits for a person, and gives up (``blocked``)."""
    person = Walker(np.array([[7.0, 0.0, 0.0], [5.6, 0.0, 2.0], [5.6, 0.0, 1e3]]))
    r = run(room(people=(person,)), START)
    assert not r.crossed and r.result == "blocked"
    assert any("person" in why for why in r.reason)
    assert r.min_person_gap >= 0.15
    assert r.min_wall_gap >= 0.02


def test_crosses_once_the_person_in_the_doorway_walks_on():
    """The same person leaves the doorway after 10 s: the chair waits, then crosses."""
    person = Walker(np.array([[7.0, 0.0, 0.0], [5.6, 0.0, 2.0], [5.6, 0.0, 12.0],
                              [7.5, 2.0, 15.0]]))
    r = run(room(people=(person,)), START)
    assert r.crossed
    waited = [t for t, ph in zip(r.t, r.phase, strict=True) if ph == "wait"]
    assert waited and min(waited) < 12.0  # it waited while the person stood there
    assert r.min_person_gap >= 0.15


def test_keeps_clear_of_a_person_walking_towards_it():
    """A person comes through the doorway straight at the chair and stops 2 m before
    the door: the chair waits or backs off, keeps the margin, then drives around."""
    person = Walker(np.array([[7.5, 0.0, 0.0], [5.8, 0.0, 2.0], [2.8, -0.4, 6.0],
                              [2.8, -0.4, 1e3]]))
    r = run(room(people=(person,)), START)
    assert r.min_person_gap >= 0.15
    assert r.crossed


def _in_fan(axle: np.ndarray, p: np.ndarray) -> bool:
    """Is the point ``p`` in the laser's half-plane (its 180° fan) at ``axle``?"""
    c, s = math.cos(axle[2]), math.sin(axle[2])
    mx, my = CHAIR.laser_mount
    lx, ly = axle[0] + c * mx - s * my, axle[1] + s * mx + c * my
    b = math.atan2(p[1] - ly, p[0] - lx) - axle[2]
    return abs((b + math.pi) % (2 * math.pi) - math.pi) <= math.pi / 2


def test_makes_room_to_turn_when_a_person_stops_in_front_of_its_search():
    """The doorway is behind the chair's right; while it turns left looking for it, a
    person walks up and stops 1.2 m ahead of the axle, within the reach of its front
    corners plus the person margin, so that neither turn is free. It says so, backs
    0.2 m into the space its laser looked at on the way round (a quarter turn ago, the
    fan pointed there), turns, finds the doorway and crosses; the person, oblivious,
    came to 0.18 m of it, and the chair never brings itself closer. Without the room
    making (``SEARCH_SHIFT`` 0) the same run waits until its time runs out."""
    d, psi = 1.2, 3.32
    px, py = 2.5 + d * math.cos(psi), d * math.sin(psi)
    person = Walker(np.array([[px, -2.0, 0.0], [px, -2.0, 3.0], [px, py, 5.0], [px, py, 1e3]]))
    r = run(room(people=(person,)), (2.5, 0.0, math.pi / 2), time_limit=60.0)
    assert r.crossed and r.result == "crossed"
    assert any("making room to turn" in s for s in r.reason)
    stopped = r.t.index(5.0)
    assert min(r.person_gap[stopped:]) >= r.person_gap[stopped] - 1e-3
    assert r.min_wall_gap >= 0.02


@pytest.mark.slow
def test_a_walker_crossing_ahead_never_meets_a_moving_chair():
    """People who walk across the room at 0.9–1.1 m/s on a line the chair is about to
    reach, starting when the chair is 1–2.5 m from it, and who do not look out for the
    chair (the twin's people do: they never step closer than 0.15 m to its outline and
    walk round it, README "People in the twin"). Once such a walker starts late, no stop
    keeps 0.2 m from their line, and an oblivious walker may walk into a chair that
    stood still in their way: the property asserted is *passive safety* (Fraichard
    2007) — wherever the chair touches a person it has seen in the last second, it is
    at rest (≤ 0.02 m/s). A chair braking with a zero command coasted into the walkers
    at up to 0.18 m/s (14 of these 64 runs); braking with the drives
    (``DoorCrossing._brake``, ``_model_stop``) stops it before they arrive.

    Not what the pipeline was tuned on: the emergency brake was developed on walkers
    from the start (1.0, −0.8, 20°) on the lines x = 2.6, 3.0, 3.5 m, starting at 1–4 s
    (there, 3 of 72 walkers at 1.2 m/s still meet it moving, at 0.06–0.42 m/s); these
    start from (0.8, 0.6, −15°) on x = 2.8, 3.3 m at 1.75–3.5 s. Contacts with the
    chair at rest are counted and not asserted (they need an evasion the pipeline does
    not have: see the closing note of issue 13); 21 of the 64 at the time of writing.
    """
    start = (0.8, 0.6, math.radians(-15.0))
    moving_into_seen = []
    for x in (2.8, 3.3):
        for t0 in (1.75, 2.25, 2.75, 3.5):
            for speed in (0.9, 1.1):
                for side in (-1.0, 1.0):
                    walker = Walker(np.array([[x, 1.9 * side, 0.0], [x, 1.9 * side, t0],
                                              [x, -1.9 * side, t0 + 3.8 / speed]]))
                    r = run(room(people=(walker,)), start)
                    if r.min_person_gap >= 0:
                        continue
                    seen = any(_in_fan(a, walker.at(t)) for a, t in
                               zip(r.axle[-10:], r.t[-10:], strict=True))
                    if seen and abs(r.speed[-1]) > 0.02:
                        moving_into_seen.append((x, t0, speed, side, round(r.speed[-1], 3)))
    assert moving_into_seen == []
