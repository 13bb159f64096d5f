"""The run served live: :class:`LiveView` sends every step to a running meshcat server
(an ``on_step(twin, pipeline, sample)`` hook of
:func:`wheelchair_twin.pipeline.evaluation.run.run_scenario`; it never feeds back).
"""

from __future__ import annotations

import time

import numpy as np

from wheelchair_twin.pipeline.evaluation.consistency import SlamFrame
from wheelchair_twin.pipeline.view.camera import setup_camera
from wheelchair_twin.pipeline.view.overlays import (
    OVERLAY_Z,
    SPEC,
    SPECS,
    capture,
    overlay_object,
    overlay_vertices,
    planar,
    pose_world,
    quat_matrix,
    triad,
    xyz,
)


class LiveView:
    """``on_step`` that sends the scene and the overlays to a meshcat server every step.

    With ``realtime`` the run is paced: each step waits until as much wall time as
    simulated time has passed since the first step.
    """

    def __init__(self, vis, realtime: bool = True) -> None:
        self.vis = vis
        self.realtime = realtime
        self.scene = None
        self._framing = SlamFrame()
        self._true: list[np.ndarray] = []
        self._est: list[np.ndarray] = []
        self._clock: tuple[float, float] | None = None
        self._plan = None

    def start(self, twin) -> None:
        from wheelchair_twin.twin.meshcat_scene import MeshcatScene

        self.scene = MeshcatScene(twin.model)
        self.vis["overlays"].delete()
        self.vis["twin"].delete()
        self.scene.draw(self.vis, twin.data)
        setup_camera(self.vis, self.scene)

    def __call__(self, twin, pipe, sample) -> None:
        if self.scene is None:
            self.start(twin)
        frame = self._framing.update(pipe.started, sample.axle)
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
            vis["overlays/slam/pose"].set_transform(planar(pose_world(st.slam, frame), 0.05))
        for key, pts in (("path/true", self._true), ("path/estimated", self._est)):
            if len(pts) >= 2:
                vis[f"overlays/{key}"].set_object(
                    overlay_object(SPEC[key], xyz(np.array(pts), OVERLAY_Z)))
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
