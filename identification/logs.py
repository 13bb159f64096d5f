"""Read identification logs (CSV, ROS 2 / ROS 1 bags) into segments with their commands.

Formats (issue 3 item 1, issue 12 item 2; written by :mod:`twin.logs`, or by a real chair):

* CSV with header ``t,u_ref,w_ref,u,w`` (s, m/s, rad/s), more columns allowed. A row is
  the command applied from ``t`` on and the velocities measured at ``t``.
* ROS bags, read with the ``rosbags`` package (no ROS installation): a rosbag2 folder
  (``metadata.yaml`` with one or more ``.mcap`` or ``.db3`` files, split bags included),
  a single ``.mcap`` or ``.db3`` file, or a ROS 1 ``.bag``. Commands on ``cmd_topic``
  (``geometry_msgs/Twist`` or ``TwistStamped``: ``linear.x``, ``angular.z``), measured
  velocities on ``odom_topic`` (``nav_msgs/Odometry``: ``twist.twist.linear.x``,
  ``twist.twist.angular.z``).

Times (``time_source``): ``"auto"`` takes ``header.stamp`` for stamped messages (when the
odometry was measured, when the command was issued) and the recorder's ``log_time`` for a
plain ``Twist``, which has no header; a topic whose header stamps are all zero (never
set) falls back to ``log_time``. ``"header"`` insists on header stamps, ``"log"`` takes
``log_time`` for both. Bag times are seconds from the earliest stamp read.

Commands stay in continuous time: each holds from its own stamp until the next one
(``Segment.cmd``), at whatever rate and phase it was published; the shooting grid
(:mod:`identification.grid`) integrates the model with them, and an input delay shifts
them. ``u_ref``/``w_ref`` of a segment are the commands in force at the measurement times
(for the least-squares start and for plots). Measurements before the first command are
dropped.

Segments: a measurement interval longer than ``gap_factor`` × the median splits a file
(in a bag also longer than ``BAG_MIN_GAP``: its commands are known in between, so dropped
odometry messages do not split it); nothing is integrated across a gap. A command holds
until the next one, as on a chair without a command timeout. Each file is one experiment.

Every problem raises :class:`twin.errors.InputError` naming the file and the line,
column, topic or message, including values outside what a wheelchair can report
(``MAX_SPEED``, ``MAX_YAW_RATE``, ``MAX_TIME``) — a CSV of 1e300s is refused here, before
any arithmetic overflows.
"""

from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from wheelchair_twin.twin.errors import InputError

REQUIRED_COLUMNS = ("t", "u_ref", "w_ref", "u", "w")
CMD_TYPES = ("geometry_msgs/msg/Twist", "geometry_msgs/Twist",
             "geometry_msgs/msg/TwistStamped", "geometry_msgs/TwistStamped")
ODOM_TYPES = ("nav_msgs/msg/Odometry", "nav_msgs/Odometry")
#: Default: at least this many samples per file (six parameters plus initial states).
MIN_SAMPLES = 20
#: Segments shorter than this are dropped (nothing to simulate over).
MIN_SEGMENT = 3
#: Largest |u|, |u_ref| (m/s) and |ω|, |ω_ref| (rad/s) a log may hold: far beyond any
#: wheelchair (≈ 3 m/s, 3 rad/s), small enough that no product or square overflows.
MAX_SPEED = 100.0
MAX_YAW_RATE = 100.0
#: Largest |t| (s): a century, so Unix times fit and nonsense like 1e300 does not.
MAX_TIME = 3.2e9
TIME_SOURCES = ("auto", "header", "log")
#: In a bag the commands are known between odometry messages, so the model is integrated
#: across dropped odometry: only a silence longer than this (s, and than ``gap_factor``
#: × the median) splits a segment.
BAG_MIN_GAP = 0.5
BAG_SUFFIXES = (".mcap", ".db3", ".bag")


