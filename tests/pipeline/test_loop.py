"""The closed loop against the twin (issue 5): crossing, blocking, never reading truth."""

import copy
import dataclasses
import json
import math

import numpy as np
import pytest

from wheelchair_twin.pipeline.cli.main import main
from wheelchair_twin.pipeline.evaluation.run import run_scenario
from wheelchair_twin.pipeline.loop import DoorCrossing, LoopConfig, Phase
from wheelchair_twin.twin.scenario import PersonPath, load
from wheelchair_twin.twin.sim import Twin


def _check_crossed(m):
    assert m.result == "crossed", m
    assert m.crossed and not m.collision, m
    assert m.min_clearance_m > 0.0


def test_door_middle_crosses_with_slam():
    r = run_scenario(load("door-middle"), seed=1)
    _check_crossed(r.metrics)
    assert r.metrics.slam_error_at_door_m < 0.05
    assert r.metrics.slam_heading_error_at_door_deg < 2.0


def test_pipeline_never_reads_ground_truth(monkeypatch):
    tw = Twin(load("door-left"), seed=0)
    pipe = DoorCrossing(tw.chair, LoopConfig())
    obs = tw.reset()

    def forbidden(*_a, **_k):
        raise AssertionError("the pipeline read the ground truth")

    monkeypatch.setattr(Twin, "truth", forbidden)
    monkeypatch.setattr(Twin, "clearance", forbidden)
    for _ in range(60):
        obs = tw.step(*pipe.step(obs))
    assert pipe.started  # it found the door on its own


def test_a_door_blocked_for_good_stops_safely(tmp_path, capsys):
    sc = load("door-middle")
    # walks into the doorway once the chair has seen it, and stays there
    stand = np.array([[3.5, 6.5, 0.0], [3.5, 6.5, 1.0], [2.0, 5.1, 3.0], [2.0, 5.1, 1000.0]])
    sc = sc.with_(person=PersonPath(stand, 0.25), time_limit=60.0)
    cfg = LoopConfig(blocked_timeout=15.0)
    r = run_scenario(sc, seed=0, config=cfg)
    m = r.metrics
    assert m.result == "blocked" and m.blocked
    assert not m.collision and not m.crossed
    assert r.samples[-1].u == pytest.approx(0.0, abs=0.02)


def test_run_cli_writes_json_and_exit_code_0_when_crossed(tmp_path, capsys):
    out = tmp_path / "run.json"
    code = main(["run", "door-right", "--seed", "2", "--quiet", "--json", str(out)])
    printed = capsys.readouterr().out
    assert code == 0, printed
    doc = json.loads(out.read_text())
    for key in ("crossed", "collision", "min_clearance_m", "time_s", "rms_tracking_m",
                "peak_accel_mps2", "peak_jerk_mps3", "peak_yaw_accel_radps2", "theta_hat",
                "slam_error_at_door_m", "nees_mean"):
        assert key in doc
    assert doc["crossed"] is True and len(doc["theta_hat"]) == 6
    assert "crossed" in printed


def test_run_cli_exit_1_when_no_door(capsys):
    code = main(["run", "open-room", "--quiet"])
    assert code == 1
    assert "no door" in capsys.readouterr().out


