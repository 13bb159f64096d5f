"""User MJCF rooms as MuJoCo reads them (issue 14, item 1): their own compiler settings
(degrees, the MJCF default, or radians; euler sequences), body and geom rotations, meshes
and textures by relative paths, includes, floors that are not planes — checked against
MuJoCo compiling the user's file on its own, against poses worked out by hand, and
against an independent 2-D ray caster (``tests/support/raycast2d.py``). The rooms are
hand-written MJCF: ``tests/data/rooms/`` and the files the tests write."""

from __future__ import annotations

import math
import struct

import mujoco
import numpy as np
import pytest
from paths import DATA

from wheelchair_twin.pipeline.bench.raycast2d import true_ranges
from wheelchair_twin.twin.meshcat_scene import MeshcatScene
from wheelchair_twin.twin.scenario import from_dict
from wheelchair_twin.twin.scene import ROOM_PREFIX
from wheelchair_twin.twin.sim import Twin

ROOMS = DATA / "rooms"
TURN = math.radians(30.0)  # the room body of degrees.xml / radians.xml
#: the room of degrees.xml in its own frame: box walls (centre, half sizes), the cabinet
#: (turned by 20° more), the table (cylinder) and the post (capsule)
WALLS = {
    "south": ((2.0, -0.06), (2.62, 0.06)), "west": ((-0.56, 4.06), (0.06, 4.06)),
    "east": ((4.56, 4.06), (0.06, 4.06)), "far": ((2.0, 8.18), (2.62, 0.06)),
    "door_wall_a": ((0.525, 5.06), (1.025, 0.06)), "door_wall_b": ((3.475, 5.06), (1.025, 0.06)),
}
CABINET = ((0.2, 1.0), (0.3, 0.2), math.radians(20.0))
ROUND = {"table": ((3.9, 0.6), 0.35), "post": ((3.9, 4.4), 0.1)}
START_LOCAL = np.array([2.0, 1.5])
DOOR_LOCAL = np.array([2.0, 5.0])  # midpoint of the doorway (inner face), 0.9 m wide


def rot(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s], [s, c]])


def world(p) -> np.ndarray:
    return rot(TURN) @ np.asarray(p, float)


def scenario(mjcf, start=None, psi_deg=120.0, **sensor):
    x, y = world(START_LOCAL) if start is None else start
    doc = {"room": {"mjcf": str(mjcf)}, "start": {"x": float(x), "y": float(y),
                                                 "psi_deg": psi_deg}}
    if sensor:
        doc["sensor"] = sensor
    return from_dict(doc, ROOMS / "s.toml")


def alone(path) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """MuJoCo's own reading of the user's file, compiled on its own."""
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    return m, d


def poses(tw: Twin, names) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    d = tw._data_at_rest()
    out = {}
    for n in names:
        g = mujoco.mj_name2id(tw.model, mujoco.mjtObj.mjOBJ_GEOM, ROOM_PREFIX + n)
        assert g >= 0, n
        out[n] = (d.geom_xpos[g].copy(), d.geom_xmat[g].reshape(3, 3).copy())
    return out


NAMES = [*WALLS, "cabinet", "table", "post"]


@pytest.mark.parametrize("file", ["degrees.xml", "radians.xml"])
def test_a_room_turned_in_its_own_units_is_placed_as_mujoco_places_it(file):
    tw = Twin(scenario(ROOMS / file), seed=0)
    got = poses(tw, NAMES)
    m, d = alone(ROOMS / file)
    for n in NAMES:
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n)
        np.testing.assert_allclose(got[n][0], d.geom_xpos[g], atol=1e-12, err_msg=n)
        np.testing.assert_allclose(got[n][1], d.geom_xmat[g].reshape(3, 3), atol=1e-12)
    # and as worked out by hand: the walls turned by 30°, the cabinet by 50°
    for n, (c, _) in WALLS.items():
        np.testing.assert_allclose(got[n][0][:2], world(c), atol=1e-12, err_msg=n)
        np.testing.assert_allclose(got[n][1][:2, :2], rot(TURN), atol=1e-12, err_msg=n)
    np.testing.assert_allclose(got["cabinet"][1][:2, :2], rot(TURN + CABINET[2]), atol=1e-12)


def test_degrees_and_radians_give_the_same_room():
    a = poses(Twin(scenario(ROOMS / "degrees.xml"), seed=0), NAMES)
    b = poses(Twin(scenario(ROOMS / "radians.xml"), seed=0), NAMES)
    for n in NAMES:
        np.testing.assert_allclose(a[n][0], b[n][0], atol=1e-12)
        np.testing.assert_allclose(a[n][1], b[n][1], atol=1e-12)


def _box_segments(centre, half, angle) -> np.ndarray:
    hx, hy = half
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    c = np.asarray(centre) + local @ rot(angle).T
    return np.stack((c, np.roll(c, -1, axis=0)), axis=1)


