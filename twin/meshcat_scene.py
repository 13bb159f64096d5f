"""A meshcat scene built from the compiled MuJoCo model itself.

Every visible geom (box, sphere, capsule, cylinder, ellipsoid, plane, mesh) becomes a
meshcat object with its colour (``geom_rgba``, or the material's ``mat_rgba`` when the
geom uses a material and keeps the default rgba). Geoms with alpha 0 (the chair's
invisible collision geoms: tyres, footprint) are skipped.

Layout of the meshcat tree, relative to the visualizer it is drawn into::

    twin/<group>/<body>/<geom>     group: walls, people, floor, chair (MJCF geom groups 0–3)

There is one node per (group, body); its transform is the body's world pose
(``data.xpos``, ``data.xquat``) and the geoms below it keep their fixed pose in the body.
Only the nodes of bodies that can move (a joint on the way to the world, or mocap) are
updated each control step. This is the only module of the view that imports mujoco; the
pipeline side (:mod:`pipeline.view.meshcat`) gets plain arrays from it.
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass, field

import mujoco
import numpy as np

with warnings.catch_warnings():  # meshcat imports zmq.eventloop.ioloop (deprecated)
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat.geometry as mg

from wheelchair_twin.twin.scene import CHAIR_PREFIX

GROUP_NAMES = {0: "walls", 1: "people", 2: "floor", 3: "chair"}
PLANE_EXTENT = 50.0  # m: half size drawn for an infinite MuJoCo plane
_DEFAULT_RGBA = np.array([0.5, 0.5, 0.5, 1.0], np.float32)
_CYL_FIX = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]], float)
"""three.js cylinders run along y, MuJoCo's along z: rotate +90° about x."""


@dataclass
class GeomVisual:
    """One drawn geom: its kind, MuJoCo size, colour and pose in its body."""

    geom: int
    name: str
    kind: str  # box, sphere, capsule, cylinder, ellipsoid, plane, mesh
    size: np.ndarray
    rgba: np.ndarray
    local: np.ndarray  # 4×4 pose in the body frame (before the three.js axis fix)


@dataclass
class BodyNode:
    """One meshcat node: the geoms of one body in one group."""

    body: int
    name: str
    group: str
    path: str  # relative to the visualizer the scene is drawn into
    moving: bool
    geoms: list[GeomVisual] = field(default_factory=list)


def _safe(name: str) -> str:
    """A MuJoCo name as one meshcat path element ("/" separates paths)."""
    s = name.strip("/").replace("//", "/").replace("/", "-")
    return s or "world"


def _pose(pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
    """4×4 homogeneous matrix of a position and a (w, x, y, z) quaternion."""
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, float))
    out = np.eye(4)
    out[:3, :3] = mat.reshape(3, 3)
    out[:3, 3] = pos
    return out


def geom_rgba(model: mujoco.MjModel, g: int) -> np.ndarray:
    """The colour MuJoCo draws geom ``g`` with (material colour when rgba is default)."""
    rgba = np.asarray(model.geom_rgba[g], np.float32)
    mat = int(model.geom_matid[g])
    if mat >= 0 and np.allclose(rgba, _DEFAULT_RGBA):
        rgba = np.asarray(model.mat_rgba[mat], np.float32)
    return rgba


def rgb_hex(rgba) -> int:
    """0xRRGGBB of an rgba in [0, 1]."""
    r, g, b = (int(round(min(max(float(c), 0.0), 1.0) * 255)) for c in rgba[:3])
    return (r << 16) | (g << 8) | b


