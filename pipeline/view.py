"""Watch a run in the browser: meshcat live, or recorded as one self-contained HTML file.

The scene (room, people, chair) comes from the MuJoCo model (:mod:`twin.meshcat_scene`);
on top of it, each in its own meshcat path so that it can be toggled in the viewer's
"Scene" controls, the overlays of what the pipeline sees and believes::

    overlays/laser              laser hit points (chair frame, moves with the chair)
    overlays/features/segments  extracted line segments      (chair frame)
    overlays/features/corners   extracted corners            (chair frame)
    overlays/slam/walls         secondary-map wall segments  (SLAM map, in the world)
    overlays/slam/corners       map corners
    overlays/slam/door          the doorway's middle point
    overlays/slam/ellipses      2-σ ellipses of the doorway, the corners and the pose
    overlays/slam/pose          the estimated chair pose (a triad)
    overlays/path/estimated     the estimated path of the axle centre
    overlays/path/true          the true path (the one overlay drawn from the twin's truth)
    overlays/plan/nodes         the planner's nodes
    overlays/plan/spline        the planned spline

The view is an ``on_step(twin, pipeline, sample)`` callback of
:func:`pipeline.loop.run_scenario`; it never feeds back into the run. The SLAM's global
frame is placed in the world as :mod:`pipeline.plot` does: at the true axle pose of the
instant the doorway was first detected (its definition, paper §II-D).

:class:`LiveView` sends every step to a running meshcat server (:class:`MeshcatServer`,
ours to start and stop: meshcat 0.3.2's ``Visualizer.close()`` calls a ``close`` that
``ViewerWindow`` does not have, so it raises ``AttributeError`` and leaves the server
subprocess running until interpreter exit, its stdout/stderr pipes unread). :class:`Recorder`
keeps only arrays per step and builds the meshcat ``Animation`` and the HTML at the end.
"""

from __future__ import annotations

import base64
import json
import math
import os
import select
import subprocess
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

with warnings.catch_warnings():  # meshcat imports zmq.eventloop.ioloop (deprecated)
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat
    import meshcat.geometry as mg
    import umsgpack
    import zmq
    from meshcat.animation import Animation, AnimationClip, AnimationTrack
    from meshcat.servers.tree import SceneTree, find_node, walk
    from meshcat.visualizer import ViewerWindow

from twin.errors import InputError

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


def _to_world(frame: np.ndarray, pts) -> np.ndarray:
    c, s = math.cos(frame[2]), math.sin(frame[2])
    pts = np.asarray(pts, float).reshape(-1, 2)
    return frame[:2] + pts @ np.array([[c, s], [-s, c]])


_CIRCLE = np.linspace(0, 2 * np.pi, 24, endpoint=False)
_CIRCLE_IDX = np.stack((np.arange(24), np.roll(np.arange(24), -1)), axis=1).ravel()


def ellipses(means: np.ndarray, covs: np.ndarray, k: float = 2.0) -> np.ndarray:
    """k-σ ellipses of 2-D Gaussians as line segments, (m · 24 · 2, 2) points.

    The unit circle mapped by the Cholesky factor of each covariance (any square root
    of Σ draws the same ellipse), for all ellipses at once.
    """
    means = np.asarray(means, float).reshape(-1, 2)
    covs = np.asarray(covs, float).reshape(-1, 2, 2)
    if not len(means):
        return np.zeros((0, 2))
    a = np.maximum(covs[:, 0, 0], 1e-18)
    l11 = np.sqrt(a)
    l21 = 0.5 * (covs[:, 0, 1] + covs[:, 1, 0]) / l11
    l22 = np.sqrt(np.maximum(covs[:, 1, 1] - l21 ** 2, 0.0))
    c, s_ = np.cos(_CIRCLE)[None, :], np.sin(_CIRCLE)[None, :]
    x = means[:, :1] + k * l11[:, None] * c
    y = means[:, 1:] + k * (l21[:, None] * c + l22[:, None] * s_)
    pts = np.stack((x, y), axis=-1)  # (m, 24, 2)
    return pts[:, _CIRCLE_IDX].reshape(-1, 2)