def _expected_scan(origin: np.ndarray, dirs: np.ndarray, max_range: float) -> np.ndarray:
    """Ranges in the room of degrees.xml worked out without MuJoCo: its boxes as segments
    (raycast2d), its table and post as circles (the laser's plane cuts the upright
    cylinder and the capsule's side in circles)."""
    segs = [_box_segments(world(c), h, TURN) for c, h in WALLS.values()]
    segs.append(_box_segments(world(CABINET[0]), CABINET[1], TURN + CABINET[2]))
    r = true_ranges(np.concatenate(segs), origin, dirs, max_range)
    for centre, radius in ROUND.values():
        w = origin - world(centre)
        b = dirs @ w
        disc = b * b - (w @ w - radius * radius)
        t = -b - np.sqrt(np.maximum(disc, 0.0))
        r = np.where((disc >= 0) & (t > 0) & (t < r), t, r)
    return r


@pytest.mark.parametrize("file", ["degrees.xml", "radians.xml"])
def test_the_laser_sees_the_turned_room_where_an_independent_caster_does(file):
    tw = Twin(scenario(ROOMS / file, range_sigma=0.0), seed=0)
    for psi in (120.0, 300.0, 30.0):  # facing the doorway, the table, the west wall
        tw = Twin(scenario(ROOMS / file, psi_deg=psi, range_sigma=0.0), seed=0)
        scan = tw.scan()
        site = mujoco.mj_name2id(tw.model, mujoco.mjtObj.mjOBJ_SITE, "wheelchair/laser")
        origin = tw.data.site_xpos[site][:2].copy()
        xmat = tw.data.site_xmat[site].reshape(3, 3)
        heading = math.atan2(xmat[1, 0], xmat[0, 0])
        dirs = np.column_stack((np.cos(scan.angles + heading), np.sin(scan.angles + heading)))
        want = _expected_scan(origin, dirs, scan.max_range)
        assert np.isfinite(want).sum() > 150
        np.testing.assert_array_equal(np.isfinite(scan.ranges), np.isfinite(want))
        ok = np.isfinite(want)
        # polygons of 24 sides stand for nothing here: MuJoCo's rays hit the true circles
        np.testing.assert_allclose(scan.ranges[ok], want[ok], atol=1e-6)


# --------------------------------------------------------------------------- assets

def _stl(path, half: tuple[float, float, float]) -> None:
    """A binary STL of a box with these half sizes, centred on the origin."""
    hx, hy, hz = half
    v = np.array([[x, y, z] for x in (-hx, hx) for y in (-hy, hy) for z in (-hz, hz)])
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = [t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))]
    out = bytearray(b"\0" * 80 + struct.pack("<I", len(tris)))
    for t in tris:
        p = v[list(t)]
        n = np.cross(p[1] - p[0], p[2] - p[0])
        out += struct.pack("<12fH", *n, *p.ravel(), 0)
    path.write_bytes(bytes(out))


def _png(path, size: int = 4) -> None:
    import matplotlib.image

    img = np.zeros((size, size, 3))
    img[::2, ::2] = 1.0
    matplotlib.image.imsave(path, img)


ROOM_WITH_ASSETS = """<mujoco model="assets">
  <compiler meshdir="assets/meshes" texturedir="assets/textures"/>
  <asset>
    <mesh name="wallmesh" file="wall.stl"/>
    <texture name="tiles" type="2d" file="tiles.png"/>
    <material name="tiles" texture="tiles"/>
  </asset>
  <include file="parts/walls.xml"/>
  <worldbody>
    <geom name="slab" type="box" size="6 6 0.05" pos="2 2 -0.05" material="tiles"/>
    <geom name="mesh_wall" type="mesh" mesh="wallmesh" pos="4 2 0.6" euler="0 0 90"/>
  </worldbody>
</mujoco>
"""
INCLUDED = """<mujoco>
  <worldbody>
    <body name="west" pos="0 2 0" euler="0 0 -90">
      <geom name="west_wall" type="box" size="2 0.05 0.6" pos="0 0.05 0.6"/>
    </body>
  </worldbody>
</mujoco>
"""


def _room_with_assets(folder):
    (folder / "assets" / "meshes").mkdir(parents=True)
    (folder / "assets" / "textures").mkdir()
    (folder / "parts").mkdir()
    _stl(folder / "assets" / "meshes" / "wall.stl", (1.5, 0.06, 0.6))
    _png(folder / "assets" / "textures" / "tiles.png")
    (folder / "parts" / "walls.xml").write_text(INCLUDED)
    (folder / "room.xml").write_text(ROOM_WITH_ASSETS)
    return folder / "room.xml"


