"""Read identification logs (CSV, ROS 2 MCAP) into segments on one time base.

Formats (issue 3 item 1; written by :mod:`twin.logs`, or by a real chair):

* CSV with header ``t,u_ref,w_ref,u,w`` (s, m/s, rad/s), more columns allowed. A row is
  the command applied from ``t`` on and the velocities measured at ``t``.
* MCAP (ROS 2 profile, CDR): commands on ``cmd_topic`` (``geometry_msgs/msg/Twist`` or
  ``TwistStamped``: ``linear.x``, ``angular.z``), measured velocities on ``odom_topic``
  (``nav_msgs/msg/Odometry``: ``twist.twist.linear.x``, ``twist.twist.angular.z``). Times
  are the MCAP ``log_time`` of each message, the one clock that both a plain ``Twist``
  (no header) and ``Odometry`` have.

Time base: the measurement times. The command at a measurement time is the zero-order
hold of the last command received at or before it, as the chair applies commands;
measurements before the first command are dropped. A command that arrives between two
measurements therefore acts from the next measurement on (a delay of at most one sample).

Segments: a time step longer than ``gap_factor`` × the median step splits a file into
segments; nothing is interpolated across a gap. Each file is one experiment.

Every problem raises :class:`twin.errors.InputError` naming the file and the line, column
or topic.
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


@dataclass
class Segment:
    """A stretch of log without gaps, on the measurement time base.

    Attributes:
        t: (n,) measurement times (s), strictly increasing.
        u_ref, w_ref: (n,) command applied on ``[t[k], t[k+1])`` (m/s, rad/s).
        u, w: (n,) measured velocities at ``t[k]`` (m/s, rad/s).
        source: the file it came from.
        index: its number within the file.
    """

    t: np.ndarray
    u_ref: np.ndarray
    w_ref: np.ndarray
    u: np.ndarray
    w: np.ndarray
    source: str = ""
    index: int = 0

    def __len__(self) -> int:
        return int(self.t.size)

    def slice(self, sl: slice, index: int | None = None) -> Segment:
        """The samples ``sl`` of this segment."""
        return Segment(self.t[sl], self.u_ref[sl], self.w_ref[sl], self.u[sl], self.w[sl],
                       self.source, self.index if index is None else index)


@dataclass
class Experiment:
    """One log file: its segments in time order."""

    source: str
    segments: list[Segment] = field(default_factory=list)

    @property
    def n_samples(self) -> int:
        return sum(len(s) for s in self.segments)


def split_gaps(t: np.ndarray, gap_factor: float = 3.0) -> list[slice]:
    """Slices of ``t`` between gaps (a step > ``gap_factor`` × median step)."""
    t = np.asarray(t, float)
    if t.size < 2:
        return [slice(0, t.size)]
    dt = np.diff(t)
    limit = gap_factor * float(np.median(dt))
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
                  min_samples: int = MIN_SAMPLES, field_name: str = "t") -> Experiment:
    """Split aligned arrays at gaps into an :class:`Experiment`; check there is enough."""
    exp = Experiment(source)
    for sl in split_gaps(t, gap_factor):
        if sl.stop - sl.start >= MIN_SEGMENT:
            exp.segments.append(Segment(t[sl], u_ref[sl], w_ref[sl], u[sl], w[sl], source,
                                        len(exp.segments)))
    if exp.n_samples < min_samples:
        raise InputError(source, field_name,
                         f"only {exp.n_samples} usable samples; at least {min_samples} are "
                         "needed to identify the six parameters")
    return exp


def _check_times(source: str, t: np.ndarray, where: list[str]) -> None:
    """Strictly increasing time; ``where[k]`` names sample ``k`` (a line or a topic)."""
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        if dt[bad[0]] == 0:
            raise InputError(source, where[k],
                             f"duplicated time stamp t={t[k]!r} (also at {where[k - 1]})")
        raise InputError(source, where[k],
                         f"time not increasing: t={t[k]!r} after t={t[k - 1]!r}")


def read_csv(path: str | os.PathLike[str], *, gap_factor: float = 3.0,
             min_samples: int = MIN_SAMPLES) -> Experiment:
    """Read a CSV log (header ``t,u_ref,w_ref,u,w``, extra columns allowed)."""
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8-sig")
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
            try:
                v = float(cell)
            except ValueError:
                raise InputError(source, f"line {n}",
                                 f"column {REQUIRED_COLUMNS[j]}: {cell!r} is not a number"
                                 ) from None
            if not math.isfinite(v):
                raise InputError(source, f"line {n}",
                                 f"column {REQUIRED_COLUMNS[j]}: {cell!r} is not finite")
            values[i, j] = v
    t, u_ref, w_ref, u, w = values.T
    _check_times(source, t, lines)
    return make_segments(source, t, u_ref, w_ref, u, w, gap_factor=gap_factor,
                         min_samples=min_samples)


def _topic_summary(types: dict[str, str]) -> str:
    return ", ".join(f"{k} ({v})" for k, v in sorted(types.items())) or "no topics"


def read_mcap(path: str | os.PathLike[str], *, cmd_topic: str = "/cmd_vel",
              odom_topic: str = "/odom", gap_factor: float = 3.0,
              min_samples: int = MIN_SAMPLES) -> Experiment:
    """Read a ROS 2 MCAP bag: commands (Twist/TwistStamped) and Odometry twist."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    source = str(path)
    types: dict[str, str] = {}
    cmd: list[tuple[int, float, float]] = []
    odom: list[tuple[int, float, float]] = []
    factory = DecoderFactory()
    try:
        fh = open(path, "rb")  # noqa: SIM115 - closed below
    except FileNotFoundError:
        raise InputError(source, "", "no such file") from None
    except OSError as exc:
        raise InputError(source, "", f"cannot read: {exc}") from None
    with fh:
        if os.fstat(fh.fileno()).st_size == 0:
            raise InputError(source, "", "empty file; expected an MCAP bag")
        try:
            reader = make_reader(fh)
            decoders = {}
            for schema, channel, message in reader.iter_messages(log_time_order=True):
                name = schema.name if schema is not None else "(no schema)"
                types[channel.topic] = name
                if channel.topic not in (cmd_topic, odom_topic):
                    continue
                wanted = CMD_TYPES if channel.topic == cmd_topic else ODOM_TYPES
                if name not in wanted:
                    raise InputError(source, f"topic {channel.topic}",
                                     f"has type {name}, expected {' or '.join(wanted[::2])}")
                dec = decoders.get(channel.id)
                if dec is None:
                    dec = factory.decoder_for(channel.message_encoding, schema)
                    if dec is None:
                        raise InputError(source, f"topic {channel.topic}",
                                         f"cannot decode encoding {channel.message_encoding!r}"
                                         " (expected cdr with a ros2msg schema)")
                    decoders[channel.id] = dec
                msg = dec(message.data)
                if channel.topic == cmd_topic:
                    tw = msg.twist if "TwistStamped" in name else msg
                    cmd.append((message.log_time, tw.linear.x, tw.angular.z))
                if channel.topic == odom_topic:
                    tw = msg.twist.twist
                    odom.append((message.log_time, tw.linear.x, tw.angular.z))
        except InputError:
            raise
        except Exception as exc:  # the mcap readers raise many kinds on a damaged file
            raise InputError(source, "", f"truncated or corrupt MCAP bag "
                             f"({type(exc).__name__}: {exc})") from None
    for topic, got in ((cmd_topic, cmd), (odom_topic, odom)):
        if not got:
            raise InputError(source, f"topic {topic}",
                             f"no messages; the bag has: {_topic_summary(types)}")
    tc = np.array([c[0] for c in cmd], np.int64)
    to = np.array([o[0] for o in odom], np.int64)
    c_vals = np.array([c[1:] for c in cmd], float)
    o_vals = np.array([o[1:] for o in odom], float)
    for topic, vals, ts in ((cmd_topic, c_vals, tc), (odom_topic, o_vals, to)):
        bad = np.flatnonzero(~np.isfinite(vals).all(axis=1))
        if bad.size:
            k = int(bad[0])
            raise InputError(source, f"topic {topic}",
                             f"message {k} (log_time {ts[k] / 1e9:.9g} s) has a value that "
                             "is not finite")
    _check_times(source, to.astype(float), [f"topic {odom_topic}"] * to.size)
    t_cmd = tc / 1e9
    t = to / 1e9
    u_ref, w_ref, ok = zoh_align(t_cmd, c_vals[:, 0], c_vals[:, 1], t)
    return make_segments(source, t[ok], u_ref[ok], w_ref[ok], o_vals[ok, 0], o_vals[ok, 1],
                         gap_factor=gap_factor, min_samples=min_samples,
                         field_name=f"topic {odom_topic}")


