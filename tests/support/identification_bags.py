"""An independent simulator of the θ model that records ROS 2 bags, for identification tests.

It shares no code with the twin or with ``identification``: the model is integrated
from DESIGN.md "Model" (paper eq. 2, velocity rows)

    u̇ = θ3/θ1 ω² − θ4/θ1 u + u_ref/θ1,    ω̇ = −θ5/θ2 u ω − θ6/θ2 ω + ω_ref/θ2

with scipy's ``solve_ivp`` (DOP853, rtol 1e-11) piece by piece between the instants at which
a command takes effect, and the bags are written with rosbags' writer, as a real chair's
recorder would:

* ``/cmd_vel`` ``geometry_msgs/msg/Twist`` (or ``TwistStamped``) published at ``cmd_hz``
  with its own phase and jitter, some dropped, the first one late; a command acts on the
  chair ``delay`` seconds after it is published (the chair's dead time); the bag's
  ``log_time`` is the publish time;
* ``/odom`` ``nav_msgs/msg/Odometry`` at ``odom_hz`` with its own phase and jitter, some
  dropped: ``header.stamp`` is the instant the velocity was measured (instantaneously),
  ``log_time`` comes a few ms later (transport), plus white noise ``sigma`` on u and ω;
* storage ``mcap`` or ``sqlite3`` (a rosbag2 folder), optionally split into two files.

The excitation is its own, a drive as a lab would make it: a random staircase (holds of
0.3–3 s; u_ref forward in 85 % of the holds, −0.4 ≤ u_ref ≤ 1.2 m/s, |ω_ref| ≤ 1 rad/s)
plus three slow sines per channel, sampled at the command instants.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp


@dataclass(frozen=True)
class BagSpec:
    """How one simulated recording is made (times in s, rates in Hz)."""

    duration: float = 60.0
    odom_hz: float = 50.0
    cmd_hz: float = 20.0
    delay: float = 0.0
    odom_phase: float = 0.0
    cmd_phase: float = 0.0
    jitter: float = 0.0005
    drop: float = 0.0
    first_cmd: float = 0.0
    latency: float = 0.004
    sigma: float = 0.005
    seed: int = 0
    stamped_cmd: bool = False
    storage: str = "mcap"
    split: bool = False

    def with_(self, **kw) -> BagSpec:
        return replace(self, **kw)


@dataclass
class Recording:
    """What the simulator recorded: command stamps and values, odometry stamps, values."""

    cmd_t: np.ndarray
    cmd_u: np.ndarray
    cmd_w: np.ndarray
    odom_t: np.ndarray
    odom_log_t: np.ndarray
    u: np.ndarray
    w: np.ndarray
    u_true: np.ndarray
    w_true: np.ndarray


def _staircase(rng, t: np.ndarray, lo: float, hi: float, hold: tuple[float, float],
               forward: float = 0.5) -> np.ndarray:
    """Levels held 0.3–3 s: in (0, hi) with probability ``forward``, else in (lo, 0)."""
    edges = [0.0]
    while edges[-1] < t[-1] + 1.0:
        edges.append(edges[-1] + rng.uniform(*hold))
    fwd = rng.random(len(edges)) < forward
    levels = np.where(fwd, rng.uniform(0.0, hi, len(edges)), rng.uniform(lo, 0.0, len(edges)))
    return levels[np.searchsorted(edges, t, side="right") - 1]


def _stamps(rng, hz: float, phase: float, start: float, end: float, jitter: float,
            drop: float) -> np.ndarray:
    t = phase + np.arange(int(np.ceil((end - phase) * hz)) + 1) / hz
    t = t + rng.normal(0.0, jitter, t.size) if jitter else t
    t = np.sort(t[(t >= start) & (t <= end)])
    keep = rng.random(t.size) >= drop
    keep[0] = True
    t = t[keep]
    return t[np.r_[True, np.diff(t) > 1e-6]]


def simulate(theta: np.ndarray, spec: BagSpec) -> Recording:
    """Simulate the θ model under the spec's commands; measurements at the odom stamps."""
    th = np.asarray(theta, float)
    rng = np.random.default_rng(spec.seed)
    cmd_t = _stamps(rng, spec.cmd_hz, spec.cmd_phase, spec.first_cmd, spec.duration,
                    spec.jitter, spec.drop)
    t_ref = cmd_t - cmd_t[0]
    cu = _staircase(rng, t_ref, -0.3, 1.1, (0.3, 3.0), forward=0.85)
    cw = _staircase(rng, t_ref, -0.9, 0.9, (0.3, 2.0))
    for _ in range(3):
        f = rng.uniform(0.05, 0.8, 2)
        ph = rng.uniform(0, 2 * np.pi, 2)
        cu += 0.1 * np.sin(2 * np.pi * f[0] * t_ref + ph[0])
        cw += 0.1 * np.sin(2 * np.pi * f[1] * t_ref + ph[1])
    cu = np.clip(cu, -0.4, 1.2)
    cw = np.clip(cw, -1.0, 1.0)
    odom_t = _stamps(rng, spec.odom_hz, spec.odom_phase, 0.0, spec.duration, spec.jitter,
                     spec.drop)
    act = cmd_t + spec.delay  # when each command takes effect

    def rhs(_t, x, ur, wr):
        u, w = x
        return [(th[2] * w * w - th[3] * u + ur) / th[0],
                (-th[4] * u * w - th[5] * w + wr) / th[1]]

    # the chair rests (x = 0, no command) until the first command takes effect
    edges = np.r_[act, max(odom_t[-1], act[-1]) + 1.0]
    ut = np.zeros(odom_t.size)
    wt = np.zeros(odom_t.size)
    x = np.zeros(2)
    for j in range(act.size):
        a, b = edges[j], edges[j + 1]
        sel = np.flatnonzero((odom_t > a) & (odom_t <= b))
        ev = np.r_[odom_t[sel], b] if sel.size == 0 or odom_t[sel[-1]] < b else odom_t[sel]
        sol = solve_ivp(rhs, (a, b), x, t_eval=ev, args=(cu[j], cw[j]), rtol=1e-11,
                        atol=1e-13, method="DOP853")
        ut[sel] = sol.y[0, : sel.size]
        wt[sel] = sol.y[1, : sel.size]
        x = sol.y[:, -1]
    noise = rng.normal(0.0, spec.sigma, (2, odom_t.size))
    lat = spec.latency * (1.0 + 0.5 * rng.random(odom_t.size))
    return Recording(cmd_t, cu, cw, odom_t, odom_t + lat, ut + noise[0], wt + noise[1], ut,
                     wt)


