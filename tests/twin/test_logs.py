"""Log writers (twin/logs.py): CSV columns, MCAP topics and types, atomicity."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from wheelchair_twin.twin.errors import InputError
from wheelchair_twin.twin.logs import TRUTH_COLUMNS, LogWriter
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
    assert meta == [("wheelchair_twin", {"input_delay": "0.0", "encoder_window": "0.01"})]
    _write(tmp_path / "run.csv")
    rows = list(csv.reader((tmp_path / "run.csv").open()))
    assert rows[0][-1] == "encoder_window" and {r[-1] for r in rows[1:]} == {"0.01"}


def test_mcap_topics_types_and_stamps(tmp_path):
    path = tmp_path / "run.mcap"
    _write(path)
    msgs = _read_mcap(path)
    assert {k: v[0][0] for k, v in msgs.items()} == {
        "/cmd_vel": "geometry_msgs/msg/Twist",
        "/odom": "nav_msgs/msg/Odometry",
        "/scan": "sensor_msgs/msg/LaserScan",
        "/ground_truth/odom": "nav_msgs/msg/Odometry",
    }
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
