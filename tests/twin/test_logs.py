"""Log writers (twin/logs.py): CSV columns, MCAP topics and types, atomicity, and the
encoder model behind the odometry's covariances (a whole run's bag: tests/pipeline/
test_bags.py)."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from wheelchair_twin.twin.errors import InputError
from wheelchair_twin.twin.logs import DEFAULT_START_TIME, TRUTH_COLUMNS, LogWriter, Rig
from wheelchair_twin.twin.observation import Encoders, GroundTruth, Scan


def _enc(t: float, u: float, w: float) -> Encoders:
    return Encoders(t, np.array([10, -3], np.int64), 4096, u, w, 0.01)


def _scan(t: float) -> Scan:
    angles = np.deg2rad(np.arange(-90, 91, 1.0))
    ranges = np.full(angles.size, 3.0)
    ranges[5] = np.inf
    ranges[7] = np.nan
    return Scan(t, ranges, angles, 10.0)


def _truth(t: float) -> GroundTruth:
    return GroundTruth(t, np.array([1.0 + t, 2.0, 0.1 * t]), np.zeros(2), 0.4, 0.1,
                       np.zeros(2))


def _write(path, n=20, **kw):
    with LogWriter(path, **kw) as log:
        for k in range(n):
            t = 0.1 * k
            log.write(t, 0.5 + 0.01 * k, -0.2, _enc(t, 0.4, 0.1), _scan(t), _truth(t))


def _read_mcap(path):
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        out: dict[str, list] = {}
        for schema, channel, message, msg in reader.iter_decoded_messages():
            out.setdefault(channel.topic, []).append((schema.name, message.log_time, msg))
    return out


def test_csv_header_and_values(tmp_path):
    path = tmp_path / "run.csv"
    _write(path, extra_columns=TRUTH_COLUMNS + ("note",))
    rows = list(csv.reader(path.open()))
    assert rows[0] == ["t", "u_ref", "w_ref", "u", "w", *TRUTH_COLUMNS, "note",
                       "encoder_window"]
    assert len(rows) == 21
    last = rows[-1]
    assert float(last[0]) == pytest.approx(1.9)
    assert float(last[1]) == pytest.approx(0.69)
    assert [float(v) for v in last[2:5]] == [-0.2, 0.4, 0.1]
    assert float(last[5]) == pytest.approx(2.9)  # truth_x
    assert float(last[7]) == pytest.approx(0.19)  # truth_psi
    assert last[-2] == ""  # extra column without a value
    assert float(last[-1]) == 0.01  # the encoders' window, on every row


def test_every_log_records_its_encoder_window(tmp_path):
    """CSV: the encoder_window column; MCAP: metadata record wheelchair_twin (with what the
    caller adds), both from the encoders written."""
    _write(tmp_path / "run.mcap", metadata={"input_delay": 0.0})
    with open(tmp_path / "run.mcap", "rb") as fh:
        meta = [(r.name, r.metadata) for r in make_reader(fh).iter_metadata()]
    assert len(meta) == 1 and meta[0][0] == "wheelchair_twin"
    facts = meta[0][1]
    assert facts["input_delay"] == "0.0" and facts["encoder_window"] == "0.01"
    assert facts["start_time"] == str(DEFAULT_START_TIME * 10**9)
    assert set(facts) == {"input_delay", "encoder_window", "start_time", "version"}
    _write(tmp_path / "run.csv")
    rows = list(csv.reader((tmp_path / "run.csv").open()))
    assert rows[0][-1] == "encoder_window" and {r[-1] for r in rows[1:]} == {"0.01"}


def test_mcap_topics_types_and_stamps(tmp_path):
    """Without a rig: commands, velocity dead reckoning, scans, truth and their TF."""
    path = tmp_path / "run.mcap"
    _write(path, start_time=0)
    msgs = _read_mcap(path)
    assert {k: v[0][0] for k, v in msgs.items()} == {
        "/cmd_vel": "geometry_msgs/msg/Twist",
        "/odom": "nav_msgs/msg/Odometry",
        "/scan": "sensor_msgs/msg/LaserScan",
        "/ground_truth/odom": "nav_msgs/msg/Odometry",
        "/tf": "tf2_msgs/msg/TFMessage",
    }
    tf = msgs["/tf"][3][2].transforms
    assert [(f.header.frame_id, f.child_frame_id) for f in tf] == [
        ("odom", "base_link"), ("world", "truth/base_link")]
    assert all(len(v) == 20 for v in msgs.values())
    name, log_time, cmd = msgs["/cmd_vel"][3]
    assert log_time == 300_000_000
    assert cmd.linear.x == pytest.approx(0.53) and cmd.angular.z == pytest.approx(-0.2)
    _, log_time, odom = msgs["/odom"][3]
    assert (odom.header.stamp.sec, odom.header.stamp.nanosec) == (0, 300_000_000)
    assert odom.twist.twist.linear.x == 0.4 and odom.twist.twist.angular.z == 0.1
    # dead reckoning at constant (u, ω) = (0.4, 0.1) for 0.3 s: an arc
    psi = 0.03
    q = odom.pose.pose.orientation
    assert 2 * math.atan2(q.z, q.w) == pytest.approx(psi)
    assert odom.pose.pose.position.x == pytest.approx(0.4 / 0.1 * math.sin(psi), rel=1e-5)
    assert odom.pose.pose.position.y == pytest.approx(0.4 / 0.1 * (1 - math.cos(psi)),
                                                      rel=1e-5)
    _, _, truth = msgs["/ground_truth/odom"][3]
    assert truth.pose.pose.position.x == pytest.approx(1.3)
    _, _, scan = msgs["/scan"][0]
    assert scan.angle_min == pytest.approx(-math.pi / 2, abs=1e-6)
    assert scan.angle_max == pytest.approx(math.pi / 2, abs=1e-6)
    assert scan.angle_increment == pytest.approx(math.radians(1), abs=1e-6)
    assert len(scan.ranges) == 181 and scan.range_max == 10.0
    assert math.isinf(scan.ranges[5]) and math.isnan(scan.ranges[7])
    assert scan.ranges[0] == pytest.approx(3.0)


@pytest.mark.parametrize("suffix", [".csv", ".mcap"])
def test_exception_leaves_nothing(tmp_path, suffix):
    path = tmp_path / f"run{suffix}"
    with pytest.raises(RuntimeError), LogWriter(path) as log:
        log.write(0.0, 0.1, 0.0, _enc(0.0, 0.0, 0.0))
        raise RuntimeError("crash mid-run")
    assert list(tmp_path.iterdir()) == []


def test_existing_file_untouched_on_exception(tmp_path):
    path = tmp_path / "run.csv"
    path.write_text("old\n")
    with pytest.raises(RuntimeError), LogWriter(path) as log:
        log.write(0.0, 0.1, 0.0, _enc(0.0, 0.0, 0.0))
        raise RuntimeError
    assert path.read_text() == "old\n"


def test_bad_suffix_and_time_order(tmp_path):
    with pytest.raises(InputError, match="suffix"):
        LogWriter(tmp_path / "run.txt")
    with LogWriter(tmp_path / "run.csv") as log:
        log.write(1.0, 0, 0, _enc(1.0, 0, 0))
        with pytest.raises(ValueError, match="does not increase"):
            log.write(1.0, 0, 0, _enc(1.0, 0, 0))


RIG = Rig(laser=(0.62, 0.0, 0.15), wheels=((0.0, -0.27, 0.0), (0.0, 0.27, 0.0)),
          wheel_radius=0.17, track=0.54, footprint=(-0.25, 0.75), width=0.62)


def test_epoch_stamps_and_start_time(tmp_path):
    """Stamps and log times are the start time plus t (default 2026-01-01T00:00:00Z)."""
    for start, path in ((None, tmp_path / "a.mcap"), (1.7e9 + 0.25, tmp_path / "b.mcap")):
        kw = {} if start is None else {"start_time": start}
        _write(path, n=3, **kw)
        base = (DEFAULT_START_TIME if start is None else start) * 1e9
        for topic, items in _read_mcap(path).items():
            for k, (_, log_time, msg) in enumerate(items):
                assert log_time == pytest.approx(base + k * 1e8, abs=1), topic
                head = getattr(msg, "header", None)
                if head is not None:
                    assert head.stamp.sec * 10**9 + head.stamp.nanosec == log_time


def test_tick_odometry_and_its_covariance(tmp_path):
    """With a rig, /odom integrates the wheel ticks; its twist covariance is the tick
    quantisation's over the encoders' window, its pose covariance grows from zero."""
    tpr, window = 4096, 0.02
    q = 2 * math.pi / tpr
    path = tmp_path / "run.mcap"
    with LogWriter(path, rig=RIG) as log:
        for k in range(11):
            ticks = np.array([100 * k, 100 * k], np.int64)  # straight ahead
            log.write(0.1 * k, 0.5, 0.0, Encoders(0.1 * k, ticks, tpr, 0.5, 0.0, window))
    msgs = _read_mcap(path)
    odom = [m for _, _, m in msgs["/odom"]]
    last = odom[-1]
    assert last.pose.pose.position.x == pytest.approx(0.17 * q * 1000, rel=1e-12)
    assert last.pose.pose.position.y == pytest.approx(0.0, abs=1e-12)
    cov = np.array(last.twist.covariance).reshape(6, 6)
    assert cov[0, 0] == pytest.approx((0.17 * q) ** 2 / (12 * window**2), rel=1e-12)
    assert cov[5, 5] == pytest.approx((0.17 * q) ** 2 / (3 * 0.54**2 * window**2), rel=1e-12)
    assert np.count_nonzero(cov) == 2
    p0 = np.array(odom[0].pose.covariance).reshape(6, 6)
    p1 = np.array(last.pose.covariance).reshape(6, 6)
    assert not p0.any()
    # ten periods of independent arc errors, var (r q)²/6 per wheel: along x their mean
    assert p1[0, 0] == pytest.approx(10 * (0.17 * q) ** 2 / 12, rel=1e-9)
    assert p1[5, 5] == pytest.approx(10 * 2 * (0.17 * q) ** 2 / 6 / 0.54**2, rel=1e-9)
    assert p1[1, 1] > 0 and p1[1, 5] > 0  # heading error moves y
    assert np.array_equal(np.flatnonzero(p1), [0, 7, 11, 31, 35])
    static = msgs["/tf_static"][0][2].transforms
    assert [(f.header.frame_id, f.child_frame_id, f.transform.translation.x,
             f.transform.translation.z) for f in static] == [
        ("base_link", "laser", 0.62, 0.15), ("base_link", "wheel_right", 0.0, 0.0),
        ("base_link", "wheel_left", 0.0, 0.0)]


def test_scan_timing_and_minimum_range(tmp_path):
    """scan_time is the scan period; time_increment 0 (every beam cast at one instant);
    range_min the laser's distance to the nearest footprint edge (0.75 − 0.62 m)."""
    path = tmp_path / "run.mcap"
    with LogWriter(path, rig=RIG) as log:
        log.write(0.0, 0.0, 0.0, _enc(0.0, 0.0, 0.0), _scan(0.0))
    scan = _read_mcap(path)["/scan"][0][2]
    assert scan.scan_time == pytest.approx(0.1) and scan.time_increment == 0.0
    assert scan.range_min == pytest.approx(0.13, abs=1e-6)
    assert scan.header.frame_id == "laser"
    assert RIG.range_min == pytest.approx(0.13)


def test_the_pose_covariance_propagation_is_the_first_order_one():
    """The writer's closed form of P ← F P Fᵀ + G Q Gᵀ against the matrices themselves."""
    from wheelchair_twin.twin.logs import _DeadReckoning

    rng = np.random.default_rng(0)
    dr = _DeadReckoning(None)
    P, psi = np.zeros((3, 3)), 0.0
    for _ in range(200):
        ds, dpsi = rng.normal(0, 0.05), rng.normal(0, 0.1)
        vs, vp = rng.uniform(0, 1e-4, 2)
        mid = psi + 0.5 * dpsi
        c, s = math.cos(mid), math.sin(mid)
        F = np.array([[1, 0, -ds * s], [0, 1, ds * c], [0, 0, 1]])
        G = np.array([[c, -0.5 * ds * s], [s, 0.5 * ds * c], [0, 1]])
        P = F @ P @ F.T + G @ np.diag((vs, vp)) @ G.T
        psi = math.remainder(psi + dpsi, 2 * math.pi)
        dr._advance(ds, dpsi, vs, vp)
    np.testing.assert_allclose(dr.P, P, rtol=1e-12, atol=1e-18)
    assert dr.psi == pytest.approx(psi, abs=1e-12)
