"""Judging a run against the doorway it went through, found from the room's geometry
(issue 14, item 3): on generated rooms (plain and cluttered; rules tuned on seeds 0…59,
asserted on 100…199) the doorway found along a path through a declared doorway is that
doorway; paths that stop short of it or wander past furniture find none (one that ends
inside the door's wall still can: a strict xfail); in a user room without ``[door]``
the chair searches, crosses, and ``run`` says which doorway — hand-checked against
``tests/data/rooms/degrees.xml``."""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest
from paths import DATA

from wheelchair_twin.pipeline.cli.main import main
from wheelchair_twin.pipeline.evaluation.metrics import Sample, judged_door
from wheelchair_twin.pipeline.evaluation.passage import doorway_crossed
from wheelchair_twin.twin.clutter import Clutter
from wheelchair_twin.twin.scenario import random_scenario
from wheelchair_twin.twin.sim import Twin

CHAIR_WIDTH = 0.62
ALL = Clutter(furniture=1.0, recess=1.0, wide_opening=1.0, rotate=1.0, thick_walls=1.0,
              second_door=1.0)


def _through(start, door, before=1.0, beyond=1.4, step=0.05) -> np.ndarray:
    """A path from the start to ``before`` m in front of the doorway's middle, then
    straight through it to ``beyond`` m past its far face (one point every ``step``)."""
    p0 = np.asarray(start[:2], float)
    p1 = door.midpoint - before * door.normal
    p2 = door.midpoint + (door.wall_thickness + beyond) * door.normal
    legs = [np.linspace(a, b, max(2, int(np.hypot(*(b - a)) / step)))
            for a, b in ((p0, p1), (p1, p2))]
    return np.vstack([legs[0], legs[1][1:]])


def _same_door(found, want, tol=1e-6):
    assert found is not None
    np.testing.assert_allclose(found.jambs, want.jambs, atol=tol)
    np.testing.assert_allclose(found.normal, want.normal, atol=tol)
    assert found.wall_thickness == pytest.approx(want.wall_thickness, abs=tol)


@pytest.mark.parametrize("seeds", [range(100, 130), pytest.param(range(130, 200),
                                                                 marks=pytest.mark.slow)])
@pytest.mark.parametrize("clutter", [None, ALL], ids=["plain", "cluttered"])
def test_the_doorway_found_along_a_path_is_the_declared_one(clutter, seeds):
    """Rules tuned on seeds 0…59 (the ``opens up`` rule on 17 and 37); asserted on the
    held-out seeds 100…199 (200 doorways when cluttered; 130…199 are slow)."""
    for seed in seeds:
        sc = random_scenario(seed, clutter=clutter)
        sections = Twin(sc, seed=0).obstacle_sections()
        for door in sc.doorways():
            _same_door(doorway_crossed(sections, _through(sc.start, door), CHAIR_WIDTH), door)


def test_no_doorway_short_of_the_door_or_past_furniture():
    """Held-out seeds 100…149 (seed 25 of the tuning range does find one: a cabinet and a
    side wall in front of the door read as a doorway)."""
    for seed in range(100, 150):
        sc = random_scenario(seed, clutter=ALL)
        sections = Twin(sc, seed=0).obstacle_sections()
        d = sc.door
        short = _through(sc.start, d, beyond=-d.wall_thickness - 0.3)  # stops before it
        assert doorway_crossed(sections, short, CHAIR_WIDTH) is None, seed
        # from piece to piece of furniture, passing beside each, inside the room's
        # interior (a rectangle: never through a doorway)
        r = sc.room
        beside = [np.clip([b.x + math.copysign(b.sx + 0.45, r.width / 2 - b.x), b.y], 0.4,
                          [r.width - 0.4, r.depth - 0.4]) for b in r.furniture]
        pts = [sc.start[:2]] + [r.to_world(p) for p in beside]
        wander = np.vstack([np.linspace(a, b, 40) for a, b in zip(pts[:-1], pts[1:],
                                                                   strict=True)])
        assert doorway_crossed(sections, wander, CHAIR_WIDTH) is None, seed


