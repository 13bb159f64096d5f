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

Only numpy; no ground truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from twin.observation import Scan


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


def wrap(a: float | np.ndarray) -> float | np.ndarray:
    """Wrap angles to (−π, π]."""
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def clusters(scan: Scan, params: FeatureParams = FeatureParams()) -> tuple[np.ndarray, list]:
    """Adaptive-breakpoint clustering (Borges & Aldon) of a scan.

    Returns:
        ``(idx, runs)``: ``idx`` the beam indices of the valid returns, ``runs`` a list of
        ``(a, b)`` half-open ranges into ``idx``, one per cluster (any size).
    """
    r = np.asarray(scan.ranges, float)
    ang = np.asarray(scan.angles, float)
    rmax = scan.max_range if params.max_range is None else params.max_range
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(r) & (r >= params.min_range) & (r < rmax)
    idx = np.flatnonzero(valid)
    if idx.size == 0:
        return idx, []
    rv = r[idx]
    x = rv * np.cos(ang[idx])
    y = rv * np.sin(ang[idx])
    if idx.size == 1:
        return idx, [(0, 1)]
    # beams that are not valid: no return (inf or beyond range) versus dropout (nan)
    noret = ~valid & ~np.isnan(r)
    cnoret = np.concatenate(([0], np.cumsum(noret)))
    i0, i1 = idx[:-1], idx[1:]
    n_noret = cnoret[i1] - cnoret[i0 + 1]
    n_skip = i1 - i0 - 1
    dphi = np.abs(ang[i1] - ang[i0])
    lam = params.abd_lambda
    with np.errstate(divide="ignore", invalid="ignore"):
        dmax = rv[:-1] * np.sin(dphi) / np.sin(lam - dphi) + params.abd_sigma_k * params.sigma_r
    dist = np.hypot(x[1:] - x[:-1], y[1:] - y[:-1])
    brk = (
        (n_noret > 0)
        | (n_skip > params.max_nan_bridge)
        | (dphi >= lam)
        | ~(dist <= dmax)
    )
    cuts = np.flatnonzero(brk) + 1
    starts = np.concatenate(([0], cuts))
    ends = np.concatenate((cuts, [idx.size]))
    return idx, list(zip(starts.tolist(), ends.tolist(), strict=True))


class _Sums:
    """Prefix sums of x, y, x², y², xy for O(1) TLS fits of any contiguous range."""

    def __init__(self, x: np.ndarray, y: np.ndarray) -> None:
        z = np.zeros((x.size + 1, 5))
        np.cumsum(np.column_stack((x, y, x * x, y * y, x * y)), axis=0, out=z[1:])
        self.z = z.tolist()  # python floats: scalar fits are faster without numpy

    def fit(self, a: int, b: int) -> tuple[float, float]:
        """TLS line (ρ, α) of points ``a..b-1`` (ρ ≥ 0)."""
        za, zb = self.z[a], self.z[b]
        n = b - a
        mx = (zb[0] - za[0]) / n
        my = (zb[1] - za[1]) / n
        sxx = (zb[2] - za[2]) / n - mx * mx
        syy = (zb[3] - za[3]) / n - my * my
        sxy = (zb[4] - za[4]) / n - mx * my
        al = 0.5 * math.atan2(-2.0 * sxy, syy - sxx)
        rho = mx * math.cos(al) + my * math.sin(al)
        if rho < 0.0:
            rho = -rho
            al += math.pi
        return rho, al


def _maxres(x: np.ndarray, y: np.ndarray, a: int, b: int, rho: float, al: float) -> float:
    return float(np.abs(x[a:b] * math.cos(al) + y[a:b] * math.sin(al) - rho).max())


