"""Read real 2-D laser scans from CARMEN text logs (``FLASER`` lines), as :class:`Scan`.

Format (one message per line, see ``shared/data/laser/README.md``)::

    FLASER n r1 … rn x y theta odom_x odom_y odom_theta ipc_timestamp hostname logger_ts

Beam ``k`` of ``n`` points at ``−90° + k·180°/n``; readings at or above ``no_return``
(about 80 m for these SICK logs) mean no return and become ``inf`` (REP 117). Gzipped
logs (``.gz``) are read directly. Perception sees the scan only; the pose fields — in the
``*-corrected`` logs the SLAM-corrected pose of the laser — are read only by
:func:`read_log`, for scoring the detector on real scans
(:mod:`pipeline.perception.reobservation`).
"""

from __future__ import annotations

import gzip
import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from wheelchair_twin.pipeline.perception.features import FeatureParams
from wheelchair_twin.twin.errors import InputError
from wheelchair_twin.twin.observation import Scan

#: Extraction settings for these SICK logs: noisier than the twin (σ_r ≈ 2 cm with
#: quantisation and mixed pixels), 80 m no-return limit. Chosen on both logs together.
REAL_PARAMS = FeatureParams(
    sigma_r=0.02, split_threshold=0.05, abd_lambda=math.radians(6.0), max_range=79.9
)


def _open(path: Path):
    if path.suffix == ".gz":
        return gzip.open(path, "rt", encoding="ascii", errors="replace")
    return open(path, encoding="ascii", errors="replace")


def iter_scans(path: str | Path, no_return: float = 79.9) -> Iterator[Scan]:
    """Yield one :class:`Scan` per ``FLASER`` line of a CARMEN log.

    Raises:
        InputError: a ``FLASER`` line is malformed (names the file and line).
    """
    for scan, _ in iter_log(path, no_return):
        yield scan


def iter_log(path: str | Path, no_return: float = 79.9) -> Iterator[tuple[Scan, np.ndarray]]:
    """Yield ``(scan, pose)`` per ``FLASER`` line: the :class:`Scan` and the line's laser
    pose ``(x, y, θ)`` (the first pose field; corrected in ``*-corrected`` logs).

    Raises:
        InputError: a ``FLASER`` line is malformed (names the file and line).
    """
    path = Path(path)
    cache: dict[int, np.ndarray] = {}
    with _open(path) as fh:
        for lineno, line in enumerate(fh, 1):
            if not line.startswith("FLASER"):
                continue
            tok = line.split()
            try:
                n = int(tok[1])
                r = np.array(tok[2 : 2 + n], dtype=float)
                pose = np.array(tok[2 + n : 5 + n], dtype=float)
                t = float(tok[2 + n + 6])
            except (IndexError, ValueError) as exc:
                raise InputError(
                    path, f"line {lineno}", f"malformed FLASER message: {exc}"
                ) from exc
            if r.size != n:
                raise InputError(path, f"line {lineno}", f"expected {n} ranges, got {r.size}")
            r[r >= no_return] = np.inf
            r[r <= 0.0] = np.nan
            ang = cache.get(n)
            if ang is None:
                ang = cache[n] = -np.pi / 2 + np.arange(n) * np.pi / n
            yield Scan(t=t, ranges=r, angles=ang, max_range=no_return, mount=(0.0, 0.0)), pose


def read_scans(path: str | Path, no_return: float = 79.9) -> list[Scan]:
    """All scans of a CARMEN log (see :func:`iter_scans`)."""
    return list(iter_scans(path, no_return))


def read_log(path: str | Path, no_return: float = 79.9) -> tuple[list[Scan], np.ndarray]:
    """All scans of a CARMEN log and their laser poses ``(n, 3)`` (see :func:`iter_log`)."""
    pairs = list(iter_log(path, no_return))
    return [s for s, _ in pairs], np.array([p for _, p in pairs]).reshape(-1, 3)