def read_log(path: str | os.PathLike[str], *, cmd_topic: str = "/cmd_vel",
             odom_topic: str = "/odom", gap_factor: float = 3.0,
             min_samples: int = MIN_SAMPLES) -> Experiment:
    """Read one log, CSV or MCAP by suffix."""
    suffix = Path(path).suffix.lower()
    if suffix == ".csv":
        return read_csv(path, gap_factor=gap_factor, min_samples=min_samples)
    if suffix == ".mcap":
        return read_mcap(path, cmd_topic=cmd_topic, odom_topic=odom_topic,
                         gap_factor=gap_factor, min_samples=min_samples)
    raise InputError(path, "suffix", f"unknown log format {suffix or '(none)'!r}; "
                     "expected .csv or .mcap")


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


def recorded_encoder_window(path: str | os.PathLike[str]) -> float | None:
    """The encoder averaging window a log says it was recorded with, if it says.

    CSV: an ``encoder_window`` column (seconds, first data row). MCAP: the metadata
    record ``wheelchair_twin`` with key ``encoder_window``. Logs from the twin carry it;
    a real chair's usually do not (``None``).
    """
    from wheelchair_twin.twin.logs import ENCODER_WINDOW_COLUMN, METADATA_NAME

    p = Path(path)
    try:
        if p.suffix.lower() == ".csv":
            with p.open(encoding="utf-8-sig", newline="") as fh:
                reader = csv.reader(fh)
                header = [h.strip() for h in next(reader, [])]
                if ENCODER_WINDOW_COLUMN not in header:
                    return None
                row = next(reader, None)
                return float(row[header.index(ENCODER_WINDOW_COLUMN)]) if row else None
        if p.suffix.lower() == ".mcap":
            from mcap.reader import make_reader

            with p.open("rb") as fh:
                for record in make_reader(fh).iter_metadata():
                    if record.name == METADATA_NAME and ENCODER_WINDOW_COLUMN in record.metadata:
                        return float(record.metadata[ENCODER_WINDOW_COLUMN])
    except (OSError, ValueError, IndexError, StopIteration):
        return None
    except Exception:  # a broken bag: read_mcap reports it properly
        return None
    return None
