"""Commands in continuous time, real containers, time sources (issue 12 items 1, 2, 4).

Bags come from the independent simulator in ``identification_bags`` (scipy's solve_ivp of
the θ model, rosbags' writer), never from the twin or the identification code.
"""

from __future__ import annotations

import numpy as np
import pytest
from identification_bags import BagSpec, record, simulate, write_ros1_bag

from wheelchair_twin.identification.api import identify
from wheelchair_twin.identification.grid import build_grid
from wheelchair_twin.identification.logs import Segment, read_log
from wheelchair_twin.identification.model import predict, shoot
from wheelchair_twin.pipeline.cli.main import main
from wheelchair_twin.twin.dynamics import THETA_125KG

LINEAR = np.array([0.4, 0.03, 0.0, 1.0, 0.0, 1.0])  # θ3 = θ5 = 0: two first-order lags


def _first_order(t, steps, J, k):
    """Exact response from rest of J ẏ + k y = c(t), c piecewise constant (t_i, c_i)."""
    y = np.zeros_like(t)
    for (t_i, dc) in steps:
        on = t > t_i
        y[on] += dc / k * (1.0 - np.exp(-k * (t[on] - t_i) / J))
    return y


def test_a_command_acts_from_its_own_stamp_between_measurements():
    """Odometry every 0.1 s, commands at 0.037 s and 0.262 s: the model switches there
    (the old reader held each command from the *next* measurement on)."""
    t = np.arange(0.0, 1.0, 0.1)
    cmd = (np.array([0.0, 0.037, 0.262]), np.array([0.0, 0.5, -0.2]),
           np.array([0.0, 0.3, 0.1]))
    seg = Segment(t, np.zeros(t.size), np.zeros(t.size), np.zeros(t.size),
                  np.zeros(t.size), cmd=cmd)
    for delay in (0.0, 0.05):
        grid = build_grid([seg], 0.0, delay)
        tk = t[grid.kept[0]:]
        assert tk[0] >= delay  # nothing is known of the drive before the first command
        u = _first_order(tk, [(0.037 + delay, 0.5), (0.262 + delay, -0.7)], 0.4, 1.0)
        w = _first_order(tk, [(0.037 + delay, 0.3), (0.262 + delay, -0.2)], 0.03, 1.0)
        y = predict(grid, shoot(LINEAR, grid, np.array([u[0], w[0]]), h=1e-3))
        np.testing.assert_allclose(y[:, 0], u, atol=1e-10)
        np.testing.assert_allclose(y[:, 1], w, atol=1e-9)


def test_encoder_window_is_the_mean_over_the_window():
    t = np.arange(0.0, 1.0, 0.05)
    cmd = (np.array([-1.0, 0.011]), np.array([0.0, 1.0]), np.array([0.0, 1.0]))  # at rest
    seg = Segment(t, np.zeros(t.size), np.zeros(t.size), np.zeros(t.size),
                  np.zeros(t.size), cmd=cmd)
    grid = build_grid([seg], 0.02, 0.0)
    y = predict(grid, shoot(LINEAR, grid, np.zeros(2), h=1e-3))

    def integral(a, b, t_i=0.011, J=0.4, k=1.0):  # ∫_a^b of the step response from t_i
        a, b = max(a, t_i), max(b, t_i)
        return ((b - a) - J / k * (np.exp(-k * (a - t_i) / J) - np.exp(-k * (b - t_i) / J))
                ) / k

    expect = [integral(tk - 0.02, tk) / 0.02 for tk in t[grid.kept[0]:]]
    np.testing.assert_allclose(y[:, 0], expect, atol=1e-11)


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    """One 60 s recording (odometry 50 Hz, commands 20 Hz, 2 ms jitter, 3 % drops, the
    first command 1.3 s late, a 0.1 s delay) in every container."""
    d = tmp_path_factory.mktemp("bags")
    spec = BagSpec(duration=60.0, delay=0.1, jitter=0.002, drop=0.03, first_cmd=1.3,
                   odom_phase=0.013, cmd_phase=0.007, seed=5)
    rec = simulate(THETA_125KG, spec)
    from identification_bags import write_bag

    out = {"rec": rec, "spec": spec}
    out["mcap"] = write_bag(d / "mcap", rec, spec)
    out["sqlite3"] = write_bag(d / "sqlite3", rec, spec.with_(storage="sqlite3"))
    out["split"] = write_bag(d / "split", rec, spec.with_(split=True))
    out["ros1"] = write_ros1_bag(d / "run.bag", rec, spec)
    out["file"] = sorted((d / "mcap").glob("*.mcap"))[0]
    out["db3"] = sorted((d / "sqlite3").glob("*.db3"))[0]
    return out