@dataclass
class Segment:
    """A stretch of log without gaps, on the measurement time base.

    Attributes:
        t: (n,) measurement times (s), strictly increasing.
        u_ref, w_ref: (n,) the command in force at ``t[k]`` (m/s, rad/s).
        u, w: (n,) measured velocities at ``t[k]`` (m/s, rad/s).
        source: the file it came from.
        index: its number within the file.
        cmd: the command signal ``(times, u_ref, ω_ref)``, piecewise constant from each
            stamp to the next (commands at their own rates and phases); ``None``: the
            commands switch at the measurement times (``u_ref[k]`` on [t[k], t[k+1]),
            as in a CSV log).
    """

    t: np.ndarray
    u_ref: np.ndarray
    w_ref: np.ndarray
    u: np.ndarray
    w: np.ndarray
    source: str = ""
    index: int = 0
    cmd: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def __len__(self) -> int:
        return int(self.t.size)

    def commands(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The command signal ``(times, u_ref, ω_ref)`` that drives this segment."""
        if self.cmd is None:
            return (np.asarray(self.t, float), np.asarray(self.u_ref, float),
                    np.asarray(self.w_ref, float))
        return self.cmd

    def slice(self, sl: slice, index: int | None = None) -> Segment:
        """The samples ``sl`` of this segment (with the same command signal, or, for a
        segment without one, the commands of those samples)."""
        return Segment(self.t[sl], self.u_ref[sl], self.w_ref[sl], self.u[sl], self.w[sl],
                       self.source, self.index if index is None else index, self.cmd)


@dataclass
class Experiment:
    """One log file: its segments in time order and what it says about itself.

    Attributes:
        source: the file (or bag folder).
        segments: the segments, in time order.
        window: the encoder window the log records (s), if it records one.
        delay: the input delay the log records (s), if it records one.
        encoder_step: the step (s) at which a simulated chair's wheels move, if the log
            records one (the twin's do; :func:`identification.model.predict`).
        time_source: the times used, per topic (bags), e.g. ``{"/odom": "header"}``.
        origin: the time (s, in the bag's clock) that bag times count from.
    """

    source: str
    segments: list[Segment] = field(default_factory=list)
    window: float | None = None
    delay: float | None = None
    encoder_step: float | None = None
    time_source: dict[str, str] = field(default_factory=dict)
    origin: float = 0.0

    @property
    def n_samples(self) -> int:
        return sum(len(s) for s in self.segments)


def split_gaps(t: np.ndarray, gap_factor: float = 3.0, min_gap: float = 0.0) -> list[slice]:
    """Slices of ``t`` between gaps (a step > ``gap_factor`` × median step and
    > ``min_gap``)."""
    t = np.asarray(t, float)
    if t.size < 2:
        return [slice(0, t.size)]
    dt = np.diff(t)
    limit = max(gap_factor * float(np.median(dt)), min_gap)
    cuts = np.flatnonzero(dt > limit) + 1
    edges = [0, *cuts.tolist(), t.size]
    return [slice(a, b) for a, b in zip(edges[:-1], edges[1:], strict=True)]


def zoh_align(t_cmd: np.ndarray, u_cmd: np.ndarray, w_cmd: np.ndarray,
              t_meas: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Zero-order hold of the commands at the measurement times.

    Returns ``(u_ref, w_ref, ok)``: for each measurement the last command with
    ``t_cmd <= t_meas`` (the latest one of equal time stamps), and ``ok`` false where no
    command had arrived yet (those entries of ``u_ref``/``w_ref`` are nan).
    """
    t_cmd = np.asarray(t_cmd, float)
    order = np.argsort(t_cmd, kind="stable")
    t_cmd = t_cmd[order]
    u_cmd = np.asarray(u_cmd, float)[order]
    w_cmd = np.asarray(w_cmd, float)[order]
    idx = np.searchsorted(t_cmd, np.asarray(t_meas, float), side="right") - 1
    ok = idx >= 0
    safe = np.where(ok, idx, 0)
    u_ref = np.where(ok, u_cmd[safe] if u_cmd.size else np.nan, np.nan)
    w_ref = np.where(ok, w_cmd[safe] if w_cmd.size else np.nan, np.nan)
    return u_ref, w_ref, ok


def make_segments(source: str, t: np.ndarray, u_ref: np.ndarray, w_ref: np.ndarray,
                  u: np.ndarray, w: np.ndarray, *, gap_factor: float = 3.0,
                  min_samples: int = MIN_SAMPLES, field_name: str = "t",
                  cmd: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
                  min_gap: float = 0.0) -> Experiment:
    """Split aligned arrays at gaps into an :class:`Experiment`; check there is enough.

    ``cmd``: the log's command signal (bags); ``None``: each segment's own rows (CSV), so
    that no command is held across a gap.
    """
    exp = Experiment(source)
    for sl in split_gaps(t, gap_factor, min_gap):
        if sl.stop - sl.start >= MIN_SEGMENT:
            exp.segments.append(Segment(t[sl], u_ref[sl], w_ref[sl], u[sl], w[sl], source,
                                        len(exp.segments), cmd))
    if exp.n_samples < min_samples:
        raise InputError(source, field_name,
                         f"only {exp.n_samples} usable samples; at least {min_samples} are "
                         "needed to identify the six parameters")
    return exp


def _check_times(source: str, t: np.ndarray, where: list[str]) -> None:
    """Strictly increasing time; ``where[k]`` names sample ``k`` (a line or a message)."""
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        if dt[bad[0]] == 0:
            raise InputError(source, where[k],
                             f"duplicated time stamp t={float(t[k]):.9g} s (also at "
                             f"{where[k - 1]})")
        raise InputError(source, where[k],
                         f"time not increasing: t={float(t[k]):.9g} s after "
                         f"t={float(t[k - 1]):.9g} s")


_LIMITS = {"t": MAX_TIME, "u_ref": MAX_SPEED, "u": MAX_SPEED, "w_ref": MAX_YAW_RATE,
           "w": MAX_YAW_RATE}
_UNITS = {"t": "s", "u_ref": "m/s", "u": "m/s", "w_ref": "rad/s", "w": "rad/s"}


def _check_range(source: str, where: str, name: str, v: float) -> None:
    if abs(v) > _LIMITS[name]:
        raise InputError(source, where, f"{name} = {v:.6g} {_UNITS[name]} is outside "
                         f"±{_LIMITS[name]:g} {_UNITS[name]}, more than any wheelchair")


def read_csv(path: str | os.PathLike[str], *, gap_factor: float = 3.0,
             min_samples: int = MIN_SAMPLES) -> Experiment:
    """Read a CSV log (header ``t,u_ref,w_ref,u,w``, extra columns allowed)."""
    source = str(path)
    p = Path(path)
    if p.is_dir():
        raise InputError(source, "", "is a folder; expected a CSV file")
    try:
        text = p.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise InputError(source, "", "no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(source, "", f"cannot read: {exc}") from None
    rows = [(n, r) for n, r in enumerate(csv.reader(io.StringIO(text)), start=1)
            if r and any(c.strip() for c in r)]
    if not rows:
        raise InputError(source, "", "empty file; expected a header t,u_ref,w_ref,u,w")
    head_line, header = rows[0]
    header = [h.strip() for h in header]
    for col in REQUIRED_COLUMNS:
        if col not in header:
            raise InputError(source, f"column {col}",
                             f"missing; the header (line {head_line}) has {','.join(header)}")
    cols = [header.index(c) for c in REQUIRED_COLUMNS]
    data = rows[1:]
    if not data:
        raise InputError(source, "", "no data rows after the header")
    values = np.empty((len(data), len(cols)))
    lines = []
    for i, (n, row) in enumerate(data):
        lines.append(f"line {n}")
        if len(row) != len(header):
            raise InputError(source, f"line {n}",
                             f"{len(row)} fields, the header has {len(header)}")
        for j, c in enumerate(cols):
            cell = row[c].strip()
            name = REQUIRED_COLUMNS[j]
            try:
                v = float(cell)
            except ValueError:
                raise InputError(source, f"line {n}",
                                 f"column {name}: {cell!r} is not a number") from None
            if not math.isfinite(v):
                raise InputError(source, f"line {n}",
                                 f"column {name}: {cell!r} is not finite")
            _check_range(source, f"line {n}", name, v)
            values[i, j] = v
    t, u_ref, w_ref, u, w = values.T
    _check_times(source, t, lines)
    exp = make_segments(source, t, u_ref, w_ref, u, w, gap_factor=gap_factor,
                        min_samples=min_samples)
    exp.window = _csv_value(header, data, "encoder_window")
    exp.delay = _csv_value(header, data, "input_delay")
    exp.encoder_step = _csv_value(header, data, "encoder_step")
    return exp


def _csv_value(header: list[str], data: list, column: str) -> float | None:
    """The first value of an optional metadata column (``None`` if absent or empty)."""
    if column not in header:
        return None
    j = header.index(column)
    for _, row in data:
        cell = row[j].strip() if j < len(row) else ""
        if cell:
            try:
                v = float(cell)
            except ValueError:
                return None
            return v if math.isfinite(v) else None
    return None


def _topic_summary(types: dict[str, str]) -> str:
    return ", ".join(f"{k} ({v})" for k, v in sorted(types.items())) or "no topics"


def _bag_paths(path: Path) -> list[Path]:
    """What ``rosbags`` opens: a rosbag2 folder or file, or one ROS 1 bag."""
    if path.is_dir():
        if not (path / "metadata.yaml").exists():
            raise InputError(path, "", "a folder without metadata.yaml; expected a rosbag2 "
                             "recording (metadata.yaml with .mcap or .db3 files)")
        return [path]
    return [path]


def _stamp(msg) -> float | None:
    """header.stamp in seconds, or None without a header."""
    header = getattr(msg, "header", None)
    if header is None:
        return None
    st = header.stamp
    return int(st.sec) * 1_000_000_000 + int(st.nanosec)


def read_bag(path: str | os.PathLike[str], *, cmd_topic: str = "/cmd_vel",
             odom_topic: str = "/odom", time_source: str = "auto",
             gap_factor: float = 3.0, min_samples: int = MIN_SAMPLES) -> Experiment:
    """Read a ROS bag (rosbag2 folder, ``.mcap``, ``.db3``, ROS 1 ``.bag``) with rosbags:
    commands (Twist/TwistStamped) and the Odometry twist, times as ``time_source`` says."""
    from rosbags.highlevel import AnyReader

    source = str(path)
    p = Path(path)
    if time_source not in TIME_SOURCES:
        raise InputError("<argument>", "--time-source",
                         f"{time_source!r}; expected one of {', '.join(TIME_SOURCES)}")
    if not p.exists():
        raise InputError(source, "", "no such file")
    if p.is_file() and p.stat().st_size == 0:
        raise InputError(source, "", "empty file; expected a ROS bag")
    types: dict[str, str] = {}
    got: dict[str, list[tuple[int, int | None, float, float]]] = {cmd_topic: [],
                                                                   odom_topic: []}
    kinds: dict[str, str] = {}
    try:
        with AnyReader(_bag_paths(p)) as reader:
            for conn in reader.connections:
                types[conn.topic] = conn.msgtype
            for topic in (odom_topic, cmd_topic):
                if topic not in types:
                    raise InputError(source, f"topic {topic}",
                                     f"no messages; the bag has: {_topic_summary(types)}")
                wanted = CMD_TYPES if topic == cmd_topic else ODOM_TYPES
                if types[topic] not in wanted:
                    raise InputError(source, f"topic {topic}",
                                     f"has type {types[topic]}, expected "
                                     f"{' or '.join(wanted[::2])}")
                kinds[topic] = types[topic]
            conns = [c for c in reader.connections if c.topic in (cmd_topic, odom_topic)]
            for conn, log_time, raw in reader.messages(connections=conns):
                msg = reader.deserialize(raw, conn.msgtype)
                if conn.topic == odom_topic:
                    tw = msg.twist.twist
                elif "TwistStamped" in conn.msgtype:
                    tw = msg.twist
                else:
                    tw = msg
                got[conn.topic].append((int(log_time), _stamp(msg), float(tw.linear.x),
                                        float(tw.angular.z)))
    except InputError:
        raise
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # rosbags and its storages raise many kinds on a damaged bag
        kind = {".mcap": "MCAP", ".db3": "SQLite", ".bag": "ROS 1"}.get(p.suffix.lower(),
                                                                      "rosbag2")
        raise InputError(source, "", f"truncated or corrupt {kind} bag "
                         f"({type(exc).__name__}: {exc}); a recording cut short by a crash "
                         "may be repaired with `ros2 bag reindex` or `mcap recover`"
                         ) from None
    for topic in (cmd_topic, odom_topic):
        if not got[topic]:
            raise InputError(source, f"topic {topic}",
                             f"no messages; the bag has: {_topic_summary(types)}")
    times: dict[str, np.ndarray] = {}
    used: dict[str, str] = {}
    vals: dict[str, np.ndarray] = {}
    for topic in (cmd_topic, odom_topic):
        rows = got[topic]
        log_ns = np.array([r[0] for r in rows], np.int64)
        stamps = [r[1] for r in rows]
        has_header = stamps[0] is not None
        if time_source == "header" and not has_header:
            raise InputError(source, f"topic {topic}",
                             f"{kinds[topic]} has no header stamp; use --time-source auto "
                             "or log")
        if has_header and time_source != "log" and any(st != 0 for st in stamps):
            times[topic] = np.array(stamps, np.int64)
            used[topic] = "header.stamp"
        else:
            times[topic] = log_ns
            used[topic] = "log_time"
        vals[topic] = np.array([r[2:] for r in rows], float)
        bad = np.flatnonzero(~np.isfinite(vals[topic]).all(axis=1))
        if bad.size:
            k = int(bad[0])
            raise InputError(source, f"topic {topic}",
                             f"message {k} (t = {times[topic][k] / 1e9:.9g} s) has a value "
                             "that is not finite")
        for k in range(len(rows)):
            for name, v in zip(("u", "w"), vals[topic][k], strict=True):
                if abs(v) > _LIMITS[name]:
                    _check_range(source, f"topic {topic} message {k}",
                                 name + ("_ref" if topic == cmd_topic else ""), float(v))
    origin = int(min(times[cmd_topic].min(), times[odom_topic].min()))
    tc = (times[cmd_topic] - origin) / 1e9
    to = (times[odom_topic] - origin) / 1e9
    if tc.min() > to.max() or to.min() > tc.max():
        raise InputError(source, f"topic {cmd_topic}",
                         f"its times ({used[cmd_topic]}, {tc.min():.3f}…{tc.max():.3f} s) do "
                         f"not overlap those of {odom_topic} ({used[odom_topic]}, "
                         f"{to.min():.3f}…{to.max():.3f} s): two clocks? try --time-source "
                         "log")
    order = np.argsort(to, kind="stable")
    to = to[order]
    o_vals = vals[odom_topic][order]
    _check_times(source, to, [f"topic {odom_topic} message {int(k)}" for k in order])
    corder = np.argsort(tc, kind="stable")
    tc = tc[corder]
    c_vals = vals[cmd_topic][corder]
    u_ref, w_ref, ok = zoh_align(tc, c_vals[:, 0], c_vals[:, 1], to)
    exp = make_segments(source, to[ok], u_ref[ok], w_ref[ok], o_vals[ok, 0], o_vals[ok, 1],
                        gap_factor=gap_factor, min_samples=min_samples,
                        field_name=f"topic {odom_topic}",
                        cmd=(tc, c_vals[:, 0].copy(), c_vals[:, 1].copy()),
                        min_gap=BAG_MIN_GAP)
    exp.time_source = used
    exp.origin = origin / 1e9
    exp.window, exp.delay, exp.encoder_step = _bag_metadata(p)
    return exp


def read_mcap(path: str | os.PathLike[str], *, cmd_topic: str = "/cmd_vel",
              odom_topic: str = "/odom", gap_factor: float = 3.0,
              min_samples: int = MIN_SAMPLES, time_source: str = "auto") -> Experiment:
    """Read a ROS 2 MCAP bag (:func:`read_bag`)."""
    return read_bag(path, cmd_topic=cmd_topic, odom_topic=odom_topic,
                    time_source=time_source, gap_factor=gap_factor, min_samples=min_samples)


def is_bag(path: str | os.PathLike[str]) -> bool:
    """A bag by its suffix or a rosbag2 folder."""
    p = Path(path)
    return p.suffix.lower() in BAG_SUFFIXES or p.is_dir()


def read_log(path: str | os.PathLike[str], *, cmd_topic: str = "/cmd_vel",
             odom_topic: str = "/odom", gap_factor: float = 3.0,
             min_samples: int = MIN_SAMPLES, time_source: str = "auto") -> Experiment:
    """Read one log: CSV, a rosbag2 folder, or a bag file by suffix."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".csv":
        return read_csv(path, gap_factor=gap_factor, min_samples=min_samples)
    if is_bag(p):
        return read_bag(path, cmd_topic=cmd_topic, odom_topic=odom_topic,
                        time_source=time_source, gap_factor=gap_factor,
                        min_samples=min_samples)
    if not p.exists():
        raise InputError(path, "", "no such file")
    raise InputError(path, "suffix", f"unknown log format {suffix or '(none)'!r}; "
                     "expected .csv, .mcap, .db3, .bag or a rosbag2 folder")


def read_logs(paths, **kwargs) -> list[Experiment]:
    """Read several logs: one :class:`Experiment` each."""
    return [read_log(p, **kwargs) for p in paths]


def split_holdout(experiments: list[Experiment], fraction: float
                  ) -> tuple[list[Segment], list[Segment]]:
    """(fit, hold-out) segments: the last ``fraction`` of each file's time span held out.

    A segment crossing the cut is split in two; pieces shorter than
    :data:`MIN_SEGMENT` samples are dropped.
    """
    if not 0.0 <= fraction < 1.0:
        raise InputError("<argument>", "holdout", f"{fraction} is not in [0, 1)")
    fit: list[Segment] = []
    held: list[Segment] = []
    for exp in experiments:
        if not exp.segments:
            continue
        if fraction == 0.0:
            fit.extend(exp.segments)
            continue
        t0 = exp.segments[0].t[0]
        t1 = exp.segments[-1].t[-1]
        cut = t0 + (1.0 - fraction) * (t1 - t0)
        for seg in exp.segments:
            k = int(np.searchsorted(seg.t, cut, side="left"))
            if k >= MIN_SEGMENT:
                fit.append(seg.slice(slice(0, k)))
            if len(seg) - k >= MIN_SEGMENT:
                held.append(seg.slice(slice(k, None)))
    return fit, held


def _bag_metadata(path: Path) -> tuple[float | None, float | None, float | None]:
    """(encoder window, input delay, encoder step) from the MCAP metadata record
    ``wheelchair_twin`` of a ``.mcap`` file or of the ``.mcap`` files of a rosbag2 folder
    (``None`` where the bag says nothing: a real chair's rarely does)."""
    from wheelchair_twin.twin.logs import (
        ENCODER_STEP_KEY,
        ENCODER_WINDOW_COLUMN,
        INPUT_DELAY_KEY,
        METADATA_NAME,
    )

    files = sorted(path.glob("*.mcap")) if path.is_dir() else [path]
    found: dict[str, float | None] = {ENCODER_WINDOW_COLUMN: None, INPUT_DELAY_KEY: None,
                                      ENCODER_STEP_KEY: None}
    for f in files:
        if f.suffix.lower() != ".mcap":
            continue
        try:
            from mcap.reader import make_reader

            with f.open("rb") as fh:
                for record in make_reader(fh).iter_metadata():
                    if record.name != METADATA_NAME:
                        continue
                    for key in found:
                        if found[key] is None and key in record.metadata:
                            found[key] = _finite(record.metadata[key])
        except KeyboardInterrupt:
            raise
        except Exception:  # a bag without a summary or metadata: it says nothing
            continue
    return (found[ENCODER_WINDOW_COLUMN], found[INPUT_DELAY_KEY], found[ENCODER_STEP_KEY])


def _finite(text: str) -> float | None:
    try:
        v = float(text)
    except ValueError:
        return None
    return v if math.isfinite(v) else None


def recorded_encoder_window(path: str | os.PathLike[str]) -> float | None:
    """The encoder averaging window a log says it was recorded with, if it says.

    CSV: an ``encoder_window`` column (seconds, first data row). MCAP: the metadata
    record ``wheelchair_twin`` with key ``encoder_window``. Logs from the twin carry it;
    a real chair's usually do not (``None``).
    """
    p = Path(path)
    try:
        if p.suffix.lower() == ".csv":
            with p.open(encoding="utf-8-sig", newline="") as fh:
                reader = csv.reader(fh)
                header = [h.strip() for h in next(reader, [])]
                rows = [(0, r) for r in [next(reader, None)] if r]
            return _csv_value(header, rows, "encoder_window")
        if is_bag(p):
            return _bag_metadata(p)[0]
    except (OSError, UnicodeDecodeError):
        return None
    return None