def _corner_covs(loc) -> list[np.ndarray]:
    """2×2 covariances of the SLAM map's corners, where the localizer exposes them."""
    return [np.asarray(c, float) for c in getattr(loc, "corner_covs", ())]


def slam_raw(loc) -> dict:
    """The SLAM map and pose as the localizer has them (global frame), copied cheaply."""
    segs = getattr(loc, "segments", None)
    segs = [np.asarray(g, float).reshape(-1, 2, 2) for g in segs] if segs is not None else []
    return {
        "segments": np.concatenate(segs) if segs else np.zeros((0, 2, 2)),
        "corners": np.asarray(getattr(loc, "corners", np.zeros((0, 2))), float).reshape(-1, 2),
        "corner_covs": _corner_covs(loc),
        "door": np.asarray(loc.door, float), "door_cov": np.asarray(loc.door_cov, float),
        "pose": np.asarray(loc.pose, float), "pose_cov": np.asarray(loc.pose_cov, float),
    }


def slam_world(raw: dict, frame: np.ndarray) -> dict:
    """The SLAM map in the world: walls, corners, door, 2-σ ellipses (segments), pose."""
    c, s = math.cos(frame[2]), math.sin(frame[2])
    R = np.array([[c, -s], [s, c]])
    walls = _to_world(frame, raw["segments"].reshape(-1, 2)).reshape(-1, 2, 2)
    corners = _to_world(frame, raw["corners"])
    door = _to_world(frame, raw["door"])[0]
    pose_g = raw["pose"]
    pose_w = _to_world(frame, pose_g[:2])[0]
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
        est = _to_world(frame, slam["pose"][:2])[0]
        plan = pipe.path
    return StepState(sample.t, poses, poses[scene.chair_index], laser, segs, corners,
                     np.asarray(sample.axle[:2], float).copy(), est, slam, plan)


def _plan_arrays(plan, frame) -> tuple[np.ndarray, np.ndarray]:
    """World nodes and sampled spline of a plan (empty arrays when there is none)."""
    if plan is None or frame is None:
        return np.zeros((0, 2)), np.zeros((0, 2))
    nodes = _to_world(frame, plan.nodes) if len(plan.nodes) else np.zeros((0, 2))
    spline = np.zeros((0, 2))
    if plan.trajectory is not None:
        sp = plan.trajectory.spline
        spline = _to_world(frame, sp(np.linspace(0, sp.x[-1], 100)))
    return nodes, spline


def _xyz(pts: np.ndarray, z: float) -> np.ndarray:
    pts = np.asarray(pts, float).reshape(-1, 2)
    return np.column_stack((pts, np.full(len(pts), z))).astype(np.float32)


def overlay_vertices(st: StepState, frame, laser_z: float,
                     plans: bool = True) -> dict[str, np.ndarray]:
    """(n, 3) float32 vertices of each overlay at one step (segments as pairs)."""
    out = {
        "laser": _xyz(st.laser, laser_z),
        "features/segments": _xyz(st.segments.reshape(-1, 2), laser_z),
        "features/corners": _xyz(st.corners, laser_z),
    }
    sl = slam_world(st.slam, frame) if st.slam is not None else {}
    for key in ("walls", "corners", "door", "ellipses"):
        arr = sl.get(key, np.zeros((0, 2)))
        out[f"slam/{key}"] = _xyz(np.asarray(arr).reshape(-1, 2), laser_z)
    if plans:
        nodes, spline = _plan_arrays(st.plan, frame)
        out["plan/nodes"] = _xyz(nodes, OVERLAY_Z)
        out["plan/spline"] = _xyz(spline, OVERLAY_Z)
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


# ---------------------------------------------------------------------------- scene setup
def room_extent(scene) -> tuple[float, float, float, float]:
    """(x0, x1, y0, y1) of the walls, for the camera."""
    pts = []
    for node in scene.nodes:
        if node.group != "walls" or node.moving:
            continue
        for gv in node.geoms:
            c = gv.local[:3, 3]
            h = np.abs(gv.local[:3, :3]) @ (gv.size if gv.kind == "box" else
                                            np.full(3, float(np.max(gv.size))))
            pts += [c[:2] - h[:2], c[:2] + h[:2]]
    if not pts:
        return (-3.0, 3.0, -3.0, 3.0)
    p = np.array(pts)
    return (float(p[:, 0].min()), float(p[:, 0].max()), float(p[:, 1].min()),
            float(p[:, 1].max()))


