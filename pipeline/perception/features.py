"""Line and corner features from one laser scan (paper §II-B, §II-D; refs [14], [19]).

Pipeline of :func:`extract`, for a scan of any beam count:

1. **Adaptive clustering** (the adaptive breakpoint detector of Borges & Aldon, 2004, the
   kind of adaptive clustering the paper cites as [14]): two consecutive valid returns
   ``p_{k-1}, p_k`` separated by the beam angle ``Δφ`` belong to the same cluster when

       ‖p_k − p_{k-1}‖ ≤ r_{k-1} · sin Δφ / sin(λ − Δφ) + 3 σ_r,

   i.e. when they could both lie on a surface seen at an incidence of at least λ. Beams
   with no return (``inf``, REP 117) between two returns always break a cluster; up to
   ``max_nan_bridge`` consecutive dropouts (``nan``) are bridged when the breakpoint test
   (with the larger ``Δφ``) says the neighbours agree, so a dropout does not split a wall.
2. **Split and merge** per cluster (Garulli et al. [19]): a segment is accepted when every
   point lies within ``split_threshold`` of its total-least-squares (TLS) line; otherwise
   it is split at the point farthest from the chord joining its end points (which finds
   corners robustly). Adjacent pieces are merged back while the TLS line of their union
   still satisfies the same test (this undoes splits caused by single outliers). The
   point shared at a split goes to the side whose line it fits better.
3. **Lines** in the chair frame (x forward, y left, origin at the axle centre; the laser
   origin is ``Scan.mount``): ``ρ ≥ 0``, ``α`` the direction of the normal, so that a point
   ``p`` on the line satisfies ``p·(cos α, sin α) = ρ``. The TLS fit comes from running
   sums in O(1) per candidate segment. Covariance by first-order (Jacobian) propagation of
   the range noise, as in Pfister et al. (2003) / Arras & Siegwart: with residuals
   ``e_i = n·p_i − ρ``, ``J_i = ∂e_i/∂(ρ, α) = (−1, s_i)`` (``s_i = t·p_i`` the position
   along the line) and ``var e_i = σ_r² (n·d_i)²`` (``d_i`` the beam direction)

       Σ_ρα = A⁻¹ B A⁻¹,  A = Σ J_iᵀ J_i,  B = Σ var(e_i) J_iᵀ J_i.

   Endpoints are the first and last points of the segment projected onto the line.
4. **Corners** where two consecutive segments meet (end points within
   ``corner_max_gap``, acute angle between the lines at least ``corner_min_angle``, the
   intersection close to both segment ends). The corner is the intersection of the two
   lines, with covariance ``J blkdiag(Σ1, Σ2) Jᵀ``; it is *concave* (an inside corner of a
   room, pointing away from the sensor) when the corner and the laser lie on opposite
   sides of the chord joining the two segments' far ends, *convex* otherwise.

Implementation: the per-point work (clustering, split, shared-point resolution, merge,
refinement, trimming, the TLS fits, endpoint projection, the length filter, the covariance
sums and the corner loop) runs in kernels (``@kernel``, :mod:`pipeline.kernels`) in the
second half of this module, one section per step above: in Python and numpy each of those
small steps costs a call (≈1 µs) for a few flops, compiled the four calls :func:`extract`
makes (steps 1–2, per-beam arrays, 3, 4) take ≈0.03 ms a scan. Their settings reach them
as one record per call (:class:`_SegmentArgs`, :class:`_LineArgs`, :class:`_CornerArgs`,
built from :class:`FeatureParams`).

No ground truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from wheelchair_twin.pipeline.geometry import distance, wrap_angle
from wheelchair_twin.pipeline.kernels import as_f64, kernel
from wheelchair_twin.twin.observation import Scan


@dataclass(frozen=True)
class FeatureParams:
    """Tuning of :func:`extract` (SI units, radians).

    Attributes:
        sigma_r: range noise standard deviation (m); the twin's laser has 0.01.
        abd_lambda: λ of the adaptive breakpoint detector (rad).
        abd_sigma_k: multiples of ``sigma_r`` added to the breakpoint distance.
        max_nan_bridge: most consecutive dropouts (``nan``) bridged inside a cluster.
        split_threshold: largest point-to-line distance inside one segment (m).
        end_trim_k: an end point farther than ``end_trim_k * sigma_r`` from the line of
            the other points is dropped.
        min_points: fewest points of a reported line.
        min_length: shortest reported line (m).
        corner_max_gap: largest distance between the adjacent ends of two segments that
            form a corner (m).
        corner_min_angle: smallest acute angle between two lines forming a corner (rad).
        corner_max_dist: largest distance from the intersection to either adjacent end (m).
        min_range: returns closer than this are ignored (m).
        max_range: returns at or beyond this are treated as no return; ``None`` uses
            ``Scan.max_range``.
    """

    sigma_r: float = 0.01
    abd_lambda: float = math.radians(10.0)
    abd_sigma_k: float = 3.0
    max_nan_bridge: int = 3
    split_threshold: float = 0.04
    end_trim_k: float = 3.0
    min_points: int = 5
    min_length: float = 0.15
    corner_max_gap: float = 0.3
    corner_min_angle: float = math.radians(30.0)
    corner_max_dist: float = 0.3
    min_range: float = 0.02
    max_range: float | None = None


@dataclass(frozen=True)
class Features:
    """Features of one scan, all in the chair frame.

    Attributes:
        t: scan time (s).
        rho: (m,) line distances ρ ≥ 0 (m).
        alpha: (m,) line normal directions α (rad, wrapped to (−π, π]).
        line_cov: (m, 2, 2) covariance of (ρ, α).
        endpoints: (m, 2, 2) first and last point of each segment on its line, in scan
            order (right to left).
        beams: (m, 2) first and last beam index of each segment (inclusive).
        npoints: (m,) number of points of each segment.
        corners: (c, 2) corner positions (m).
        corner_cov: (c, 2, 2) corner covariances (m²).
        convex: (c,) True for a convex corner, False for a concave one (seen from the laser).
        corner_lines: (c, 2) indices of the two lines meeting at each corner.
        xy: (n, 2) every beam's return in the chair frame, ``nan`` where no valid return.
        valid: (n,) which beams are valid returns.
        cluster: (n,) cluster id of each valid beam, −1 elsewhere.
        origin: (2,) the laser origin in the chair frame (the mount).
    """

    t: float
    rho: np.ndarray
    alpha: np.ndarray
    line_cov: np.ndarray
    endpoints: np.ndarray
    beams: np.ndarray
    npoints: np.ndarray
    corners: np.ndarray
    corner_cov: np.ndarray
    convex: np.ndarray
    corner_lines: np.ndarray
    xy: np.ndarray = field(repr=False)
    valid: np.ndarray = field(repr=False)
    cluster: np.ndarray = field(repr=False)
    origin: np.ndarray = field(default_factory=lambda: np.zeros(2))

    @property
    def n_lines(self) -> int:
        return int(self.rho.size)

    @property
    def n_corners(self) -> int:
        return int(self.corners.shape[0])

    def lengths(self) -> np.ndarray:
        """(m,) segment lengths (m)."""
        d = self.endpoints[:, 1] - self.endpoints[:, 0]
        return np.hypot(d[:, 0], d[:, 1])


def _beams(scan: Scan) -> tuple[np.ndarray, np.ndarray]:
    """The scan's ranges and angles as contiguous float64 arrays (one kernel signature)."""
    r = as_f64(scan.ranges).reshape(-1)
    ang = as_f64(scan.angles).reshape(-1)
    return r, ang


