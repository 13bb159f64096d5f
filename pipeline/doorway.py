"""Doorway detection from one scan and its features (paper §II-B, Fig. 3).

An open doorway is a gap in a wall that the chair can drive through. Candidates come from
the line segments of :func:`pipeline.features.extract` (adaptive clustering, ref. [14]):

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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pipeline.features import Features
from twin.observation import Scan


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


def _point_cov(rho_cov: np.ndarray, alpha: float, p: np.ndarray, along_var: float):
    """Covariance of a point on a line: across from (ρ, α), along from ``along_var``."""
    c, s = math.cos(alpha), math.sin(alpha)  # normal n = (c, s), tangent t = (−s, c)
    st = c * float(p[1]) - s * float(p[0])
    (c00, c01), (_, c11) = np.asarray(rho_cov, float).tolist()
    var_n = c00 - 2 * st * c01 + st * st * c11
    # var_n n nᵀ + along_var t tᵀ
    xy = (var_n - along_var) * c * s
    return np.array(((var_n * c * c + along_var * s * s, xy),
                     (xy, var_n * s * s + along_var * c * c)))


def _ray_line(o: np.ndarray, ang: float, rho: float, alpha: float) -> float:
    """Range along the ray from ``o`` at angle ``ang`` to the line (ρ, α); inf if none."""
    c = math.cos(ang - alpha)
    if abs(c) < 1e-9:
        return math.inf
    t = (rho - o[0] * math.cos(alpha) - o[1] * math.sin(alpha)) / c
    return t if t > 0 else math.inf


@dataclass
class _Jamb:
    line: int
    side: int  # +1: the segment's left end (gap at higher beams), -1: its right end
    beam: int  # last beam on the wall
    point: np.ndarray
    along_var: float


def _jambs(scan: Scan, f: Features, p: DoorParams) -> list[_Jamb]:
    """Wall ends at depth discontinuities (see module docstring).

    A walk over a few beams per segment end: plain Python floats (numpy's per-element
    indexing would cost more than the arithmetic).
    """
    r = np.asarray(scan.ranges, float).tolist()
    ang = np.asarray(scan.angles, float).tolist()
    n = len(r)
    ox, oy = float(f.origin[0]), float(f.origin[1])
    out = []
    xy = np.where(np.isfinite(f.xy), f.xy, 0.0).tolist()
    lengths = f.lengths().tolist()
    beams = np.asarray(f.beams).tolist()
    ends = np.asarray(f.endpoints, float).tolist()
    rhos, alphas = f.rho.tolist(), f.alpha.tolist()
    isfinite = math.isfinite
    for i in range(f.n_lines):
        if lengths[i] < p.min_wall:
            continue
        rho, al = rhos[i], alphas[i]
        c_, s_ = math.cos(al), math.sin(al)
        for side, k0, end in ((-1, beams[i][0], ends[i][0]), (+1, beams[i][1], ends[i][1])):
            # walk past beams that still lie on the wall line (points the segment dropped)
            k = k0
            nb = k + side
            steps = 0
            on_line = False
            front = 0.0  # distance of the next return in front of the wall line
            while 0 <= nb < n:
                if not isfinite(r[nb]):
                    on_line = False
                    break
                # perpendicular offsets: at grazing incidence ranges along the ray say little
                front = rho - (xy[nb][0] * c_ + xy[nb][1] * s_)
                on_line = -p.on_tol <= front <= p.front_tol
                if not on_line or steps == 3:
                    break
                k, nb, steps = nb, nb + side, steps + 1
            if nb < 0 or nb >= n or on_line:
                continue  # the scan's edge, or the wall runs on (e.g. seen at a grazing angle)
            if isfinite(r[nb]) and front > p.front_tol:
                continue  # the next beam hits something in front of the wall line
            ex, ey = end
            if k != k0:
                pkx = ox + r[k] * math.cos(ang[k])
                pky = oy + r[k] * math.sin(ang[k])
                e = pkx * c_ + pky * s_ - rho
                ex, ey = pkx - e * c_, pky - e * s_
            t_line = _ray_line((ox, oy), ang[nb], rho, al)
            if isfinite(t_line):
                qx = ox + t_line * math.cos(ang[nb])
                qy = oy + t_line * math.sin(ang[nb])
                gap = math.hypot(qx - ex, qy - ey)
                if gap < 0.5:
                    out.append(_Jamb(i, side, k, np.array((0.5 * (ex + qx), 0.5 * (ey + qy))),
                                     gap * gap / 12.0))
                    continue
            out.append(_Jamb(i, side, k, np.array((ex, ey)), 0.05**2))
    return out


def _clear(scan: Scan, f: Features, a: np.ndarray, b: np.ndarray, p: DoorParams) -> bool:
    """True when the beams between the jambs pass through the segment ``ab``."""
    o = f.origin
    ang = np.asarray(scan.angles, float)
    aa = math.atan2(a[1] - o[1], a[0] - o[0])
    ab = math.atan2(b[1] - o[1], b[0] - o[0])
    lo, hi = min(aa, ab), max(aa, ab)
    # beam angles increase (right to left): the beams strictly between the jambs
    i0, i1 = np.searchsorted(ang, lo, side="right"), np.searchsorted(ang, hi, side="left")
    if i1 <= i0:
        return False
    d = b - a
    # range along each ray to the door line
    ang_s = ang[i0:i1]
    w = a - o
    den = np.cos(ang_s) * d[1] - np.sin(ang_s) * d[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[0] * d[1] - w[1] * d[0]) / den
    rs = np.asarray(scan.ranges, float)[i0:i1]
    with np.errstate(invalid="ignore"):
        if np.any(rs < t - p.front_tol):  # nan and inf compare False: finite returns only
            return False
        through = np.count_nonzero(np.isinf(rs) | (np.isfinite(rs) & (rs > t + p.depth_min)))
    return int(through) >= p.min_through


def detect_all(scan: Scan, f: Features, params: DoorParams | None = None) -> list[Doorway]:
    """Every doorway in the scan, closest first (paper §II-B, Fig. 3)."""
    p = params or DoorParams()
    jambs = _jambs(scan, f, p)
    o = f.origin
    found: list[Doorway] = []

    def add(ja: _Jamb, b: np.ndarray, cov_b: np.ndarray, disp: str) -> None:
        a = ja.point
        w = float(np.linalg.norm(b - a))
        if not (p.min_width <= w <= p.max_width):
            return
        if not _clear(scan, f, a, b, p):
            return
        mid = 0.5 * (a + b)
        for d in found:
            if np.linalg.norm(d.midpoint - mid) < 0.3:
                return
        cov_a = _point_cov(f.line_cov[ja.line], float(f.alpha[ja.line]), a, ja.along_var)
        # left jamb first: the one at the larger bearing from the laser
        ba = math.atan2(a[1] - o[1], a[0] - o[0])
        bb = math.atan2(b[1] - o[1], b[0] - o[0])
        jj = np.array([b, a]) if bb > ba else np.array([a, b])
        tvec = (b - a) / w
        nrm = np.array([tvec[1], -tvec[0]])
        if nrm @ (mid - o) < 0:
            nrm = -nrm
        found.append(Doorway(mid, w, 0.25 * (cov_a + cov_b), disp, jj, nrm))

    # (a) two wall ends facing each other across the gap
    for ja in jambs:
        if ja.side != +1:
            continue
        for jb in jambs:
            if jb.side != -1 or jb.beam <= ja.beam or jb.line == ja.line:
                continue
            gap = math.hypot(*(jb.point - ja.point).tolist())
            if not (p.min_width <= gap <= p.max_width):
                continue
            cov_b = _point_cov(f.line_cov[jb.line], float(f.alpha[jb.line]), jb.point,
                               jb.along_var)
            add(ja, jb.point, cov_b, "middle")
    # (b) a wall end and a point within a wall that reaches into the room; the cheap
    # tests first, in plain floats
    pts = f.xy[f.valid]
    lengths = f.lengths().tolist()
    beams = np.asarray(f.beams).tolist()
    rhos, alphas = f.rho.tolist(), f.alpha.tolist()
    normals = [(math.cos(a), math.sin(a)) for a in alphas]
    sin30 = math.sin(math.radians(30.0))
    for ja in jambs:
        i = ja.line
        if lengths[i] < p.min_wall_abutting:
            continue
        e = f.endpoints[i]
        u = (e[1] - e[0]) if ja.side == +1 else (e[0] - e[1])
        ux, uy = (float(v) for v in u / np.linalg.norm(u))
        jx, jy = float(ja.point[0]), float(ja.point[1])
        for j in range(f.n_lines):
            if j == i:
                continue
            if ja.side == +1 and beams[j][0] <= ja.beam:
                continue
            if ja.side == -1 and beams[j][1] >= ja.beam:
                continue
            njx, njy = normals[j]
            den = njx * ux + njy * uy
            if abs(den) < sin30:
                continue
            dist = (rhos[j] - (njx * jx + njy * jy)) / den
            if not (p.min_width <= dist <= p.max_width):
                continue
            u_ = np.array((ux, uy))
            nj = np.array((njx, njy))
            b = ja.point + dist * u_
            # the wall j must reach into the room and run on through b: its segment
            # covers b, or returns on its line continue past the door line (a side wall
            # seen at a grazing angle breaks up into sparse points)
            tj = np.array([-nj[1], nj[0]])
            door_n = np.array([u_[1], -u_[0]])
            if door_n @ (b - o) < 0:
                door_n = -door_n
            depth = (f.endpoints[j] - b) @ door_n  # negative: on the chair's side
            if depth.min() > -p.reach:
                continue
            s = (f.endpoints[j] - b) @ tj
            if not (s.min() <= p.extent_tol and s.max() >= -p.extent_tol):
                q = pts - b
                on = np.abs(pts @ nj - rhos[j]) <= p.on_tol
                past = (q @ door_n > 0.0) & (np.hypot(q[:, 0], q[:, 1]) <= p.continue_dist)
                if not np.any(on & past):
                    continue
            # covariance of b: across wall j from its line, along wall j from wall i
            var_i = _point_cov(f.line_cov[i], alphas[i], b, 0.0)
            ni = np.array(normals[i])
            s_ = abs(float(ni @ tj))
            along = float(ni @ var_i @ ni) / max(s_, 0.3) ** 2
            cov_b = _point_cov(f.line_cov[j], alphas[j], b, along)
            bb = math.atan2(b[1] - o[1], b[0] - o[0])
            ba = math.atan2(ja.point[1] - o[1], ja.point[0] - o[0])
            add(ja, b, cov_b, "left" if bb > ba else "right")
    found.sort(key=lambda d: float(np.linalg.norm(d.midpoint - o)))
    return found


def detect(scan: Scan, f: Features, params: DoorParams | None = None) -> Doorway | None:
    """The closest doorway in the scan, or ``None`` (paper §II-B)."""
    doors = detect_all(scan, f, params)
    return doors[0] if doors else None