@functools.lru_cache(maxsize=64)
def capsule_mesh(radius: float, half_length: float, n: int = 24, rings: int = 6):
    """Vertices and faces of a capsule along z (MuJoCo's capsule): cylinder + two caps
    (made once per size: read-only arrays)."""
    verts = []
    # latitude rings: top cap (from the pole down), then the bottom cap (down to the pole)
    lats = [(half_length, math.pi / 2 * (1 - i / rings)) for i in range(rings + 1)]
    lats += [(-half_length, -math.pi / 2 * i / rings) for i in range(rings + 1)]
    az = np.linspace(0, 2 * math.pi, n, endpoint=False)
    for zc, lat in lats:
        r = radius * math.cos(lat)
        z = zc + radius * math.sin(lat)
        verts.extend(np.column_stack((r * np.cos(az), r * np.sin(az), np.full(n, z))))
    faces = []
    for k in range(len(lats) - 1):
        a, b = k * n, (k + 1) * n
        for j in range(n):
            j2 = (j + 1) % n
            faces.append((a + j, b + j, b + j2))
            faces.append((a + j, b + j2, a + j2))
    verts, faces = np.asarray(verts, np.float32), np.asarray(faces, np.uint32)
    verts.setflags(write=False)
    faces.setflags(write=False)
    return verts, faces


def geometry(model: mujoco.MjModel, gv: GeomVisual):
    """The meshcat geometry of a drawn geom, and the fix of its intrinsic axes."""
    s = gv.size
    fix = np.eye(4)
    if gv.kind == "box":
        geo = mg.Box(list(map(float, 2 * s)))
    elif gv.kind == "sphere":
        geo = mg.Sphere(float(s[0]))
    elif gv.kind == "ellipsoid":
        geo = mg.Ellipsoid(list(map(float, s)))
    elif gv.kind == "cylinder":
        geo = mg.Cylinder(float(2 * s[1]), float(s[0]))
        fix = _CYL_FIX
    elif gv.kind == "capsule":
        geo = mg.TriangularMeshGeometry(*capsule_mesh(float(s[0]), float(s[1])))
    elif gv.kind == "plane":
        hx = float(s[0]) if s[0] > 0 else PLANE_EXTENT
        hy = float(s[1]) if s[1] > 0 else PLANE_EXTENT
        v = np.array([[-hx, -hy, 0], [hx, -hy, 0], [hx, hy, 0], [-hx, hy, 0]], np.float32)
        geo = mg.TriangularMeshGeometry(v, np.array([[0, 1, 2], [0, 2, 3]], np.uint32))
    elif gv.kind == "mesh":
        mid = int(model.geom_dataid[gv.geom])
        va, vn = model.mesh_vertadr[mid], model.mesh_vertnum[mid]
        fa, fn = model.mesh_faceadr[mid], model.mesh_facenum[mid]
        geo = mg.TriangularMeshGeometry(model.mesh_vert[va:va + vn], model.mesh_face[fa:fa + fn])
    else:  # pragma: no cover - filtered out by MeshcatScene
        raise ValueError(gv.kind)
    return geo, fix


_KINDS = {
    mujoco.mjtGeom.mjGEOM_BOX: "box", mujoco.mjtGeom.mjGEOM_SPHERE: "sphere",
    mujoco.mjtGeom.mjGEOM_CAPSULE: "capsule", mujoco.mjtGeom.mjGEOM_CYLINDER: "cylinder",
    mujoco.mjtGeom.mjGEOM_ELLIPSOID: "ellipsoid", mujoco.mjtGeom.mjGEOM_PLANE: "plane",
    mujoco.mjtGeom.mjGEOM_MESH: "mesh",
}