def test_run_cli_bad_gains_file(tmp_path, capsys):
    g = tmp_path / "g.toml"
    g.write_text("[gains.mine]\nK1 = [1.0]\n")
    code = main(["run", "door-left", "--gains", str(g), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and str(g) in err and "gains.mine.K1" in err


def _same(a, b) -> bool:
    """Deep equality of configs: dataclasses field by field, arrays element by element."""
    if dataclasses.is_dataclass(a):
        return type(a) is type(b) and all(
            _same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and np.array_equal(a, b)
    return a == b


def test_the_loop_leaves_its_config_as_given():
    """The chair's build reaches the planner and the doorway detector through the loop's
    own copies; the caller's config (shared by a sweep's runs) is not written to."""
    cfg = LoopConfig()
    cfg.planner.chair_width, cfg.door = 0.5, dataclasses.replace(cfg.door, chair_width=0.5)
    before = copy.deepcopy(cfg)
    tw = Twin(load("door-left"), seed=0)
    pipe = DoorCrossing(tw.chair, cfg)
    obs = tw.reset()
    for _ in range(30):
        obs = tw.step(*pipe.step(obs))
    assert _same(cfg, before)
    assert pipe.planner.params.chair_width == tw.chair.width != 0.5
    assert pipe.planner.params.a == tw.chair.control_point
    assert pipe.door_params.chair_width == tw.chair.width


def test_phases_read_as_strings():
    r = run_scenario(load("door-left"), seed=3)
    phases = [s.phase for s in r.samples]
    assert phases[-1] == "done" and "track" in phases
    assert all(isinstance(p, Phase) for p in phases)
    assert {str(p) for p in phases} <= {"search", "track", "wait", "done"}
    assert json.dumps([Phase.WAIT, f"{Phase.TRACK}"]) == '["wait", "track"]'


def test_a_shared_config_gives_the_runs_of_fresh_ones():
    shared = LoopConfig()
    a = [run_scenario(load("door-left"), seed=s, config=shared).metrics.to_dict()
         for s in (3, 4)]
    b = [run_scenario(load("door-left"), seed=s, config=LoopConfig()).metrics.to_dict()
         for s in (3, 4)]
    assert a == b


def test_same_seed_same_run():
    a = run_scenario(load("door-left"), seed=3).metrics.to_dict()
    b = run_scenario(load("door-left"), seed=3).metrics.to_dict()
    assert a == b


@pytest.mark.slow
@pytest.mark.parametrize("preset", ["door-left", "door-middle", "door-right", "door-person",
                                    "door-cluttered"])
def test_presets_cross_for_20_seeds(preset):
    for seed in range(20):
        _check_crossed(run_scenario(load(preset), seed=seed).metrics)


#: random rooms that the loop, the planner and the controller were tuned on (their seeds)
TUNED_SEEDS = range(0, 200)
#: random rooms whose failures shaped the back-off (a back-off runs to its end, faces the
#: doorway's axis, turns only where the footprint is free; rooms 1044 and 1236 below)
EXAMINED_SEEDS = range(1000, 2000)
#: random rooms held out of all of that: the crossing tests below run on these
HELD_OUT_SEEDS = range(2000, 2200)


def _random_rooms(seeds: range):
    """(seed, metrics) of the issue's randomized rooms: door 0.8–1.1 m, all dispositions,
    start 2–6 m away, heading ±45°, a person in a third of them."""
    from wheelchair_twin.twin.scenario import random_scenario

    for seed in seeds:
        sc = random_scenario(seed, person_probability=1 / 3)
        yield seed, run_scenario(sc, seed=seed).metrics


@pytest.fixture(scope="module")
def random_rooms():
    """The 200 held-out rooms (seeds 2000–2199; tuning used 0–199, the back-off's
    design 1000–1999)."""
    assert not set(HELD_OUT_SEEDS) & (set(TUNED_SEEDS) | set(EXAMINED_SEEDS))
    return list(_random_rooms(HELD_OUT_SEEDS))


@pytest.mark.slow
def test_200_held_out_random_rooms_cross_without_collision(random_rooms):
    failures = [(seed, m.result) for seed, m in random_rooms if not m.crossed]
    assert not [seed for seed, m in random_rooms if m.collision]
    assert len(random_rooms) - len(failures) >= 196, failures


@pytest.mark.slow
def test_200_held_out_random_rooms_within_comfort_limits(random_rooms):
    from wheelchair_twin.pipeline.evaluation.comfort import ComfortLimits

    limits = ComfortLimits()
    over = [(seed, m.peak_accel_mps2, m.peak_jerk_mps3) for seed, m in random_rooms
            if m.crossed and (m.peak_accel_mps2 > limits.peak_accel_mps2
                              or m.peak_jerk_mps3 > limits.peak_jerk_mps3)]
    assert not over, over


@pytest.mark.slow
@pytest.mark.parametrize("fault", ["dropout", "slip", "pause"])
def test_faults_for_20_seeds(fault):
    from wheelchair_twin.twin.scenario import Box, SensorNoise

    base = load("door-middle")
    for seed in range(20):
        if fault == "dropout":
            sc = base.with_(noise=SensorNoise(dropout=0.10))
        elif fault == "slip":
            patch = Box(2.0, 3.2, 0.8, 0.6, friction=0.15)
            sc = base.with_(room=base.room.__class__(**{**base.room.__dict__,
                                                        "patches": (patch,)}))
        else:
            wp = np.array([[3.5, 6.2, 0.0], [2.0, 5.3, 3.0], [2.0, 5.3, 13.0],
                           [0.5, 6.5, 17.0]])
            sc = base.with_(person=PersonPath(wp, 0.22), time_limit=90.0)
        _check_crossed(run_scenario(sc, seed=seed).metrics)


def test_scenario_toml_can_switch_faults_on(tmp_path):
    f = tmp_path / "faults.toml"
    f.write_text("""
[room]
door_width = 0.9
patches = [{x = 2.0, y = 3.0, sx = 0.8, sy = 0.5, friction = 0.15}]
[start]
x = 2.0
y = 1.2
[sensor]
dropout = 0.1
[person]
waypoints = [[3.5, 6.2, 0.0], [2.0, 5.3, 3.0], [2.0, 5.3, 13.0], [0.5, 6.5, 17.0]]
""")
    sc = load(f)
    assert sc.noise.dropout == 0.1 and sc.room.patches[0].friction == 0.15
    assert math.isclose(sc.person.position(8.0)[1], 5.3)


def test_a_door_abutting_the_side_wall_is_approached_clear_of_the_wall():
    """Random room 195 (of the tuning set): a 0.81 m door abutting the side wall, 9.5 cm
    each side of the 0.62 m chair. The side wall runs beside the whole straight
    approach, as near as the jambs; the swept-footprint test holds it to the jamb
    margin over the doorway's passage (footprint.passage_depth), so the first plan
    passes and the chair crosses without ever stopping — neither nosing into the wall
    (which once took a back-off, turning towards the door) nor waiting for a plan that
    keeps the wall margin from a wall the doorway itself comes nearer than."""
    from wheelchair_twin.twin.scenario import random_scenario

    r = run_scenario(random_scenario(195, person_probability=1 / 3), seed=195)
    assert r.metrics.crossed and not r.metrics.collision, r.metrics.result
    assert not [s.t for s in r.samples if s.phase == "wait"]
    assert r.metrics.min_clearance_m > 0.02  # the jamb margin, in the twin's truth


def _backing(r):
    return [s for s in r.samples if s.u_ref < 0 and s.phase == "wait"]


@pytest.mark.xfail(strict=True, reason="issue 13: the chair now crosses room 1236, but its "
                   "swept-footprint test stops it before the doorway (h 0.4 m before the "
                   "door line, 0.13 rad off its axis), so the back-off is not inside the "
                   "doorway and turns towards the axis as designed; the case this test "
                   "describes needs another room")
def test_backing_off_inside_a_doorway_keeps_straight_and_crosses():
    """Random room 1236: the chair is in the doorway when a person crossing beyond it
    stops, waiting for the chair (people keep 15 cm from it), and the chair waits for the
    person. Its back-off makes room by backing straight out — the doorway's axis is
    straight ahead, and turning would swing the chair into a jamb (the back-off once
    turned towards the door's midpoint, by then behind it, and hit the wall) — the
    person walks on and the chair crosses."""
    from wheelchair_twin.twin.scenario import random_scenario

    r = run_scenario(random_scenario(1236, person_probability=1 / 3), seed=1236)
    assert r.metrics.crossed and not r.metrics.collision, r.metrics.result
    back = _backing(r)
    assert sum(-s.u for s in back) * 0.1 >= 0.3  # it backed off (most of) the 0.4 m
    psi = [s.axle[2] for s in back]
    assert max(psi) - min(psi) < 0.02  # rad: straight out of the doorway


def test_a_back_off_runs_to_its_end_and_lines_the_chair_up():
    """Random room 1044: a 0.80 m door abutting the side wall, reached at an angle; the
    front corner comes within the footprint margin of the side wall. The back-off, once
    begun, runs its full distance (it was cut short as soon as the footprint check
    cleared, and the chair crept on in stops and starts until the blockage timed out),
    turning the chair towards the doorway's axis, and the chair crosses. The blockage is
    at the start, so the back-off needs room behind the start: the default takes none as
    clear (the laser never saw it), and this chair is told 0.4 m (``start_room_behind``);
    with the default it waits and times out, safely."""
    from wheelchair_twin.twin.scenario import random_scenario

    r = run_scenario(random_scenario(1044, person_probability=1 / 3), seed=1044,
                     config=LoopConfig(start_room_behind=0.4))
    assert r.metrics.crossed and not r.metrics.collision, r.metrics.result
    back = _backing(r)
    assert sum(-s.u for s in back) * 0.1 >= 0.35
    assert any(abs(s.w_ref) > 0.05 for s in back)  # it turned where that was free


def test_no_back_off_into_what_the_laser_never_saw_behind_the_chair():
    """The chair starts with its rear 0.12 m from the back wall, which the laser (ahead
    only) has never seen, and a person walks from the doorway straight at it: a person
    coming towards the chair makes it back off, but only into space it drove through.
    It used to take the 0.4 m behind its start as clear and backed to 16 mm from the wall
    (below the 0.05 m wall margin and the 0.02 m of the comfort criterion)."""
    walker = PersonPath(np.array([[2.25, 5.6, 0.0], [2.25, 5.6, 1.0], [2.25, 1.9, 4.7],
                                  [2.25, 1.9, 40.0]]))
    sc = dataclasses.replace(load("door-person"), start=np.array([2.25, 0.37, math.pi / 2]),
                             people=(walker,))
    r = run_scenario(sc, seed=0)
    assert not r.metrics.collision
    assert r.metrics.min_clearance_m >= 0.1, r.metrics.min_clearance_m