def _ns(t: float) -> int:
    return int(round(float(t) * 1e9)) + 1_700_000_000 * 1_000_000_000  # a Unix epoch


def write_bag(path: str | Path, rec: Recording, spec: BagSpec) -> Path:
    """Write the recording as a rosbag2 folder (``spec.storage``; two files if split)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    plugin = StoragePlugin.MCAP if spec.storage == "mcap" else StoragePlugin.SQLITE3
    path = Path(path)
    cmd_type = ("geometry_msgs/msg/TwistStamped" if spec.stamped_cmd
                else "geometry_msgs/msg/Twist")
    events = [(_ns(t), "cmd", k) for k, t in enumerate(rec.cmd_t)]
    events += [(_ns(t), "odom", k) for k, t in enumerate(rec.odom_log_t)]
    events.sort()
    parts = [events] if not spec.split else [events[: len(events) // 2],
                                             events[len(events) // 2:]]
    folders = []
    for i, part in enumerate(parts):
        folder = path if not spec.split else path.with_name(f"{path.name}.part{i}")
        with Writer(folder, version=9, storage_plugin=plugin) as w:
            c_cmd = w.add_connection("/cmd_vel", cmd_type, typestore=ts)
            c_odom = w.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=ts)
            for ns, kind, k in part:
                if kind == "cmd":
                    tw = T["geometry_msgs/msg/Twist"](
                        linear=T["geometry_msgs/msg/Vector3"](x=rec.cmd_u[k], y=0.0, z=0.0),
                        angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=rec.cmd_w[k]))
                    if spec.stamped_cmd:
                        msg = T["geometry_msgs/msg/TwistStamped"](
                            header=_header(T, _ns(rec.cmd_t[k]), "base_link"), twist=tw)
                    else:
                        msg = tw
                    w.write(c_cmd, ns, ts.serialize_cdr(msg, cmd_type))
                else:
                    msg = _odometry(T, _ns(rec.odom_t[k]), rec.u[k], rec.w[k])
                    w.write(c_odom, ns, ts.serialize_cdr(msg, "nav_msgs/msg/Odometry"))
        folders.append(folder)
    if spec.split:
        _merge_split(path, folders)
    return path


def _header(T, ns: int, frame: str, ros1: bool = False):
    stamp = T["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000,
                                             nanosec=ns % 1_000_000_000)
    if ros1:
        return T["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id=frame)
    return T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)


def _odometry(T, ns: int, u: float, w: float, ros1: bool = False):
    z3 = T["geometry_msgs/msg/Vector3"]
    return T["nav_msgs/msg/Odometry"](
        header=_header(T, ns, "odom", ros1), child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](
            pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)),
            covariance=np.zeros(36)),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](linear=z3(x=float(u), y=0.0, z=0.0),
                                               angular=z3(x=0.0, y=0.0, z=float(w))),
            covariance=np.zeros(36)))


def _merge_split(path: Path, folders: list[Path]) -> None:
    """One rosbag2 folder from two: both storage files, one metadata.yaml listing them (as
    ``ros2 bag record --max-bag-size`` leaves a split recording)."""
    import io

    from ruamel.yaml import YAML  # rosbags' own YAML library

    yaml = YAML(typ="safe")
    path.mkdir()
    metas = []
    for i, f in enumerate(folders):
        meta = yaml.load((f / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        (name,) = meta["relative_file_paths"]
        new = f"{path.name}_{i}{Path(name).suffix}"
        shutil.move(str(f / name), str(path / new))
        meta["relative_file_paths"] = [new]
        meta["files"][0]["path"] = new
        metas.append(meta)
        shutil.rmtree(f)
    out = metas[0]
    out["relative_file_paths"] = [m["relative_file_paths"][0] for m in metas]
    out["files"] = [m["files"][0] for m in metas]
    out["message_count"] = sum(m["message_count"] for m in metas)
    start = min(m["starting_time"]["nanoseconds_since_epoch"] for m in metas)
    end = max(m["starting_time"]["nanoseconds_since_epoch"] + m["duration"]["nanoseconds"]
              for m in metas)
    out["starting_time"]["nanoseconds_since_epoch"] = start
    out["duration"]["nanoseconds"] = end - start
    counts: dict[str, int] = {}
    for m in metas:
        for tm in m["topics_with_message_count"]:
            counts[tm["topic_metadata"]["name"]] = counts.get(tm["topic_metadata"]["name"], 0) \
                + tm["message_count"]
    for tm in out["topics_with_message_count"]:
        tm["message_count"] = counts[tm["topic_metadata"]["name"]]
    buf = io.StringIO()
    yaml.dump({"rosbag2_bagfile_information": out}, buf)
    (path / "metadata.yaml").write_text(buf.getvalue())


def record(path: str | Path, theta: np.ndarray, spec: BagSpec) -> tuple[Path, Recording]:
    """Simulate and write one bag."""
    rec = simulate(theta, spec)
    return write_bag(path, rec, spec), rec


def write_ros1_bag(path: str | Path, rec: Recording, spec: BagSpec) -> Path:
    """The recording as a ROS 1 ``.bag`` (rosbags' rosbag1 writer, Noetic types)."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC)
    T = ts.types
    path = Path(path)
    events = [(_ns(t), "cmd", k) for k, t in enumerate(rec.cmd_t)]
    events += [(_ns(t), "odom", k) for k, t in enumerate(rec.odom_log_t)]
    events.sort()
    with Writer(path) as w:
        c_cmd = w.add_connection("/cmd_vel", "geometry_msgs/msg/Twist", typestore=ts)
        c_odom = w.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=ts)
        for ns, kind, k in events:
            if kind == "cmd":
                v3 = T["geometry_msgs/msg/Vector3"]
                msg = T["geometry_msgs/msg/Twist"](linear=v3(x=rec.cmd_u[k], y=0.0, z=0.0),
                                                   angular=v3(x=0.0, y=0.0, z=rec.cmd_w[k]))
                w.write(c_cmd, ns, ts.serialize_ros1(msg, "geometry_msgs/msg/Twist"))
            else:
                stamp = _ns(rec.odom_t[k])
                odom = _odometry(T, stamp, rec.u[k], rec.w[k], ros1=True)
                w.write(c_odom, ns, ts.serialize_ros1(odom, "nav_msgs/msg/Odometry"))
    return path
