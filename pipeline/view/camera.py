"""The view's camera: above the room and a little behind its near wall."""

from __future__ import annotations

import numpy as np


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