def _split(x, y, sums: _Sums, a: int, b: int, thr: float, min_pts: int) -> list[tuple[int, int]]:
    """Recursive end-point-fit split of points ``a..b-1``: a range is split at the point
    farthest from the chord joining its ends while that distance exceeds ``thr`` (the TLS
    test comes in :func:`_merge`)."""
    out: list[tuple[int, int]] = []
    stack = [(a, b)]
    while stack:
        a, b = stack.pop()
        if b - a < 3:
            out.append((a, b))
            continue
        x0, y0 = x[a], y[a]
        dx = x[b - 1] - x0
        dy = y[b - 1] - y0
        nn = math.hypot(dx, dy)
        d = np.abs((x[a + 1 : b - 1] - x0) * dy - (y[a + 1 : b - 1] - y0) * dx)
        k = int(d.argmax())
        if d[k] <= thr * nn:
            out.append((a, b))
            continue
        k += a + 1
        stack.append((k, b))  # the shared point k is resolved after splitting
        stack.append((a, k + 1))
    out.sort()
    return out


def _merge(x, y, sums: _Sums, segs: list[tuple[int, int]], thr: float) -> list[tuple[int, int]]:
    """Merge adjacent ranges while the TLS line of their union fits within ``thr``."""
    if len(segs) < 2:
        return segs
    merged = [segs[0]]
    for s in segs[1:]:
        a0, b0 = merged[-1]
        a1, b1 = s
        a, b = a0, b1
        if a1 != b0:  # not adjacent (a short piece was dropped between): keep apart
            merged.append(s)
            continue
        rho, al = sums.fit(a, b)
        if _maxres(x, y, a, b, rho, al) <= thr:
            merged[-1] = (a, b)
        else:
            merged.append(s)
    return merged


