"""The sparse sequential SLAM kernels against the dense textbook EKF (tests/support/dense_ekf.py):
prediction, sequential Joseph updates, feature initialisation and whole scans, on random
maps of lines, corners and a doorway seen from random poses (paper §II-D, eq. 2–5)."""

from __future__ import annotations

import numpy as np
import pytest
from dense_ekf import CORNER, DOOR, LINE, DenseEkf, h

from wheelchair_twin.pipeline.bench.raycast2d import cast, room, start_pose
from wheelchair_twin.pipeline.perception.doorway import detect
from wheelchair_twin.pipeline.perception.features import extract
from wheelchair_twin.pipeline.slam.ekf import (
    Slam,
    SlamParams,
    _add,
    _h,
    _kalman,
    _mirror,
    _predict,
    _Work,
)

MOUNT = (0.62, 0.0)


def random_map(rng: np.random.Generator):
    """A random state: pose, doorway, 2–8 lines and 1–6 corners in random order, and a
    dense random covariance (every cross-covariance non-zero). Returns (x, P, kinds)."""
    kinds = rng.permutation([LINE] * rng.integers(2, 9) + [CORNER] * rng.integers(1, 7))
    pose = [*rng.uniform(-2.0, 2.0, 2), rng.uniform(-np.pi, np.pi)]
    x = [*pose, *(np.array(pose[:2]) + rng.uniform(1.0, 4.0) * np.array(
        [np.cos(b := rng.uniform(-np.pi, np.pi)), np.sin(b)]))]
    for kind in kinds:
        if kind == LINE:
            x += [rng.uniform(0.5, 4.0), rng.uniform(-np.pi, np.pi)]
        else:
            b, r = rng.uniform(-np.pi, np.pi), rng.uniform(1.0, 6.0)
            x += [pose[0] + r * np.cos(b), pose[1] + r * np.sin(b)]
    n = len(x)
    L = 0.03 * rng.standard_normal((n, n))
    return np.array(x), L @ L.T + 1e-5 * np.eye(n), [int(k) for k in kinds]


def random_cov(rng: np.random.Generator, scale: tuple[float, float]) -> np.ndarray:
    c = rng.uniform(-0.5, 0.5) * np.sqrt(scale[0] * scale[1])
    return np.array([[scale[0], c], [c, scale[1]]]) * rng.uniform(0.5, 2.0)


def dense_of(x: np.ndarray, P: np.ndarray, kinds: list[int]) -> DenseEkf:
    d = DenseEkf(SlamParams())
    d.x, d.P, d.kinds = x.copy(), P.copy(), list(kinds)
    return d


def work(n: int) -> _Work:
    return _Work(np.empty((2, 3)), np.empty((2, 2)), np.empty((2, n)), np.empty((2, n)))


@pytest.mark.parametrize("odometry", ["command", "encoders"])
def test_predict_is_the_dense_prediction(odometry):
    """Eq. 2: x ← f(x, u, ω), P ← F P Fᵀ + G Q Gᵀ + Q_floor, on 40 random states."""
    rng = np.random.default_rng(21)
    noise = Slam(SlamParams(odometry=odometry))._noise
    for _ in range(40):
        x, P, kinds = random_map(rng)
        u, w, dt = rng.uniform(-0.5, 1.2), rng.uniform(-1.0, 1.0), rng.choice([0.05, 0.1, 0.2])
        d = dense_of(x, P, kinds)
        d.noise = SlamParams(odometry=odometry).noise()
        d.predict(u, w, dt)
        _predict(x, P, x.size, u, w, dt, noise)
        assert np.allclose(x, d.x, rtol=0, atol=1e-14)
        assert np.allclose(P, d.P, rtol=0, atol=1e-16)
        assert np.array_equal(P, P.T)


