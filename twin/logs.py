"""Log writers for the twin's runs: CSV and ROS 2 MCAP (issue 2 item 7, DESIGN.md "Logs").

CSV
    Header ``t,u_ref,w_ref,u,w`` (SI units: s, m/s, rad/s) then the ``extra_columns``
    asked for, then ``encoder_window`` (s, the encoders' differencing window, from each
    :class:`~twin.observation.Encoders`) unless asked for earlier. ``u`` and ``w`` are what
    the encoders measured at ``t``; ``u_ref`` and ``w_ref`` are the command applied from
    ``t`` on (zero-order hold). The extra columns :data:`TRUTH_COLUMNS` are filled from the
    ground truth passed to :meth:`LogWriter.write`; any other extra column from its
    ``extra`` mapping; a column without a value is left empty.

MCAP (ROS 2 profile, CDR, message definitions embedded as ``ros2msg`` text, no ROS needed)
    ``/cmd_vel``            ``geometry_msgs/msg/Twist``     the command (linear.x, angular.z)
    ``/odom``               ``nav_msgs/msg/Odometry``        encoder twist; pose by encoder
                                                             dead-reckoning of the axle centre
    ``/scan``               ``sensor_msgs/msg/LaserScan``    REP 117: ``inf`` no return,
                                                             ``nan`` dropout
    ``/ground_truth/odom``  ``nav_msgs/msg/Odometry``        the simulator's truth (axle pose,
                                                             u, ω), for metrics only

Every message is stamped with the run's time ``t`` (header stamp and MCAP ``log_time``, in
nanoseconds from ``t = 0``). A metadata record ``wheelchair_twin`` holds facts about the
recording: ``encoder_window`` (s, from the encoders written) and whatever the caller adds
(``excite``: ``encoder_step``, ``input_delay``). Files are written all-or-nothing through
:func:`twin.atomic.atomic_write`: an exception inside the ``with`` block leaves no file.
"""

from __future__ import annotations

import contextlib
import csv
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType

import numpy as np

from wheelchair_twin.twin.atomic import atomic_write
from wheelchair_twin.twin.errors import InputError
from wheelchair_twin.twin.observation import Encoders, GroundTruth, Scan

BASE_COLUMNS = ("t", "u_ref", "w_ref", "u", "w")
#: Extra CSV columns that :meth:`LogWriter.write` fills from the ground truth.
#: name of the MCAP metadata record with facts about the recording (e.g. the encoder
#: window, key ``encoder_window`` in seconds); CSV logs carry the same as a column.
METADATA_NAME = "wheelchair_twin"
ENCODER_WINDOW_COLUMN = "encoder_window"
#: metadata key of the dead time (s) between a command's stamp and its effect.
INPUT_DELAY_KEY = "input_delay"
#: metadata key of the step (s) at which a simulated chair's wheels move (0: continuous).
ENCODER_STEP_KEY = "encoder_step"
TRUTH_COLUMNS = ("truth_x", "truth_y", "truth_psi", "truth_u", "truth_w")

CMD_TOPIC = "/cmd_vel"
ODOM_TOPIC = "/odom"
SCAN_TOPIC = "/scan"
TRUTH_TOPIC = "/ground_truth/odom"

_SEP = "=" * 80

_VECTOR3 = """MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z"""

_HEADER = """MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id"""

#: ``geometry_msgs/msg/Twist``, concatenated ``ros2msg`` definition.
TWIST_MSGDEF = "\n".join(["geometry_msgs/Vector3 linear", "geometry_msgs/Vector3 angular",
                          _SEP, _VECTOR3])

#: ``geometry_msgs/msg/TwistStamped`` (the readers accept it; the twin writes Twist).
TWIST_STAMPED_MSGDEF = "\n".join([
    "std_msgs/Header header", "geometry_msgs/Twist twist",
    _SEP, _HEADER,
    _SEP, "MSG: geometry_msgs/Twist", "geometry_msgs/Vector3 linear",
    "geometry_msgs/Vector3 angular",
    _SEP, _VECTOR3,
])

#: ``nav_msgs/msg/Odometry``.
ODOMETRY_MSGDEF = "\n".join([
    "std_msgs/Header header",
    "string child_frame_id",
    "geometry_msgs/PoseWithCovariance pose",
    "geometry_msgs/TwistWithCovariance twist",
    _SEP, _HEADER,
    _SEP, "MSG: geometry_msgs/PoseWithCovariance", "geometry_msgs/Pose pose",
    "float64[36] covariance",
    _SEP, "MSG: geometry_msgs/Pose", "geometry_msgs/Point position",
    "geometry_msgs/Quaternion orientation",
    _SEP, "MSG: geometry_msgs/Point", "float64 x", "float64 y", "float64 z",
    _SEP, "MSG: geometry_msgs/Quaternion", "float64 x 0", "float64 y 0", "float64 z 0",
    "float64 w 1",
    _SEP, "MSG: geometry_msgs/TwistWithCovariance", "geometry_msgs/Twist twist",
    "float64[36] covariance",
    _SEP, "MSG: geometry_msgs/Twist", "geometry_msgs/Vector3 linear",
    "geometry_msgs/Vector3 angular",
    _SEP, _VECTOR3,
])