def setup_camera(vis, scene) -> None:
    """Look at the room from above and a little behind its near wall; hide the grid.

    meshcat's orbit controls look at the world origin whatever the camera's parent
    transform, so the scene (everything under ``/meshcat``) is shifted to put the
    room's centre at the origin instead.
    """
    x0, x1, y0, y1 = room_extent(scene)
    span = max(x1 - x0, y1 - y0)
    shift = np.eye(4)
    shift[:3, 3] = (-(x0 + x1) / 2, -(y0 + y1) / 2, 0.0)
    vis["/meshcat"].set_transform(shift)
    # the camera's own position is in the y-up "rotated" frame: (x, z_world, -y_world)
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [0.0, 0.95 * span, 0.3 * span])
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)


# ---------------------------------------------------------------------------- windows
class RecordingWindow:
    """Stands in for meshcat's ``ViewerWindow`` without a server: keeps the scene tree as
    the server does and writes the static HTML itself (commands decoded synchronously, in
    order, so the animation finds every object).

    Besides the scene, the page reads two URL parameters: ``?hide=PATH,PATH`` hides nodes
    (paths below ``/meshcat``, e.g. ``overlays/laser``), ``?t=SECONDS`` shows that instant
    of the animation, paused (``?t=end`` the last one).
    """

    web_url = None

    def __init__(self) -> None:
        self.tree = SceneTree()
        self.animation: bytes | None = None
        self.frames: dict | None = None  # {"times": [...], "overlays": {path: [s, c]}}

    def send(self, command) -> None:
        data = command.lower()
        blob = pack(data)
        path = [p for p in data["path"].split("/") if p]
        kind = data["type"]
        if kind == "set_animation":
            self.animation = blob
            return
        node = find_node(self.tree, path)
        if kind == "set_transform":
            node.transform = blob
        elif kind == "set_object":
            node.object, node.properties = blob, []
        elif kind == "set_property":
            node.properties.append(blob)
        elif kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()

    def blobs(self) -> list[bytes]:
        """The drawing commands, msgpack-encoded, in the order the page runs them."""
        out = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
        if self.animation is not None:
            out.append(self.animation)
        return out

    def get_scene(self) -> str:
        js_path = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
        cmds = ",\n".join('"' + base64.b64encode(b).decode("ascii") + '"' for b in self.blobs())
        frames = json.dumps(self.frames or {"times": [], "overlays": {}}, separators=(",", ":"))
        return (_HTML.replace("{mainminjs}", js_path.read_text(encoding="utf-8"))
                .replace("{commands}", cmds).replace("{frames}", frames))

    def close(self) -> None:
        pass