@pytest.mark.parametrize("kind", ["mcap", "sqlite3", "split", "ros1", "file", "db3"])
def test_every_container_reads_the_same_recording(bags, kind):
    rec = bags["rec"]
    exp = read_log(bags[kind])
    assert exp.time_source == {"/cmd_vel": "log_time", "/odom": "header.stamp"}
    seg = exp.segments[0]
    assert len(exp.segments) == 1  # dropped odometry does not split a bag
    t_cmd, u_cmd, _ = seg.commands()
    # times from the first stamp; the odometry from its header stamps
    origin = min(rec.cmd_t[0], rec.odom_t[0])
    np.testing.assert_allclose(t_cmd, rec.cmd_t - origin, atol=2e-9)
    np.testing.assert_array_equal(u_cmd, rec.cmd_u)
    keep = rec.odom_t >= rec.cmd_t[0]  # measurements before the first command are dropped
    np.testing.assert_allclose(seg.t, rec.odom_t[keep] - origin, atol=2e-9)
    np.testing.assert_array_equal(seg.u, rec.u[keep])


def test_time_source_log_uses_the_recorders_clock(bags):
    rec = bags["rec"]
    exp = read_log(bags["mcap"], time_source="log")
    assert exp.time_source == {"/cmd_vel": "log_time", "/odom": "log_time"}
    origin = min(rec.cmd_t[0], rec.odom_log_t[0])
    keep = rec.odom_log_t >= rec.cmd_t[0]
    np.testing.assert_allclose(exp.segments[0].t, rec.odom_log_t[keep] - origin, atol=2e-9)
    with pytest.raises(Exception, match="has no header stamp"):
        read_log(bags["mcap"], time_source="header")


def test_missing_topics_are_listed(capsys, bags):
    rc = main(["identify", str(bags["sqlite3"]), "--odom-topic", "/wheel_odom"])
    err = capsys.readouterr().err
    assert rc == 2 and "topic /wheel_odom" in err
    assert "/cmd_vel (geometry_msgs/msg/Twist)" in err and "/odom (nav_msgs/msg/Odometry)" in err


def test_a_folder_that_is_not_a_bag(capsys, tmp_path):
    (tmp_path / "notabag").mkdir()
    assert main(["identify", str(tmp_path / "notabag")]) == 2
    assert "without metadata.yaml" in capsys.readouterr().err


def test_asynchronous_bag_identifies_theta_and_its_delay(capsys, bags, tmp_path):
    """The whole path, fast: θ1, θ4, θ6 within 1 %, θ3, θ5 ± 0.002, the 0.1 s delay
    within 2 ms, and the delay printed and in the JSON."""
    out = tmp_path / "theta.json"
    assert main(["identify", str(bags["sqlite3"]), "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "input delay: 100" in printed and "(estimated" in printed
    assert "times: " in printed and "/odom header.stamp" in printed
    import json

    data = json.loads(out.read_text())
    assert data["delay"]["source"] == "estimated"
    assert data["delay"]["seconds"] == pytest.approx(0.1, abs=0.002)
    lo, hi = data["delay"]["ci95"]
    assert lo < 0.1 < hi
    theta = np.array(data["theta"])
    rel = np.abs(theta - THETA_125KG) / THETA_125KG
    assert rel[[0, 3, 5]].max() < 0.01 and np.abs(theta - THETA_125KG)[[2, 4]].max() < 0.002
    # the delay given is the delay used
    res = identify([bags["mcap"]], delay=0.1)
    assert res.delay == 0.1 and res.delay_source == "argument" and res.delay_ci95 is None


def test_twin_logs_record_window_and_delay_and_identify_uses_them(tmp_path):
    from wheelchair_twin.twin.excite import run_excitation
    from wheelchair_twin.twin.scenario import load

    sc = load("open-room")
    for name in ("run.csv", "run.mcap"):
        log = run_excitation(sc, tmp_path / name, duration=20.0, seed=1)
        exp = read_log(log)
        assert exp.window == pytest.approx(0.02) and exp.delay == 0.0
        assert exp.encoder_step == pytest.approx(0.002)
        res = identify([log], holdout=0.0)
        assert res.window == pytest.approx(0.02) and res.window_source == "log"
        assert res.encoder_step == pytest.approx(0.002)
        assert res.delay == 0.0 and res.delay_source == "log"


def test_dropped_commands_and_a_late_first_command(tmp_path):
    """10 % of the commands dropped (they hold longer, as on the chair), the first one at
    5 s: measurements before it are dropped, θ still within the targets."""
    spec = BagSpec(duration=90.0, odom_hz=25.0, cmd_hz=15.0, drop=0.1, first_cmd=5.0,
                   jitter=0.003, seed=8, storage="sqlite3")
    path, rec = record(tmp_path / "drops", THETA_125KG, spec)
    res = identify([path])
    assert res.ok, res.problems
    assert res.segments[0]["t_start"] >= rec.cmd_t[0] - min(rec.cmd_t[0], rec.odom_t[0])
    rel = np.abs(res.theta - THETA_125KG) / THETA_125KG
    assert rel[[0, 3, 5]].max() < 0.01 and np.abs(res.theta - THETA_125KG)[[2, 4]].max() < 0.002