#: ``sensor_msgs/msg/LaserScan``.
LASER_SCAN_MSGDEF = "\n".join([
    "std_msgs/Header header",
    "float32 angle_min", "float32 angle_max", "float32 angle_increment",
    "float32 time_increment", "float32 scan_time",
    "float32 range_min", "float32 range_max",
    "float32[] ranges", "float32[] intensities",
    _SEP, _HEADER,
])


def stamp(t: float) -> dict:
    """``builtin_interfaces/Time`` of ``t`` seconds."""
    ns = to_ns(t)
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def to_ns(t: float) -> int:
    """Seconds to integer nanoseconds (the MCAP ``log_time``)."""
    return int(round(float(t) * 1e9))


def _twist(u: float, w: float) -> dict:
    return {"linear": {"x": float(u), "y": 0.0, "z": 0.0},
            "angular": {"x": 0.0, "y": 0.0, "z": float(w)}}


def _odometry(t: float, frame: str, x: float, y: float, psi: float, u: float,
              w: float) -> dict:
    zeros = [0.0] * 36
    return {
        "header": {"stamp": stamp(t), "frame_id": frame},
        "child_frame_id": "base_link",
        "pose": {
            "pose": {
                "position": {"x": float(x), "y": float(y), "z": 0.0},
                "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(psi / 2),
                                "w": math.cos(psi / 2)},
            },
            "covariance": zeros,
        },
        "twist": {"twist": _twist(u, w), "covariance": zeros},
    }


def _laser_scan(scan: Scan, scan_time: float) -> dict:
    angles = np.asarray(scan.angles, float)
    n = angles.size
    inc = float((angles[-1] - angles[0]) / (n - 1)) if n > 1 else 0.0
    return {
        "header": {"stamp": stamp(scan.t), "frame_id": "laser"},
        "angle_min": float(angles[0]) if n else 0.0,
        "angle_max": float(angles[-1]) if n else 0.0,
        "angle_increment": inc,
        "time_increment": 0.0,
        "scan_time": float(scan_time),
        "range_min": 0.0,
        "range_max": float(scan.max_range),
        "ranges": np.asarray(scan.ranges, np.float32).tolist(),
        "intensities": [],
    }


class _DeadReckoning:
    """Pose of the axle centre integrated from the encoders' (u, ω) (midpoint heading)."""

    def __init__(self) -> None:
        self.x = self.y = self.psi = 0.0
        self._last: tuple[float, float, float] | None = None

    def update(self, t: float, u: float, w: float) -> tuple[float, float, float]:
        if self._last is not None:
            t0, u0, w0 = self._last
            dt = t - t0
            # The velocities measured at t are those over the period that just ended.
            mid = self.psi + 0.5 * w * dt
            self.x += u * math.cos(mid) * dt
            self.y += u * math.sin(mid) * dt
            self.psi = math.remainder(self.psi + w * dt, 2 * math.pi)
        self._last = (t, u, w)
        return self.x, self.y, self.psi


