"""What logging a run as a ROS 2 bag costs the closed loop, measured side by side.

``log_rtf_ratio``: real-time factor of the closed loop on ``door-person`` writing an MCAP
bag (:class:`twin.logs.LogWriter`: TF, scans, odometry, the SLAM map, doorway and plan)
over that of the same run without it (paired runs, alternating, median of the pairs;
target ≥ 0.8). The first bag of a process also loads ``rosbags``' type store and builds its
serializers (about half a second, once); a warm-up run pays it before the pairs.
``log_mb_per_30s``: size of the bag scaled to 30 s of simulated time.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

from wheelchair_twin.pipeline.evaluation.run import run_scenario
from wheelchair_twin.twin.logs import LogWriter
from wheelchair_twin.twin.scenario import load


def _timed(sc, log: bool, out: Path) -> tuple[float, float, int]:
    """(real-time factor, simulated seconds, bag bytes) of one run."""
    t0 = time.perf_counter()
    if log:
        with LogWriter(out) as writer:
            result = run_scenario(sc, log=writer)
    else:
        result = run_scenario(sc)
    wall = time.perf_counter() - t0
    sim = result.samples[-1].t
    return sim / wall, sim, out.stat().st_size if log else 0


def run(repeats: int = 3, scenario: str = "door-person") -> dict:
    """Paired plain/logged runs; returns the bench keys."""
    sc = load(scenario)
    ratios, plain, logged, mb30 = [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run.mcap"
        _timed(sc, True, out)  # warm up imports, the type store and the serializers
        for k in range(repeats):
            order = (False, True) if k % 2 == 0 else (True, False)
            res = {log: _timed(sc, log, out) for log in order}
            plain.append(res[False][0])
            logged.append(res[True][0])
            ratios.append(res[True][0] / res[False][0])
            mb30.append(res[True][2] / 1e6 * 30.0 / max(res[True][1], 1e-9))
    return {
        "log_rtf_ratio": statistics.median(ratios),
        "log_rtf": statistics.median(logged),
        "log_plain_rtf": statistics.median(plain),
        "log_mb_per_30s": statistics.median(mb30),
    }


if __name__ == "__main__":  # pragma: no cover
    print(run())
