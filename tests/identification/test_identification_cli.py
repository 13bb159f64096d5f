"""Bad input to ``wheelchair-twin identify``: one line naming file and field, exit code 2."""

from __future__ import annotations

import numpy as np
import pytest
from test_identification_logs import write_bag

from wheelchair_twin.identification.simulate import simulated_log, write_log
from wheelchair_twin.pipeline.cli.main import main
from wheelchair_twin.twin.dynamics import THETA_125KG

GOOD_ROWS = [f"{0.1 * k!r},0.5,0.1,0.4,0.09" for k in range(40)]


def _csv(tmp_path, lines, name="log.csv"):
    path = tmp_path / name
    path.write_text("\n".join(lines) + ("\n" if lines else ""))
    return path


def _with_row(k, row):
    rows = list(GOOD_ROWS)
    rows[k] = row
    return ["t,u_ref,w_ref,u,w", *rows]


def _run_bad(capsys, tmp_path, path, *expected, extra=()):
    out = tmp_path / "out.json"
    rc = main(["identify", str(path), "--json", str(out), *extra])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    assert str(path) in err
    for e in expected:
        assert e in err, err
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out.json")]
    return err


def test_empty_file(capsys, tmp_path):
    _run_bad(capsys, tmp_path, _csv(tmp_path, []), "empty file")


def test_header_only(capsys, tmp_path):
    _run_bad(capsys, tmp_path, _csv(tmp_path, ["t,u_ref,w_ref,u,w"]), "no data rows")


def test_missing_column(capsys, tmp_path):
    rows = ["t,u_ref,w_ref,u"] + [r.rsplit(",", 1)[0] for r in GOOD_ROWS]
    _run_bad(capsys, tmp_path, _csv(tmp_path, rows), "column w", "missing")


def test_non_numeric_cell(capsys, tmp_path):
    path = _csv(tmp_path, _with_row(2, "0.2,0.5,abc,0.4,0.09"))
    _run_bad(capsys, tmp_path, path, "line 4", "column w_ref", "'abc'")


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf"])
def test_non_finite(capsys, tmp_path, bad):
    path = _csv(tmp_path, _with_row(3, f"0.3,0.5,0.1,{bad},0.09"))
    _run_bad(capsys, tmp_path, path, "line 5", "column u", "not finite")


def test_time_not_increasing(capsys, tmp_path):
    path = _csv(tmp_path, _with_row(10, "0.5,0.5,0.1,0.4,0.09"))
    _run_bad(capsys, tmp_path, path, "line 12", "not increasing")


def test_duplicated_time(capsys, tmp_path):
    path = _csv(tmp_path, _with_row(10, f"{0.1 * 9!r},0.5,0.1,0.4,0.09"))
    _run_bad(capsys, tmp_path, path, "line 12", "duplicated time stamp", "line 11")


def test_ragged_row(capsys, tmp_path):
    path = _csv(tmp_path, _with_row(5, "0.5,0.5,0.1"))
    _run_bad(capsys, tmp_path, path, "line 7", "3 fields")


def test_too_few_samples(capsys, tmp_path):
    path = _csv(tmp_path, ["t,u_ref,w_ref,u,w", *GOOD_ROWS[:10]])
    _run_bad(capsys, tmp_path, path, ": t:", "only 10 usable samples")


def test_too_few_after_gaps(capsys, tmp_path):
    # 40 rows in pairs 0.1 s apart, 5 s between pairs: no segment long enough
    rows = [f"{5.0 * (k // 2) + 0.1 * (k % 2)!r},0.5,0.1,0.4,0.09" for k in range(40)]
    _run_bad(capsys, tmp_path, _csv(tmp_path, ["t,u_ref,w_ref,u,w", *rows]),
             "usable samples")


def test_missing_file(capsys, tmp_path):
    _run_bad(capsys, tmp_path, tmp_path / "nope.csv", "no such file")


def test_unknown_suffix(capsys, tmp_path):
    _run_bad(capsys, tmp_path, _csv(tmp_path, GOOD_ROWS, "log.txt"), "suffix")


def test_bad_holdout(capsys, tmp_path):
    path = _csv(tmp_path, ["t,u_ref,w_ref,u,w", *GOOD_ROWS])
    out = tmp_path / "out.json"
    rc = main(["identify", str(path), "--holdout", "1.5", "--json", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and "--holdout" in err and err.count("\n") == 1
    assert not out.exists()


@pytest.fixture(scope="module")
def good_bag(tmp_path_factory):
    seg, _ = simulated_log(THETA_125KG, duration=10.0, seed=1)
    path = tmp_path_factory.mktemp("bag") / "good.mcap"
    write_log(path, seg)
    return path


def test_bag_without_topic(capsys, tmp_path, good_bag):
    err = _run_bad(capsys, tmp_path, good_bag, "topic /chair/cmd", "no messages",
                   "/cmd_vel (geometry_msgs/msg/Twist)", "/odom (nav_msgs/msg/Odometry)",
                   extra=["--cmd-topic", "/chair/cmd"])
    assert "the bag has" in err


def test_topic_of_wrong_type(capsys, tmp_path, good_bag):
    _run_bad(capsys, tmp_path, good_bag, "topic /cmd_vel", "nav_msgs/msg/Odometry",
             extra=["--odom-topic", "/cmd_vel", "--cmd-topic", "/odom"])


@pytest.mark.parametrize("keep", [0.3, 0.6, 0.9, 0.99])
def test_truncated_bag(capsys, tmp_path, good_bag, keep):
    data = good_bag.read_bytes()
    path = tmp_path / "cut.mcap"
    path.write_bytes(data[: int(len(data) * keep)])
    _run_bad(capsys, tmp_path, path, "truncated or corrupt MCAP")


def test_corrupt_bag(capsys, tmp_path, good_bag):
    rng = np.random.default_rng(0)
    data = bytearray(good_bag.read_bytes())
    data[8:] = rng.integers(0, 256, len(data) - 8, dtype=np.uint8).tobytes()
    path = tmp_path / "junk.mcap"
    path.write_bytes(bytes(data))
    _run_bad(capsys, tmp_path, path, "corrupt MCAP")
    path.write_bytes(b"not an mcap file at all")
    _run_bad(capsys, tmp_path, path, "corrupt MCAP")


def test_empty_bag(capsys, tmp_path):
    path = tmp_path / "empty.mcap"
    path.write_bytes(b"")
    _run_bad(capsys, tmp_path, path, "empty file")


def test_bag_non_finite_odometry(capsys, tmp_path):
    path = tmp_path / "nan.mcap"
    odoms = [(0.1 * k, float("nan") if k == 7 else 0.2, 0.1) for k in range(40)]
    write_bag(path, [(0.1 * k, 0.3, 0.1) for k in range(40)], odoms)
    _run_bad(capsys, tmp_path, path, "topic /odom", "message 7", "not finite")


def test_bag_duplicated_odometry_stamp(capsys, tmp_path):
    path = tmp_path / "dup.mcap"
    odoms = [(0.1 * k, 0.2, 0.1) for k in range(40)] + [(0.5, 0.2, 0.1)]
    write_bag(path, [(0.1 * k, 0.3, 0.1) for k in range(40)], odoms)
    _run_bad(capsys, tmp_path, path, "topic /odom", "duplicated time stamp")


def test_sample_interval_too_long(capsys, tmp_path):
    rows = [f"{2.0 * k!r},0.5,0.1,0.4,0.09" for k in range(40)]
    _run_bad(capsys, tmp_path, _csv(tmp_path, ["t,u_ref,w_ref,u,w", *rows]), ": t:",
             "sample interval of 2 s")