class LogWriter:
    """Write a run's log as CSV or MCAP, chosen by the suffix of ``path``.

    Use as a context manager (or call :meth:`close`); if the ``with`` body raises, the
    partial file is discarded and ``path`` is left as it was.

    Args:
        path: ``*.csv`` or ``*.mcap``.
        extra_columns: CSV columns after ``t,u_ref,w_ref,u,w`` (see :data:`TRUTH_COLUMNS`);
            ignored for MCAP, where ground truth has its own topic.
    """

    def __init__(self, path: str | os.PathLike[str], *,
                 extra_columns: Sequence[str] = (),
                 metadata: Mapping[str, str] | None = None) -> None:
        self.path = Path(path)
        suffix = self.path.suffix.lower()
        if suffix not in (".csv", ".mcap"):
            raise InputError(self.path, "suffix",
                             f"unknown log format {suffix or '(none)'!r}; use .csv or .mcap")
        self.format = suffix[1:]
        self.extra_columns = tuple(extra_columns)
        if self.format == "csv" and ENCODER_WINDOW_COLUMN not in self.extra_columns:
            self.extra_columns += (ENCODER_WINDOW_COLUMN,)
        self._metadata = {k: str(v) for k, v in (metadata or {}).items()}
        dup = set(BASE_COLUMNS) & set(self.extra_columns)
        if dup or len(set(self.extra_columns)) != len(self.extra_columns):
            raise InputError("<argument>", "extra_columns",
                             f"duplicate column names in {self.extra_columns}")
        self._stack = contextlib.ExitStack()
        self._closed = False
        self._last_t: float | None = None
        self._last_scan_t: float | None = None
        self._odom = _DeadReckoning()
        if self.format == "csv":
            fh = self._stack.enter_context(atomic_write(self.path, "w", newline="",
                                                        encoding="utf-8"))
            self._csv = csv.writer(fh, lineterminator="\n")
            self._csv.writerow(BASE_COLUMNS + self.extra_columns)
        else:
            from mcap_ros2.writer import Writer

            fh = self._stack.enter_context(atomic_write(self.path, "wb"))
            self._mcap = Writer(fh)
            self._schemas = {
                "twist": self._mcap.register_msgdef("geometry_msgs/msg/Twist", TWIST_MSGDEF),
                "odom": self._mcap.register_msgdef("nav_msgs/msg/Odometry", ODOMETRY_MSGDEF),
                "scan": self._mcap.register_msgdef("sensor_msgs/msg/LaserScan",
                                                   LASER_SCAN_MSGDEF),
            }

    def write(self, t: float, u_ref: float, w_ref: float, encoders: Encoders,
              scan: Scan | None = None, truth: GroundTruth | None = None,
              extra: Mapping[str, float] | None = None) -> None:
        """Log one control period: the command applied from ``t`` and what was measured.

        Args:
            t: time (s); strictly increasing from call to call.
            u_ref, w_ref: the command (m/s, rad/s).
            encoders: the encoder reading at ``t`` (its ``u``, ``w`` are logged).
            scan: the laser scan, if one was taken (MCAP only).
            truth: ground truth (CSV truth columns, MCAP ``/ground_truth/odom``).
            extra: values of other extra CSV columns.
        """
        if self._closed:
            raise ValueError(f"{self.path}: log already closed")
        t = float(t)
        if self._last_t is not None and not t > self._last_t:
            raise ValueError(f"{self.path}: time {t} does not increase (last {self._last_t})")
        self._last_t = t
        self._metadata.setdefault(ENCODER_WINDOW_COLUMN, repr(float(encoders.window)))
        u, w = float(encoders.u), float(encoders.w)
        x, y, psi = self._odom.update(t, u, w)
        if self.format == "csv":
            values = {}
            if truth is not None:
                values.update(zip(TRUTH_COLUMNS, (*np.asarray(truth.axle, float)[:3],
                                                  truth.u, truth.w), strict=True))
            values[ENCODER_WINDOW_COLUMN] = float(encoders.window)
            if extra:
                values.update(extra)
            row = [repr(v) for v in (t, float(u_ref), float(w_ref), u, w)]
            row += [repr(float(values[c])) if c in values else "" for c in self.extra_columns]
            self._csv.writerow(row)
            return
        ns = to_ns(t)
        self._mcap.write_message(CMD_TOPIC, self._schemas["twist"], _twist(u_ref, w_ref),
                                 log_time=ns, publish_time=ns)
        self._mcap.write_message(ODOM_TOPIC, self._schemas["odom"],
                                 _odometry(t, "odom", x, y, psi, u, w),
                                 log_time=ns, publish_time=ns)
        if scan is not None:
            scan_ns = to_ns(scan.t)
            period = scan.t - self._last_scan_t if self._last_scan_t is not None else 0.0
            self._last_scan_t = scan.t
            self._mcap.write_message(SCAN_TOPIC, self._schemas["scan"],
                                     _laser_scan(scan, period),
                                     log_time=scan_ns, publish_time=scan_ns)
        if truth is not None:
            tx, ty, tpsi = np.asarray(truth.axle, float)[:3]
            tns = to_ns(truth.t)
            self._mcap.write_message(TRUTH_TOPIC, self._schemas["odom"],
                                     _odometry(truth.t, "world", tx, ty, tpsi, truth.u,
                                               truth.w),
                                     log_time=tns, publish_time=tns)

    def close(self) -> None:
        """Finish the file and move it into place."""
        if self._closed:
            return
        self._closed = True
        if self.format == "mcap":
            if self._metadata:
                self._mcap.add_metadata(METADATA_NAME, self._metadata)
            self._mcap.finish()
        self._stack.close()

    def abort(self, exc: BaseException | None = None) -> None:
        """Discard the partial file; ``path`` is left untouched."""
        if self._closed:
            return
        self._closed = True
        exc = exc or RuntimeError("log aborted")
        with contextlib.suppress(BaseException):
            self._stack.__exit__(type(exc), exc, exc.__traceback__)

    def __enter__(self) -> LogWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc is None:
            self.close()
        else:
            self.abort(exc)
