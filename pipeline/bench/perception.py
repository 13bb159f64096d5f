"""Perception and SLAM benchmarks, the real-scan metric and its baseline (issue 4).

* :func:`explained_fraction`: of the returns within ``within`` (6 m) of the laser, the
  fraction that lie within ``tol`` (3 cm) of an extracted segment, counting only segments
  of at least 5 points and 0.15 m.
* :func:`baseline_segments`: the baseline the issue compares against — gap clustering
  with a fixed distance threshold, then a plain recursive end-point-fit split (Douglas–
  Peucker); each piece is the chord between its end points.
* :func:`run`: ``extract_ms`` (per 181-beam scan) and ``slam_ms`` keyed by the number of
  features in the state (``"20"``, ``"50"``, ``"200"``), one core, median of repeats; on
  the real logs (``../shared/data/laser``, when present) ours and the baseline side by
  side: ``real_{intel,aces}_explained[_baseline]``, ``…_ms_per_scan[_baseline]`` and
  ``…_speedup_vs_baseline``; ``doorway_ms``, the doorway detection of one scan.
* :func:`bench_doors`: doorway detection in cluttered rooms (issue 14), on the benchmark of
  :mod:`.clutter2d` (rooms, laser and ground truth made independently of MuJoCo, the
  twin and the detector), on seeds the detector was not tuned on, per dropout level
  (``"0%"``, ``"5%"``, ``"10%"``): ``door_recall`` (of the fully visible doors, the
  fraction detected in one scan) and ``door_false_per_scan`` (doorways matching no door,
  a scan), and the same after confirmation over scan sequences,
  ``door_confirmed_recall`` and ``door_confirmed_false_per_scan``.
"""

from __future__ import annotations

import math
import time

import numpy as np

from wheelchair_twin.pipeline.perception.features import FeatureParams, extract
from wheelchair_twin.twin.observation import Scan


def scan_points(scan: Scan, within: float = math.inf) -> np.ndarray:
    """(k, 2) laser-frame points of the finite returns closer than ``within``."""
    r = np.asarray(scan.ranges, float)
    ok = np.isfinite(r) & (r < within)
    a = np.asarray(scan.angles, float)[ok]
    return np.column_stack((r[ok] * np.cos(a), r[ok] * np.sin(a)))


def explained_fraction(
    scan: Scan,
    segments: np.ndarray,
    npoints: np.ndarray,
    within: float = 6.0,
    tol: float = 0.03,
    min_points: int = 5,
    min_length: float = 0.15,
) -> tuple[int, int]:
    """(explained, total): returns within ``within`` m lying within ``tol`` of a segment.

    ``segments`` (m, 2, 2) are in the laser frame; only those with at least
    ``min_points`` points and ``min_length`` metres count.
    """
    p = scan_points(scan, within)
    if p.shape[0] == 0:
        return 0, 0
    seg = np.asarray(segments, float).reshape(-1, 2, 2)
    d = seg[:, 1] - seg[:, 0]
    L2 = np.einsum("ij,ij->i", d, d)
    keep = (np.asarray(npoints) >= min_points) & (L2 >= min_length**2)
    seg, d, L2 = seg[keep], d[keep], L2[keep]
    if seg.shape[0] == 0:
        return 0, p.shape[0]
    w = p[:, None, :] - seg[None, :, 0, :]
    s = np.clip(np.einsum("nmj,mj->nm", w, d) / L2, 0.0, 1.0)
    q = w - s[..., None] * d[None]
    dist = np.sqrt(np.einsum("nmj,nmj->nm", q, q)).min(axis=1)
    return int(np.sum(dist <= tol)), int(p.shape[0])