def test_sequential_updates_are_the_dense_joseph_form():
    """Several features of a random map measured one after the other (lines, corners and
    the doorway, each relinearised at the estimate of the update before): the sparse
    upper-triangle updates equal K = P Hᵀ S⁻¹ and the dense Joseph form, on 60 maps."""
    rng = np.random.default_rng(5)
    flipped = 0
    for _ in range(60):
        x, P, kinds = random_map(rng)
        d = dense_of(x, P, kinds)
        truth = x + 0.02 * rng.standard_normal(x.size)  # the world the chair measures
        slots = [(CORNER, DOOR)] + [(k, 5 + 2 * i) for i, k in enumerate(kinds)]
        order = rng.permutation(len(slots))[: rng.integers(3, len(slots) + 1)]
        ws = work(x.size)
        for kind, k in (slots[i] for i in order):
            R = random_cov(rng, (1e-4, 1e-5) if kind == LINE else (1e-4, 1e-4))
            z = h(kind, truth, k)[0] + rng.multivariate_normal(np.zeros(2), R)
            flipped += kind == LINE and x[k] - x[0] * np.cos(x[k + 1]) - x[1] * np.sin(
                x[k + 1]) < 0
            assert _kalman(x, P, x.size, k, z, R, _h(kind, x, k, ws), ws, np.inf)
            assert d.update(kind, k, z, R)
        _mirror(P, x.size)  # the kernels keep the upper triangle during a scan
        assert np.allclose(x, d.x, rtol=0, atol=1e-13)
        assert np.allclose(P, d.P, rtol=0, atol=1e-15)
        assert np.linalg.eigvalsh(P).min() > 0
    assert flipped > 10  # lines seen from their other side (ρ̂ < 0) were among them


@pytest.mark.parametrize("kind", [LINE, CORNER])
def test_new_features_are_the_dense_augmentation(kind):
    """g(x_v, z) with P_nn = G_v P_vv G_vᵀ + G_z R G_zᵀ and P_n· = G_v P_v·, on 40 random
    states (lines also behind the chair's frame origin, r < 0 flipped)."""
    rng = np.random.default_rng(8 + kind)
    flipped = 0
    for trial in range(40):
        x0, P0, kinds = random_map(rng)
        n = x0.size
        z = np.array([rng.uniform(0.2, 5.0), rng.uniform(-np.pi, np.pi)])
        if trial % 2:  # a line's normal pointing back past the frame origin: r < 0
            z = np.array([0.3 * np.hypot(*x0[:2]), np.arctan2(-x0[1], -x0[0]) - x0[2]])
        R = random_cov(rng, (1e-4, 1e-5))
        d = dense_of(x0, P0, kinds)
        d.add(kind, z, R)
        x, P = np.zeros(n + 2), np.zeros((n + 2, n + 2))
        x[:n], P[:n, :n] = x0, P0
        _add(x, P, n, kind, z, R)
        _mirror(P, n + 2)
        a = x0[2] + z[1]
        flipped += kind == LINE and z[0] + x0[0] * np.cos(a) + x0[1] * np.sin(a) < 0
        assert np.allclose(x, d.x, rtol=0, atol=1e-14)
        assert np.allclose(P, d.P, rtol=0, atol=1e-14)
    assert kind == CORNER or flipped > 3


@pytest.mark.parametrize("seed", range(4))
def test_scans_are_the_dense_filter(seed):
    """Slam against the dense filter on a drive through a random room with a doorway: the
    same association, updates and new features scan after scan, and the same state."""
    rng = np.random.default_rng(seed)
    rm = room(rng, rng.uniform(0.8, 1.1), ["left", "middle", "right"][seed % 3])
    params = SlamParams(odometry="encoders", sigma_u0=0.003, k_u=0.0, sigma_w0=0.003, k_w=0.0,
                        k_uw=0.0, pose_floor=(1e-5, 1e-5, 1e-6),
                        line_floor=(0.005, np.radians(0.3)), corner_floor=0.01)
    slam, dense = Slam(params), DenseEkf(params)
    door = None
    while door is None:  # SLAM starts where the doorway is seen
        pose = start_pose(rng, rm, dist=(2.0, 4.0), heading=0.3)
        sc = cast(rm.walls, pose, mount=MOUNT, rng=rng)
        f = extract(sc)
        door = detect(sc, f)
    slam.start(f, door)
    dense.start(f, door)
    updated = 0
    for k in range(25):
        u, w = 0.3, 0.15 * np.sin(0.3 * k)
        c, s = np.cos(pose[2] + 0.05 * w), np.sin(pose[2] + 0.05 * w)
        pose = pose + np.array([0.03 * c, 0.03 * s, 0.1 * w])
        um, wm = u + 0.003 * rng.standard_normal(), w + 0.003 * rng.standard_normal()
        slam.predict(um, wm, 0.1)
        dense.predict(um, wm, 0.1)
        sc = cast(rm.walls, pose, mount=MOUNT, rng=rng, dropout=0.02)
        f = extract(sc)
        door = detect(sc, f)
        slam.update(f, door)
        updated += sum(a == 1 for a, _ in dense.scan(f, door))
        assert slam.kinds.tolist() == dense.kinds
        assert np.allclose(slam.x, dense.x, rtol=0, atol=1e-13)
        assert np.allclose(slam.P, dense.P, rtol=0, atol=1e-15)
    assert updated > 60  # most measurements matched a map feature
