"""The view in a real browser: Debian's headless Chromium, screenshots, pixels.

A recorded ``door-person`` run (the HTML file, offline) and the live meshcat server are
loaded and photographed; the chair's blue and the walls' cream must be on the picture,
the animation must move the chair, and an overlay or group toggled off must change it.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium not installed "
                       "(Debian: apt-get install -y chromium)"),
]
FLAGS = ["--headless", "--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
         "--disable-gpu", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--hide-scrollbars"]


def screenshot(url: str, out: Path, budget_ms: int = 6000) -> np.ndarray:
    """RGB pixels of ``url`` rendered at 800×600 by headless Chromium."""
    from PIL import Image

    profile = out.with_suffix(".profile")
    profile.mkdir()
    proc = subprocess.run(
        [CHROMIUM, *FLAGS, f"--user-data-dir={profile}", "--window-size=800,600",
         f"--virtual-time-budget={budget_ms}", f"--screenshot={out}", url],
        capture_output=True, timeout=180)
    assert out.exists(), proc.stderr.decode(errors="replace")[-2000:]
    with Image.open(out) as im:
        return np.asarray(im.convert("RGB")).astype(int)


def chair_blue(px: np.ndarray) -> np.ndarray:
    """Pixels of the seat and backrest's blue (rgba 0.1 0.25 0.55), shaded."""
    r, g, b = px[..., 0], px[..., 1], px[..., 2]
    return (b > 80) & (b > r + 50) & (b > g + 25)


def wall_cream(px: np.ndarray) -> np.ndarray:
    """Pixels of the walls' cream (rgba 0.86 0.84 0.78), lit."""
    r, g, b = px[..., 0], px[..., 1], px[..., 2]
    return (r > 170) & (g > 165) & (b > 130) & (r >= b) & (r - b < 60)


def laser_red(px: np.ndarray) -> np.ndarray:
    r, g, b = px[..., 0], px[..., 1], px[..., 2]
    return (r > 150) & (g < 90) & (b < 90)


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    from wheelchair_twin.pipeline.evaluation.run import run_scenario
    from wheelchair_twin.pipeline.view.recorder import Recorder
    from wheelchair_twin.twin.scenario import load

    rec = Recorder()
    run_scenario(load("door-person"), on_step=rec)
    return rec.write(tmp_path_factory.mktemp("rec") / "door-person.html")


def test_recorded_run_renders_plays_and_toggles(recording, tmp_path):
    url = recording.as_uri()
    start = screenshot(url + "?t=0", tmp_path / "start.png")
    end = screenshot(url + "?t=end", tmp_path / "end.png")
    mid = screenshot(url + "?t=8", tmp_path / "mid.png")
    no_laser = screenshot(url + "?t=8&hide=overlays/laser", tmp_path / "mid-no-laser.png")
    for px in (start, end, mid):
        assert chair_blue(px).sum() > 40
        assert wall_cream(px).sum() > 3000
    # the chair moved between the first and the last frame (forward: up the picture)
    ys0, xs0 = np.nonzero(chair_blue(start))
    ys1, xs1 = np.nonzero(chair_blue(end))
    assert ys0.mean() - ys1.mean() > 50
    # hiding the laser overlay removes red points and changes nothing else much
    changed = np.abs(mid - no_laser).sum(axis=2) > 30
    assert changed.sum() > 20
    assert laser_red(mid)[changed].mean() > 0.5
    assert laser_red(no_laser).sum() < laser_red(mid).sum()


def test_live_server_renders_and_toggles(tmp_path):
    from wheelchair_twin.pipeline.evaluation.run import run_scenario
    from wheelchair_twin.pipeline.view.live import LiveView
    from wheelchair_twin.pipeline.view.server import MeshcatServer
    from wheelchair_twin.twin.scenario import load

    class _Enough(Exception):
        pass

    with MeshcatServer() as server:
        view = LiveView(server.vis, realtime=False)

        def on_step(twin, pipe, sample):
            view(twin, pipe, sample)
            if sample.t >= 2.0:
                raise _Enough

        with pytest.raises(_Enough):
            run_scenario(load("door-left"), on_step=on_step)
        full = screenshot(server.web_url, tmp_path / "live.png")
        assert chair_blue(full).sum() > 40
        assert wall_cream(full).sum() > 3000
        server.vis["overlays/laser"].set_property("visible", False)
        no_laser = screenshot(server.web_url, tmp_path / "live-no-laser.png")
        server.vis["twin/walls"].set_property("visible", False)
        no_walls = screenshot(server.web_url, tmp_path / "live-no-walls.png")
    assert laser_red(full).sum() > 20
    assert laser_red(no_laser).sum() < 0.2 * laser_red(full).sum()
    assert wall_cream(no_walls).sum() < 0.1 * wall_cream(full).sum()