def baseline_segments(
    scan: Scan, gap: float = 0.2, threshold: float = 0.03, min_points: int = 5
) -> tuple[np.ndarray, np.ndarray]:
    """Gap clustering + recursive end-point-fit split; segments are chords (laser frame).

    Returns ``(segments (m, 2, 2), npoints (m,))``.
    """
    p = scan_points(scan)
    if p.shape[0] < 2:
        return np.zeros((0, 2, 2)), np.zeros(0, int)
    jumps = np.flatnonzero(np.hypot(*np.diff(p, axis=0).T) > gap) + 1
    bounds = np.concatenate(([0], jumps, [p.shape[0]]))
    segs, npts = [], []
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        stack = [(int(a), int(b))]
        while stack:
            i, j = stack.pop()
            if j - i < min_points:
                continue
            q = p[i:j]
            d = q[-1] - q[0]
            n = math.hypot(d[0], d[1])
            if n < 1e-9:
                continue
            dist = np.abs((q[:, 0] - q[0, 0]) * d[1] - (q[:, 1] - q[0, 1]) * d[0]) / n
            k = int(np.argmax(dist))
            if dist[k] > threshold:
                stack.append((i + k, j))
                stack.append((i, i + k + 1))
            else:
                segs.append((q[0], q[-1]))
                npts.append(j - i)
    if not segs:
        return np.zeros((0, 2, 2)), np.zeros(0, int)
    return np.array(segs), np.array(npts)


def feature_segments(scan: Scan, params: FeatureParams | None = None):
    """Our extraction's segments in the laser frame: ``(segments, npoints)``."""
    f = extract(scan, params or FeatureParams())
    return f.endpoints - f.origin, f.npoints


def real_data_metric(scans, segmenter, repeat: int = 1) -> dict:
    """Explained fraction over a list of scans and the mean time per scan (ms)."""
    t0 = time.perf_counter()
    results = []
    for _ in range(repeat):
        results = [segmenter(s) for s in scans]
    ms = (time.perf_counter() - t0) / (repeat * max(len(scans), 1)) * 1e3
    ex = tot = 0
    for s, (seg, npts) in zip(scans, results, strict=True):
        e, t = explained_fraction(s, seg, npts)
        ex += e
        tot += t
    return {"explained": ex / max(tot, 1), "ms_per_scan": ms, "scans": len(scans)}


def _bench_scan(rng: np.random.Generator) -> Scan:
    """A 181-beam scan of a 4 × 5 m room with a doorway (analytic, no MuJoCo)."""
    ang = (np.arange(181) - 90) * np.pi / 180
    d = np.column_stack((np.cos(ang), np.sin(ang)))
    o = np.array([2.0, 1.0])
    walls = np.array(
        [[[0, 0], [4, 0]], [[4, 0], [4, 5]], [[0, 5], [1.5, 5]], [[2.4, 5], [4, 5]],
         [[0, 0], [0, 5]], [[1.5, 5], [1.5, 5.12]], [[2.4, 5], [2.4, 5.12]],
         [[-1, 8], [5, 8]]], float)
    # rotate the fan to face +y
    c, s = 0.0, 1.0
    dirs = np.column_stack((c * d[:, 0] - s * d[:, 1], s * d[:, 0] + c * d[:, 1]))
    p, e = walls[:, 0], walls[:, 1] - walls[:, 0]
    w = p - o
    den = dirs[:, None, 0] * -e[None, :, 1] + dirs[:, None, 1] * e[None, :, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[None, :, 0] * -e[None, :, 1] + w[None, :, 1] * e[None, :, 0]) / den
        u = (dirs[:, None, 0] * w[None, :, 1] - dirs[:, None, 1] * w[None, :, 0]) / den
    t = np.where((t > 0) & (u >= 0) & (u <= 1), t, np.inf).min(axis=1)
    r = t + 0.01 * rng.standard_normal(181)
    r[~(r < 10.0)] = np.inf
    return Scan(0.0, r, ang, 10.0, (0.0, 0.0))