def _max_range(scan: Scan, params: FeatureParams) -> float:
    return float(scan.max_range if params.max_range is None else params.max_range)


class _SegmentArgs(NamedTuple):
    """Settings of steps 1–2 (:func:`_segment_kernel`), from :class:`FeatureParams`."""

    mount_x: float  # the laser origin in the chair frame (m)
    mount_y: float
    min_range: float  # valid returns: min_range ≤ r < max_range (m)
    max_range: float
    lam: float  # λ of the breakpoint detector (rad)
    d_add: float  # abd_sigma_k · σ_r added to the breakpoint distance (m)
    max_bridge: int  # most consecutive dropouts bridged inside a cluster
    thr: float  # split threshold (m)
    min_points: int  # fewest points of a segment
    tol: float  # end_trim_k · σ_r: end points farther than this are trimmed (m)

    @staticmethod
    def of(scan: Scan, p: FeatureParams) -> _SegmentArgs:
        return _SegmentArgs(
            float(scan.mount[0]), float(scan.mount[1]), float(p.min_range),
            _max_range(scan, p), float(p.abd_lambda), float(p.abd_sigma_k * p.sigma_r),
            int(p.max_nan_bridge), float(p.split_threshold), int(p.min_points),
            float(p.end_trim_k * p.sigma_r),
        )