def _resolve_shared(x, y, sums: _Sums, segs: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """Give a point shared by two adjacent ranges to the side whose line it fits better."""
    segs = list(segs)
    for i in range(len(segs) - 1):
        a0, b0 = segs[i]
        a1, b1 = segs[i + 1]
        if b0 - 1 != a1:
            continue
        k = a1
        if b0 - a0 < 3:
            segs[i] = (a0, b0 - 1)
            continue
        if b1 - a1 < 3:
            segs[i + 1] = (a1 + 1, b1)
            continue
        r0, l0 = sums.fit(a0, b0 - 1)
        r1, l1 = sums.fit(a1 + 1, b1)
        e0 = abs(x[k] * math.cos(l0) + y[k] * math.sin(l0) - r0)
        e1 = abs(x[k] * math.cos(l1) + y[k] * math.sin(l1) - r1)
        if e0 <= e1:
            segs[i + 1] = (a1 + 1, b1)
        else:
            segs[i] = (a0, b0 - 1)
    return segs


def _refine(x, y, sums: _Sums, segs: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """Move boundary points between adjacent ranges to the line they fit better."""
    segs = list(segs)
    for i in range(len(segs) - 1):
        a0, b0 = segs[i]
        a1, b1 = segs[i + 1]
        if b0 != a1 or b0 - a0 < 4 or b1 - a1 < 4:
            continue
        for _ in range(3):
            r0, l0 = sums.fit(a0, b0)
            r1, l1 = sums.fit(a1, b1)
            c0, s0, c1, s1 = math.cos(l0), math.sin(l0), math.cos(l1), math.sin(l1)
            k = b0 - 1  # last point of the left range: does it fit the right line better?
            if abs(x[k] * c1 + y[k] * s1 - r1) < abs(x[k] * c0 + y[k] * s0 - r0) and b0 - a0 > 4:
                b0 -= 1
                a1 -= 1
                continue
            k = a1  # first point of the right range
            if abs(x[k] * c0 + y[k] * s0 - r0) < abs(x[k] * c1 + y[k] * s1 - r1) and b1 - a1 > 4:
                b0 += 1
                a1 += 1
                continue
            break
        segs[i] = (a0, b0)
        segs[i + 1] = (a1, b1)
    return segs


def _trim(x, y, sums: _Sums, segs: list[tuple[int, int]], tol: float) -> list[tuple[int, int]]:
    """Drop end points farther than ``tol`` from the line fitted without them (a point of
    the neighbouring wall at a corner, or a mixed pixel at an edge)."""
    out = []
    for a, b in segs:
        for _ in range(2):
            if b - a <= 4:
                break
            r, al = sums.fit(a + 1, b)
            if abs(x[a] * math.cos(al) + y[a] * math.sin(al) - r) > tol:
                a += 1
                continue
            r, al = sums.fit(a, b - 1)
            if abs(x[b - 1] * math.cos(al) + y[b - 1] * math.sin(al) - r) > tol:
                b -= 1
                continue
            break
        out.append((a, b))
    return out


def segment_ranges(scan: Scan, params: FeatureParams = FeatureParams()):
    """Clusters, then split and merge: ranges of points that form lines.

    Returns ``(idx, x, y, runs, segs, sums)`` with ``x, y`` the chair-frame points of the valid
    beams ``idx``, ``runs`` the clusters and ``segs`` the line ranges (half-open, into idx).
    """
    idx, runs = clusters(scan, params)
    r = np.asarray(scan.ranges, float)[idx]
    ang = np.asarray(scan.angles, float)[idx]
    mx, my = float(scan.mount[0]), float(scan.mount[1])
    x = r * np.cos(ang) + mx
    y = r * np.sin(ang) + my
    segs: list[tuple[int, int]] = []
    sums = _Sums(x, y) if idx.size else None
    if idx.size:
        thr = params.split_threshold
        for a, b in runs:
            if b - a < params.min_points:
                continue
            pieces = _split(x, y, sums, a, b, thr, params.min_points)
            pieces = _resolve_shared(x, y, sums, pieces)
            pieces = _merge(x, y, sums, pieces, thr)
            pieces = _refine(x, y, sums, pieces)
            pieces = _trim(x, y, sums, pieces, params.end_trim_k * params.sigma_r)
            segs.extend(p for p in pieces if p[1] - p[0] >= params.min_points)
    return idx, x, y, runs, segs, sums


def extract(scan: Scan, params: FeatureParams = FeatureParams()) -> Features:
    """Lines (ρ, α, covariance, endpoints) and corners of one scan, in the chair frame.

    See the module docstring for the method (paper §II-B, §II-D; refs [14], [19]).
    """
    idx, x, y, runs, segs, sums = segment_ranges(scan, params)
    n_beams = np.asarray(scan.ranges).size
    ang_all = np.asarray(scan.angles, float)
    origin = np.array([float(scan.mount[0]), float(scan.mount[1])])
    valid = np.zeros(n_beams, bool)
    valid[idx] = True
    xy = np.full((n_beams, 2), np.nan)
    xy[idx, 0] = x
    xy[idx, 1] = y
    cluster = np.full(n_beams, -1, int)
    for c, (a, b) in enumerate(runs):
        cluster[idx[a:b]] = c

    # fits, endpoints projected onto the line, lengths: scalar work per segment
    xl, yl = x.tolist(), y.tolist()
    kept, rl, al, el = [], [], [], []
    for a, b in segs:
        r_, a_ = sums.fit(a, b)
        c_, s_ = math.cos(a_), math.sin(a_)
        e0 = xl[a] * c_ + yl[a] * s_ - r_
        e1 = xl[b - 1] * c_ + yl[b - 1] * s_ - r_
        q = (xl[a] - e0 * c_, yl[a] - e0 * s_, xl[b - 1] - e1 * c_, yl[b - 1] - e1 * s_)
        if math.hypot(q[2] - q[0], q[3] - q[1]) < params.min_length:
            continue
        kept.append((a, b))
        rl.append(r_)
        al.append(a_)
        el.append(q)
    segs = kept
    m = len(segs)
    if m:
        rho = np.array(rl)
        alpha = np.array(al)
        ends = np.array(el).reshape(m, 2, 2)
        ca, sn = np.cos(alpha), np.sin(alpha)
        sa = np.array([s[0] for s in segs])
        sb = np.array([s[1] for s in segs])
        # covariance sums per segment, one reduceat over the segments' points
        lens = sb - sa
        pick = np.concatenate([np.arange(a, b) for a, b in segs])
        li = np.repeat(np.arange(m), lens)
        px, py = x[pick], y[pick]
        cl, sl = ca[li], sn[li]
        s = cl * py - sl * px
        angp = ang_all[idx[pick]]
        c = cl * np.cos(angp) + sl * np.sin(angp)
        w = (params.sigma_r * c) ** 2
        ws = w * s
        vals = np.column_stack((s, s * s, w, ws, ws * s))
        S1, S2, W0, W1, W2 = np.add.reduceat(vals, np.cumsum(lens) - lens, axis=0).T
        # A = [[n, −S1], [−S1, S2]], B = [[W0, −W1], [−W1, W2]], cov = A⁻¹ B A⁻¹
        det = lens * S2 - S1 * S1
        i00, i01, i11 = S2 / det, S1 / det, lens / det
        t00 = i00 * W0 - i01 * W1
        t01 = -i00 * W1 + i01 * W2
        t10 = i01 * W0 - i11 * W1
        t11 = -i01 * W1 + i11 * W2
        cov = np.empty((m, 2, 2))
        cov[:, 0, 0] = t00 * i00 + t01 * i01
        cov[:, 0, 1] = cov[:, 1, 0] = t10 * i00 + t11 * i01
        cov[:, 1, 1] = t10 * i01 + t11 * i11
        beams = np.column_stack((idx[sa], idx[sb - 1]))
        npts = lens
        alpha = wrap(alpha)
    else:
        rho = np.zeros(0)
        alpha = np.zeros(0)
        cov = np.zeros((0, 2, 2))
        ends = np.zeros((0, 2, 2))
        beams = np.zeros((0, 2), int)
        npts = np.zeros(0, int)

    corners, ccov, convex, clines = _corners(rho, alpha, cov, ends, origin, params)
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
        origin=origin,
    )


def _corners(rho, alpha, cov, ends, origin, params: FeatureParams):
    """Corners between consecutive segments (see module docstring, step 4).

    Scalar code: a scan has a handful of candidate pairs, for which plain floats beat
    numpy's per-call overhead.
    """
    m = rho.size
    out_c, out_cov, out_cvx, out_l = [], [], [], []
    if m >= 2:
        rl, al = rho.tolist(), alpha.tolist()
        el = ends.reshape(m, 4).tolist()
        ox, oy = float(origin[0]), float(origin[1])
        smin = math.sin(params.corner_min_angle)
        for i in range(m - 1):
            j = i + 1
            ei, ej = el[i], el[j]
            if math.hypot(ej[0] - ei[2], ej[1] - ei[3]) > params.corner_max_gap:
                continue
            c1, s1, c2, s2 = math.cos(al[i]), math.sin(al[i]), math.cos(al[j]), math.sin(al[j])
            det = c1 * s2 - s1 * c2  # sine of the angle between the normals
            if abs(det) < smin:
                continue
            cx = (rl[i] * s2 - rl[j] * s1) / det
            cy = (c1 * rl[j] - c2 * rl[i]) / det
            if (
                math.hypot(cx - ei[2], cy - ei[3]) > params.corner_max_dist
                or math.hypot(cx - ej[0], cy - ej[1]) > params.corner_max_dist
            ):
                continue
            # dc = A⁻¹ [dρ1 − (t1·c) dα1; dρ2 − (t2·c) dα2],  A = [[c1, s1], [c2, s2]]
            tc1 = -s1 * cx + c1 * cy
            tc2 = -s2 * cx + c2 * cy
            ai = np.array([[s2, -s1], [-c2, c1]]) / det
            g = np.array([[1.0, -tc1, 0.0, 0.0], [0.0, 0.0, 1.0, -tc2]])
            J = ai @ g
            C = np.zeros((4, 4))
            C[:2, :2] = cov[i]
            C[2:, 2:] = cov[j]
            cc = J @ C @ J.T
            out_cov.append(0.5 * (cc + cc.T))
            # concave when the corner and the laser lie on opposite sides of the chord
            # joining the far ends of the two segments
            px, py, qx, qy = ei[0], ei[1], ej[2], ej[3]
            dx, dy = qx - px, qy - py
            side_c = dx * (cy - py) - dy * (cx - px)
            side_o = dx * (oy - py) - dy * (ox - px)
            out_c.append((cx, cy))
            out_cvx.append(side_c * side_o > 0)
            out_l.append((i, j))
    if not out_c:
        return np.zeros((0, 2)), np.zeros((0, 2, 2)), np.zeros(0, bool), np.zeros((0, 2), int)
    return np.array(out_c), np.array(out_cov), np.array(out_cvx), np.array(out_l)