def bench_extract(repeat: int = 2000) -> float:
    """Median-of-5 time (ms) of :func:`extract` on a 181-beam room scan."""
    sc = _bench_scan(np.random.default_rng(0))
    extract(sc)
    best = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(repeat // 5):
            extract(sc)
        best.append((time.perf_counter() - t0) / (repeat // 5) * 1e3)
    return float(np.median(best))


def bench_doorway(repeat: int = 2000) -> float:
    """Median-of-5 time (ms) of :func:`detect_all` on the bench scan's features."""
    from wheelchair_twin.pipeline.perception.doorway import detect_all

    sc = _bench_scan(np.random.default_rng(0))
    f = extract(sc)
    detect_all(sc, f)
    best = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(repeat // 5):
            detect_all(sc, f)
        best.append((time.perf_counter() - t0) / (repeat // 5) * 1e3)
    return float(np.median(best))


#: benchmark seeds the detector was not tuned on (tuned on rooms 0-399, sequences 0-199)
DOOR_ROOMS = range(10000, 10200)
DOOR_SEQUENCES = range(10000, 10100)


def bench_doors(rooms=DOOR_ROOMS, sequences=DOOR_SEQUENCES) -> dict:
    """``door_recall``, ``door_false_per_scan`` (one scan) and ``door_confirmed_recall``,
    ``door_confirmed_false_per_scan`` (confirmed over sequences), each per dropout level."""
    from wheelchair_twin.pipeline.bench import clutter2d as cl
    from wheelchair_twin.pipeline.perception.door_confirmation import DoorConfirmation
    from wheelchair_twin.pipeline.perception.doorway import detect_all

    def doorways(scan):
        return detect_all(scan, extract(scan))

    def midpoints(scan):
        return np.array([d.midpoint for d in doorways(scan)]).reshape(-1, 2)

    out: dict = {k: {} for k in ("door_recall", "door_false_per_scan", "door_confirmed_recall",
                                  "door_confirmed_false_per_scan")}
    for dropout in (0.0, 0.05, 0.10):
        key = f"{round(100 * dropout)}%"
        one = cl.benchmark(midpoints, rooms, dropout)
        seq = cl.sequence_benchmark(doorways, DoorConfirmation, sequences, dropout)
        out["door_recall"][key] = one.recall
        out["door_false_per_scan"][key] = one.false_per_scan
        out["door_confirmed_recall"][key] = seq.recall
        out["door_confirmed_false_per_scan"][key] = seq.false_per_scan
    return out


def bench_slam(counts=(20, 50, 200), observed: int = 20, repeat: int = 50) -> dict:
    """Time (ms) of one SLAM step (predict + update with ``observed`` features) with
    ``n`` features in the state, for each ``n`` in ``counts``."""
    from wheelchair_twin.pipeline.bench.slam_step import slam_step_ms

    return {str(n): slam_step_ms(n, min(observed, n), repeat) for n in counts}


#: the real SICK logs (CARMEN), looked for beside the checkout and beside the working folder
REAL_LOGS = {"intel": "intel-corrected.log.gz", "aces": "aces-corrected.log.gz"}


def _real_data_dir():
    from pathlib import Path

    for base in (Path(__file__).resolve().parents[2], Path.cwd()):
        d = base.parent / "shared" / "data" / "laser"
        if all((d / f).exists() for f in REAL_LOGS.values()):
            return d
    return None


def bench_real(repeat: int = 3) -> dict:
    """On the real scans (when found): explained fraction and ms per scan of our
    extraction and of the baseline, side by side in this run, and the speed-up."""
    from wheelchair_twin.pipeline.perception.carmen import REAL_PARAMS, read_scans

    d = _real_data_dir()
    if d is None:
        return {}
    out = {}
    for name, f in REAL_LOGS.items():
        scans = read_scans(d / f)
        ours = real_data_metric(scans, lambda s: feature_segments(s, REAL_PARAMS), repeat)
        base = real_data_metric(scans, baseline_segments, repeat)
        out[f"real_{name}_explained"] = ours["explained"]
        out[f"real_{name}_explained_baseline"] = base["explained"]
        out[f"real_{name}_ms_per_scan"] = ours["ms_per_scan"]
        out[f"real_{name}_ms_per_scan_baseline"] = base["ms_per_scan"]
        out[f"real_{name}_speedup_vs_baseline"] = base["ms_per_scan"] / ours["ms_per_scan"]
    return out


def run() -> dict:
    """Bench rows for ``wheelchair-twin bench``: ``extract_ms``, ``doorway_ms``,
    ``slam_ms``, the ``door_*`` rows of :func:`bench_doors` and, when the real logs are
    found, the ``real_*`` rows of :func:`bench_real`."""
    from wheelchair_twin.pipeline.warmup import warm_up

    warm_up()  # compile or load the kernels outside the timed blocks
    return {"extract_ms": bench_extract(), "doorway_ms": bench_doorway(),
            "slam_ms": bench_slam(), **bench_doors(), **bench_real()}