class _LineArgs(NamedTuple):
    """Settings of step 3 (:func:`_line_kernel`)."""

    sigma_r: float  # range noise σ (m)
    min_length: float  # shortest reported line (m)


@lru_cache(maxsize=16)
def _line_args(p: FeatureParams) -> tuple:
    """:class:`_LineArgs` of ``p`` as the plain tuple the kernel takes."""
    return tuple(_LineArgs(float(p.sigma_r), float(p.min_length)))


class _CornerArgs(NamedTuple):
    """Settings of step 4 (:func:`_corner_kernel`)."""

    ox: float  # the laser origin in the chair frame (m)
    oy: float
    max_gap: float  # largest gap between the adjacent ends of the two segments (m)
    min_angle: float  # smallest acute angle between the two lines (rad)
    max_dist: float  # largest distance of the intersection from either adjacent end (m)


def clusters(scan: Scan, params: FeatureParams = FeatureParams()) -> tuple[np.ndarray, list]:
    """Adaptive-breakpoint clustering (Borges & Aldon) of a scan.

    Returns:
        ``(idx, runs)``: ``idx`` the beam indices of the valid returns, ``runs`` a list of
        ``(a, b)`` half-open ranges into ``idx``, one per cluster (any size).
    """
    r, ang = _beams(scan)
    sp = _SegmentArgs.of(scan, params)
    valid, idx, x, y = _valid_returns(r, ang, sp.min_range, sp.max_range)
    starts, ends = _breakpoints(r, ang, valid, idx, x, y, sp)
    return idx, list(zip(starts.tolist(), ends.tolist(), strict=True))


class _Sums:
    """Prefix sums of x, y, x², y², xy for O(1) TLS fits of any contiguous range."""

    def __init__(self, z: np.ndarray) -> None:
        self.z = z  # (n+1, 5), from the segmentation kernel

    def fit(self, a: int, b: int) -> tuple[float, float]:
        """TLS line (ρ, α) of points ``a..b-1`` (ρ ≥ 0)."""
        return _fit(self.z, a, b)


def segment_ranges(scan: Scan, params: FeatureParams = FeatureParams()):
    """Clusters, then split and merge: ranges of points that form lines.

    Returns ``(idx, x, y, runs, segs, sums)`` with ``x, y`` the chair-frame points of the valid
    beams ``idx``, ``runs`` the clusters and ``segs`` the line ranges (half-open, into idx);
    ``sums`` (``None`` for a scan without valid returns) fits any range of the points.
    """
    r, ang = _beams(scan)
    _, idx, starts, ends, x, y, z, sa, sb = _segment_kernel(
        r, ang, tuple(_SegmentArgs.of(scan, params))
    )
    runs = list(zip(starts.tolist(), ends.tolist(), strict=True))
    segs = list(zip(sa.tolist(), sb.tolist(), strict=True))
    return idx, x, y, runs, segs, (_Sums(z) if idx.size else None)


def extract(scan: Scan, params: FeatureParams = FeatureParams()) -> Features:
    """Lines (ρ, α, covariance, endpoints) and corners of one scan, in the chair frame.

    See the module docstring for the method (paper §II-B, §II-D; refs [14], [19]).
    """
    r, ang = _beams(scan)
    mx, my = float(scan.mount[0]), float(scan.mount[1])
    valid, idx, starts, ends_c, x, y, z, sa, sb = _segment_kernel(
        r, ang, tuple(_SegmentArgs.of(scan, params))
    )
    xy, cluster = _beam_arrays(r.size, idx, x, y, starts, ends_c)
    rho, alpha, cov, ends, beams, npts = _line_kernel(
        x, y, z, ang, idx, sa, sb, _line_args(params)
    )
    corner_args = _CornerArgs(mx, my, float(params.corner_max_gap),
                              float(params.corner_min_angle), float(params.corner_max_dist))
    corners, ccov, convex, clines = _corner_kernel(rho, alpha, cov, ends, tuple(corner_args))
    return Features(
        t=float(scan.t),
        rho=rho,
        alpha=alpha,
        line_cov=cov,
        endpoints=ends,
        beams=beams,
        npoints=npts,
        corners=corners,
        corner_cov=ccov,
        convex=convex,
        corner_lines=clines,
        xy=xy,
        valid=valid,
        cluster=cluster,
        origin=np.array([mx, my]),
    )