_HTML = """<!DOCTYPE html>
<html>
<head><meta charset=utf-8><title>wheelchair-twin</title>
<style>body {margin: 0;} #meshcat-pane {width: 100vw; height: 100vh; overflow: hidden;}</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>
{mainminjs}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var commands = [
{commands}
];
for (var k = 0; k < commands.length; k++) {
  var s = atob(commands[k]), a = new Uint8Array(s.length);
  for (var i = 0; i < s.length; i++) a[i] = s.charCodeAt(i);
  viewer.handle_command_bytearray(a);
}
commands = null;
// overlays hold every step's vertices; show the current step's range (geometry.drawRange)
var FRAMES = {frames};
function showStep() {
  var an = viewer.animator, t = 0, times = FRAMES.times;
  an.actions.forEach(function (a) { t = Math.max(t, a.time); });
  var lo = 0, hi = times.length - 1;
  while (lo < hi) {
    var mid = (lo + hi + 1) >> 1;
    if (times[mid] <= t + 1e-6) lo = mid; else hi = mid - 1;
  }
  Object.keys(FRAMES.overlays).forEach(function (path) {
    var node = viewer.scene_tree.find(
      path.split("/").filter(function (e) { return e.length; }).concat(["<object>"]));
    var sc = FRAMES.overlays[path];
    if (node.object.geometry) node.object.geometry.setDrawRange(sc[0][lo], sc[1][lo]);
  });
}
(function () {
  var mixer = viewer.animator.mixer, update = mixer.update.bind(mixer);
  mixer.update = function (dt) { var r = update(dt); showStep(); return r; };
  showStep();
})();
var params = new URLSearchParams(window.location.search);
(params.get("hide") || "").split(",").filter(function (p) { return p.length > 0; })
  .forEach(function (p) {
    viewer.set_property(("meshcat/" + p).split("/").filter(function (e) { return e.length; }),
                        "visible", false);
  });
if (params.has("t") && viewer.animator.actions.length) {
  var t = params.get("t") === "end" ? viewer.animator.duration : parseFloat(params.get("t"));
  var an = viewer.animator;
  an.pause();
  // three.js wraps a clip's time at its duration to 0 on a zero-delta update: stop short
  an.actions.forEach(function (a) {
    a.time = Math.max(0, Math.min(a.getClip().duration - 1e-6, t));
  });
  an.mixer.update(0);
  an.display_progress(t);
}
viewer.set_dirty();
</script>
</body>
</html>
"""

_SERVER = r"""
import os, sys, warnings
warnings.simplefilter("ignore")
from meshcat.servers import zmqserver as z
host, port = sys.argv[1], int(sys.argv[2])

class Bridge(z.ZMQWebSocketBridge):
    def make_app(self):
        app = super().make_app()
        listen = app.listen
        app.listen = lambda p, **kw: listen(p, address=host, **kw)  # bind host only
        return app

b = Bridge(host=host, port=port or None)
print("zmq_url=" + b.zmq_url)
print("web_url=" + b.web_url, flush=True)
null = os.open(os.devnull, os.O_WRONLY)
os.dup2(null, 1)
os.dup2(null, 2)
try:
    b.run()
except KeyboardInterrupt:
    pass
"""


class _Window(ViewerWindow):
    """meshcat's ViewerWindow on a server we started (no prints, no URL round trip)."""

    def __init__(self, zmq_url: str, web_url: str) -> None:  # noqa: D107
        self.server_proc = None
        self.zmq_url, self.web_url = zmq_url, web_url
        self.connect_zmq()
        self.zmq_socket.setsockopt(zmq.RCVTIMEO, 20000)
        self.zmq_socket.setsockopt(zmq.LINGER, 0)

    def close(self) -> None:
        self.zmq_socket.close(linger=0)


