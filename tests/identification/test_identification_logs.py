"""Log readers (identification/logs.py): ZOH alignment, gaps, CSV/MCAP round trip."""

from __future__ import annotations

import numpy as np
import pytest
from mcap_ros2.writer import Writer

from wheelchair_twin.identification.logs import (
    read_csv,
    read_log,
    read_mcap,
    split_gaps,
    split_holdout,
    zoh_align,
)
from wheelchair_twin.identification.simulate import simulated_log, write_log
from wheelchair_twin.twin.dynamics import THETA_125KG
from wheelchair_twin.twin.logs import (
    ODOMETRY_MSGDEF,
    TWIST_MSGDEF,
    TWIST_STAMPED_MSGDEF,
    stamp,
    to_ns,
)


def write_bag(path, cmds, odoms, *, cmd_topic="/cmd_vel", odom_topic="/odom",
              stamped=False, extra_topics=()):
    """A hand-made bag: ``cmds``/``odoms`` are (t, u, w) with their own time stamps."""
    with open(path, "wb") as fh, Writer(fh) as w:
        if stamped:
            sc = w.register_msgdef("geometry_msgs/msg/TwistStamped", TWIST_STAMPED_MSGDEF)
        else:
            sc = w.register_msgdef("geometry_msgs/msg/Twist", TWIST_MSGDEF)
        so = w.register_msgdef("nav_msgs/msg/Odometry", ODOMETRY_MSGDEF)
        for t, u, om in cmds:
            tw = {"linear": {"x": u}, "angular": {"z": om}}
            msg = {"header": {"stamp": stamp(t)}, "twist": tw} if stamped else tw
            w.write_message(cmd_topic, sc, msg, log_time=to_ns(t))
        for t, u, om in odoms:
            msg = {"header": {"stamp": stamp(t), "frame_id": "odom"},
                   "twist": {"twist": {"linear": {"x": u}, "angular": {"z": om}}}}
            w.write_message(odom_topic, so, msg, log_time=to_ns(t))
        for topic in extra_topics:
            w.write_message(topic, sc, {"linear": {"x": 0.0}} if not stamped else {},
                            log_time=0)


def test_zoh_align_holds_last_command():
    t_cmd = np.array([0.05, 0.25, 0.25, 0.31])
    u_cmd = np.array([1.0, 2.0, 3.0, 4.0])
    w_cmd = -u_cmd
    t_meas = np.array([0.0, 0.1, 0.2, 0.25, 0.3, 0.4])
    u, w, ok = zoh_align(t_cmd, u_cmd, w_cmd, t_meas)
    assert ok.tolist() == [False, True, True, True, True, True]
    # at 0.25 two commands share the stamp: the later one (3.0) holds
    assert u[ok].tolist() == [1.0, 1.0, 3.0, 3.0, 4.0]
    assert w[ok].tolist() == [-1.0, -1.0, -3.0, -3.0, -4.0]


def test_split_gaps():
    t = np.r_[np.arange(10) * 0.1, 5.0 + np.arange(10) * 0.1, 9.0 + np.arange(5) * 0.1]
    sl = split_gaps(t, 3.0)
    assert [(s.start, s.stop) for s in sl] == [(0, 10), (10, 20), (20, 25)]
    # a step of 2.9 × median is not a gap
    t2 = np.r_[np.arange(10) * 0.1, 0.9 + 0.29 + np.arange(10) * 0.1]
    assert len(split_gaps(t2, 3.0)) == 1


def test_csv_gap_splits_segments_without_interpolating(tmp_path):
    path = tmp_path / "gap.csv"
    t = np.r_[np.arange(30) * 0.1, 10.0 + np.arange(40) * 0.1]
    rows = ["t,u_ref,w_ref,u,w,extra"]
    rows += [f"{float(x)!r},{k * 0.01!r},0.5,{k * 0.02!r},0.1,7" for k, x in enumerate(t)]
    path.write_text("\n".join(rows) + "\n")
    exp = read_csv(path)
    assert [len(s) for s in exp.segments] == [30, 40]
    assert exp.segments[1].t[0] == pytest.approx(10.0)
    assert exp.segments[0].u[-1] == pytest.approx(29 * 0.02)
    assert exp.segments[1].u[0] == pytest.approx(30 * 0.02)
    assert all(s.source == str(path) for s in exp.segments)


def test_mcap_commands_at_other_times_are_zero_order_held(tmp_path):
    path = tmp_path / "async.mcap"
    # commands at 0.03 + 0.25 k (slower, offset), odometry every 0.1 s from 0
    cmds = [(0.03 + 0.25 * k, 0.1 * k, -0.05 * k) for k in range(20)]
    odoms = [(0.1 * k, 0.01 * k, 0.02 * k) for k in range(50)]
    write_bag(path, cmds, odoms)
    exp = read_mcap(path)
    seg = exp.segments[0]
    assert seg.t[0] == pytest.approx(0.1)  # the measurement at 0 precedes all commands
    assert len(seg) == 49
    for k, t in enumerate(seg.t):
        j = int(np.floor((t - 0.03) / 0.25 + 1e-9))
        assert seg.u_ref[k] == pytest.approx(0.1 * j), t
        assert seg.w_ref[k] == pytest.approx(-0.05 * j), t
    np.testing.assert_allclose(seg.u, 0.01 * np.arange(1, 50))


def test_mcap_twist_stamped_and_topic_names(tmp_path):
    path = tmp_path / "stamped.mcap"
    cmds = [(0.1 * k, 0.3, 0.2) for k in range(30)]
    odoms = [(0.1 * k, 0.25, 0.15) for k in range(30)]
    write_bag(path, cmds, odoms, cmd_topic="/chair/cmd", odom_topic="/chair/odom",
              stamped=True)
    exp = read_log(path, cmd_topic="/chair/cmd", odom_topic="/chair/odom")
    seg = exp.segments[0]
    assert len(seg) == 30
    assert np.all(seg.u_ref == 0.3) and np.all(seg.w == 0.15)


def test_csv_mcap_round_trip(tmp_path):
    seg, _ = simulated_log(THETA_125KG, duration=20.0, seed=3)
    write_log(tmp_path / "a.csv", seg)
    write_log(tmp_path / "a.mcap", seg)
    a = read_log(tmp_path / "a.csv").segments
    b = read_log(tmp_path / "a.mcap").segments
    assert len(a) == len(b) == 1
    for s in (a[0], b[0]):
        np.testing.assert_allclose(s.t, seg.t, atol=1e-9)
        np.testing.assert_array_equal(s.u_ref, seg.u_ref)
        np.testing.assert_array_equal(s.w_ref, seg.w_ref)
        np.testing.assert_array_equal(s.u, seg.u)
        np.testing.assert_array_equal(s.w, seg.w)


def test_holdout_takes_the_end_of_each_file():
    seg, _ = simulated_log(THETA_125KG, duration=10.0, seed=0)
    from wheelchair_twin.identification.logs import Experiment
    exps = [Experiment("a", [seg.slice(slice(0, 60)), seg.slice(slice(70, 100), 1)]),
            Experiment("b", [seg])]
    fit, held = split_holdout(exps, 0.2)
    # file a spans 0…9.9 s: cut at 7.92 s, inside its second segment
    assert [len(s) for s in fit] == [60, 10, 80]
    assert [len(s) for s in held] == [20, 20]
    assert all(s.t[0] >= 7.92 for s in held[:1])
    assert max(s.t[-1] for s in fit[:2]) < 7.92