# ---------------------------------------------------------------- step 1: clustering


@kernel
def _valid_returns(r: np.ndarray, ang: np.ndarray, min_range: float, max_range: float):
    """Valid beams (finite, ``min_range ≤ r < max_range``): ``(valid, idx, x, y)`` with
    ``x, y`` the laser-frame points of the beams ``idx``."""
    n = r.size
    valid = np.zeros(n, np.bool_)
    idx = np.empty(n, np.int64)
    k = 0
    for i in range(n):
        ri = r[i]
        if math.isfinite(ri) and ri >= min_range and ri < max_range:
            valid[i] = True
            idx[k] = i
            k += 1
    idx = idx[:k].copy()
    x = np.empty(k)
    y = np.empty(k)
    for j in range(k):
        x[j] = r[idx[j]] * math.cos(ang[idx[j]])
        y[j] = r[idx[j]] * math.sin(ang[idx[j]])
    return valid, idx, x, y


@kernel
def _breakpoints(
    r: np.ndarray, ang: np.ndarray, valid: np.ndarray, idx: np.ndarray, x: np.ndarray,
    y: np.ndarray, sp: _SegmentArgs,
):
    """Adaptive breakpoint test between consecutive valid returns (module docstring,
    step 1): ``(starts, ends)`` half-open cluster ranges into ``idx``."""
    lam, d_add, max_bridge = sp.lam, sp.d_add, sp.max_bridge
    k = idx.size
    starts = np.empty(k, np.int64)
    ends = np.empty(k, np.int64)
    if k == 0:
        return starts, ends
    # prefix counts of the no-return beams (invalid and not nan)
    cnoret = np.zeros(r.size + 1, np.int64)
    for i in range(r.size):
        cnoret[i + 1] = cnoret[i] + (0 if valid[i] or math.isnan(r[i]) else 1)
    nc = 0
    starts[0] = 0
    for j in range(1, k):
        i0, i1 = idx[j - 1], idx[j]
        dphi = abs(ang[i1] - ang[i0])
        brk = cnoret[i1] - cnoret[i0 + 1] > 0 or i1 - i0 - 1 > max_bridge or dphi >= lam
        if not brk:  # 0 ≤ Δφ < λ: sin(λ − Δφ) > 0
            dmax = r[i0] * math.sin(dphi) / math.sin(lam - dphi) + d_add
            brk = not (distance(x[j] - x[j - 1], y[j] - y[j - 1]) <= dmax)
        if brk:
            ends[nc] = j
            nc += 1
            starts[nc] = j
    ends[nc] = k
    return starts[: nc + 1].copy(), ends[: nc + 1].copy()


# ---------------------------------------------------------------- step 2: split and merge