class MeshcatServer:
    """meshcat's ZMQ/websocket server in a subprocess of ours, on ``host:port``.

    ``close()`` (or leaving the ``with`` block) closes our socket, terminates the
    subprocess and waits for it: what meshcat 0.3.2's own ``close()`` should do.
    """

    def __init__(self, host: str = "127.0.0.1", port: int | None = None,
                 timeout: float = 20.0) -> None:
        if port is not None and not 0 < port < 65536:
            raise InputError("<argument>", "--port", f"{port} is not a TCP port")
        env = dict(os.environ, PYTHONWARNINGS="ignore")
        self.proc = subprocess.Popen(
            [sys.executable, "-u", "-c", _SERVER, host, str(port or 0)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL,
            env=env, start_new_session=True)
        try:
            lines = self._read_urls(timeout)
        except BaseException:
            self._stop()
            raise
        self.zmq_url = lines["zmq_url"]
        self.web_url = lines["web_url"]
        self.window = _Window(self.zmq_url, self.web_url)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            self.vis = meshcat.Visualizer(window=self.window)

    def _read_urls(self, timeout: float) -> dict[str, str]:
        out: dict[str, str] = {}
        end = time.monotonic() + timeout
        buf = b""
        while "web_url" not in out:
            left = end - time.monotonic()
            ready, _, _ = select.select([self.proc.stdout], [], [], max(0.0, left))
            chunk = os.read(self.proc.stdout.fileno(), 4096) if ready else b""
            if not chunk:
                err = self.proc.stderr.read().decode("utf-8", "replace") \
                    if self.proc.poll() is not None else "no answer"
                last = [ln for ln in err.strip().splitlines() if ln.strip()][-1:] or ["?"]
                raise InputError("<meshcat>", "--host/--port",
                                 f"the meshcat server did not start: {last[0]}")
            buf += chunk
            for line in buf.decode("utf-8", "replace").splitlines():
                if "=" in line:
                    k, v = line.split("=", 1)
                    out[k.strip()] = v.strip()
        return out

    def _stop(self) -> None:
        p = self.proc
        if p.poll() is None:
            p.terminate()
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        for fh in (p.stdout, p.stderr):
            if fh is not None:
                fh.close()

    def close(self) -> None:
        """Close the socket, stop the server process, reap it."""
        window = getattr(self, "window", None)
        if window is not None:
            window.close()
        self._stop()

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# ---------------------------------------------------------------------------- hooks
@dataclass
class _Framing:
    """The SLAM frame in the world, fixed at the first step with a detected doorway."""

    frame: np.ndarray | None = None

    def update(self, pipe, sample) -> np.ndarray | None:
        if self.frame is None and pipe.started:
            self.frame = np.asarray(sample.axle, float).copy()
        return self.frame


class LiveView:
    """``on_step`` that sends the scene and the overlays to a meshcat server every step.

    With ``realtime`` the run is paced: each step waits until as much wall time as
    simulated time has passed since the first step.
    """

    def __init__(self, vis, realtime: bool = True) -> None:
        self.vis = vis
        self.realtime = realtime
        self.scene = None
        self._framing = _Framing()
        self._true: list[np.ndarray] = []
        self._est: list[np.ndarray] = []
        self._clock: tuple[float, float] | None = None
        self._plan = None

    def start(self, twin) -> None:
        from twin.meshcat_scene import MeshcatScene

        self.scene = MeshcatScene(twin.model)
        self.vis["overlays"].delete()
        self.vis["twin"].delete()
        self.scene.draw(self.vis, twin.data)
        setup_camera(self.vis, self.scene)

    def __call__(self, twin, pipe, sample) -> None:
        if self.scene is None:
            self.start(twin)
        frame = self._framing.update(pipe, sample)
        st = capture(twin, pipe, sample, self.scene, frame)
        vis = self.vis
        self.scene.update(vis, twin.data)
        chair_m = quat_matrix(st.chair)
        verts = overlay_vertices(st, frame, self.scene.overlay_height)
        for spec in SPECS:
            if spec.key.startswith("path/"):
                continue
            if spec.key.startswith("plan/") and st.plan is self._plan:
                continue
            node = vis[f"overlays/{spec.key}"]
            node.set_object(overlay_object(spec, verts[spec.key]))
            if spec.chair:
                node.set_transform(chair_m)
        self._plan = st.plan
        self._true.append(st.true_xy)
        if st.est_xy is not None:
            self._est.append(st.est_xy)
            vis["overlays/slam/pose"].set_object(triad())
            vis["overlays/slam/pose"].set_transform(_planar(_pose_world(st.slam, frame), 0.05))
        for key, pts in (("path/true", self._true), ("path/estimated", self._est)):
            if len(pts) >= 2:
                vis[f"overlays/{key}"].set_object(
                    overlay_object(SPEC[key], _xyz(np.array(pts), OVERLAY_Z)))
        self._pace(sample.t)

    def _pace(self, t: float) -> None:
        if not self.realtime:
            return
        now = time.perf_counter()
        if self._clock is None:
            self._clock = (now, t)
            return
        wait = (t - self._clock[1]) - (now - self._clock[0])
        if wait > 0:
            time.sleep(wait)


def _pose_world(raw: dict, frame: np.ndarray) -> np.ndarray:
    """The SLAM's pose estimate (x, y, ψ) in the world."""
    p = raw["pose"]
    return np.array([*_to_world(frame, p[:2])[0], frame[2] + p[2]])


def _planar(pose: np.ndarray, z: float) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    m = np.eye(4)
    m[:2, :2] = [[c, -s], [s, c]]
    m[:3, 3] = (pose[0], pose[1], z)
    return m


@dataclass
class Recorder:
    """``on_step`` that keeps each step's arrays; :meth:`html` builds the animation.

    Per step it copies the moving bodies' poses and the SLAM state and keeps references
    to the (new each step) feature and plan objects. At the end the bodies get meshcat
    ``Animation`` tracks, and each overlay becomes *one* object holding every step's
    vertices; a few lines of script in the page show, at each instant of the animation,
    the range of that object's vertices that belongs to the current step (three.js
    ``geometry.drawRange``). A 30 s run stays a few dozen objects.
    """

    steps: list[StepState] = field(default_factory=list)
    scene: object | None = None
    twin: object | None = None
    t_end: float = 0.0
    _framing: _Framing = field(default_factory=_Framing)

    def __call__(self, twin, pipe, sample) -> None:
        if self.scene is None:
            from twin.meshcat_scene import MeshcatScene

            self.scene = MeshcatScene(twin.model)
            self.twin = twin
        frame = self._framing.update(pipe, sample)
        self.steps.append(capture(twin, pipe, sample, self.scene, frame))

    @property
    def frame(self) -> np.ndarray | None:
        """The SLAM frame in the world (true axle pose at door detection)."""
        return self._framing.frame

    def build(self) -> RecordingWindow:
        """The scene, its animation and the overlays' frame ranges, in a window."""
        if not self.steps:
            raise ValueError("nothing recorded")
        win = RecordingWindow()
        vis = meshcat.Visualizer(window=win)
        scene = self.scene
        scene.draw(vis, self.twin.data)
        setup_camera(vis, scene)
        times = [s.t for s in self.steps]
        poses = np.array([s.poses for s in self.steps])
        chair = np.array([s.chair for s in self.steps])
        times_b = times
        if self.twin.time > times[-1] + 1e-9:  # stepped once more after the last call
            end = scene.poses(self.twin.data)
            times_b = times + [float(self.twin.time)]
            poses = np.concatenate((poses, end[None]))
            chair = np.vstack((chair, end[scene.chair_index]))
        t_end = self.t_end = times_b[-1]
        anim = Animation(default_framerate=1)
        for i, node in enumerate(scene.moving):
            _track_poses(anim, vis[node.path].path, times_b, poses[:, i], t_end)
            vis[node.path].set_transform(quat_matrix(poses[0, i]))
        for key in ("laser", "features"):  # chair-frame overlays ride on the chair
            _track_poses(anim, vis[f"overlays/{key}"].path, times_b, chair, t_end)
            vis[f"overlays/{key}"].set_transform(quat_matrix(chair[0]))
        series = self._series()
        for key, (verts, _, _) in series.items():
            vis[f"overlays/{key}"].set_object(overlay_object(SPEC[key], verts))
        win.frames = {"times": [float(t) for t in times], "overlays": {
            f"/meshcat/overlays/{k}": [start, count] for k, (_, start, count) in series.items()}}
        self._pose_marker(vis, anim, times, t_end)
        vis.set_animation(anim, play=True, repetitions=1)
        return win

    def _series(self) -> dict[str, tuple[np.ndarray, list[int], list[int]]]:
        """Per overlay: all vertices, and per step the first vertex and how many."""
        frame, z = self.frame, self.scene.overlay_height
        per_step = [overlay_vertices(s, frame, z, plans=False) for s in self.steps]
        out = {}
        for spec in SPECS:
            if spec.key.startswith(("path/", "plan/")):
                continue
            seq = [v[spec.key] for v in per_step]
            out[spec.key] = _concat(seq)
        # plans: one block per plan, repeated steps point at the same block
        blocks: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        nodes_seq, spline_seq = [], []
        for st in self.steps:
            if st.plan is not None and id(st.plan) not in blocks:
                nodes, spline = _plan_arrays(st.plan, frame)
                blocks[id(st.plan)] = (_xyz(nodes, OVERLAY_Z), _xyz(spline, OVERLAY_Z))
            nodes_seq.append(id(st.plan) if st.plan is not None else None)
            spline_seq.append(nodes_seq[-1])
        for j, key in ((0, "plan/nodes"), (1, "plan/spline")):
            order = list(blocks)
            arrays = [blocks[b][j] for b in order]
            verts, starts, counts = _concat(arrays)
            where = {b: i for i, b in enumerate(order)}
            ids = nodes_seq if j == 0 else spline_seq
            out[key] = (verts, [starts[where[b]] if b is not None else 0 for b in ids],
                        [counts[where[b]] if b is not None else 0 for b in ids])
        # paths: the whole path once, drawn up to the current step
        true = _xyz(np.array([s.true_xy for s in self.steps]), OVERLAY_Z)
        out["path/true"] = (true, [0] * len(true), list(range(1, len(true) + 1)))
        est_pts, counts = [], []
        for s in self.steps:
            if s.est_xy is not None:
                est_pts.append(s.est_xy)
            counts.append(len(est_pts))
        est = _xyz(np.array(est_pts).reshape(-1, 2), OVERLAY_Z)
        out["path/estimated"] = (est, [0] * len(counts), counts)
        return out

    def _pose_marker(self, vis, anim, times, t_end: float) -> None:
        idx = [i for i, s in enumerate(self.steps) if s.slam is not None]
        if not idx:
            return
        node = vis["overlays/slam/pose"]
        node.set_object(triad())
        mats = [_planar(_pose_world(self.steps[i].slam, self.frame), 0.05) for i in idx]
        rows = np.array([_matrix_pose7(m) for m in mats])
        t_on = [times[i] for i in idx]
        _track_poses(anim, node.path, t_on, rows, t_end)
        node.set_transform(quat_matrix(rows[0]))
        if t_on[0] > 1e-9:  # shown from the doorway's detection on
            _clip(anim, node.path).tracks["visible"] = AnimationTrack(
                "visible", "boolean", [0.0, t_on[0], t_end], [False, True, True])
            node.set_property("visible", False)

    def html(self) -> str:
        """The whole run as one self-contained HTML page (meshcat's ``static_html``)."""
        return meshcat.Visualizer(window=self.build()).static_html()

    def write(self, path: str | Path) -> Path:
        """Write :meth:`html` to ``path`` atomically."""
        from twin.atomic import atomic_write_text

        atomic_write_text(path, self.html())
        return Path(path)


def _concat(seq: list[np.ndarray]) -> tuple[np.ndarray, list[int], list[int]]:
    """Arrays one after the other, with the start and length of each."""
    counts = [len(v) for v in seq]
    starts = np.concatenate(([0], np.cumsum(counts)[:-1])).astype(int).tolist() if seq else []
    verts = np.concatenate(seq) if seq else np.zeros((0, 3), np.float32)
    return verts.astype(np.float32), starts, counts


def _matrix_pose7(m: np.ndarray) -> np.ndarray:
    """(x, y, z, w, qx, qy, qz) of a planar 4×4 pose (rotation about z only)."""
    psi = math.atan2(m[1, 0], m[0, 0])
    return np.array([m[0, 3], m[1, 3], m[2, 3], math.cos(psi / 2), 0.0, 0.0,
                     math.sin(psi / 2)])


def _clip(anim: Animation, path) -> AnimationClip:
    if path not in anim.clips:
        anim.clips[path] = AnimationClip(fps=1)
    return anim.clips[path]


def _track_poses(anim: Animation, path, times, poses: np.ndarray,
                 t_end: float | None = None) -> None:
    """Position and quaternion tracks (keys at ``times`` s) from (n, 7) poses, held to
    ``t_end`` (every clip of a recording ends at the same time)."""
    clip = _clip(anim, path)
    tt = [float(t) for t in times]
    if t_end is not None and t_end > tt[-1] + 1e-9:
        tt.append(float(t_end))
        poses = np.vstack((poses, poses[-1:]))
    clip.tracks["position"] = AnimationTrack(
        "position", "vector3", tt, poses[:, :3].astype(float).tolist())
    q = poses[:, [4, 5, 6, 3]].astype(float)  # three.js wants (x, y, z, w)
    clip.tracks["quaternion"] = AnimationTrack("quaternion", "quaternion", tt, q.tolist())
