"""Doorway detection from one scan and its features (paper §II-B, Fig. 3).

An open doorway is a gap in a wall that the chair can drive through. Candidates come from
the line segments of :func:`pipeline.perception.features.extract` (adaptive clustering, ref. [14]):

* a **jamb** ``A`` is the end of a wall segment at a depth discontinuity: the next beam
  past the end (on the gap side) has no return, a dropout, or a return *behind* the wall
  line. The true edge lies between the last hit and the next beam's ray, so ``A`` is put
  half way between them on the wall line (this halves the beam quantisation error);
* the opposite jamb ``B`` is either
  (a) the facing end of another segment that is also at a depth discontinuity — the door
      in the middle of a wall, or between two walls (Fig. 3b), or
  (b) a point *within a wall*: where the extension of ``A``'s wall meets another wall that
      reaches into the room — the doorway that abuts a side wall (Fig. 3a, 3c);
* the gap ``AB`` is accepted when its width lies in ``[chair_width + margin, max_width]``
  (narrower: the chair does not fit; wider: a corridor or a missing wall, not a door),
  no return between the two jambs lies in front of the line ``AB`` (beyond a tolerance
  for the jambs' reveal), and at least ``min_through`` beams pass through it (no return,
  or a return at least ``depth_min`` behind it) — an opening you could drive through.

Disposition: (b) with ``B`` on the left of the chair is ``left``, on the right ``right``;
(a) is ``middle``. The doorway is its middle point with covariance ``(Σ_A + Σ_B)/4``,
each jamb's covariance from its wall line's (ρ, α) covariance across the wall and from the
edge quantisation (uniform over the gap between the last hit and the next ray) along it.
Everything is in the chair frame; nothing here reads ground truth.

Implementation: the per-scan work runs in numba kernels (``@kernel``, :mod:`pipeline.kernels`)
in the second half of this module, because in Python and numpy each of its small steps
(a few beams walked per wall end, a few dozen candidate pairs, each a handful of 2-vector
products) cost a call (≈1 µs) for a few flops: :func:`detect` took ≈0.08–0.12 ms a scan,
the one compiled call it now makes (:func:`_detect`: the jambs :func:`_jambs`, case (a)
in its loop over jamb pairs, case (b) in :func:`_abutting`, each candidate through
:func:`_add` and :func:`_clear`, then closest first) ≈0.01 ms. The wrapper passes the scan,
the features and the parameters as contiguous arrays and plain floats and ints, and builds
the :class:`Doorway` records from the rows the kernel returns. The kernels give the same
doorways, with the same values to the bit, as the numpy/Python code they replace: the same
operations in the same order, with libm's ``cos``/``sin``/``atan2``/``hypot`` as ``math``
and numpy use, CPython's ``math.hypot`` (:func:`pipeline.perception.exact.py_hypot`), numpy's
binary search (:func:`_beams_between`) and division by zero, and the fused multiply-adds of
OpenBLAS's ``ddot``/``dgemv`` for numpy's 2-vector products (:func:`_dot`, :func:`_row`);
the one exception is a square that CPython computed with libm's ``pow`` (within an ulp of
the variance it divides). The first call in a fresh install compiles them (a few seconds,
then numba's cache).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from wheelchair_twin.pipeline.kernels import as_f64, kernel
from wheelchair_twin.pipeline.perception.exact import fma, py_div, py_hypot
from wheelchair_twin.pipeline.perception.features import Features
from wheelchair_twin.twin.observation import Scan


@dataclass(frozen=True)
class DoorParams:
    """Tuning of :func:`detect` (SI units).

    Attributes:
        chair_width: the chair's width (m); the twin's chair is 0.62 m wide.
        margin: safety margin added to the chair width for the narrowest door (m).
        max_width: widest opening still called a door (m).
        min_wall: shortest wall segment that can carry a jamb (m).
        min_wall_abutting: shortest wall whose end, extended, makes a doorway that abuts
            a side wall (Fig. 3a, 3c); longer than a person is wide (m).
        depth_min: a beam passes through the door when its return is at least this much
            behind the door line, or it has no return (m).
        min_through: fewest beams that must pass through the door.
        front_tol: returns between the jambs may lie at most this much in front of the
            door line (m).
        on_tol: a return within this of a wall line is on the wall (2.5 σ_r) (m).
        reach: a wall that a doorway abuts (Fig. 3a, 3c) must reach at least this far into
            the room from the door line (m).
        extent_tol: how far the abutting wall's observed segment may stop short of the
            jamb (m).
        continue_dist: otherwise, a return on the abutting wall's line at most this far
            past the jamb, behind the door line, shows that the wall runs on (m).
    """

    chair_width: float = 0.62
    margin: float = 0.1
    max_width: float = 1.3
    min_wall: float = 0.3
    min_wall_abutting: float = 0.6
    depth_min: float = 0.3
    min_through: int = 1
    front_tol: float = 0.04
    on_tol: float = 0.025
    reach: float = 0.3
    extent_tol: float = 0.25
    continue_dist: float = 1.5

    @property
    def min_width(self) -> float:
        return self.chair_width + self.margin


@dataclass(frozen=True)
class Doorway:
    """A detected doorway in the chair frame.

    Attributes:
        midpoint: (2,) the doorway's middle point (m).
        width: distance between the jambs (m).
        covariance: (2, 2) covariance of the midpoint (m²).
        disposition: ``left``, ``middle`` or ``right`` (paper Fig. 3).
        jambs: (2, 2) the jamb points, the left one (as seen from the chair) first.
        normal: (2,) unit normal of the door line pointing away from the chair.
    """

    midpoint: np.ndarray
    width: float
    covariance: np.ndarray
    disposition: str
    jambs: np.ndarray
    normal: np.ndarray


_DEFAULT_PARAMS = DoorParams()
_DISPOSITIONS = ("middle", "left", "right")  # the kernels' disposition codes 0, 1, 2
_SIN30 = math.sin(math.radians(30.0))  # the abutting wall meets the door line at ≥ 30°
_EDGE_VAR = 0.05**2  # along-wall variance of a jamb whose edge could not be bracketed
_MERGE_DIST = 0.3  # doorways whose midpoints are closer than this are one doorway (m)
# one row of the kernels' doorway records: midpoint, width, covariance, jambs, normal
_MID, _WIDTH, _COV, _JAMBS, _NORMAL, _NREC = 0, 2, 3, 7, 11, 13


def detect_all(scan: Scan, f: Features, params: DoorParams | None = None) -> list[Doorway]:
    """Every doorway in the scan, closest first (paper §II-B, Fig. 3)."""
    p = params or _DEFAULT_PARAMS
    rec, disp = _detect(
        as_f64(scan.ranges), as_f64(scan.angles), float(f.origin[0]), float(f.origin[1]),
        as_f64(f.xy), np.ascontiguousarray(f.valid, np.bool_), as_f64(f.rho), as_f64(f.alpha),
        as_f64(f.line_cov), as_f64(f.endpoints), np.ascontiguousarray(f.beams, np.int64),
        float(p.min_width), float(p.max_width), float(p.min_wall), float(p.min_wall_abutting),
        float(p.depth_min), int(p.min_through), float(p.front_tol), float(p.on_tol),
        float(p.reach), float(p.extent_tol), float(p.continue_dist),
    )
    return [
        Doorway(rec[k, _MID:_WIDTH], float(rec[k, _WIDTH]), rec[k, _COV:_JAMBS].reshape(2, 2),
                _DISPOSITIONS[d], rec[k, _JAMBS:_NORMAL].reshape(2, 2), rec[k, _NORMAL:_NREC])
        for k, d in enumerate(disp.tolist())
    ]


def detect(scan: Scan, f: Features, params: DoorParams | None = None) -> Doorway | None:
    """The closest doorway in the scan, or ``None`` (paper §II-B)."""
    doors = detect_all(scan, f, params)
    return doors[0] if doors else None


# ---------------------------------------------------------------- small products (kernels)


@kernel
def _dot(a0: float, a1: float, b0: float, b1: float) -> float:
    """``a @ b`` of two 2-vectors as numpy rounds it (OpenBLAS ``ddot``: one fused
    multiply-add onto the first product); also a 1-row ``(1, 2) @ (2,)``."""
    return fma(a1, b1, a0 * b0)


@kernel
def _row(a0: float, a1: float, x0: float, x1: float) -> float:
    """One row of ``A @ x`` for an ``(n, 2)`` matrix, ``n ≥ 2``, as numpy rounds it
    (OpenBLAS ``dgemv``: the second product, then a fused multiply-add of the first)."""
    return fma(a0, x0, a1 * x1)


@kernel
def _norm(d0: float, d1: float) -> float:
    """``np.linalg.norm`` of a 2-vector (``sqrt(d @ d)``)."""
    return math.sqrt(_dot(d0, d1, d0, d1))


@kernel
def _point_cov(
    c00: float, c01: float, c11: float, alpha: float, px: float, py: float, along_var: float
) -> tuple[float, float, float]:
    """Covariance ``(xx, xy, yy)`` of the point ``p`` on the line (ρ, α) with covariance
    ``[[c00, c01], [c01, c11]]``: across from (ρ, α), along from ``along_var``."""
    c, s = math.cos(alpha), math.sin(alpha)  # normal n = (c, s), tangent t = (−s, c)
    st = c * py - s * px
    var_n = c00 - 2.0 * st * c01 + st * st * c11
    # var_n n nᵀ + along_var t tᵀ
    xy = (var_n - along_var) * c * s
    return var_n * c * c + along_var * s * s, xy, var_n * s * s + along_var * c * c


@kernel
def _ray_line(ox: float, oy: float, ang: float, rho: float, alpha: float) -> float:
    """Range along the ray from ``o`` at angle ``ang`` to the line (ρ, α); inf if none."""
    c = math.cos(ang - alpha)
    if abs(c) < 1e-9:
        return math.inf
    t = (rho - ox * math.cos(alpha) - oy * math.sin(alpha)) / c
    return t if t > 0 else math.inf


@kernel
def _beams_between(ang: np.ndarray, lo: float, hi: float) -> tuple[int, int]:
    """``(np.searchsorted(ang, lo, "right"), np.searchsorted(ang, hi, "left"))``: numpy's
    binary search (nan sorts last) for the beams strictly between the angles ``lo``, ``hi``
    (beam angles increase, right to left)."""
    i0 = i1 = 0
    for side in range(2):
        v = lo if side == 0 else hi
        a, b = 0, ang.size
        while a < b:
            mid = a + ((b - a) >> 1)
            m = ang[mid]
            if side == 0:  # not (v < m)
                below = not (v < m or (m != m and v == v))
            else:  # m < v
                below = m < v or (v != v and m == m)
            if below:
                a = mid + 1
            else:
                b = mid
        if side == 0:
            i0 = a
        else:
            i1 = a
    return i0, i1


# ---------------------------------------------------------------- jambs


@kernel
def _jambs(
    r: np.ndarray, ang: np.ndarray, ox: float, oy: float, xy: np.ndarray, rho: np.ndarray,
    alpha: np.ndarray, ends: np.ndarray, beams: np.ndarray, min_wall: float, on_tol: float,
    front_tol: float,
):
    """Wall ends at depth discontinuities (module docstring): ``(line, side, beam, point,
    along_var)`` per jamb, ``side`` +1 for a segment's left end (gap at higher beams), −1
    for its right end, ``beam`` the last beam on the wall."""
    n, m = r.size, rho.size
    jline = np.empty(2 * m, np.int64)
    jside = np.empty(2 * m, np.int64)
    jbeam = np.empty(2 * m, np.int64)
    jpt = np.empty((2 * m, 2))
    jvar = np.empty(2 * m)
    nj = 0
    for i in range(m):
        if math.hypot(ends[i, 1, 0] - ends[i, 0, 0], ends[i, 1, 1] - ends[i, 0, 1]) < min_wall:
            continue
        rh, al = rho[i], alpha[i]
        c_, s_ = math.cos(al), math.sin(al)
        for e in range(2):
            side = 2 * e - 1
            k0 = beams[i, e]
            # walk past beams that still lie on the wall line (points the segment dropped)
            k = k0
            nb = k + side
            steps = 0
            on_line = False
            front = 0.0  # distance of the next return in front of the wall line
            while 0 <= nb < n:
                if not math.isfinite(r[nb]):
                    on_line = False
                    break
                # perpendicular offsets: at grazing incidence ranges along the ray say little
                x0 = xy[nb, 0] if math.isfinite(xy[nb, 0]) else 0.0
                x1 = xy[nb, 1] if math.isfinite(xy[nb, 1]) else 0.0
                front = rh - (x0 * c_ + x1 * s_)
                on_line = -on_tol <= front <= front_tol
                if not on_line or steps == 3:
                    break
                k, nb, steps = nb, nb + side, steps + 1
            if nb < 0 or nb >= n or on_line:
                continue  # the scan's edge, or the wall runs on (e.g. seen at a grazing angle)
            if math.isfinite(r[nb]) and front > front_tol:
                continue  # the next beam hits something in front of the wall line
            ex, ey = ends[i, e, 0], ends[i, e, 1]
            if k != k0:
                pkx = ox + r[k] * math.cos(ang[k])
                pky = oy + r[k] * math.sin(ang[k])
                d = pkx * c_ + pky * s_ - rh
                ex, ey = pkx - d * c_, pky - d * s_
            jline[nj], jside[nj], jbeam[nj] = i, side, k
            jpt[nj, 0], jpt[nj, 1], jvar[nj] = ex, ey, _EDGE_VAR
            t_line = _ray_line(ox, oy, ang[nb], rh, al)
            if math.isfinite(t_line):
                qx = ox + t_line * math.cos(ang[nb])
                qy = oy + t_line * math.sin(ang[nb])
                gap = py_hypot(qx - ex, qy - ey)
                if gap < 0.5:  # the edge lies between the last hit and the next ray
                    jpt[nj, 0], jpt[nj, 1] = 0.5 * (ex + qx), 0.5 * (ey + qy)
                    jvar[nj] = gap * gap / 12.0
            nj += 1
    return jline[:nj], jside[:nj], jbeam[:nj], jpt[:nj], jvar[:nj]


# ---------------------------------------------------------------- a candidate doorway


@kernel
def _clear(
    r: np.ndarray, ang: np.ndarray, ox: float, oy: float, ax: float, ay: float, bx: float,
    by: float, front_tol: float, depth_min: float, min_through: int,
) -> bool:
    """True when the beams between the jambs ``a``, ``b`` pass through the segment ``ab``."""
    aa = math.atan2(ay - oy, ax - ox)
    ab = math.atan2(by - oy, bx - ox)
    lo, hi = (ab, aa) if ab < aa else (aa, ab)
    i0, i1 = _beams_between(ang, lo, hi)  # the beams strictly between the jambs
    if i1 <= i0:
        return False
    dx, dy = bx - ax, by - ay
    num = (ax - ox) * dy - (ay - oy) * dx
    through = 0
    for k in range(i0, i1):
        t = py_div(num, math.cos(ang[k]) * dy - math.sin(ang[k]) * dx)  # range to the door line
        rk = r[k]
        if rk < t - front_tol:  # nan and inf compare False: finite returns only
            return False
        if math.isinf(rk) or (math.isfinite(rk) and rk > t + depth_min):
            through += 1
    return through >= min_through


@kernel
def _add(
    rec: np.ndarray, disp: np.ndarray, nf: int, r: np.ndarray, ang: np.ndarray, ox: float,
    oy: float, ax: float, ay: float, cov_a: tuple[float, float, float], bx: float, by: float,
    cov_b: tuple[float, float, float], code: int, min_width: float, max_width: float,
    front_tol: float, depth_min: float, min_through: int,
) -> int:
    """Record the doorway between the jambs ``a`` and ``b`` (covariances ``(xx, xy, yy)``)
    as row ``nf`` of ``rec`` when it is wide enough, clear, and not a doorway already
    found; returns the new number of rows."""
    w = _norm(bx - ax, by - ay)
    if not (min_width <= w <= max_width):
        return nf
    if not _clear(r, ang, ox, oy, ax, ay, bx, by, front_tol, depth_min, min_through):
        return nf
    mx, my = 0.5 * (ax + bx), 0.5 * (ay + by)
    for d in range(nf):
        if _norm(rec[d, _MID] - mx, rec[d, _MID + 1] - my) < _MERGE_DIST:
            return nf
    row = rec[nf]
    row[_MID], row[_MID + 1], row[_WIDTH] = mx, my, w
    row[_COV] = 0.25 * (cov_a[0] + cov_b[0])
    row[_COV + 1] = row[_COV + 2] = 0.25 * (cov_a[1] + cov_b[1])
    row[_COV + 3] = 0.25 * (cov_a[2] + cov_b[2])
    # left jamb first: the one at the larger bearing from the laser
    if math.atan2(by - oy, bx - ox) > math.atan2(ay - oy, ax - ox):
        row[_JAMBS], row[_JAMBS + 1], row[_JAMBS + 2], row[_JAMBS + 3] = bx, by, ax, ay
    else:
        row[_JAMBS], row[_JAMBS + 1], row[_JAMBS + 2], row[_JAMBS + 3] = ax, ay, bx, by
    tx, ty = py_div(bx - ax, w), py_div(by - ay, w)
    nx, ny = ty, -tx
    if _dot(nx, ny, mx - ox, my - oy) < 0:
        nx, ny = -nx, -ny
    row[_NORMAL], row[_NORMAL + 1] = nx, ny
    disp[nf] = code
    return nf + 1


# ---------------------------------------------------------------- the abutting wall


@kernel
def _runs_on(
    pts: np.ndarray, bx: float, by: float, njx: float, njy: float, rho_j: float, dnx: float,
    dny: float, on_tol: float, continue_dist: float,
) -> bool:
    """Whether a return on the line (n_j, ρ_j) lies behind the door line (normal ``dn``)
    within ``continue_dist`` of ``b``: the wall runs on past the jamb."""
    one = pts.shape[0] == 1  # numpy's (1, 2) @ (2,) is a dot, not a dgemv
    for k in range(pts.shape[0]):
        px, py = pts[k, 0], pts[k, 1]
        qx, qy = px - bx, py - by
        pn = _dot(px, py, njx, njy) if one else _row(px, py, njx, njy)
        qd = _dot(qx, qy, dnx, dny) if one else _row(qx, qy, dnx, dny)
        if abs(pn - rho_j) <= on_tol and qd > 0.0 and math.hypot(qx, qy) <= continue_dist:
            return True
    return False


@kernel
def _wall_reaches(
    ends: np.ndarray, j: int, bx: float, by: float, dnx: float, dny: float, tjx: float,
    tjy: float, reach: float, extent_tol: float,
) -> tuple[bool, bool]:
    """``(reaches, covers)``: whether segment ``j`` reaches at least ``reach`` into the
    room from the door line through ``b`` (normal ``dn``, away from the chair), and
    whether it covers ``b`` along its tangent ``tj`` (to within ``extent_tol``)."""
    q0x, q0y = ends[j, 0, 0] - bx, ends[j, 0, 1] - by
    q1x, q1y = ends[j, 1, 0] - bx, ends[j, 1, 1] - by
    depth0, depth1 = _row(q0x, q0y, dnx, dny), _row(q1x, q1y, dnx, dny)
    s0, s1 = _row(q0x, q0y, tjx, tjy), _row(q1x, q1y, tjx, tjy)
    reaches = min(depth0, depth1) <= -reach
    covers = min(s0, s1) <= extent_tol and max(s0, s1) >= -extent_tol
    return reaches, covers


@kernel
def _abutting(
    rec: np.ndarray, disp: np.ndarray, nf: int, r: np.ndarray, ang: np.ndarray, ox: float,
    oy: float, pts: np.ndarray, rho: np.ndarray, alpha: np.ndarray, cov: np.ndarray,
    ends: np.ndarray, beams: np.ndarray, i: int, side: int, beam: int, jx: float, jy: float,
    jvar: float, min_width: float, max_width: float, depth_min: float, min_through: int,
    front_tol: float, on_tol: float, reach: float, extent_tol: float, continue_dist: float,
) -> int:
    """Case (b) for the jamb ``j`` (line ``i``, ``side``, ``beam``): a point within a wall
    where the extension of the jamb's wall meets it; returns the new number of rows."""
    e = 1 if side == 1 else 0
    ux, uy = ends[i, e, 0] - ends[i, 1 - e, 0], ends[i, e, 1] - ends[i, 1 - e, 1]
    nu = _norm(ux, uy)
    ux, uy = py_div(ux, nu), py_div(uy, nu)
    nix, niy = math.cos(alpha[i]), math.sin(alpha[i])
    for j in range(rho.size):
        if j == i:
            continue
        if side == 1 and beams[j, 0] <= beam:
            continue
        if side == -1 and beams[j, 1] >= beam:
            continue
        njx, njy = math.cos(alpha[j]), math.sin(alpha[j])
        den = njx * ux + njy * uy
        if abs(den) < _SIN30:
            continue
        dist = (rho[j] - (njx * jx + njy * jy)) / den
        if not (min_width <= dist <= max_width):
            continue
        bx, by = jx + dist * ux, jy + dist * uy
        # the wall j must reach into the room and run on through b: its segment covers b,
        # or returns on its line continue past the door line (a side wall seen at a
        # grazing angle breaks up into sparse points)
        tjx, tjy = -njy, njx
        dnx, dny = uy, -ux
        if _dot(dnx, dny, bx - ox, by - oy) < 0:
            dnx, dny = -dnx, -dny
        reaches, covers = _wall_reaches(ends, j, bx, by, dnx, dny, tjx, tjy, reach,
                                        extent_tol)
        if not reaches:
            continue
        if not covers and not _runs_on(pts, bx, by, njx, njy, rho[j], dnx, dny, on_tol,
                                       continue_dist):
            continue
        # covariance of b: across wall j from its line, along wall j from wall i
        vxx, vxy, vyy = _point_cov(cov[i, 0, 0], cov[i, 0, 1], cov[i, 1, 1], alpha[i], bx, by,
                                   0.0)
        s_ = abs(_dot(nix, niy, tjx, tjy))
        along = _dot(_dot(nix, niy, vxx, vxy), _dot(nix, niy, vxy, vyy), nix, niy)
        m = max(s_, 0.3)
        along = along / (m * m)  # CPython's ``** 2`` is libm's pow: at most 1 ulp apart
        cov_b = _point_cov(cov[j, 0, 0], cov[j, 0, 1], cov[j, 1, 1], alpha[j], bx, by, along)
        cov_a = _point_cov(cov[i, 0, 0], cov[i, 0, 1], cov[i, 1, 1], alpha[i], jx, jy, jvar)
        left = math.atan2(by - oy, bx - ox) > math.atan2(jy - oy, jx - ox)
        nf = _add(rec, disp, nf, r, ang, ox, oy, jx, jy, cov_a, bx, by, cov_b,
                  1 if left else 2, min_width, max_width, front_tol, depth_min, min_through)
    return nf


