"""The laser and the encoders of the twin (issue 2 item 6)."""

import math

import numpy as np
import pytest

from wheelchair_twin.twin.scenario import RoomSpec, Scenario, SensorNoise, load
from wheelchair_twin.twin.sim import Twin


def _box_room(noise: SensorNoise, start=(1.7, 2.2, 0.6)) -> Scenario:
    room = RoomSpec(width=4.0, depth=6.0, door_width=None)
    return Scenario("box", np.array(start), None, room=room, noise=noise)


def _analytic_ranges(origin, yaw, angles, width, depth):
    """Distances from ``origin`` to the inner faces of the rectangle [0,W]×[0,D]."""
    out = []
    for a in angles:
        dx, dy = math.cos(yaw + a), math.sin(yaw + a)
        ts = []
        if dx > 1e-12:
            ts.append((width - origin[0]) / dx)
        if dx < -1e-12:
            ts.append(-origin[0] / dx)
        if dy > 1e-12:
            ts.append((depth - origin[1]) / dy)
        if dy < -1e-12:
            ts.append(-origin[1] / dy)
        out.append(min(ts))
    return np.array(out)


def test_noise_free_scan_equals_analytic_distances_within_1mm():
    tw = Twin(_box_room(SensorNoise(range_sigma=0.0)), seed=0)
    scan = tw.scan()
    truth = tw.truth()
    x, y, psi = truth.axle
    lx, ly = tw.chair.laser_mount
    c, s = math.cos(psi), math.sin(psi)
    origin = (x + lx * c - ly * s, y + lx * s + ly * c)
    expected = _analytic_ranges(origin, psi, scan.angles, 4.0, 6.0)
    assert scan.ranges.shape == (181,)
    np.testing.assert_allclose(scan.ranges, expected, atol=1e-3)


def test_beam_order_is_right_to_left_one_degree_apart():
    tw = Twin(_box_room(SensorNoise(range_sigma=0.0)), seed=0)
    a = tw.scan().angles
    assert a[0] == pytest.approx(-math.pi / 2) and a[90] == pytest.approx(0.0)
    assert a[180] == pytest.approx(math.pi / 2)
    np.testing.assert_allclose(np.diff(a), math.radians(1.0))


def test_no_return_is_inf_and_dropout_is_nan():
    tw = Twin(_box_room(SensorNoise(range_sigma=0.0, max_range=2.0, dropout=0.2)), seed=4)
    r = tw.scan().ranges
    assert np.isinf(r).sum() > 10  # walls farther than 2 m
    assert 15 < np.isnan(r).sum() < 60  # ~20 % of 181
    finite = r[np.isfinite(r)]
    assert np.all((finite > 0) & (finite <= 2.0))


def test_range_noise_has_the_configured_sigma():
    clean = Twin(_box_room(SensorNoise(range_sigma=0.0)), seed=0).scan().ranges
    noisy = Twin(_box_room(SensorNoise(range_sigma=0.02)), seed=0).scan().ranges
    assert np.std(noisy - clean) == pytest.approx(0.02, rel=0.25)


def test_same_seed_same_scan_different_seed_different_noise():
    sc = load("door-left")
    a = Twin(sc, seed=5).scan().ranges
    b = Twin(sc, seed=5).scan().ranges
    c = Twin(sc, seed=6).scan().ranges
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_encoders_measure_wheel_speeds_quantised():
    tw = Twin(load("open-room"), seed=0)
    for _ in range(30):
        obs = tw.step(0.5, 0.2)
    enc, truth = obs.encoders, tw.truth()
    assert enc.ticks.dtype == np.int64
    assert enc.u == pytest.approx(truth.u, abs=0.01)
    assert enc.w == pytest.approx(truth.w, abs=0.02)
    # one tick of one wheel over the window is the resolution of u
    res = tw.chair.wheel_radius * 2 * math.pi / enc.ticks_per_rev / enc.window / 2
    assert (enc.u / res) == pytest.approx(round(enc.u / res), abs=1e-6)
