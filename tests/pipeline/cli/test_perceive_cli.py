"""``wheelchair-twin perceive``: a CARMEN log in, counts, JSON and pictures out."""

from __future__ import annotations

import json

import numpy as np

from wheelchair_twin.pipeline.bench.raycast2d import box, true_ranges
from wheelchair_twin.pipeline.cli.main import main


def _room_with_door():
    t = 0.12  # a 4 × 5 m room, a 0.9 m door in the far wall
    return np.concatenate([box(-t, -t, 4 + t, 0.0), box(-t, 0.0, 0.0, 8.5),
                           box(4, 0, 4 + t, 8.5), box(0.0, 5.0, 1.5, 5.0 + t),
                           box(2.4, 5.0, 4.0, 5.0 + t), box(-t, 8.5, 4 + t, 8.6)])


def _carmen(path, n_scans: int = 3) -> None:
    """FLASER lines of 180 beams (beam k at −90° + k°) from (2, 1) looking at the door."""
    rng = np.random.default_rng(0)
    ang = -np.pi / 2 + np.arange(180) * np.pi / 180
    lines = ["# CARMEN test log", "PARAM robot_front_laser_max 81.9"]
    for k in range(n_scans):
        origin, psi = np.array([2.0, 1.0 + 0.1 * k]), np.pi / 2
        dirs = np.column_stack((np.cos(ang + psi), np.sin(ang + psi)))
        r = true_ranges(_room_with_door(), origin, dirs, 81.0) + 0.01 * rng.standard_normal(180)
        r[~np.isfinite(r)] = 81.91  # no return, as the SICK logs write it
        vals = " ".join(f"{v:.3f}" for v in r)
        lines.append(f"FLASER 180 {vals} 2 {1 + 0.1 * k} 1.57 2 1 1.57 {k * 0.2:.3f} host 0.0")
    path.write_text("\n".join(lines) + "\n")


def test_perceive_finds_the_door_and_draws_it(tmp_path, capsys):
    log = tmp_path / "room.log"
    _carmen(log)
    out = tmp_path / "p.json"
    assert main(["perceive", str(log), "--plot", str(tmp_path / "pics"), "--json", str(out),
                 "--max-plots", "2"]) == 0
    doc = json.loads(out.read_text())
    assert doc["scans"] == 3 and doc["beams"] == 180
    assert doc["scans_with_doors"] == 3 and doc["doors_by_disposition"].get("middle", 0) == 3
    assert doc["lines_per_scan"] >= 4
    pics = sorted((tmp_path / "pics").glob("*.png"))
    assert len(pics) == 2 and all(p.read_bytes()[:4] == b"\x89PNG" for p in pics)
    assert "doorways 3 in 3 scans" in capsys.readouterr().out


def test_perceive_bad_log_names_file_and_line(tmp_path, capsys):
    log = tmp_path / "bad.log"
    log.write_text("FLASER 180 1.0 2.0 oops\n")
    out = tmp_path / "p.json"
    assert main(["perceive", str(log), "--json", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(log) in err and "line 1" in err and not out.exists()


def test_perceive_missing_and_empty_logs(tmp_path, capsys):
    assert main(["perceive", str(tmp_path / "none.log")]) == 2
    empty = tmp_path / "empty.log"
    empty.write_text("# nothing\n")
    assert main(["perceive", str(empty)]) == 2
    assert "no laser scans" in capsys.readouterr().err


def test_perceive_reobservation_and_json_per_scan(tmp_path, capsys):
    """Three scans see the door from poses 0.1 m apart: each doorway is re-detected at the
    same place (by the log's poses) in the two other scans — re-observed in 2, fewer than
    3, so not counted as re-observed, and none seen only once. A fourth scan, from a pose
    the log puts 1 m off, sees the same door at a place no other scan does."""
    log = tmp_path / "room.log"
    _carmen(log)
    lines = log.read_text().splitlines()
    tok = lines[-1].split()
    tok[2 + 180] = "3"  # the last scan's x pose field moved 1 m: its doorway is elsewhere
    lines.append(" ".join(tok))
    log.write_text("\n".join(lines) + "\n")
    out = tmp_path / "p.json"
    assert main(["perceive", str(log), "--json", str(out), "--plot", str(tmp_path / "p")]) == 0
    doc = json.loads(out.read_text())
    assert doc["scans"] == 4 and len(doc["per_scan"]) == 4
    rows = [r for s in doc["per_scan"] for r in s["doorways"]]
    assert [s["scan"] for s in doc["per_scan"]] == [0, 1, 2, 3]
    assert [s["t"] for s in doc["per_scan"]][:3] == [0.0, 0.2, 0.4]
    assert [r["reobserved_in"] for r in rows] == [2, 2, 2, 0]
    assert not any(r["reobserved"] for r in rows)
    assert doc["reobserved_fraction"] == 0.0 and doc["seen_once"] == 1
    r0 = rows[0]
    assert r0["disposition"] == "middle" and abs(r0["width"] - 0.9) < 0.1
    # in the laser frame: the door 4 m ahead of the first pose (2, 1), looking along +y
    assert np.allclose(r0["midpoint"], [4.0, 0.05], atol=0.08)
    assert np.allclose(np.mean(r0["jambs"], axis=0), r0["midpoint"])
    assert "1 only once" in capsys.readouterr().out
