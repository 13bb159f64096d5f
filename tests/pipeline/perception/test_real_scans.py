"""Perception on real SICK scans (Intel lab, ACES; CARMEN logs in ../shared/data/laser)."""

from __future__ import annotations

import numpy as np
import pytest
from paths import LASER as DATA

from wheelchair_twin.pipeline.bench.perception import (
    baseline_segments,
    feature_segments,
    real_data_metric,
)
from wheelchair_twin.pipeline.perception.carmen import REAL_PARAMS, read_scans
from wheelchair_twin.pipeline.perception.doorway import detect_all
from wheelchair_twin.pipeline.perception.features import extract

FILES = {"intel": "intel-corrected.log.gz", "aces": "aces-corrected.log.gz"}

pytestmark = pytest.mark.skipif(
    not all((DATA / f).exists() for f in FILES.values()),
    reason=f"real laser logs not found in {DATA} (CI lays ../shared beside the checkout)",
)


@pytest.fixture(scope="module")
def scans():
    return {k: read_scans(DATA / f) for k, f in FILES.items()}


def test_reads_every_scan(scans):
    assert len(scans["intel"]) == 910 and len(scans["aces"]) >= 440
    assert all(s.ranges.size == 180 for s in scans["intel"] + scans["aces"])


def test_extraction_runs_on_every_scan(scans):
    for name, ss in scans.items():
        n_lines = 0
        for s in ss:
            f = extract(s, REAL_PARAMS)
            assert np.all(np.isfinite(f.rho)) and np.all(f.rho >= 0)
            assert np.all(np.linalg.eigvalsh(f.line_cov) > 0)
            n_lines += f.n_lines
            detect_all(s, f)
        assert n_lines > 3 * len(ss), name


def test_explains_more_than_the_baseline(scans):
    for name, ss in scans.items():
        ours = real_data_metric(ss, lambda s: feature_segments(s, REAL_PARAMS))
        base = real_data_metric(ss, baseline_segments)
        assert ours["explained"] >= base["explained"] + 0.03, (name, ours, base)
