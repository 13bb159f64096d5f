"""Paired runs with and without an attachment (a recording, a bag), for the ``view`` and
``log`` sections: one warm-up run with it, then ``repeats`` pairs in alternating order
(with first, then without first), the medians of the real-time factors, of their ratios
and of the output's size scaled to 30 s of simulated time."""

from __future__ import annotations

import statistics
import tempfile
from collections.abc import Callable
from pathlib import Path

#: (scenario, with the attachment?, output path) → (real-time factor, simulated s, bytes)
Timed = Callable[[object, bool, Path], tuple[float, float, int]]


def paired(timed: Timed, scenario, filename: str, repeats: int, prefix: str) -> dict:
    """``{prefix}_rtf_ratio`` (with / without, median of the pairs), ``{prefix}_rtf``,
    ``{prefix}_plain_rtf`` and ``{prefix}_mb_per_30s``."""
    ratios, plain, attached, mb30 = [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / filename
        timed(scenario, True, out)  # warm up imports, caches and serializers
        for k in range(repeats):
            order = (False, True) if k % 2 == 0 else (True, False)
            res = {on: timed(scenario, on, out) for on in order}
            plain.append(res[False][0])
            attached.append(res[True][0])
            ratios.append(res[True][0] / res[False][0])
            mb30.append(res[True][2] / 1e6 * 30.0 / max(res[True][1], 1e-9))
    return {
        f"{prefix}_rtf_ratio": statistics.median(ratios),
        f"{prefix}_rtf": statistics.median(attached),
        f"{prefix}_plain_rtf": statistics.median(plain),
        f"{prefix}_mb_per_30s": statistics.median(mb30),
    }
