"""Angle wrapping and SE(2) poses (pipeline/geometry.py)."""

import math

import numpy as np
import pytest

from wheelchair_twin.pipeline.geometry import (
    any_within,
    compose,
    inverse,
    points_to_frame,
    points_to_parent,
    wrap,
    wrap_angle,
)


@pytest.mark.parametrize("a, expected", [(0.0, 0.0), (math.pi, math.pi), (-math.pi, math.pi),
                                         (3 * math.pi, math.pi), (2 * math.pi + 0.1, 0.1),
                                         (-0.1, -0.1), (-2 * math.pi - 0.1, -0.1)])
def test_wrap_is_into_minus_pi_exclusive_pi_inclusive(a, expected):
    assert wrap(a) == pytest.approx(expected, abs=1e-12)
    assert wrap_angle(a) == pytest.approx(expected, abs=1e-12)
    assert isinstance(wrap(a), float)


def test_wrap_of_an_array_is_elementwise():
    a = np.linspace(-20, 20, 101)
    w = wrap(a)
    assert np.all((w > -math.pi) & (w <= math.pi))
    assert np.allclose(np.cos(w), np.cos(a)) and np.allclose(np.sin(w), np.sin(a))
    assert np.allclose(w, [wrap_angle(float(x)) for x in a])


def test_pose_algebra():
    rng = np.random.default_rng(0)
    for _ in range(20):
        a = np.array([*rng.normal(size=2), rng.uniform(-4, 4)])
        b = np.array([*rng.normal(size=2), rng.uniform(-4, 4)])
        ident = compose(a, inverse(a))
        assert np.allclose(ident, 0.0, atol=1e-12)
        p = rng.normal(size=(5, 2))
        assert np.allclose(points_to_frame(a, points_to_parent(a, p)), p)
        # composing poses agrees with moving points through both frames
        ab = compose(a, b)
        assert np.allclose(points_to_parent(ab, p), points_to_parent(a, points_to_parent(b, p)))


def test_any_within_agrees_with_all_pairs():
    """The bounding-box shortcut never changes the answer of the brute force, also for
    points at exactly the radius (strictly closer counts) and empty sets."""
    rng = np.random.default_rng(1)
    for k in range(300):
        a = rng.uniform(-2, 2, (int(rng.integers(1, 30)), 2))
        b = rng.uniform(-4, 4, (int(rng.integers(0, 60)), 2))
        r = float(rng.uniform(0.05, 1.0))
        if k % 3 == 0 and len(b):  # a point of b at exactly r from a point of a
            b[0] = a[0] + r * np.array([1.0, 0.0])
        d2 = ((a[:, None, :] - b[None, :, :]) ** 2).sum(-1)
        assert any_within(a, b, r) == bool(np.any(d2 < r * r))
    assert not any_within(np.zeros((0, 2)), np.ones((3, 2)), 1.0)
    assert not any_within(np.ones((3, 2)), np.zeros((0, 2)), 1.0)
