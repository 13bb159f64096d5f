"""A ``wheelchair-twin run --log RUN.mcap`` bag, read back by standard readers (issue 15
item 1): every message decodes with ``rosbags``' AnyReader, the TF tree is a tree with the
truth on its own frames, and it resolves ``laser → map`` at every scan stamp once the
SLAM frame exists — composed here with a few lines of numpy, not the writer's code."""

from __future__ import annotations

import bisect
import math
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from wheelchair_twin.pipeline.cli.main import main

# the chair starts with its back to the doorway: the pipeline turns in place until it sees
# it (the SLAM frame starts a few seconds in), then crosses
SCENARIO = """\
name = "door-behind"
seed = 0
time_limit = 14.0

[room]
width = 4.0
depth = 5.0
door_width = 0.9
disposition = "middle"

[start]
x = 2.0
y = 2.0
psi_deg = -90.0
"""


def _matrix(translation, rotation) -> np.ndarray:
    """4×4 of a translation and a unit quaternion (x, y, z, w)."""
    x, y, z, w = rotation
    m = np.eye(4)
    m[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    m[:3, 3] = translation
    return m


def _pose_matrix(pose) -> np.ndarray:
    p, q = pose.position, pose.orientation
    return _matrix((p.x, p.y, p.z), (q.x, q.y, q.z, q.w))


def _ns(header) -> int:
    return header.stamp.sec * 10**9 + header.stamp.nanosec


class TfTree:
    """The transforms of /tf (latest at or before a time) and /tf_static (from when they
    were published), looked up child → parent."""

    def __init__(self) -> None:
        self.dynamic: dict[str, list[tuple[int, str, np.ndarray]]] = defaultdict(list)
        self.static: dict[str, list[tuple[int, str, np.ndarray]]] = defaultdict(list)
        self.parents: dict[str, set[str]] = defaultdict(set)

    def add(self, msg, static: bool) -> None:
        for tf in msg.transforms:
            tr, rot = tf.transform.translation, tf.transform.rotation
            m = _matrix((tr.x, tr.y, tr.z), (rot.x, rot.y, rot.z, rot.w))
            (self.static if static else self.dynamic)[tf.child_frame_id].append(
                (_ns(tf.header), tf.header.frame_id, m))
            self.parents[tf.child_frame_id].add(tf.header.frame_id)

    def parent(self, child: str, t: int) -> tuple[str, np.ndarray] | None:
        for table in (self.static, self.dynamic):
            items = sorted(table.get(child, []), key=lambda e: e[0])
            k = bisect.bisect_right([e[0] for e in items], t)
            if k:
                return items[k - 1][1], items[k - 1][2]
        return None

    def lookup(self, target: str, source: str, t: int) -> np.ndarray | None:
        """``target ← source`` at ``t`` (source's pose in target), None if unconnected."""
        m, frame = np.eye(4), source
        while frame != target:
            up = self.parent(frame, t)
            if up is None:
                return None
            frame, step = up
            m = step @ m
        return m


def _read(path: Path):
    """Every message of the bag, decoded by rosbags: {topic: [(log_time, msg)]}."""
    out: dict[str, list] = defaultdict(list)
    with AnyReader([path]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for conn, log_time, raw in reader.messages():
            out[conn.topic].append((log_time, reader.deserialize(raw, conn.msgtype)))
    return types, out


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    """The same run --log twice, in two folders, with the same command line."""
    root = tmp_path_factory.mktemp("bags")
    (root / "door-behind.toml").write_text(SCENARIO)
    out = []
    for name in ("a", "b"):
        (root / name).mkdir()
        cwd = Path.cwd()
        try:
            import os

            os.chdir(root / name)
            rc = main(["run", "../door-behind.toml", "--log", "run.mcap", "--json",
                       "run.json", "-q"])
        finally:
            os.chdir(cwd)
        assert rc in (0, 1)
        out.append(root / name / "run.mcap")
    return out


def test_every_message_decodes_with_rosbags(bags):
    types, msgs = _read(bags[0])
    assert types == {
        "/cmd_vel": "geometry_msgs/msg/Twist", "/odom": "nav_msgs/msg/Odometry",
        "/scan": "sensor_msgs/msg/LaserScan", "/tf": "tf2_msgs/msg/TFMessage",
        "/tf_static": "tf2_msgs/msg/TFMessage",
        "/slam/pose": "geometry_msgs/msg/PoseWithCovarianceStamped",
        "/slam/map": "visualization_msgs/msg/MarkerArray",
        "/doorway": "visualization_msgs/msg/MarkerArray", "/plan": "nav_msgs/msg/Path",
        "/ground_truth/odom": "nav_msgs/msg/Odometry",
        "/ground_truth/walls": "visualization_msgs/msg/MarkerArray",
    }
    with bags[0].open("rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        counts = {summary.channels[c].topic: n
                  for c, n in summary.statistics.channel_message_counts.items()}
        meta = {r.name: r.metadata for r in reader.iter_metadata()}
    assert {k: len(v) for k, v in msgs.items()} == counts  # every message, decoded
    assert counts["/scan"] == counts["/cmd_vel"] == 140 and counts["/plan"] >= 1
    facts = meta["wheelchair_twin"]
    assert facts["command_line"] == ("wheelchair-twin run ../door-behind.toml --log run.mcap "
                                     "--json run.json -q")
    assert facts["scenario"] == SCENARIO and facts["seed"] == "0"
    assert len(facts["chair_theta"].split()) == 6 and float(facts["encoder_window"]) == 0.02
    assert facts["start_time"] == "1767225600000000000"  # 2026-01-01T00:00:00Z
    assert facts["version"]


def test_same_seed_same_bytes(bags):
    assert bags[0].read_bytes() == bags[1].read_bytes()


def test_tf_tree_resolves_laser_in_map_at_every_scan_after_the_slam_frame(bags):
    _, msgs = _read(bags[0])
    tree = TfTree()
    for topic, static in (("/tf_static", True), ("/tf", False)):
        for _, msg in msgs[topic]:
            tree.add(msg, static)
    # a tree: one parent each, the truth on its own frames, base_link under odom only
    assert all(len(p) == 1 for p in tree.parents.values()), dict(tree.parents)
    parent = {c: next(iter(p)) for c, p in tree.parents.items()}
    assert parent == {"laser": "base_link", "wheel_right": "base_link",
                      "wheel_left": "base_link", "base_link": "odom", "odom": "map",
                      "map": "world", "truth/base_link": "world"}
    slam = {_ns(m.header): m for _, m in msgs["/slam/pose"]}
    first = min(slam)
    scans = [_ns(m.header) for _, m in msgs["/scan"]]
    before = [t for t in scans if t < first]
    after = [t for t in scans if t >= first]
    assert len(before) >= 10 and len(after) >= 50  # the SLAM frame starts mid-run
    for t in before:
        assert tree.lookup("map", "laser", t) is None
    mount = tree.lookup("base_link", "laser", first)
    for t in after:
        laser_in_map = tree.lookup("map", "laser", t)
        assert laser_in_map is not None, t
        # the same as the SLAM estimate of base_link with the laser's mount on it
        np.testing.assert_allclose(laser_in_map, _pose_matrix(slam[t].pose.pose) @ mount,
                                   atol=1e-9)
        # and, through world → map, near where the truth has the laser
        est = tree.lookup("world", "laser", t)
        true = tree.lookup("world", "truth/base_link", t) @ mount
        assert np.hypot(*(est[:2, 3] - true[:2, 3])) < 0.2


def test_estimates_carry_their_covariances(bags):
    _, msgs = _read(bags[0])
    for k, (_, m) in enumerate(msgs["/slam/pose"]):
        cov = np.array(m.pose.covariance).reshape(6, 6)
        p3 = cov[np.ix_([0, 1, 5], [0, 1, 5])]
        assert not cov[2:5].any() and not cov[:, 2:5].any()
        if k == 0:  # the SLAM frame is the chair's pose at that instant: known exactly
            assert not p3.any()
        else:
            assert np.all(np.linalg.eigvalsh(p3) > 0) and np.array_equal(p3, p3.T)
    odom = [m for _, m in msgs["/odom"]]
    var_u = [np.array(m.twist.covariance)[0] for m in odom]
    assert len(set(var_u)) == 1 and 0 < var_u[0] < 1e-6  # 65536 ticks, 20 ms window
    yaw_var = [np.array(m.pose.covariance)[35] for m in odom]  # grows every period
    assert yaw_var[0] == 0 and np.all(np.diff(yaw_var) > 0)
    assert np.array(odom[-1].pose.covariance)[[0, 7]].sum() > 0
    scan = msgs["/scan"][0][1]
    assert (scan.scan_time, scan.time_increment) == (pytest.approx(0.1), 0.0)
    assert scan.range_min == pytest.approx(0.13, abs=1e-6)


def test_map_doorway_and_plan_are_in_the_map_frame(bags):
    _, msgs = _read(bags[0])
    last_map = msgs["/slam/map"][-1][1]
    kinds = {m.ns: m for m in last_map.markers}
    assert set(kinds) == {"walls", "corners", "corner_ellipses"}
    assert all(m.header.frame_id == "map" for m in last_map.markers)
    assert len(kinds["walls"].points) >= 4 and len(kinds["walls"].points) % 2 == 0
    assert len(kinds["corner_ellipses"].points) == 48 * len(kinds["corners"].points)
    door = {m.ns: m for m in msgs["/doorway"][-1][1].markers}
    assert set(door) == {"door", "door_ellipse", "door_normal"}
    pose = msgs["/slam/pose"][-1][1].pose.pose.position
    mid = door["door"].pose.position
    # the chair crossed towards the doorway: it lies ahead of the SLAM frame's origin
    assert math.hypot(mid.x, mid.y) > 1.0 and math.hypot(pose.x, pose.y) > 0.5
    plans = [m for _, m in msgs["/plan"]]
    assert any(len(p.poses) == 100 for p in plans)
    assert all(p.header.frame_id == "map" for p in plans)
    walls = msgs["/ground_truth/walls"][0][1].markers[0]
    assert walls.header.frame_id == "world" and len(walls.points) >= 8
    assert Counter(m.header.frame_id for _, m in msgs["/odom"]) == {"odom": 140}


def test_the_foxglove_layout_names_what_the_bag_has(bags):
    """models/foxglove/wheelchair-twin.json (shipped in the package): every topic of its
    3D panel is in the bag, every plot path resolves on a decoded message, every frame it
    mentions is in the TF tree."""
    import json

    from wheelchair_twin import models

    layout = json.loads(models.path("foxglove", "wheelchair-twin.json").read_text())
    types, msgs = _read(bags[0])
    panels = layout["configById"]
    three_d = panels["3D!wheelchair"]
    assert set(three_d["topics"]) <= set(types)
    tree = TfTree()
    for topic, static in (("/tf_static", True), ("/tf", False)):
        for _, msg in msgs[topic]:
            tree.add(msg, static)
    frames = set(tree.parents) | {p for ps in tree.parents.values() for p in ps}
    named = {k.removeprefix("frame:") for k in three_d["transforms"]}
    assert named <= frames and three_d["followTf"] in frames
    plotted = [p["value"] for key, cfg in panels.items() if key.startswith("Plot!")
               for p in cfg["paths"]]
    assert len(plotted) == 6
    for value in plotted:
        topic = next(t for t in sorted(types, key=len, reverse=True)
                     if value.startswith(t + "."))
        obj = msgs[topic][-1][1]
        for part in value[len(topic) + 1:].split("."):
            obj = getattr(obj, part)
        assert isinstance(obj, float), value
    leaves = []

    def walk(node):
        if isinstance(node, str):
            leaves.append(node)
        else:
            walk(node["first"])
            walk(node["second"])

    walk(layout["layout"])
    assert sorted(leaves) == sorted(panels)


def test_the_preview_draws_a_bag(bags, tmp_path):
    """pipeline/view/bag_preview.py (the README's picture, labelled as no screenshot)."""
    from wheelchair_twin.pipeline.view.bag_preview import render

    out = render(bags[0], tmp_path / "p.png", at=10.0)
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
