"""Planar geometry shared by every stage: angle wrapping and SE(2) poses.

Conventions (DESIGN.md): angles in radians wrapped to (−π, π]; a pose is (x, y, ψ); the
pose ``a ⊕ b`` is ``b`` expressed in ``a``'s frame and then in ``a``'s parent frame.
:func:`wrap` works on floats and arrays (numpy); :func:`wrap_angle` is the same for one
float inside a compiled kernel, and :func:`distance` the length of a 2-vector there.
"""

from __future__ import annotations

import math

import numpy as np

from wheelchair_twin.pipeline.kernels import kernel


def wrap(a):
    """Angles wrapped to (−π, π] (a float for a float, an array for an array)."""
    out = np.pi - np.mod(np.pi - np.asarray(a, float), 2.0 * np.pi)
    return float(out) if out.ndim == 0 else out


@kernel
def wrap_angle(a: float) -> float:
    """One angle wrapped to (−π, π] (for compiled kernels; :func:`wrap` elsewhere)."""
    return math.pi - (math.pi - a) % (2.0 * math.pi)


@kernel
def distance(dx: float, dy: float) -> float:
    """Length ``√(dx² + dy²)`` of the vector (dx, dy), for compiled kernels. Written out
    rather than ``math.hypot``: compiled, that is the C library's ``hypot``, in plain
    Python (``NUMBA_DISABLE_JIT=1``) CPython's own algorithm, and the two can differ in
    the last bit; these three IEEE operations round the same in both."""
    return math.sqrt(dx * dx + dy * dy)


def compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pose composition ``a ⊕ b`` (b expressed in a's frame)."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return np.array([a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], wrap(a[2] + b[2])])


def inverse(a: np.ndarray) -> np.ndarray:
    """Inverse pose ``a⁻¹`` (``a ⊕ a⁻¹`` is the identity)."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return np.array([-c * a[0] - s * a[1], s * a[0] - c * a[1], wrap(-a[2])])


def points_to_parent(frame: np.ndarray, pts) -> np.ndarray:
    """(n, 2) points given in ``frame`` (a pose x, y, ψ) expressed in its parent frame."""
    c, s = math.cos(frame[2]), math.sin(frame[2])
    pts = np.asarray(pts, float).reshape(-1, 2)
    return frame[:2] + pts @ np.array([[c, s], [-s, c]])


def points_to_frame(frame: np.ndarray, pts) -> np.ndarray:
    """(n, 2) points of the parent frame expressed in ``frame`` (inverse of
    :func:`points_to_parent`)."""
    c, s = math.cos(frame[2]), math.sin(frame[2])
    pts = np.asarray(pts, float).reshape(-1, 2) - np.asarray(frame[:2], float)
    return pts @ np.array([[c, -s], [s, c]])


def any_within(a, b, radius: float) -> bool:
    """Is any point of ``b`` (m, 2) closer than ``radius`` to any point of ``a`` (k, 2)?

    Brute force over the pairs, but only for the points of ``b`` inside the bounding box
    of ``a`` grown by ``radius`` (a point outside it is at least ``radius`` from every
    point of ``a``): a path's samples against a scan's returns cost the returns near the
    path only.
    """
    a = np.asarray(a, float).reshape(-1, 2)
    b = np.asarray(b, float).reshape(-1, 2)
    if not len(a) or not len(b):
        return False
    grow = radius + 1e-9
    lo, hi = a.min(axis=0) - grow, a.max(axis=0) + grow
    near = b[(b[:, 0] > lo[0]) & (b[:, 0] < hi[0]) & (b[:, 1] > lo[1]) & (b[:, 1] < hi[1])]
    if not len(near):
        return False
    d2 = ((a[:, None, :] - near[None, :, :]) ** 2).sum(-1)
    return bool(np.any(d2 < radius * radius))