# ---------------------------------------------------------------- the scan


@kernel
def _detect(
    r: np.ndarray, ang: np.ndarray, ox: float, oy: float, xy: np.ndarray, valid: np.ndarray,
    rho: np.ndarray, alpha: np.ndarray, cov: np.ndarray, ends: np.ndarray, beams: np.ndarray,
    min_width: float, max_width: float, min_wall: float, min_wall_abutting: float,
    depth_min: float, min_through: int, front_tol: float, on_tol: float, reach: float,
    extent_tol: float, continue_dist: float,
):
    """Every doorway of one scan, closest first: ``(rec, disp)`` with one row of ``rec``
    per doorway (midpoint, width, covariance, jambs, normal; ``_MID`` … ``_NORMAL``) and
    its disposition code (``_DISPOSITIONS``)."""
    jl, js, jk, jp, jv = _jambs(r, ang, ox, oy, xy, rho, alpha, ends, beams, min_wall, on_tol,
                                front_tol)
    nj, m = jl.size, rho.size
    cap = nj * (nj + m) + 1  # at most one doorway per candidate pair
    rec = np.empty((cap, _NREC))
    disp = np.empty(cap, np.int64)
    nf = np.int64(0)  # not a literal 0: one specialisation of _add and _abutting
    middle = np.int64(0)
    # (a) two wall ends facing each other across the gap
    for a in range(nj):
        if js[a] != 1:
            continue
        ia = jl[a]
        cov_a = _point_cov(cov[ia, 0, 0], cov[ia, 0, 1], cov[ia, 1, 1], alpha[ia], jp[a, 0],
                           jp[a, 1], jv[a])
        for b in range(nj):
            if js[b] != -1 or jk[b] <= jk[a] or jl[b] == ia:
                continue
            gap = py_hypot(jp[b, 0] - jp[a, 0], jp[b, 1] - jp[a, 1])
            if not (min_width <= gap <= max_width):
                continue
            ib = jl[b]
            cov_b = _point_cov(cov[ib, 0, 0], cov[ib, 0, 1], cov[ib, 1, 1], alpha[ib],
                               jp[b, 0], jp[b, 1], jv[b])
            nf = _add(rec, disp, nf, r, ang, ox, oy, jp[a, 0], jp[a, 1], cov_a, jp[b, 0],
                      jp[b, 1], cov_b, middle, min_width, max_width, front_tol, depth_min,
                      min_through)
    # (b) a wall end and a point within a wall that reaches into the room
    nv = 0
    for k in range(valid.size):
        nv += 1 if valid[k] else 0
    pts = np.empty((nv, 2))
    nv = 0
    for k in range(valid.size):
        if valid[k]:
            pts[nv, 0], pts[nv, 1] = xy[k, 0], xy[k, 1]
            nv += 1
    for a in range(nj):
        i = jl[a]
        if math.hypot(ends[i, 1, 0] - ends[i, 0, 0],
                      ends[i, 1, 1] - ends[i, 0, 1]) < min_wall_abutting:
            continue
        nf = _abutting(rec, disp, nf, r, ang, ox, oy, pts, rho, alpha, cov, ends, beams, i,
                       js[a], jk[a], jp[a, 0], jp[a, 1], jv[a], min_width, max_width,
                       depth_min, min_through, front_tol, on_tol, reach, extent_tol,
                       continue_dist)
    # closest first (a stable insertion sort, as Python's sort)
    key = np.empty(nf)
    order = np.empty(nf, np.int64)
    for d in range(nf):
        key[d] = _norm(rec[d, _MID] - ox, rec[d, _MID + 1] - oy)
        order[d] = d
        q = d
        while q > 0 and key[order[q - 1]] > key[d]:
            order[q] = order[q - 1]
            q -= 1
        order[q] = d
    return rec[order], disp[order]