class MeshcatScene:
    """The drawable part of a MuJoCo model, as meshcat nodes; cheap per-step transforms."""

    def __init__(self, model: mujoco.MjModel, root: str = "twin") -> None:
        self.model = model
        self.root = root
        self.skipped: list[str] = []  # geoms not drawn (invisible or unsupported kind)
        nodes: dict[tuple[int, int], BodyNode] = {}
        m = model
        for g in range(m.ngeom):
            name = m.geom(g).name or f"geom{g}"
            rgba = geom_rgba(m, g)
            kind = _KINDS.get(int(m.geom_type[g]))
            if rgba[3] <= 0 or kind is None:
                self.skipped.append(name)
                continue
            b = int(m.geom_bodyid[g])
            grp = int(m.geom_group[g])
            gname = GROUP_NAMES.get(grp, f"group{grp}")
            key = (grp, b)
            if key not in nodes:
                bname = _safe(m.body(b).name)
                moving = bool(m.body_weldid[b] != 0 or m.body_mocapid[b] >= 0)
                nodes[key] = BodyNode(b, bname, gname, f"{root}/{gname}/{bname}", moving)
            nodes[key].geoms.append(GeomVisual(
                g, f"{_safe(name)}" if m.geom(g).name else f"geom{g}", kind,
                np.array(m.geom_size[g], float), rgba, _pose(m.geom_pos[g], m.geom_quat[g])))
        self.nodes = list(nodes.values())
        self.moving = [n for n in self.nodes if n.moving]
        self._moving_bodies = np.array([n.body for n in self.moving], int)
        chair = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, CHAIR_PREFIX + "chair")
        self.chair_body = int(chair)
        self.chair_index = next((i for i, n in enumerate(self.moving) if n.body == chair), -1)
        """Row of the chair body in :meth:`poses`."""
        laser = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, CHAIR_PREFIX + "laser")
        self.laser_height = float(m.site_pos[laser][2]) if laser >= 0 else 0.3
        self.overlay_height = max(_static_tops(m), default=1.0) + 0.05
        """Height (m) at which 2-D overlays are drawn: just above the walls, seen from above."""

    # ------------------------------------------------------------------ drawing
    def draw(self, vis, data: mujoco.MjData) -> None:
        """Create every node in ``vis`` (a meshcat Visualizer) and place the bodies."""
        for node in self.nodes:
            for gv in node.geoms:
                geo, fix = geometry(self.model, gv)
                mat = mg.MeshLambertMaterial(color=rgb_hex(gv.rgba), opacity=float(gv.rgba[3]))
                obj = vis[f"{node.path}/{gv.name}"]
                obj.set_object(geo, mat)
                obj.set_transform(gv.local @ fix)
            vis[node.path].set_transform(self.body_matrix(data, node.body))

    def update(self, vis, data: mujoco.MjData) -> None:
        """Move the nodes of the moving bodies to where the simulation has them now."""
        for node in self.moving:
            vis[node.path].set_transform(self.body_matrix(data, node.body))

    # ------------------------------------------------------------------ poses
    def body_matrix(self, data: mujoco.MjData, body: int) -> np.ndarray:
        """World pose of ``body`` as a 4×4 matrix."""
        return _pose(data.xpos[body], data.xquat[body])

    def poses(self, data: mujoco.MjData) -> np.ndarray:
        """(n_moving, 7) position and (w, x, y, z) quaternion of each moving node, a copy."""
        b = self._moving_bodies
        return np.concatenate((data.xpos[b], data.xquat[b]), axis=1)

    def chair_matrix(self, data: mujoco.MjData) -> np.ndarray:
        """World pose of the chair body (the axle centre frame)."""
        return self.body_matrix(data, self.chair_body)

    def chair_path(self) -> str:
        """Path of the node that carries the chair body."""
        return next(n.path for n in self.moving if n.body == self.chair_body)


def _static_tops(m: mujoco.MjModel) -> list[float]:
    """World heights of the tops of the walls and furniture (group 0 geoms of bodies that
    do not move), of any shape and in any body (a user room's are often in one)."""
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    out = []
    for g in range(m.ngeom):
        b = m.geom_bodyid[g]
        if m.geom_group[g] != 0 or m.body_weldid[b] != 0 or m.body_mocapid[b] >= 0 \
                or m.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE:
            continue
        rot = d.geom_xmat[g].reshape(3, 3)
        centre = d.geom_xpos[g] + rot @ m.geom_aabb[g, :3]
        out.append(float(centre[2] + np.abs(rot[2]) @ m.geom_aabb[g, 3:]))
    return out