def test_meshes_textures_includes_and_a_slab_floor_by_the_rooms_own_paths(tmp_path):
    path = _room_with_assets(tmp_path)
    sc = from_dict({"room": {"mjcf": "room.xml"}, "start": {"x": 2.0, "y": 2.0,
                                                             "psi_deg": 0.0},
                    "sensor": {"range_sigma": 0.0}}, tmp_path / "s.toml")
    assert sc.mjcf == path.resolve()
    tw = Twin(sc, seed=0)
    m = tw.model
    geom = {n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, ROOM_PREFIX + n)
            for n in ("slab", "mesh_wall", "west_wall")}
    assert min(geom.values()) >= 0
    assert m.ntex == 1 and m.tex_width[0] == 4  # the PNG, found through texturedir
    # the slab is the floor: no plane was added, the chair stands on it
    assert not any(m.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE for g in range(m.ngeom))
    assert (m.geom_group[geom["slab"]], m.geom_contype[geom["slab"]]) == (2, 1)
    for n in ("mesh_wall", "west_wall"):
        assert (m.geom_group[geom[n]], m.geom_contype[geom[n]]) == (0, 3), n
    assert abs(tw.truth().axle[0] - 2.0) < 0.01  # settled where it was put, not fallen
    chair = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "wheelchair/chair")
    assert tw.data.xpos[chair][2] == pytest.approx(0.17, abs=0.01)
    # the mesh wall, turned by 90° (degrees: the default), spans y 0.5…3.5 at x 3.94…4.06;
    # the included west wall, turned by −90° with its body, spans y 0…4 at x 0…0.1
    out = tw.obstacle_sections()
    np.testing.assert_allclose(np.sort(out[ROOM_PREFIX + "mesh_wall"], axis=0),
                               [[3.94, 0.5], [3.94, 0.5], [4.06, 3.5], [4.06, 3.5]],
                               atol=1e-6)
    west = out[ROOM_PREFIX + "west_wall"]
    np.testing.assert_allclose([west[:, 0].min(), west[:, 0].max(), west[:, 1].min(),
                                west[:, 1].max()], [0.0, 0.1, 0.0, 4.0], atol=1e-9)
    scan = tw.scan()
    ahead = scan.ranges[90]  # straight ahead (+x) from the laser, 0.5 m before the axle…
    laser = tw.data.site_xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE,
                                                "wheelchair/laser")]
    assert ahead == pytest.approx(3.94 - laser[0], abs=1e-6)
    behind_left = scan.ranges[-1]  # +90°: the room's far side, nothing there
    assert not np.isfinite(behind_left)


def test_a_room_without_a_floor_gets_a_plane(tmp_path):
    room = tmp_path / "walls.xml"
    room.write_text('<mujoco><worldbody><geom name="w" type="box" size="0.1 2 0.5" '
                    'pos="3 0 0.5"/></worldbody></mujoco>')
    tw = Twin(scenario(room, start=(0.0, 0.0), psi_deg=0.0), seed=0)
    m = tw.model
    planes = [g for g in range(m.ngeom) if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE]
    assert len(planes) == 1 and m.geom_group[planes[0]] == 2
    chair = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "wheelchair/chair")
    assert tw.data.xpos[chair][2] == pytest.approx(0.17, abs=0.01)


# --------------------------------------------------------------------------- drawn

def test_every_user_geom_is_outlined_at_the_laser_height():
    tw = Twin(scenario(ROOMS / "degrees.xml"), seed=0)
    out = tw.obstacle_sections()
    assert sorted(out) == sorted(ROOM_PREFIX + n for n in NAMES)
    for n, (c, h) in WALLS.items():
        want = _box_segments(world(c), h, TURN)[:, 0]
        got = out[ROOM_PREFIX + n]
        assert len(got) == 4
        d = np.hypot(*(got[:, None, :] - want[None, :, :]).transpose(2, 0, 1))
        assert d.min(axis=1).max() < 1e-9, n  # the same corners
    for n, (c, radius) in ROUND.items():
        ring = out[ROOM_PREFIX + n]
        dist = np.hypot(*(ring - world(c)).T)
        np.testing.assert_allclose(dist, radius, atol=1e-9)  # points on the true circle
        assert len(ring) >= 20


def test_meshcat_draws_the_user_room_where_mujoco_has_it():
    tw = Twin(scenario(ROOMS / "degrees.xml"), seed=0)
    scene = MeshcatScene(tw.model)
    d = tw._data_at_rest()
    drawn = {}
    for node in scene.nodes:
        for gv in node.geoms:
            drawn[gv.geom] = (node.group, scene.body_matrix(d, node.body) @ gv.local)
    for n in NAMES:
        g = mujoco.mj_name2id(tw.model, mujoco.mjtObj.mjOBJ_GEOM, ROOM_PREFIX + n)
        group, pose = drawn[g]
        assert group == "walls", n
        np.testing.assert_allclose(pose[:3, 3], d.geom_xpos[g], atol=1e-12)
        np.testing.assert_allclose(pose[:3, :3], d.geom_xmat[g].reshape(3, 3), atol=1e-12)
    assert scene.overlay_height == pytest.approx(1.2 + 0.05)  # above the user's walls
