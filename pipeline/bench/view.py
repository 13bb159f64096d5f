"""What recording a run costs the closed loop, measured side by side in one run.

``record_rtf_ratio``: real-time factor of the closed loop on ``door-person`` with a
:class:`pipeline.view.recorder.Recorder` attached — including building the animation and the
HTML page at the end — over the real-time factor of the same run without it (paired
runs, alternating, median of the pairs; target ≥ 0.8). ``record_html_mb_per_30s``: size
of the page scaled to 30 s of simulated time.
"""

from __future__ import annotations

import time
from pathlib import Path

from wheelchair_twin.pipeline.bench.paired import paired
from wheelchair_twin.pipeline.evaluation.run import run_scenario
from wheelchair_twin.pipeline.view.recorder import Recorder
from wheelchair_twin.twin.scenario import load


def _timed(sc, record: bool, out: Path) -> tuple[float, float, int]:
    """(real-time factor, simulated seconds, HTML bytes) of one run."""
    rec = Recorder() if record else None
    t0 = time.perf_counter()
    result = run_scenario(sc, on_step=rec)
    size = rec.write(out).stat().st_size if rec is not None else 0
    wall = time.perf_counter() - t0
    sim = result.samples[-1].t
    return sim / wall, sim, size


def run(repeats: int = 3, scenario: str = "door-person") -> dict:
    """Paired plain/recorded runs; returns the bench keys."""
    keys = paired(_timed, load(scenario), "run.html", repeats, "record")
    keys["record_html_mb_per_30s"] = keys.pop("record_mb_per_30s")
    return keys


if __name__ == "__main__":  # pragma: no cover
    print(run())
