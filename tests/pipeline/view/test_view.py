"""The meshcat view: the scene from the MJCF, a recorded run, the server's shutdown."""

from __future__ import annotations

import base64
import gc
import math
import re
import warnings

import msgpack
import numpy as np
import pytest

from wheelchair_twin.pipeline.cli.main import main
from wheelchair_twin.pipeline.evaluation.run import run_scenario
from wheelchair_twin.pipeline.view.recorder import Recorder, RecordingWindow
from wheelchair_twin.pipeline.view.server import MeshcatServer
from wheelchair_twin.twin.meshcat_scene import MeshcatScene, geom_rgba, rgb_hex
from wheelchair_twin.twin.scenario import load
from wheelchair_twin.twin.sim import Twin


def _decode(blob: bytes) -> dict:
    return msgpack.unpackb(blob, raw=False, ext_hook=lambda code, data: data,
                           strict_map_key=False)


def _drawn(tw: Twin) -> tuple[MeshcatScene, RecordingWindow]:
    import meshcat

    scene = MeshcatScene(tw.model)
    win = RecordingWindow()
    scene.draw(meshcat.Visualizer(window=win), tw.data)
    return scene, win


def _node(win: RecordingWindow, path: str):
    node = win.tree
    for part in path.strip("/").split("/"):
        assert part in node, f"no meshcat node {path}"
        node = node[part]
    return node


def test_scene_has_a_node_per_visual_geom_with_its_colour_and_size():
    tw = Twin(load("door-person"), laser=False)
    scene, win = _drawn(tw)
    m = tw.model
    visible = [g for g in range(m.ngeom) if geom_rgba(m, g)[3] > 0]
    drawn = {gv.geom: (node, gv) for node in scene.nodes for gv in node.geoms}
    assert sorted(drawn) == visible
    assert {n.group for n in scene.nodes} == {"walls", "people", "floor", "chair"}
    for g, (node, gv) in drawn.items():
        obj = _decode(_node(win, f"/meshcat/{node.path}/{gv.name}").object)["object"]
        mat = obj["materials"][0]
        assert mat["color"] == rgb_hex(m.geom_rgba[g])
        geo = obj["geometries"][0]
        size = m.geom_size[g]
        if gv.kind == "box":
            assert [geo["width"], geo["height"], geo["depth"]] == pytest.approx(2 * size)
        elif gv.kind == "cylinder":
            assert (geo["radiusTop"], geo["height"]) == pytest.approx((size[0], 2 * size[1]))
        elif gv.kind == "sphere":
            assert geo["radius"] == pytest.approx(size[0])
    # invisible collision geoms (alpha 0) are not drawn
    assert all(geom_rgba(m, g)[3] == 0 for g in range(m.ngeom) if g not in drawn)
    # each body node sits where the simulation has its body
    chair = _decode(_node(win, f"/meshcat/{scene.chair_path()}").transform)
    mat = np.array(chair["matrix"], float).reshape(4, 4).T
    assert mat[:3, 3] == pytest.approx(tw.data.xpos[scene.chair_body])


@pytest.fixture(scope="module")
def recorded():
    rec = Recorder()
    result = run_scenario(load("door-person"), on_step=rec)
    return rec, result, rec.html()


def _commands(html: str) -> list[dict]:
    block = html[html.index("var commands = ["):html.index("];", html.index("var commands"))]
    return [_decode(base64.b64decode(b)) for b in re.findall(r'"([A-Za-z0-9+/=]+)"', block)]


def test_recorded_run_ends_at_the_simulation_final_pose(recorded):
    rec, result, html = recorded
    anim = next(c for c in _commands(html) if c["type"] == "set_animation")
    path = f"/meshcat/{rec.scene.chair_path()}"
    clip = next(a["clip"] for a in anim["animations"] if a["path"] == path)
    tracks = {t["name"]: t["keys"] for t in clip["tracks"]}
    pos, quat = tracks[".position"][-1], tracks[".quaternion"][-1]
    tw = rec.twin
    assert pos["time"] == pytest.approx(tw.time)
    assert pos["value"] == pytest.approx(tw.data.xpos[rec.scene.chair_body], abs=1e-9)
    w, x, y, z = tw.data.xquat[rec.scene.chair_body]
    assert quat["value"] == pytest.approx([x, y, z, w], abs=1e-9)
    # and that is the pose the run's metrics saw last (the axle: x, y, ψ)
    last = result.samples[-1]
    if abs(last.t - tw.time) < 1e-9:
        xq, yq, zq, wq = quat["value"]
        psi = math.atan2(2 * (wq * zq + xq * yq), 1 - 2 * (yq * yq + zq * zq))
        assert pos["value"][:2] == pytest.approx(last.axle[:2], abs=1e-9)
        assert psi == pytest.approx(last.axle[2], abs=1e-9)
    # every clip runs to the same end, so the last frame shows the final state everywhere
    ends = {a["clip"]["tracks"][0]["keys"][-1]["time"] for a in anim["animations"]}
    assert max(ends) - min(ends) < 1e-9 and min(ends) == pytest.approx(tw.time)


def test_recorded_html_is_self_contained_and_small(recorded):
    rec, result, html = recorded
    assert "<script src" not in html and "http://" not in html.split("var commands")[1]
    mb = len(html.encode()) / 1e6
    per_30s = mb * 30.0 / max(rec.t_end, 1e-9)
    assert mb < 10 and per_30s < 10, (mb, per_30s)
    frames = re.search(r"var FRAMES = (\{.*?\});\n", html)
    assert frames and '"/meshcat/overlays/laser"' in frames.group(1)


def test_server_closes_cleanly_without_warnings():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        server = MeshcatServer(port=None)
        tw = Twin(load("door-left"), laser=False)
        MeshcatScene(tw.model).draw(server.vis, tw.data)
        assert server.web_url.startswith("http://127.0.0.1:")
        proc = server.proc
        server.close()
        assert proc.poll() is not None
        del server
        gc.collect()
    assert not [str(w.message) for w in caught]


def test_cli_view_writes_html_and_rejects_bad_input(tmp_path, capsys):
    out = tmp_path / "scene.html"
    assert main(["view", "door-middle", "--record", str(out)]) == 0
    assert out.stat().st_size > 500_000 and "MeshCat.Viewer" in out.read_text()
    assert main(["view", "door-middle", "--record", str(tmp_path / "scene.png")]) == 2
    assert main(["view", "no-such-preset"]) == 2
    assert main(["run", "door-left", "--quiet", "--record", str(tmp_path / "x.txt")]) == 2
    err = capsys.readouterr().err
    assert "--record" in err and "Traceback" not in err