@pytest.mark.xfail(strict=True, reason="known: a path that ends inside the door's wall, "
                   "having passed a cabinet-to-wall gap in front of the door, is judged to "
                   "have gone through that gap (21 of seeds 0…199, e.g. 104); the gap "
                   "separates start from end like a doorway and opens up on both sides")
def test_no_doorway_for_a_path_that_ends_inside_the_wall():
    for seed in range(100, 200):
        sc = random_scenario(seed, clutter=ALL)
        sections = Twin(sc, seed=0).obstacle_sections()
        d = sc.door
        inside = _through(sc.start, d, beyond=-d.wall_thickness / 2)
        assert doorway_crossed(sections, inside, CHAIR_WIDTH) is None, seed


def _samples(path, psi):
    return [Sample(0.1 * k, np.array([*p, psi]), p, 0.0, 0.0, (), 1.0, "done", 0.0, 0.0)
            for k, p in enumerate(path)]


def test_of_two_declared_doorways_the_run_is_judged_on_the_one_it_went_through():
    chair = Twin(random_scenario(0), seed=0).chair
    n = 0
    for seed in range(40):
        sc = random_scenario(seed, clutter=Clutter(second_door=1.0))
        doors = sc.doorways()
        if len(doors) < 2:
            continue
        n += 1
        for door in doors:
            path = _through(sc.start, door)
            psi = math.atan2(door.normal[1], door.normal[0])
            assert judged_door(_samples(path, psi), doors, {}, chair) is door
    assert n >= 25


ROOM = DATA / "rooms" / "degrees.xml"
TURN = math.radians(30.0)


def _world(p) -> np.ndarray:
    c, s = math.cos(TURN), math.sin(TURN)
    return np.array([[c, -s], [s, c]]) @ np.asarray(p, float)


def test_a_doorless_user_room_in_degrees_is_crossed_and_the_doorway_reported(tmp_path, capsys):
    """The acceptance case of issue 14: a room turned by 30° in degrees (the MJCF
    default), no [door]; the chair finds the doorway, crosses it, and says where."""
    shutil.copy(ROOM, tmp_path / "room.xml")
    x, y = (float(v) for v in _world([2.0, 1.5]))
    (tmp_path / "scenario.toml").write_text(
        f'name = "turned"\n[room]\nmjcf = "room.xml"\n[start]\nx = {x!r}\ny = {y!r}\n'
        "psi_deg = 120.0\n")
    out = tmp_path / "run.json"
    code = main(["run", str(tmp_path / "scenario.toml"), "--json", str(out), "-q"])
    err = capsys.readouterr()
    assert code == 0, err
    m = json.loads(out.read_text())
    assert m["crossed"] and not m["collision"] and m["result"] == "crossed"
    mid = _world([2.0, 5.0])  # the doorway's middle on the wall's inner face, 0.9 m wide
    np.testing.assert_allclose(m["doorway_xy"], mid, atol=1e-6)
    assert m["doorway_width_m"] == pytest.approx(0.9, abs=1e-6)
    assert np.hypot(*(np.array(m["doorway_estimate_xy"]) - mid)) < 0.1
    assert m["doorway_estimate_width_m"] == pytest.approx(0.9, abs=0.1)
    assert "doorway" in err.err or "doorway" in err.out


def test_a_doorless_user_room_the_chair_cannot_leave_is_not_crossed(tmp_path):
    """The same room with its doorway walled up: the chair finds no doorway."""
    text = ROOM.read_text().replace(
        '<geom name="door_wall_b"',
        '<geom name="plug" class="wall" size="0.45 0.06 0.6" pos="2 5.06 0.6"/>\n'
        '      <geom name="door_wall_b"')
    (tmp_path / "room.xml").write_text(text)
    x, y = (float(v) for v in _world([2.0, 1.5]))
    (tmp_path / "s.toml").write_text(f'time_limit = 40.0\n[room]\nmjcf = "room.xml"\n'
                                     f"[start]\nx = {x!r}\ny = {y!r}\npsi_deg = 120.0\n")
    out = tmp_path / "run.json"
    code = main(["run", str(tmp_path / "s.toml"), "--json", str(out), "-q"])
    m = json.loads(out.read_text())
    assert code == 1
    assert not m["crossed"] and m["doorway_xy"] is None
