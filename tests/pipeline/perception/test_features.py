"""Line and corner extraction on synthetic scans (paper §II-B, §II-D; refs [14], [19])."""

from __future__ import annotations

import numpy as np
import pytest

from wheelchair_twin.pipeline.bench.raycast2d import box, cast, room, start_pose
from wheelchair_twin.pipeline.geometry import wrap
from wheelchair_twin.pipeline.perception.features import (
    FeatureParams,
    clusters,
    extract,
    segment_ranges,
)
from wheelchair_twin.twin.observation import Scan

MOUNT = (0.3, 0.0)


def to_chair(pose, pts):
    c, s = np.cos(pose[2]), np.sin(pose[2])
    d = np.asarray(pts, float) - pose[:2]
    return np.column_stack((c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]))


def true_line(pose, seg):
    """(ρ, α) of the infinite line through a world segment, in the chair frame."""
    a, b = to_chair(pose, seg)
    t = (b - a) / np.linalg.norm(b - a)
    n = np.array([-t[1], t[0]])
    rho = n @ a
    if rho < 0:
        n, rho = -n, -rho
    return rho, np.arctan2(n[1], n[0])


def match_lines(f, pose, walls, hit):
    """Error of each extracted line to the wall face most of its points hit."""
    out = []
    for k, (rho, al) in enumerate(zip(f.rho, f.alpha, strict=True)):
        b0, b1 = f.beams[k]
        ids = hit[b0 : b1 + 1]
        ids = ids[ids >= 0]
        w = np.bincount(ids).argmax()
        tr, ta = true_line(pose, walls[w])
        out.append((abs(tr - rho), abs(wrap(ta - al))))
    return np.array(out).reshape(-1, 2)


def pillar_room():
    """A rectangular room with a square pillar in it: 4 concave + visible convex corners."""
    walls = np.concatenate((box(-0.1, -3.1, 0.0, 3.1), box(-0.1, -3.1, 7.1, -3.0),
                            box(-0.1, 3.0, 7.1, 3.1), box(7.0, -3.1, 7.1, 3.1),
                            box(3.5, 0.3, 4.7, 1.5)))
    concave = np.array([[7.0, -3.0], [7.0, 3.0], [0.0, -3.0], [0.0, 3.0]])
    convex = np.array([[3.5, 0.3], [3.5, 1.5], [4.7, 0.3], [4.7, 1.5]])
    return walls, concave, convex


def test_lines_within_1cm_and_half_degree():
    """Every line whose own covariance says it is well observed (3σ inside 1 cm and 0.5°)
    is within 1 cm and 0.5° of the truth; the others are checked by the NEES test below."""
    rng = np.random.default_rng(4)
    errs = []
    for _ in range(60):
        rm = room(rng, rng.uniform(0.8, 1.1), rng.choice(["left", "middle", "right"]))
        pose = start_pose(rng, rm)
        sc = cast(rm.walls, pose, mount=MOUNT, sigma=0.01, dropout=0.02, rng=rng)
        f = extract(sc)
        assert f.n_lines >= 2
        sd = np.sqrt(np.diagonal(f.line_cov, axis1=1, axis2=2))
        well = (3 * sd[:, 0] <= 0.01) & (3 * sd[:, 1] <= np.radians(0.5))
        errs.append(match_lines(f, pose, rm.walls, cast.last_hit)[well])
    e = np.concatenate(errs)
    assert e.shape[0] > 100
    assert np.max(e[:, 0]) <= 0.01, np.max(e[:, 0])
    assert np.degrees(np.max(e[:, 1])) <= 0.5, np.degrees(np.max(e[:, 1]))


def test_all_lines_errors_match_their_covariance():
    """Over all lines of random rooms, |error|/σ behaves like a standard normal."""
    rng = np.random.default_rng(14)
    z = []
    for _ in range(40):
        rm = room(rng, rng.uniform(0.8, 1.1), rng.choice(["left", "middle", "right"]))
        pose = start_pose(rng, rm)
        f = extract(cast(rm.walls, pose, mount=MOUNT, dropout=0.02, rng=rng))
        e = match_lines(f, pose, rm.walls, cast.last_hit)
        sd = np.sqrt(np.diagonal(f.line_cov, axis1=1, axis2=2))
        z.append(e / sd)
    z = np.concatenate(z)
    assert np.median(z[:, 0]) < 0.9 and np.median(z[:, 1]) < 0.9  # N(0,1): 0.674
    assert np.mean(z[:, 0] > 3.5) < 0.01 and np.mean(z[:, 1] > 3.5) < 0.01