@kernel
def _prefix_sums(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(n+1, 5) prefix sums of x, y, x², y², xy (sequential, as ``np.cumsum``)."""
    n = x.size
    z = np.zeros((n + 1, 5))
    for i in range(n):
        xi, yi = x[i], y[i]
        z[i + 1, 0] = z[i, 0] + xi
        z[i + 1, 1] = z[i, 1] + yi
        z[i + 1, 2] = z[i, 2] + xi * xi
        z[i + 1, 3] = z[i, 3] + yi * yi
        z[i + 1, 4] = z[i, 4] + xi * yi
    return z


@kernel
def _fit(z: np.ndarray, a: int, b: int) -> tuple[float, float]:
    """TLS line (ρ, α) of points ``a..b-1`` from the prefix sums ``z`` (ρ ≥ 0)."""
    n = b - a
    mx = (z[b, 0] - z[a, 0]) / n
    my = (z[b, 1] - z[a, 1]) / n
    sxx = (z[b, 2] - z[a, 2]) / n - mx * mx
    syy = (z[b, 3] - z[a, 3]) / n - my * my
    sxy = (z[b, 4] - z[a, 4]) / n - mx * my
    al = 0.5 * math.atan2(-2.0 * sxy, syy - sxx)
    rho = mx * math.cos(al) + my * math.sin(al)
    if rho < 0.0:
        rho = -rho
        al += math.pi
    return rho, al


@kernel
def _residual(x: np.ndarray, y: np.ndarray, k: int, rho: float, al: float) -> float:
    """Distance of point ``k`` from the line (ρ, α)."""
    return abs(x[k] * math.cos(al) + y[k] * math.sin(al) - rho)


@kernel
def _max_residual(
    x: np.ndarray, y: np.ndarray, a: int, b: int, rho: float, al: float
) -> float:
    """Largest distance of points ``a..b-1`` from the line (ρ, α)."""
    c, s = math.cos(al), math.sin(al)
    m = 0.0
    for k in range(a, b):
        e = abs(x[k] * c + y[k] * s - rho)
        if e > m:
            m = e
    return m


@kernel
def _split(
    x: np.ndarray, y: np.ndarray, a: int, b: int, thr: float,
    pa: np.ndarray, pb: np.ndarray,
) -> int:
    """Recursive end-point-fit split of points ``a..b-1`` into ``pa, pb`` (returns their
    number): a range is split at the point farthest from the chord joining its ends while
    that distance exceeds ``thr``; both sides keep the split point (resolved by
    :func:`_resolve_shared`; the TLS test comes in :func:`_merge`). Depth first, left half
    first, so the pieces come out in scan order."""
    stack = np.empty((b - a + 1, 2), np.int64)
    top = 0
    stack[0, 0], stack[0, 1] = a, b
    top = 1
    n = 0
    while top:
        top -= 1
        i, j = stack[top, 0], stack[top, 1]
        if j - i < 3:
            pa[n], pb[n] = i, j
            n += 1
            continue
        x0, y0 = x[i], y[i]
        dx = x[j - 1] - x0
        dy = y[j - 1] - y0
        nn = distance(dx, dy)
        k = i + 1
        dk = -1.0
        for q in range(i + 1, j - 1):
            d = abs((x[q] - x0) * dy - (y[q] - y0) * dx)
            if d > dk:  # first maximum, as argmax
                dk, k = d, q
        if dk <= thr * nn:
            pa[n], pb[n] = i, j
            n += 1
            continue
        stack[top, 0], stack[top, 1] = k, j
        stack[top + 1, 0], stack[top + 1, 1] = i, k + 1
        top += 2
    return n


@kernel
def _resolve_shared(
    x: np.ndarray, y: np.ndarray, z: np.ndarray, pa: np.ndarray, pb: np.ndarray, n: int
) -> None:
    """Give a point shared by two adjacent ranges to the side whose line it fits better."""
    for i in range(n - 1):
        a0, b0, a1, b1 = pa[i], pb[i], pa[i + 1], pb[i + 1]
        if b0 - 1 != a1:
            continue
        if b0 - a0 < 3:
            pb[i] = b0 - 1
            continue
        if b1 - a1 < 3:
            pa[i + 1] = a1 + 1
            continue
        r0, l0 = _fit(z, a0, b0 - 1)
        r1, l1 = _fit(z, a1 + 1, b1)
        if _residual(x, y, a1, r0, l0) <= _residual(x, y, a1, r1, l1):
            pa[i + 1] = a1 + 1
        else:
            pb[i] = b0 - 1


@kernel
def _merge(
    x: np.ndarray, y: np.ndarray, z: np.ndarray, pa: np.ndarray, pb: np.ndarray, n: int,
    thr: float,
) -> int:
    """Merge adjacent ranges (in place) while the TLS line of their union fits within
    ``thr``; returns the new number of ranges."""
    if n < 2:
        return n
    m = 1
    for i in range(1, n):
        a, b = pa[m - 1], pb[i]
        if pa[i] != pb[m - 1]:  # not adjacent (a short piece was dropped between)
            pa[m], pb[m] = pa[i], pb[i]
            m += 1
            continue
        rho, al = _fit(z, a, b)
        if _max_residual(x, y, a, b, rho, al) <= thr:
            pb[m - 1] = b
        else:
            pa[m], pb[m] = pa[i], pb[i]
            m += 1
    return m


@kernel
def _refine(
    x: np.ndarray, y: np.ndarray, z: np.ndarray, pa: np.ndarray, pb: np.ndarray, n: int
) -> None:
    """Move boundary points between adjacent ranges to the line they fit better."""
    for i in range(n - 1):
        a0, b0, a1, b1 = pa[i], pb[i], pa[i + 1], pb[i + 1]
        if b0 != a1 or b0 - a0 < 4 or b1 - a1 < 4:
            continue
        for _ in range(3):
            r0, l0 = _fit(z, a0, b0)
            r1, l1 = _fit(z, a1, b1)
            k = b0 - 1  # last point of the left range: does it fit the right line better?
            if _residual(x, y, k, r1, l1) < _residual(x, y, k, r0, l0) and b0 - a0 > 4:
                b0 -= 1
                a1 -= 1
                continue
            k = a1  # first point of the right range
            if _residual(x, y, k, r0, l0) < _residual(x, y, k, r1, l1) and b1 - a1 > 4:
                b0 += 1
                a1 += 1
                continue
            break
        pb[i], pa[i + 1] = b0, a1


@kernel
def _trim(
    x: np.ndarray, y: np.ndarray, z: np.ndarray, pa: np.ndarray, pb: np.ndarray, n: int,
    tol: float,
) -> None:
    """Drop end points farther than ``tol`` from the line fitted without them (a point of
    the neighbouring wall at a corner, or a mixed pixel at an edge)."""
    for i in range(n):
        a, b = pa[i], pb[i]
        for _ in range(2):
            if b - a <= 4:
                break
            r, al = _fit(z, a + 1, b)
            if _residual(x, y, a, r, al) > tol:
                a += 1
                continue
            r, al = _fit(z, a, b - 1)
            if _residual(x, y, b - 1, r, al) > tol:
                b -= 1
                continue
            break
        pa[i], pb[i] = a, b


@kernel
def _segment_kernel(r: np.ndarray, ang: np.ndarray, args: tuple):
    """Steps 1–2: ``(valid, idx, starts, ends, x, y, z, sa, sb)`` with ``x, y`` the
    chair-frame points of the valid beams ``idx``, ``starts/ends`` the clusters, ``z``
    their prefix sums and ``sa/sb`` the line ranges (half-open, into ``idx``); ``args``
    the fields of :class:`_SegmentArgs`."""
    sp = _SegmentArgs(*args)
    valid, idx, xl, yl = _valid_returns(r, ang, sp.min_range, sp.max_range)
    starts, ends = _breakpoints(r, ang, valid, idx, xl, yl, sp)
    thr, min_points, tol = sp.thr, sp.min_points, sp.tol
    k = idx.size
    x = np.empty(k)
    y = np.empty(k)
    for j in range(k):  # the laser-frame points moved to the chair frame
        x[j] = xl[j] + sp.mount_x
        y[j] = yl[j] + sp.mount_y
    z = _prefix_sums(x, y)
    sa = np.empty(k, np.int64)
    sb = np.empty(k, np.int64)
    pa = np.empty(k + 1, np.int64)
    pb = np.empty(k + 1, np.int64)
    m = 0
    for c in range(starts.size):
        a, b = starts[c], ends[c]
        if b - a < min_points:
            continue
        n = _split(x, y, a, b, thr, pa, pb)
        _resolve_shared(x, y, z, pa, pb, n)
        n = _merge(x, y, z, pa, pb, n, thr)
        _refine(x, y, z, pa, pb, n)
        _trim(x, y, z, pa, pb, n, tol)
        for i in range(n):
            if pb[i] - pa[i] >= min_points:
                sa[m], sb[m] = pa[i], pb[i]
                m += 1
    return valid, idx, starts, ends, x, y, z, sa[:m].copy(), sb[:m].copy()


# ---------------------------------------------------------------- step 3: lines


@kernel
def _line_cov(
    x: np.ndarray, y: np.ndarray, ang: np.ndarray, idx: np.ndarray, a: int, b: int,
    al: float, sigma_r: float, out: np.ndarray,
) -> None:
    """Σ_ρα = A⁻¹ B A⁻¹ of the line α through points ``a..b-1`` into ``out`` (2, 2)
    (module docstring, step 3): with ``J_i = (−1, s_i)``, ``A = Σ J_iᵀ J_i =
    [[n, −Σs], [−Σs, Σs²]]`` and ``B = Σ w_i J_iᵀ J_i``, ``w_i = σ_r² (n·d_i)²``."""
    cl, sl = math.cos(al), math.sin(al)
    s1 = s2 = w0 = w1 = w2 = 0.0
    for k in range(a, b):
        s = cl * y[k] - sl * x[k]  # position along the line, t·p
        c = cl * math.cos(ang[idx[k]]) + sl * math.sin(ang[idx[k]])  # n·d, d the beam
        w = (sigma_r * c) * (sigma_r * c)
        s1 += s
        s2 += s * s
        w0 += w
        w1 += w * s
        w2 += w * s * s
    n = b - a
    det = n * s2 - s1 * s1  # n² var(s) > 0: the points span at least min_length
    i00, i01, i11 = s2 / det, s1 / det, n / det  # A⁻¹
    t00 = i00 * w0 - i01 * w1  # T = A⁻¹ B
    t01 = -i00 * w1 + i01 * w2
    t10 = i01 * w0 - i11 * w1
    t11 = -i01 * w1 + i11 * w2
    out[0, 0] = t00 * i00 + t01 * i01  # T A⁻¹
    out[0, 1] = out[1, 0] = t10 * i00 + t11 * i01
    out[1, 1] = t10 * i01 + t11 * i11


@kernel
def _line_kernel(
    x: np.ndarray, y: np.ndarray, z: np.ndarray, ang: np.ndarray, idx: np.ndarray,
    sa: np.ndarray, sb: np.ndarray, args: tuple,
):
    """Step 3: TLS fit, endpoints projected onto the line, the ``min_length`` filter and
    the covariance of each range: ``(rho, alpha, cov, ends, beams, npoints)``; ``args``
    the fields of :class:`_LineArgs`."""
    lp = _LineArgs(*args)
    m0 = sa.size
    rho = np.empty(m0)
    alpha = np.empty(m0)
    cov = np.empty((m0, 2, 2))
    ends = np.empty((m0, 2, 2))
    beams = np.empty((m0, 2), np.int64)
    npts = np.empty(m0, np.int64)
    m = 0
    for i in range(m0):
        a, b = sa[i], sb[i]
        r_, a_ = _fit(z, a, b)
        c_, s_ = math.cos(a_), math.sin(a_)
        e0 = x[a] * c_ + y[a] * s_ - r_
        e1 = x[b - 1] * c_ + y[b - 1] * s_ - r_
        q0, q1 = x[a] - e0 * c_, y[a] - e0 * s_
        q2, q3 = x[b - 1] - e1 * c_, y[b - 1] - e1 * s_
        if distance(q2 - q0, q3 - q1) < lp.min_length:
            continue
        rho[m] = r_
        alpha[m] = wrap_angle(a_)
        ends[m, 0, 0], ends[m, 0, 1], ends[m, 1, 0], ends[m, 1, 1] = q0, q1, q2, q3
        _line_cov(x, y, ang, idx, a, b, a_, lp.sigma_r, cov[m])
        beams[m, 0], beams[m, 1] = idx[a], idx[b - 1]
        npts[m] = b - a
        m += 1
    return (rho[:m].copy(), alpha[:m].copy(), cov[:m].copy(), ends[:m].copy(),
            beams[:m].copy(), npts[:m].copy())


# ---------------------------------------------------------------- step 4: corners


@kernel
def _corner_cov(
    c1: float, s1: float, c2: float, s2: float, det: float, tc1: float, tc2: float,
    cov1: np.ndarray, cov2: np.ndarray, out: np.ndarray,
) -> None:
    """``J blkdiag(Σ1, Σ2) Jᵀ`` (symmetrised) into ``out`` (2, 2), the covariance of the
    intersection c of the lines (ρ1, α1), (ρ2, α2). Line i holds ``n_i·c = ρ_i``; its
    differential ``n_i·dc = dρ_i − (t_i·c) dα_i`` (``t_i = (−s_i, c_i)`` the tangent, ``tc_i
    = t_i·c``) gives, with ``A = [[c1, s1], [c2, s2]]`` (rows n_i),
    ``J = ∂c/∂(ρ1, α1, ρ2, α2) = A⁻¹ [[1, −tc1, 0, 0], [0, 0, 1, −tc2]]``."""
    a00, a01 = s2 / det, -s1 / det  # A⁻¹
    a10, a11 = -c2 / det, c1 / det
    # J = [[a00, −a00·t1, a01, −a01·t2], [a10, −a10·t1, a11, −a11·t2]]: its blocks J1, J2
    # act on Σ1 and Σ2, so J C Jᵀ = J1 Σ1 J1ᵀ + J2 Σ2 J2ᵀ
    j1 = ((a00, -a00 * tc1), (a10, -a10 * tc1))
    j2 = ((a01, -a01 * tc2), (a11, -a11 * tc2))
    for r in range(2):
        for q in range(2):
            v = 0.0
            for i in range(2):
                for k in range(2):
                    v += j1[r][i] * cov1[i, k] * j1[q][k] + j2[r][i] * cov2[i, k] * j2[q][k]
            out[r, q] = v
    off = 0.5 * (out[0, 1] + out[1, 0])
    out[0, 1] = out[1, 0] = off


@kernel
def _corner_kernel(
    rho: np.ndarray, alpha: np.ndarray, cov: np.ndarray, ends: np.ndarray, args: tuple,
):
    """Step 4, corners between consecutive segments: ``(corners, cov, convex, lines)``;
    ``args`` the fields of :class:`_CornerArgs`."""
    cp = _CornerArgs(*args)
    ox, oy, max_gap, max_dist = cp.ox, cp.oy, cp.max_gap, cp.max_dist
    m = rho.size
    nc = max(m - 1, 0)
    pts = np.empty((nc, 2))
    ccov = np.empty((nc, 2, 2))
    convex = np.empty(nc, np.bool_)
    lines = np.empty((nc, 2), np.int64)
    smin = math.sin(cp.min_angle)
    k = 0
    for i in range(m - 1):
        j = i + 1
        if distance(ends[j, 0, 0] - ends[i, 1, 0], ends[j, 0, 1] - ends[i, 1, 1]) > max_gap:
            continue
        c1, s1 = math.cos(alpha[i]), math.sin(alpha[i])
        c2, s2 = math.cos(alpha[j]), math.sin(alpha[j])
        det = c1 * s2 - s1 * c2  # sine of the angle between the normals
        if abs(det) < smin or det == 0.0:  # too shallow an angle, or parallel
            continue
        cx = (rho[i] * s2 - rho[j] * s1) / det
        cy = (c1 * rho[j] - c2 * rho[i]) / det
        if (
            distance(cx - ends[i, 1, 0], cy - ends[i, 1, 1]) > max_dist
            or distance(cx - ends[j, 0, 0], cy - ends[j, 0, 1]) > max_dist
        ):
            continue
        tc1 = -s1 * cx + c1 * cy
        tc2 = -s2 * cx + c2 * cy
        _corner_cov(c1, s1, c2, s2, det, tc1, tc2, cov[i], cov[j], ccov[k])
        # concave when the corner and the laser lie on opposite sides of the chord
        # joining the far ends of the two segments
        px, py, qx, qy = ends[i, 0, 0], ends[i, 0, 1], ends[j, 1, 0], ends[j, 1, 1]
        dx, dy = qx - px, qy - py
        side_c = dx * (cy - py) - dy * (cx - px)
        side_o = dx * (oy - py) - dy * (ox - px)
        pts[k, 0], pts[k, 1] = cx, cy
        convex[k] = side_c * side_o > 0
        lines[k, 0], lines[k, 1] = i, j
        k += 1
    return pts[:k].copy(), ccov[:k].copy(), convex[:k].copy(), lines[:k].copy()


# ---------------------------------------------------------------- per-beam outputs


@kernel
def _beam_arrays(
    n: int, idx: np.ndarray, x: np.ndarray, y: np.ndarray, starts: np.ndarray,
    ends: np.ndarray,
):
    """Per-beam outputs: ``xy`` (n, 2) with nan where invalid, ``cluster`` (n,) ids (−1
    where invalid)."""
    xy = np.empty((n, 2))
    cluster = np.empty(n, np.int64)
    for i in range(n):
        xy[i, 0] = xy[i, 1] = math.nan
        cluster[i] = -1
    for j in range(idx.size):
        xy[idx[j], 0], xy[idx[j], 1] = x[j], y[j]
    for c in range(starts.size):
        for j in range(starts[c], ends[c]):
            cluster[idx[j]] = c
    return xy, cluster
