"""Scenario files: presets, user rooms, and every bad input a user can hand over."""

import math

import numpy as np
import pytest
from paths import DATA

from wheelchair_twin.pipeline.cli.main import main
from wheelchair_twin.twin.scenario import load, preset_names, random_scenario
from wheelchair_twin.twin.sim import Twin


def test_presets_are_there_and_build():
    names = preset_names()
    for expected in ("door-left", "door-middle", "door-right", "door-person", "open-room",
                     "door-cluttered"):
        assert expected in names
    for name in names:
        sc = load(name)
        tw = Twin(sc, seed=0)
        assert tw.truth().clearance > 0.3  # the start pose is free


def test_dispositions_put_the_door_where_fig3_says():
    left, mid, right = (load(f"door-{d}").door for d in ("left", "middle", "right"))
    assert left.jambs[0][0] == pytest.approx(0.0)  # abuts the left side wall
    assert right.jambs[1][0] == pytest.approx(4.0)  # abuts the right side wall
    assert mid.midpoint[0] == pytest.approx(2.0)


def test_random_scenario_is_seeded_and_respects_ranges():
    a, b = random_scenario(7), random_scenario(7)
    np.testing.assert_array_equal(a.start, b.start)
    for seed in range(40):
        sc = random_scenario(seed)
        assert 0.8 <= sc.door.width <= 1.1
        d = np.linalg.norm(sc.door.midpoint - sc.start[:2])
        assert 2.0 - 1e-9 <= d <= 6.0 + 1e-9
        bearing = math.atan2(*(sc.door.midpoint - sc.start[:2])[::-1])
        off = math.remainder(sc.start[2] - bearing, 2 * math.pi)
        assert abs(off) <= math.radians(45) + 1e-9


@pytest.mark.parametrize("seed", [70461, 20159, 70004, 201, 20036])
def test_random_rooms_start_the_chair_clear_of_the_walls(seed):
    """The generator keeps the start footprint START_ROOM (0.1 m) from the walls by its
    own corner arithmetic; MuJoCo's geometry (the twin's clearance, mj_geomDistance)
    must agree. These seeds' starts were 5–62 mm from a wall before (70461: 5 mm, a
    comfort-criterion failure that the chair never caused)."""
    from wheelchair_twin.pipeline.sweeps.gains import ScenarioDistribution

    sc = ScenarioDistribution(person_probability=0.0, people=(0, 3)).scenario(seed)
    assert Twin(sc, seed=0).truth().clearance >= 0.1 - 1e-6


def test_user_mjcf_room_with_door_jambs(tmp_path):
    f = tmp_path / "mine.toml"
    f.write_text(f"""
[room]
mjcf = "{DATA / 'user_room.xml'}"
[door]
jambs = [[1.55, 5.0], [2.45, 5.0]]
[start]
x = 2.0
y = 1.5
""")
    sc = load(f)
    assert sc.door.width == pytest.approx(0.9)
    np.testing.assert_allclose(sc.door.normal, [0.0, 1.0])
    tw = Twin(sc, seed=0)
    scan = tw.scan()
    ahead = scan.ranges[85:96]  # through the doorway: nothing within 10 m
    assert np.isinf(ahead).all()
    assert np.isfinite(scan.ranges).sum() > 120  # it sees the user's walls


def _cli(capsys, *argv):
    code = main(list(argv))
    err = capsys.readouterr().err
    return code, err


BAD = {
    "not toml": ("x = = 1", "not valid TOML"),
    "missing start": ("[room]\ndoor_width = 0.9\n", "start"),
    "bad disposition": ('[room]\ndoor_width = 0.9\ndisposition = "up"\n[start]\nx=2\ny=1\n',
                        "room.disposition"),
    "door too wide": ("[room]\nwidth = 3\ndoor_width = 3.5\n[start]\nx=1\ny=1\n",
                      "room.door_width"),
    "string for number": ('[room]\ndoor_width = "wide"\n[start]\nx=2\ny=1\n', "room.door_width"),
    "unknown field": ("[room]\ndoor_width = 0.9\ncolour = 3\n[start]\nx=2\ny=1\n", "room.colour"),
    "start outside": ("[room]\ndoor_width = 0.9\n[start]\nx=-3\ny=1\n", "start"),
    "person rows": ("[room]\ndoor_width=0.9\n[start]\nx=2\ny=1\n[person]\nwaypoints=[[1,2]]\n",
                    "person.waypoints"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_malformed_scenario_is_exit_2_naming_file_and_field(tmp_path, capsys, case):
    text, field = BAD[case]
    f = tmp_path / "bad.toml"
    f.write_text(text)
    out = tmp_path / "log.csv"
    code, err = _cli(capsys, "excite", "--scenario", str(f), "--out", str(out), "--duration", "10")
    assert code == 2
    assert str(f) in err and field in err
    assert "Traceback" not in err
    assert not out.exists()


def test_unknown_preset_lists_the_presets(capsys, tmp_path):
    code, err = _cli(capsys, "excite", "--scenario", "door-upstairs", "--out",
                     str(tmp_path / "x.csv"))
    assert code == 2 and "door-upstairs" in err and "door-left" in err


def test_missing_mjcf_room(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text('[room]\nmjcf = "nowhere.xml"\n[door]\njambs=[[0,0],[1,0]]\n[start]\nx=0\ny=0\n')
    code, err = _cli(capsys, "excite", "--scenario", str(f), "--out", str(tmp_path / "x.csv"))
    assert code == 2 and "room.mjcf" in err and "nowhere.xml" in err


def test_broken_mjcf_room(tmp_path, capsys):
    room = tmp_path / "broken.xml"
    room.write_text("<mujoco><worldbody><geom type='box' size='1 1'</worldbody>")
    f = tmp_path / "s.toml"
    f.write_text(f'[room]\nmjcf = "{room}"\n[door]\njambs=[[0,0],[1,0]]\n[start]\nx=0\ny=0\n')
    code, err = _cli(capsys, "excite", "--scenario", str(f), "--out", str(tmp_path / "x.csv"))
    assert code == 2 and str(room) in err and "Traceback" not in err


def test_broken_chair_mjcf(tmp_path, capsys):
    chair = tmp_path / "chair.xml"
    chair.write_text("<mujoco><worldbody><body name='chair'/></worldbody></mujoco>")
    code, err = _cli(capsys, "excite", "--chair", str(chair), "--out", str(tmp_path / "x.csv"))
    assert code == 2 and "chair_root" in err