def test_line_covariance_is_consistent():
    """NEES of (ρ, α) over noise draws averages 2 (the covariance is neither over- nor
    under-confident)."""
    walls, _, _ = pillar_room()
    pose = np.array([1.5, -1.0, 0.3])
    rng = np.random.default_rng(9)
    truth = {}
    nees = []
    for _ in range(300):
        f = extract(cast(walls, pose, mount=MOUNT, rng=rng))
        for rho, al, C in zip(f.rho, f.alpha, f.line_cov, strict=True):
            key = (round(rho, 1), round(al, 1))
            if key not in truth:
                # the exact line: the nearest true face
                tl = np.array([true_line(pose, w) for w in walls])
                k = np.argmin(np.abs(tl[:, 0] - rho) + np.abs(wrap(tl[:, 1] - al)))
                truth[key] = tl[k]
            e = np.array([rho - truth[key][0], wrap(al - truth[key][1])])
            nees.append(e @ np.linalg.solve(C, e))
    m = np.mean(nees)
    assert 1.6 < m < 2.5, m


def test_corners_within_2cm_and_labelled():
    walls, concave, convex = pillar_room()
    rng = np.random.default_rng(2)
    found = {"concave": 0, "convex": 0}
    for pose in ([1.0, -1.5, 0.2], [1.5, 2.6, -0.6], [2.0, -2.0, 0.6], [6.0, -2.0, 2.5]):
        pose = np.array(pose)
        f = extract(cast(walls, pose, mount=MOUNT, rng=rng, dropout=0.02))
        tcc = to_chair(pose, concave)
        tcv = to_chair(pose, convex)
        for c, is_cvx in zip(f.corners, f.convex, strict=True):
            dcc = np.min(np.hypot(*(tcc - c).T))
            dcv = np.min(np.hypot(*(tcv - c).T))
            assert min(dcc, dcv) <= 0.02, (c, dcc, dcv)
            assert is_cvx == (dcv < dcc)
            found["convex" if is_cvx else "concave"] += 1
    assert found["concave"] >= 4 and found["convex"] >= 3, found


def test_dropout_does_not_split_a_wall():
    wall = box(3.0, -4.0, 3.1, 4.0)
    r0 = cast(wall, np.zeros(3), sigma=0.01).ranges.copy()
    for k in (60, 90, 91, 120):
        r0[k] = np.nan
    sc = Scan(0.0, r0, cast(wall, np.zeros(3)).angles)
    f = extract(sc)
    assert f.n_lines == 1
    assert abs(f.rho[0] - 3.0) < 0.01
    # but a no-return beam in the middle does split it
    r1 = r0.copy()
    r1[100] = np.inf
    assert extract(Scan(0.0, r1, sc.angles)).n_lines == 2


def test_empty_and_degenerate_scans():
    ang = np.linspace(-np.pi / 2, np.pi / 2, 181)
    for r in (np.full(181, np.inf), np.full(181, np.nan), np.full(181, 0.5)):
        f = extract(Scan(0.0, r, ang))
        assert f.rho.shape == f.alpha.shape and f.line_cov.shape == (f.n_lines, 2, 2)
    r = np.full(181, np.inf)
    r[50] = 2.0
    assert extract(Scan(0.0, r, ang)).n_lines == 0


@pytest.mark.parametrize("k", [1, 2, 3])
def test_scans_with_few_valid_beams(k):
    """1–3 returns in a sea of no-returns: one cluster, no line, per-beam arrays right."""
    ang = np.linspace(-np.pi / 2, np.pi / 2, 181)
    r = np.full(181, np.inf)
    r[80 : 80 + k] = 2.0
    sc = Scan(0.0, r, ang, 10.0, MOUNT)
    f = extract(sc)
    assert f.n_lines == 0 and f.n_corners == 0 and f.line_cov.shape == (0, 2, 2)
    assert f.valid.sum() == k and np.all(f.cluster[f.valid] == 0)
    assert np.all(f.cluster[~f.valid] == -1) and np.all(np.isnan(f.xy[~f.valid]))
    assert np.allclose(f.xy[80], [MOUNT[0] + 2.0 * np.cos(ang[80]), 2.0 * np.sin(ang[80])])
    idx, runs = clusters(sc)
    assert idx.tolist() == list(range(80, 80 + k)) and runs == [(0, k)]
    for n in (1, 2, 3):  # scans of that many beams in all
        a = np.radians(np.arange(n) - 1.0)  # 1° apart
        g = extract(Scan(0.0, np.full(n, 2.0), a))
        assert g.n_lines == 0 and g.xy.shape == (n, 2) and np.all(g.cluster == 0)


