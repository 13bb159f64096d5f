"""What the browser view draws of the pipeline: one overlay per meshcat path, as plain
arrays per step (laser hits, features, the SLAM map and its ellipses, paths, the plan).

The SLAM's global frame is placed in the world at the true axle pose of the instant the
doorway was detected (its definition, paper §II-D), as the plots do: the detection that
started the SLAM running (a doorway left unconfirmed drops the SLAM, and the next one
starts another).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from wheelchair_twin.pipeline.beliefs import (  # the readers of the SLAM map and the plan
    ELLIPSE_POINTS,
    ellipses,
    plan_arrays,
    slam_raw,
)
from wheelchair_twin.pipeline.geometry import compose, points_to_parent

with warnings.catch_warnings():  # meshcat imports zmq.eventloop.ioloop (deprecated)
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat.geometry as mg
    import umsgpack


try:  # the C implementation, ~10× faster than meshcat's pure-Python umsgpack
    import msgpack as _msgpack
except ImportError:  # pragma: no cover
    _msgpack = None



LASER_RGB = 0xE02020
OVERLAY_Z = 0.03  # m: paths and plans are drawn just above the floor


# ---------------------------------------------------------------------------- overlays
@dataclass(frozen=True)
class OverlaySpec:
    """How one overlay is drawn."""

    key: str  # path below overlays/
    kind: str  # points, segments, line
    color: int
    size: float = 0.05  # point size (m)
    chair: bool = False  # drawn in the chair frame (moves with the chair body)


SPECS = (
    OverlaySpec("laser", "points", LASER_RGB, 0.1, chair=True),
    OverlaySpec("features/segments", "segments", 0x00A0FF, chair=True),
    OverlaySpec("features/corners", "points", 0x00E0E0, 0.12, chair=True),
    OverlaySpec("slam/walls", "segments", 0x101010),
    OverlaySpec("slam/corners", "points", 0x202020, 0.12),
    OverlaySpec("slam/door", "points", 0x9030C0, 0.2),
    OverlaySpec("slam/ellipses", "segments", 0x9030C0),
    OverlaySpec("path/estimated", "line", 0xD62728),
    OverlaySpec("path/true", "line", 0x2CA02C),
    OverlaySpec("plan/nodes", "points", 0x1F77B4, 0.1),
    OverlaySpec("plan/spline", "line", 0x1F77B4),
)
SPEC = {s.key: s for s in SPECS}


@dataclass
class StepState:
    """What one control step shows, as plain arrays (cheap to keep for a whole run)."""

    t: float
    poses: np.ndarray  # (n_moving, 7) scene body poses
    chair: np.ndarray  # (7,) chair body pose (position, w x y z quaternion)
    laser: np.ndarray  # (k, 2) hit points, chair frame
    segments: np.ndarray  # (m, 2, 2) chair frame
    corners: np.ndarray  # (c, 2) chair frame
    true_xy: np.ndarray  # (2,) true axle position (world)
    est_xy: np.ndarray | None  # (2,) estimated axle position (world)
    slam: dict | None = None  # the SLAM map and pose, global frame (:func:`slam_raw`)
    plan: object | None = None  # the planner's current Path (by reference)


def quat_matrix(pose7: np.ndarray) -> np.ndarray:
    """4×4 matrix of a (x, y, z, w, qx, qy, qz) pose."""
    x, y, z, w, a, b, c = (float(v) for v in pose7)
    rot = np.array([
        [1 - 2 * (b * b + c * c), 2 * (a * b - c * w), 2 * (a * c + b * w)],
        [2 * (a * b + c * w), 1 - 2 * (a * a + c * c), 2 * (b * c - a * w)],
        [2 * (a * c - b * w), 2 * (b * c + a * w), 1 - 2 * (a * a + b * b)],
    ])
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = (x, y, z)
    return out


def slam_world(raw: dict, frame: np.ndarray) -> dict:
    """The SLAM map in the world: walls, corners, door, 2-σ ellipses (segments), pose."""
    c, s = math.cos(frame[2]), math.sin(frame[2])
    R = np.array([[c, -s], [s, c]])
    walls = points_to_parent(frame, raw["segments"].reshape(-1, 2)).reshape(-1, 2, 2)
    corners = points_to_parent(frame, raw["corners"])
    door = points_to_parent(frame, raw["door"])[0]
    pose_g = raw["pose"]
    pose_w = points_to_parent(frame, pose_g[:2])[0]
    means = [door[None], pose_w[None]]
    covs = [raw["door_cov"][None], raw["pose_cov"][None, :2, :2]]
    if len(raw["corner_covs"]) == len(corners) and len(corners):
        means.append(corners)
        covs.append(np.asarray(raw["corner_covs"], float).reshape(-1, 2, 2))
    covs_w = R @ np.concatenate(covs) @ R.T
    return {
        "walls": walls, "corners": corners, "door": door.reshape(1, 2),
        "ellipses": ellipses(np.concatenate(means), covs_w),
        "pose": np.array([*pose_w, frame[2] + pose_g[2]]),
    }


SLAM_KEYS = ("walls", "corners", "door", "ellipses")
_ELLIPSE_POINTS = ELLIPSE_POINTS  # vertices of one drawn ellipse (24 segments)


def slam_series(raws: list[dict | None], frame: np.ndarray) -> dict[str, tuple]:
    """:func:`slam_world` of many steps at once (a recording's whole run).

    Per key of :data:`SLAM_KEYS`: the world points of every step one after the other,
    (N, 2), and how many of them each step has (0 for a step without a SLAM state).
    Every step's points are transformed in one go, and all ellipses drawn in one call.
    """
    parts: dict[str, list[np.ndarray]] = {k: [] for k in SLAM_KEYS}
    counts: dict[str, list[int]] = {k: [] for k in SLAM_KEYS}
    means, covs = [], []
    for raw in raws:
        if raw is None:
            for k in SLAM_KEYS:
                counts[k].append(0)
            continue
        door = raw["door"].reshape(1, 2)
        corners = raw["corners"]
        for k, pts in (("walls", raw["segments"].reshape(-1, 2)), ("corners", corners),
                       ("door", door)):
            parts[k].append(pts)
            counts[k].append(len(pts))
        step_means = [door, raw["pose"][None, :2]]
        step_covs = [raw["door_cov"][None], raw["pose_cov"][None, :2, :2]]
        if len(raw["corner_covs"]) == len(corners) and len(corners):
            step_means.append(corners)
            step_covs.append(np.asarray(raw["corner_covs"], float).reshape(-1, 2, 2))
        means += step_means
        covs += step_covs
        counts["ellipses"].append(sum(len(m) for m in step_means) * _ELLIPSE_POINTS)

    def world(pieces: list[np.ndarray]) -> np.ndarray:
        return points_to_parent(frame, np.concatenate(pieces)) if pieces else np.zeros((0, 2))

    out = {k: (world(parts[k]), counts[k]) for k in ("walls", "corners", "door")}
    c, s = math.cos(frame[2]), math.sin(frame[2])
    R = np.array([[c, -s], [s, c]])
    ell = ellipses(world(means), R @ np.concatenate(covs) @ R.T) if means else np.zeros((0, 2))
    out["ellipses"] = (ell, counts["ellipses"])
    return out


def capture(twin, pipe, sample, scene, frame: np.ndarray | None) -> StepState:
    """What the view shows after one step (plain arrays; nothing fed back)."""
    f = pipe.features
    if f is not None:
        laser = f.xy[f.valid]
        segs = f.endpoints
        corners = f.corners
    else:
        laser, segs, corners = np.zeros((0, 2)), np.zeros((0, 2, 2)), np.zeros((0, 2))
    poses = scene.poses(twin.data)
    est = slam = plan = None
    if frame is not None and pipe.started:
        slam = slam_raw(pipe.localizer)
        est = points_to_parent(frame, slam["pose"][:2])[0]
        plan = pipe.path
    return StepState(sample.t, poses, poses[scene.chair_index], laser, segs, corners,
                     np.asarray(sample.axle[:2], float).copy(), est, slam, plan)


def xyz(pts: np.ndarray, z: float) -> np.ndarray:
    pts = np.asarray(pts, float).reshape(-1, 2)
    return np.column_stack((pts, np.full(len(pts), z))).astype(np.float32)


def overlay_vertices(st: StepState, frame, laser_z: float,
                     plans: bool = True) -> dict[str, np.ndarray]:
    """(n, 3) float32 vertices of each overlay at one step (segments as pairs)."""
    out = {
        "laser": xyz(st.laser, laser_z),
        "features/segments": xyz(st.segments.reshape(-1, 2), laser_z),
        "features/corners": xyz(st.corners, laser_z),
    }
    sl = slam_world(st.slam, frame) if st.slam is not None else {}
    for key in ("walls", "corners", "door", "ellipses"):
        arr = sl.get(key, np.zeros((0, 2)))
        out[f"slam/{key}"] = xyz(np.asarray(arr).reshape(-1, 2), laser_z)
    if plans:
        nodes, spline = plan_arrays(st.plan, frame)
        out["plan/nodes"] = xyz(nodes, OVERLAY_Z)
        out["plan/spline"] = xyz(spline, OVERLAY_Z)
    return out


class CompactObject(mg.Object):
    """A points/line object lowered to the few fields three.js needs.

    meshcat's own objects carry three fresh 36-character UUIDs and a dozen material
    defaults each; a recording holds thousands of overlay objects, so these use short
    ids and only the material fields that differ from three.js' defaults.
    """

    _next = 0

    def __init__(self, kind: str, verts: np.ndarray, material: dict) -> None:
        CompactObject._next += 1
        self.uuid = f"o{CompactObject._next}"
        self.kind, self.verts, self.material = kind, verts, material

    def lower(self) -> dict:
        gid, mid = self.uuid + "g", self.uuid + "m"
        return {
            "metadata": {"version": 4.5, "type": "Object"},
            "geometries": [{"uuid": gid, "type": "BufferGeometry", "data": {"attributes": {
                "position": mg.pack_numpy_array(np.ascontiguousarray(self.verts.T))}}}],
            "materials": [{"uuid": mid, **self.material}],
            "object": {"uuid": self.uuid, "type": self.kind, "geometry": gid, "material": mid},
        }


def overlay_object(spec: OverlaySpec, verts: np.ndarray) -> CompactObject:
    """The meshcat object of an overlay's (n, 3) float32 vertices."""
    verts = np.asarray(verts, np.float32).reshape(-1, 3)
    if spec.kind == "points":
        return CompactObject("Points", verts, {"type": "PointsMaterial", "color": spec.color,
                                               "size": spec.size})
    kind = "LineSegments" if spec.kind == "segments" else "Line"
    return CompactObject(kind, verts, {"type": "LineBasicMaterial", "color": spec.color})


def pack(data: dict) -> bytes:
    """msgpack of a lowered meshcat command (the C ``msgpack`` when installed)."""
    if _msgpack is None:
        return umsgpack.packb(data)
    return _msgpack.packb(data, use_bin_type=True, default=_ext)


def _ext(obj):
    if isinstance(obj, umsgpack.Ext):
        return _msgpack.ExtType(obj.type, obj.data)
    raise TypeError(f"cannot pack {type(obj).__name__}")


def triad(scale: float = 0.4):
    """An (x red, y green, z blue) triad for the estimated pose."""
    return mg.triad(scale)


def pose_world(raw: dict, frame: np.ndarray) -> np.ndarray:
    """The SLAM's pose estimate (x, y, ψ) in the world."""
    return compose(frame, raw["pose"])


def planar(pose: np.ndarray, z: float) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    m = np.eye(4)
    m[:2, :2] = [[c, -s], [s, c]]
    m[:3, 3] = (pose[0], pose[1], z)
    return m
