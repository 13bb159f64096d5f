"""A run recorded as one self-contained HTML file (meshcat ``static_html`` with an
animation): :class:`Recorder` keeps only arrays per step and builds the meshcat
``Animation`` at the end; :class:`RecordingWindow` stands in for meshcat's server.
"""

from __future__ import annotations

import base64
import contextlib
import functools
import gc
import json
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

with warnings.catch_warnings():  # meshcat imports zmq.eventloop.ioloop (deprecated)
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat
    from meshcat.animation import Animation, AnimationClip, AnimationTrack
    from meshcat.servers.tree import SceneTree, find_node, walk



from wheelchair_twin.pipeline.evaluation.consistency import SlamFrame
from wheelchair_twin.pipeline.view.camera import setup_camera
from wheelchair_twin.pipeline.view.overlays import (
    OVERLAY_Z,
    SLAM_KEYS,
    SPEC,
    SPECS,
    StepState,
    capture,
    overlay_object,
    pack,
    plan_arrays,
    planar,
    pose_world,
    quat_matrix,
    slam_series,
    triad,
    xyz,
)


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
        cmds = ",\n".join('"' + base64.b64encode(b).decode("ascii") + '"' for b in self.blobs())
        frames = json.dumps(self.frames or {"times": [], "overlays": {}}, separators=(",", ":"))
        # one join of the page's pieces: the script and the commands are megabytes
        head, rest = _HTML.split("{mainminjs}")
        middle, rest = rest.split("{commands}")
        before, tail = rest.split("{frames}")
        return "".join((head, _viewer_js(), middle, cmds, before, frames, tail))

    def close(self) -> None:
        pass


@functools.lru_cache(maxsize=1)
def _viewer_js() -> str:
    """meshcat's viewer script (read once)."""
    js_path = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    return js_path.read_text(encoding="utf-8")


@contextlib.contextmanager
def _collector_paused():
    """The cyclic garbage collector off while a page is built.

    Building the animation makes tens of thousands of small lists and dicts (the
    keyframes), none of them in a cycle; each 700 of them would start a collection of
    the young generations, and every tenth of those may become a full one, which walks
    the whole heap (numba, scipy, MuJoCo: ~10⁵ objects, ~0.1 s). Freed by reference
    counting, they need no collector; it is switched back on (if it was on) after.
    """
    was_on = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_on:
            gc.enable()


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
    _framing: SlamFrame = field(default_factory=SlamFrame)

    def __call__(self, twin, pipe, sample) -> None:
        if self.scene is None:
            from wheelchair_twin.twin.meshcat_scene import MeshcatScene

            self.scene = MeshcatScene(twin.model)
            self.twin = twin
        frame = self._framing.update(pipe.started, sample.axle)
        self.steps.append(capture(twin, pipe, sample, self.scene, frame))

    @property
    def frame(self) -> np.ndarray | None:
        """The SLAM frame in the world (true axle pose at door detection)."""
        return self._framing.frame

    def build(self) -> RecordingWindow:
        """The scene, its animation and the overlays' frame ranges, in a window."""
        if not self.steps:
            raise ValueError("nothing recorded")
        with _collector_paused():
            return self._build()

    def _build(self) -> RecordingWindow:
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
        """Per overlay: all vertices, and per step the first vertex and how many.

        Each overlay's points of the whole run are stacked and transformed at once (the
        SLAM map by :func:`slam_series`), not step by step.
        """
        frame, z, steps = self.frame, self.scene.overlay_height, self.steps
        per_step = {"laser": [s.laser for s in steps],
                    "features/segments": [s.segments.reshape(-1, 2) for s in steps],
                    "features/corners": [s.corners for s in steps]}
        stacked = {key: (np.concatenate(seq) if seq else np.zeros((0, 2)), [len(v) for v in seq])
                   for key, seq in per_step.items()}
        if frame is not None:
            slam = slam_series([s.slam for s in steps], frame)
        else:
            slam = {k: (np.zeros((0, 2)), [0] * len(steps)) for k in SLAM_KEYS}
        stacked.update({f"slam/{k}": v for k, v in slam.items()})
        out = {}
        for spec in SPECS:
            if spec.key.startswith(("path/", "plan/")):
                continue
            pts, counts = stacked[spec.key]
            starts = np.concatenate(([0], np.cumsum(counts)[:-1])).astype(int).tolist()
            out[spec.key] = (xyz(pts, z), starts, counts)
        # plans: one block per plan, repeated steps point at the same block
        blocks: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        nodes_seq, spline_seq = [], []
        for st in self.steps:
            if st.plan is not None and id(st.plan) not in blocks:
                nodes, spline = plan_arrays(st.plan, frame)
                blocks[id(st.plan)] = (xyz(nodes, OVERLAY_Z), xyz(spline, OVERLAY_Z))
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
        true = xyz(np.array([s.true_xy for s in self.steps]), OVERLAY_Z)
        out["path/true"] = (true, [0] * len(true), list(range(1, len(true) + 1)))
        est_pts, counts = [], []
        for s in self.steps:
            if s.est_xy is not None:
                est_pts.append(s.est_xy)
            counts.append(len(est_pts))
        est = xyz(np.array(est_pts).reshape(-1, 2), OVERLAY_Z)
        out["path/estimated"] = (est, [0] * len(counts), counts)
        return out

    def _pose_marker(self, vis, anim, times, t_end: float) -> None:
        idx = [i for i, s in enumerate(self.steps) if s.slam is not None]
        if not idx:
            return
        node = vis["overlays/slam/pose"]
        node.set_object(triad())
        mats = [planar(pose_world(self.steps[i].slam, self.frame), 0.05) for i in idx]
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
        with _collector_paused():
            return meshcat.Visualizer(window=self.build()).static_html()

    def write(self, path: str | Path) -> Path:
        """Write :meth:`html` to ``path`` atomically."""
        from wheelchair_twin.twin.atomic import atomic_write_text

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