def test_long_segment_covariance_matches_direct_formula():
    """A near wall seen by 361 beams gives segments of well over 128 points; their Σ_ρα is
    A⁻¹ B A⁻¹ (module docstring, step 3) computed directly from the points."""
    wall = box(1.0, -4.0, 1.1, 4.0)
    sc = cast(wall, np.zeros(3), mount=MOUNT, n=361, sigma=0.01, dropout=0.02,
              rng=np.random.default_rng(3))
    f = extract(sc)
    assert f.n_lines == 1 and f.npoints[0] > 200
    b0, b1 = f.beams[0]
    ok = f.valid[b0 : b1 + 1]
    p = f.xy[b0 : b1 + 1][ok]
    phi = sc.angles[b0 : b1 + 1][ok]
    n = np.array([np.cos(f.alpha[0]), np.sin(f.alpha[0])])
    s = p @ np.array([-n[1], n[0]])
    var = (0.01 * (np.cos(phi) * n[0] + np.sin(phi) * n[1])) ** 2
    J = np.column_stack((-np.ones_like(s), s))
    Ai = np.linalg.inv(J.T @ J)
    cov = Ai @ (J.T * var) @ J @ Ai
    assert np.allclose(f.line_cov[0], cov, rtol=1e-9, atol=0)


def test_segment_ranges_agree_with_extract():
    """segment_ranges' clusters and ranges are those behind extract's beams and cluster ids."""
    walls, _, _ = pillar_room()
    sc = cast(walls, np.array([1.5, -1.0, 0.3]), mount=MOUNT, dropout=0.05,
              rng=np.random.default_rng(8))
    idx, x, y, runs, segs, sums = segment_ranges(sc)
    f = extract(sc)
    assert np.array_equal(np.flatnonzero(f.valid), idx)
    assert np.array_equal(f.xy[idx], np.column_stack((x, y)))
    for c, (a, b) in enumerate(runs):
        assert np.all(f.cluster[idx[a:b]] == c)
    kept = {(int(idx[a]), int(idx[b - 1])) for a, b in segs}
    assert {tuple(b) for b in f.beams.tolist()} <= kept and f.n_lines >= 4
    a, b = segs[0]
    rho, al = sums.fit(a, b)
    assert np.all(np.abs(x[a:b] * np.cos(al) + y[a:b] * np.sin(al) - rho) <= 0.04 + 1e-12)


@pytest.mark.parametrize("n", [180, 181, 361])
def test_any_beam_count(n):
    walls, _, _ = pillar_room()
    pose = np.array([1.5, -1.0, 0.3])
    sc = cast(walls, pose, n=n, rng=np.random.default_rng(n))
    f = extract(sc)
    sd = np.sqrt(np.diagonal(f.line_cov, axis1=1, axis2=2))
    well = (3 * sd[:, 0] <= 0.01) & (3 * sd[:, 1] <= np.radians(0.5))
    e = match_lines(f, pose, walls, cast.last_hit)[well]
    assert len(e) >= 2
    assert np.max(e[:, 0]) < 0.01 and np.degrees(np.max(e[:, 1])) < 0.5


def test_clutter_is_not_a_wall():
    """Random points (clutter) yield no long line; the wall behind is still found."""
    rng = np.random.default_rng(5)
    wall = box(4.0, -6.0, 4.1, 6.0)
    sc = cast(wall, np.zeros(3), rng=rng)
    r = sc.ranges.copy()
    k = rng.choice(181, 25, replace=False)
    r[k] = rng.uniform(0.5, 3.5, 25)
    f = extract(Scan(0.0, r, sc.angles))
    long = f.lengths() >= 1.0
    assert np.sum(long) >= 1
    assert np.all(np.abs(f.rho[long] - 4.0) < 0.02)


def test_params_threshold_changes_result():
    """The split threshold matters: a very loose one merges the two walls of a corner."""
    walls, _, _ = pillar_room()
    sc = cast(walls, np.array([1.0, -1.5, 0.2]), mount=MOUNT, rng=np.random.default_rng(1))
    assert extract(sc, FeatureParams(split_threshold=5.0)).n_corners == 0
    assert extract(sc).n_corners > 0
