"""Doorway detection from one scan and its features (paper §II-B, Fig. 3).

The paper finds possible doorways by adaptive clustering of the scan (ref. [14]) and
accepts one when "the features — lines and corners — surrounding the doorway" match one
of three dispositions: to the left of the chair, in the middle of a wall, to the right
(Fig. 3); the doorway is represented by its middle point with a covariance. A doorway is
an opening the chair fits through *between two wall segments*. Each part of that
sentence is a geometric test here, on the lines of
:func:`pipeline.perception.features.extract`, so that furniture, niches and openings that
are not doors are not taken for doors.

**Jambs.** A jamb ``A`` is the end of a wall segment (at least ``min_wall`` long) at a
depth discontinuity: past beams still on the wall line, the next beam has no return or a
return *behind* the wall line (dropouts, ``nan``, are skipped: they say nothing). A beam
that hits something in front of the wall line makes the end an occlusion edge — the wall
runs on behind whatever hides it — and no jamb. The true edge lies between the last hit
and the next beam's ray, so ``A`` is put half way between them on the wall line.

**The middle disposition (Fig. 3b): two jambs of one wall.** The facing ends ``A``, ``B``
of two segments, with both segments on *one wall line*: nearly parallel (within
``collinear_angle``) and each jamb within ``collinear_dist`` — plus three standard
deviations of the other line's position there, from its (ρ, α) covariance — of the other's
line. Two faces at different depths (a box and the wall behind it, two pieces of
furniture) are not a wall with a gap in it. Facing ends of two walls at 30° or more to
each other make a doorway at a *corner* when one wall's line runs on to the other wall's
end (``B`` within ``collinear_dist`` of ``A``'s line): the door in that wall, flush with a
side wall that ends there; it is ``left`` or ``right`` like those below.

**Left and right (Fig. 3a, 3c): a jamb and a side wall.** The wall of a jamb ``A``,
extended across the gap, meets a side wall ``j`` at ``B``; ``j`` must reach at least
``reach`` into the room from the door line, be seen at ``B`` (its segment covers ``B``, or
returns on its line lie within ``cover_dist`` of ``B`` on the room side) and *run on
behind the door line* (a return on its line at least ``side_behind`` behind it, within
``continue_dist`` of ``B``): the side wall continues into the space beyond the door. The
disposition is ``left`` when ``B`` is on the chair's left of ``A``, else ``right``.

**Wall segments, not furniture.** A face of something standing in the room looks like a
wall segment, but its far end is free: past it the room goes on behind its line. A
segment's end *bounds the room* (:func:`_bounded_end`) when the extractor found a concave
corner there (a convex one is the corner of an object); or the next valid beam past it is
on or in front of its line (a concave corner the extractor missed, or something hiding the
rest of the wall), has no return, or steps back less than ``step_back`` onto a parallel
face (a niche or a pilaster); or the segment runs out of the field of view and is at
least ``edge_min_length`` long; or, a free end after all, the same wall line resumes
within ``wall_gap`` (another segment collinear with it: an opening in the wall). The wall
of a left or right doorway's jamb must bound the room at its far end; of the two walls of
a middle doorway, at least one (a stub of wall between two doors has free ends on both
sides only when both doors lie open next to it, and then the other wall bounds).

**An opening the chair fits through** (:func:`_clear`). The width lies in
``[chair_width + margin, max_width]`` (narrower: the chair does not fit; wider: a corridor
or a missing wall). The beams strictly between the jambs' bearings must show the opening:
no return in front of the door line (beyond ``front_tol``); at least ``min_through`` beams
through it (no return, or one at least ``depth_min`` behind); no two returns *on* the door
line inside the opening (within ``on_door_line``: the wall runs on across it); and *free
space behind it*: when every return seen through the opening — but those on the lines of
its jambs' sides (within ``closed_margin``: a reveal, or a side wall running on behind
the door line) — is less than ``closed_depth`` behind the door line and no beam through it
goes without a return, the space behind is closed — a niche, or the gap between two
cabinets with the wall behind them — and not a door. Beams that cross the door line at
less than 30° are left out of this count: along them depth says little (a door in a
corridor's wall, seen along the corridor).

**Representation.** The doorway is its middle point with covariance ``(Σ_A + Σ_B)/4``,
each jamb's covariance from its wall line's (ρ, α) covariance across the wall and from the
edge quantisation (uniform over the gap between the last hit and the next ray) along it.
Everything is in the chair frame; nothing here reads ground truth. One scan cannot tell
every piece of furniture from a wall (a cabinet seen end-on at the edge of the field of
view, a bed a door's width from a wall); a doorway the pipeline acts on is confirmed over
several scans (:mod:`pipeline.perception.door_confirmation`).

Implementation: the per-scan work runs in kernels (``@kernel``, :mod:`pipeline.kernels`)
in the second half of this module, because in Python and numpy each of its small steps
(a few beams walked per wall end, a few dozen candidate pairs, each a handful of 2-vector
products) costs a call (≈1 µs) for a few flops: :func:`detect_all` makes one compiled call,
:func:`_detect` (the jambs :func:`_jambs`, the middle disposition in its loop over jamb
pairs, left and right in :func:`_abutting`, each candidate through :func:`_add` and
:func:`_clear`, then closest first), ≈0.02 ms a scan. The kernels read the scan, the lines
and the settings as three records (:class:`_Beams`, :class:`_Lines`, :class:`_Limits`) and
write one row of an array per doorway (:class:`_Found`), from which the wrapper builds the
:class:`Doorway` records.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from wheelchair_twin.pipeline.geometry import distance
from wheelchair_twin.pipeline.kernels import as_f64, kernel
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
            a side wall (Fig. 3a, 3c) (m).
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
        cover_dist: otherwise, a return on the abutting wall's line within this of the
            jamb, on the room side, shows the wall there (m).
        side_behind: the abutting wall runs on behind the door line: a return on its line
            at least this far behind it (m) …
        continue_dist: … and at most this far from the jamb (m).
        collinear_dist: the two jambs of a middle doorway lie within this of each other's
            wall line (m) …
        collinear_angle: … and the two lines are parallel to within this (rad).
        closed_depth: returns behind the opening all closer than this to the door line
            (and none missing) make it a closed recess, not a door (m) …
        closed_margin: … counting the returns farther than this from the lines of the
            jambs' sides (m).
        on_door_line: a return less than this behind the door line, inside the opening,
            is on it (m).
        step_back: a wall end that steps back by less than this onto a parallel face is
            not a free end (a niche, a pilaster) (m).
        edge_min_length: a segment that runs out of the field of view bounds the room when
            at least this long (m).
        wall_gap: a free end still bounds the room when the wall line resumes within this
            (m).
        max_nan_skip: most consecutive dropouts skipped when looking past a wall's end.
    """

    chair_width: float = 0.62
    margin: float = 0.1
    max_width: float = 1.3
    min_wall: float = 0.25
    min_wall_abutting: float = 0.25
    depth_min: float = 0.3
    min_through: int = 1
    front_tol: float = 0.04
    on_tol: float = 0.025
    reach: float = 0.3
    extent_tol: float = 0.25
    cover_dist: float = 0.5
    side_behind: float = 0.2
    continue_dist: float = 1.5
    collinear_dist: float = 0.08
    collinear_angle: float = math.radians(10.0)
    closed_depth: float = 0.9
    closed_margin: float = 0.06
    on_door_line: float = 0.06
    step_back: float = 0.28
    edge_min_length: float = 0.6
    wall_gap: float = 3.0
    max_nan_skip: int = 3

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


class _Beams(NamedTuple):
    """The scan as the kernels read it (chair frame)."""

    r: np.ndarray  # (n,) ranges (REP 117: inf no return, nan a dropout)
    ang: np.ndarray  # (n,) beam angles, increasing (right to left)
    ox: float  # the laser origin
    oy: float
    xy: np.ndarray  # (n, 2) the returns, nan where not valid (Features.xy)
    valid: np.ndarray  # (n,) which beams are valid returns


class _Lines(NamedTuple):
    """The scan's lines and corners as :func:`_detect` receives them (:class:`Features`)."""

    rho: np.ndarray  # (m,) ρ
    alpha: np.ndarray  # (m,) α
    cov: np.ndarray  # (m, 2, 2) covariance of (ρ, α)
    ends: np.ndarray  # (m, 2, 2) end points, in scan order
    beams: np.ndarray  # (m, 2) first and last beam
    corner_lines: np.ndarray  # (c, 2) the two lines of each corner
    convex: np.ndarray  # (c,) whether it is convex


class _Walls(NamedTuple):
    """The scan's lines as the kernels read them."""

    rho: np.ndarray  # (m,) ρ
    alpha: np.ndarray  # (m,) α
    cov: np.ndarray  # (m, 2, 2) covariance of (ρ, α)
    ends: np.ndarray  # (m, 2, 2) end points, in scan order
    beams: np.ndarray  # (m, 2) first and last beam
    corner: np.ndarray  # (m, 2) at each end: 0 no corner, 1 a concave one, 2 a convex one


class _Limits(NamedTuple):
    """The thresholds of :class:`DoorParams` (``min_width`` the chair width + margin)."""

    min_width: float
    max_width: float
    min_wall: float
    min_wall_abutting: float
    depth_min: float
    min_through: int
    front_tol: float
    on_tol: float
    reach: float
    extent_tol: float
    cover_dist: float
    side_behind: float
    continue_dist: float
    collinear_dist: float
    collinear_sin: float  # sin(collinear_angle)
    closed_depth: float
    closed_margin: float
    on_door_line: float
    step_back: float
    edge_min_length: float
    wall_gap: float
    max_nan_skip: int

    @staticmethod
    def of(p: DoorParams) -> _Limits:
        return _Limits(float(p.min_width), float(p.max_width), float(p.min_wall),
                       float(p.min_wall_abutting), float(p.depth_min), int(p.min_through),
                       float(p.front_tol), float(p.on_tol), float(p.reach),
                       float(p.extent_tol), float(p.cover_dist), float(p.side_behind),
                       float(p.continue_dist), float(p.collinear_dist),
                       float(math.sin(p.collinear_angle)), float(p.closed_depth),
                       float(p.closed_margin), float(p.on_door_line), float(p.step_back),
                       float(p.edge_min_length), float(p.wall_gap), int(p.max_nan_skip))


class _Jambs(NamedTuple):
    """The jambs of a scan (:func:`_jambs`), one entry each."""

    line: np.ndarray  # the wall's line index
    side: np.ndarray  # +1 for a segment's left end (gap at higher beams), −1 its right end
    beam: np.ndarray  # the last beam on the wall
    pt: np.ndarray  # (k, 2) the jamb point
    var: np.ndarray  # its variance along the wall (edge quantisation)


class _Found(NamedTuple):
    """The doorways found so far: one row of ``rec`` each (``_MID`` … ``_NORMAL``) and its
    disposition code (``_DISPOSITIONS``) in ``disp``."""

    rec: np.ndarray
    disp: np.ndarray


def detect_all(scan: Scan, f: Features, params: DoorParams | None = None) -> list[Doorway]:
    """Every doorway in the scan, closest first (paper §II-B, Fig. 3)."""
    sc = _Beams(as_f64(scan.ranges), as_f64(scan.angles), float(f.origin[0]),
                float(f.origin[1]), as_f64(f.xy), np.ascontiguousarray(f.valid, np.bool_))
    walls = _Lines(as_f64(f.rho), as_f64(f.alpha), as_f64(f.line_cov), as_f64(f.endpoints),
                   np.ascontiguousarray(f.beams, np.int64),
                   np.ascontiguousarray(f.corner_lines, np.int64),
                   np.ascontiguousarray(f.convex, np.bool_))
    rec, disp = _detect(tuple(sc), tuple(walls), _limits(params or _DEFAULT_PARAMS))
    return [
        Doorway(rec[k, _MID:_WIDTH], float(rec[k, _WIDTH]), rec[k, _COV:_JAMBS].reshape(2, 2),
                _DISPOSITIONS[d], rec[k, _JAMBS:_NORMAL].reshape(2, 2), rec[k, _NORMAL:_NREC])
        for k, d in enumerate(disp.tolist())
    ]


@lru_cache(maxsize=16)
def _limits(p: DoorParams) -> tuple:
    """:class:`_Limits` of ``p`` as the plain tuple :func:`_detect` takes."""
    return tuple(_Limits.of(p))


def detect(scan: Scan, f: Features, params: DoorParams | None = None) -> Doorway | None:
    """The closest doorway in the scan, or ``None`` (paper §II-B)."""
    doors = detect_all(scan, f, params)
    return doors[0] if doors else None


# ---------------------------------------------------------------- small helpers (kernels)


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
def _line_point_cov(w: _Walls, i: int, px: float, py: float,
                    along_var: float) -> tuple[float, float, float]:
    """:func:`_point_cov` of the point ``p`` on line ``i``."""
    return _point_cov(w.cov[i, 0, 0], w.cov[i, 0, 1], w.cov[i, 1, 1], w.alpha[i], px, py,
                      along_var)


@kernel
def _ray_line(ox: float, oy: float, ang: float, rho: float, alpha: float) -> float:
    """Range along the ray from ``o`` at angle ``ang`` to the line (ρ, α); inf if none."""
    c = math.cos(ang - alpha)
    if abs(c) < 1e-9:
        return math.inf
    t = (rho - ox * math.cos(alpha) - oy * math.sin(alpha)) / c
    return t if t > 0 else math.inf


@kernel
def _length(w: _Walls, i: int) -> float:
    """Length of wall segment ``i``."""
    return distance(w.ends[i, 1, 0] - w.ends[i, 0, 0], w.ends[i, 1, 1] - w.ends[i, 0, 1])


# ---------------------------------------------------------------- jambs


@kernel
def _jambs(sc: _Beams, w: _Walls, lim: _Limits) -> _Jambs:
    """Wall ends at depth discontinuities (module docstring), one entry of :class:`_Jambs`
    each."""
    r, ang, ox, oy, xy = sc.r, sc.ang, sc.ox, sc.oy, sc.xy
    on_tol, front_tol = lim.on_tol, lim.front_tol
    n, m = r.size, w.rho.size
    jline = np.empty(2 * m, np.int64)
    jside = np.empty(2 * m, np.int64)
    jbeam = np.empty(2 * m, np.int64)
    jpt = np.empty((2 * m, 2))
    jvar = np.empty(2 * m)
    nj = 0
    for i in range(m):
        if _length(w, i) < lim.min_wall:
            continue
        rh, al = w.rho[i], w.alpha[i]
        c_, s_ = math.cos(al), math.sin(al)
        for e in range(2):
            side = 2 * e - 1
            k0 = w.beams[i, e]
            # walk past beams that still lie on the wall line (points the segment dropped)
            k = k0
            nb = k + side
            steps = 0
            on_line = False
            front = 0.0  # distance of the next return in front of the wall line
            nans = 0
            while 0 <= nb < n:
                if math.isnan(r[nb]) and nans < lim.max_nan_skip:
                    nans += 1  # a dropout says nothing: look at the next beam
                    nb += side
                    continue
                if not math.isfinite(r[nb]):
                    on_line = False
                    break
                nans = 0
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
            ex, ey = w.ends[i, e, 0], w.ends[i, e, 1]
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
                gap = distance(qx - ex, qy - ey)
                if gap < 0.5:  # the edge lies between the last hit and the next ray
                    jpt[nj, 0], jpt[nj, 1] = 0.5 * (ex + qx), 0.5 * (ey + qy)
                    jvar[nj] = gap * gap / 12.0
            nj += 1
    return _Jambs(jline[:nj], jside[:nj], jbeam[:nj], jpt[:nj], jvar[:nj])


# ---------------------------------------------------------------- a candidate doorway


@kernel
def _collinear(w: _Walls, lim: _Limits, i: int, j: int, ax: float, ay: float, bx: float,
               by: float) -> bool:
    """Whether the walls ``i`` (carrying jamb ``a``) and ``j`` (jamb ``b``) are one wall:
    nearly parallel, and each jamb within ``collinear_dist`` (plus three standard
    deviations of the other line's position there) of the other's line."""
    ci, si = math.cos(w.alpha[i]), math.sin(w.alpha[i])
    cj, sj = math.cos(w.alpha[j]), math.sin(w.alpha[j])
    if ci * cj + si * sj <= 0.0 or abs(ci * sj - si * cj) > lim.collinear_sin:
        return False
    return abs(bx * ci + by * si - w.rho[i]) <= lim.collinear_dist + 3.0 * _across(w, i, bx, by) \
        and abs(ax * cj + ay * sj - w.rho[j]) <= lim.collinear_dist + 3.0 * _across(w, j, ax, ay)


@kernel
def _across(w: _Walls, i: int, px: float, py: float) -> float:
    """Standard deviation of the position of line ``i`` across itself at the point ``p``
    (from its (ρ, α) covariance)."""
    c, s = math.cos(w.alpha[i]), math.sin(w.alpha[i])
    st = c * py - s * px
    return math.sqrt(max(w.cov[i, 0, 0] - 2.0 * st * w.cov[i, 0, 1] + st * st * w.cov[i, 1, 1],
                         0.0))


@kernel
def _clear(sc: _Beams, lim: _Limits, ax: float, ay: float, bx: float, by: float) -> bool:
    """True when the beams strictly between the jambs ``a``, ``b`` show an opening the
    chair can drive through (module docstring): nothing in front of the segment ``ab``,
    at least ``min_through`` beams through it, the wall not running on across it, and
    free space behind it."""
    r, ang, ox, oy = sc.r, sc.ang, sc.ox, sc.oy
    aa = math.atan2(ay - oy, ax - ox)
    ab = math.atan2(by - oy, bx - ox)
    lo, hi = (ab, aa) if ab < aa else (aa, ab)
    # the beams strictly between the jambs' bearings
    i0 = np.searchsorted(ang, lo, side="right")
    i1 = np.searchsorted(ang, hi, side="left")
    if i1 <= i0:
        return False
    dx, dy = bx - ax, by - ay
    num = (ax - ox) * dy - (ay - oy) * dx
    w = distance(dx, dy)
    tx, ty = dx / w, dy / w
    nx, ny = ty, -tx  # the door line's normal, away from the laser
    if nx * (ax - ox) + ny * (ay - oy) < 0.0:
        nx, ny = -nx, -ny
    through = 0
    behind = 0  # returns behind the opening, but not on its jambs' sides
    on_line = 0  # of those, returns on the door line
    deepest = 0.0
    open_beam = False
    for k in range(i0, i1):
        den = math.cos(ang[k]) * dy - math.sin(ang[k]) * dx
        if den == 0.0:  # a beam parallel to the door line does not cross it
            continue
        t = num / den  # range to the door line
        rk = r[k]
        if rk < t - lim.front_tol:  # nan and inf compare False: finite returns only
            return False
        if math.isinf(rk):
            through += 1
            open_beam = True
        elif math.isfinite(rk):
            if rk > t + lim.depth_min:
                through += 1
            px = ox + rk * math.cos(ang[k]) - ax
            py = oy + rk * math.sin(ang[k]) - ay
            s = px * tx + py * ty
            depth = px * nx + py * ny
            # on the lines of the jambs' sides: a reveal, or a side wall running on; and a
            # beam crossing the door line at a grazing angle says little of the depth
            side = abs(s) < lim.closed_margin or abs(s - w) < lim.closed_margin
            steep = abs(math.cos(ang[k]) * nx + math.sin(ang[k]) * ny) >= _SIN30
            if not side and steep:
                behind += 1
                deepest = max(deepest, depth)
                if depth <= lim.on_door_line and 0.0 < s < w:
                    on_line += 1
    if on_line >= 2:
        return False  # the wall runs on across the opening
    if not open_beam and behind >= 2 and deepest < lim.closed_depth:
        return False  # a recess, or the gap between furniture and the wall behind it
    return through >= lim.min_through


@kernel
def _add(
    found: _Found, nf: int, sc: _Beams, lim: _Limits, ax: float, ay: float,
    cov_a: tuple[float, float, float], bx: float, by: float,
    cov_b: tuple[float, float, float], code: int,
) -> int:
    """Record the doorway between the jambs ``a`` and ``b`` (covariances ``(xx, xy, yy)``)
    as row ``nf`` of ``found`` when it is wide enough, clear, and not a doorway already
    found; returns the new number of rows."""
    ox, oy = sc.ox, sc.oy
    w = distance(bx - ax, by - ay)
    if not (lim.min_width <= w <= lim.max_width) or w == 0.0:
        return nf
    if not _clear(sc, lim, ax, ay, bx, by):
        return nf
    rec = found.rec
    mx, my = 0.5 * (ax + bx), 0.5 * (ay + by)
    for d in range(nf):
        if distance(rec[d, _MID] - mx, rec[d, _MID + 1] - my) < _MERGE_DIST:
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
    tx, ty = (bx - ax) / w, (by - ay) / w
    nx, ny = ty, -tx
    if nx * (mx - ox) + ny * (my - oy) < 0:  # pointing away from the chair
        nx, ny = -nx, -ny
    row[_NORMAL], row[_NORMAL + 1] = nx, ny
    found.disp[nf] = code
    return nf + 1


# ---------------------------------------------------------------- walls and side walls


@kernel
def _bounded_end(sc: _Beams, w: _Walls, lim: _Limits, i: int, e: int) -> bool:
    """Whether the end ``e`` of segment ``i`` is the end of a wall that bounds the room
    rather than the free end of something standing in it (module docstring, "Wall
    segments, not furniture")."""
    if w.corner[i, e] != 0:
        return w.corner[i, e] == 1
    side = 2 * e - 1
    n = sc.r.size
    c, s = math.cos(w.alpha[i]), math.sin(w.alpha[i])
    nb = w.beams[i, e] + side
    nans = 0
    steps = 0
    off = 0.0  # of the first return past the end off the line, > 0 behind it
    while 0 <= nb < n:
        if math.isnan(sc.r[nb]) and nans < lim.max_nan_skip:
            nb += side  # a dropout says nothing
            nans += 1
            continue
        if not math.isfinite(sc.r[nb]):
            return True  # no return: nothing seen past the wall
        nans = 0
        off = sc.xy[nb, 0] * c + sc.xy[nb, 1] * s - w.rho[i]
        if off < -lim.front_tol:
            return True  # in front: a wall coming towards the laser, or the rest hidden
        if off > lim.on_tol:
            break
        steps += 1  # still on the line (points the segment left out)
        if steps > 3:
            return True
        nb += side
    if nb < 0 or nb >= n:  # out of view: a wall when long enough not to be furniture
        return _length(w, i) >= lim.edge_min_length
    if 2.0 * lim.on_tol <= off <= lim.step_back:  # a step back onto a parallel face?
        nb2 = nb + side
        nans = 0
        while 0 <= nb2 < n and math.isnan(sc.r[nb2]) and nans < lim.max_nan_skip:
            nb2 += side
            nans += 1
        if 0 <= nb2 < n and math.isfinite(sc.r[nb2]) and \
                abs(sc.xy[nb2, 0] * c + sc.xy[nb2, 1] * s - w.rho[i] - off) <= lim.on_tol:
            return True
    # a free end: still a wall when the wall runs on past a gap (an opening in it)
    ex, ey = w.ends[i, e, 0], w.ends[i, e, 1]
    for k in range(w.rho.size):
        if k == i or (side == 1 and w.beams[k, 0] <= w.beams[i, 1]) or \
                (side == -1 and w.beams[k, 1] >= w.beams[i, 0]):
            continue
        kx, ky = w.ends[k, 1 - e, 0], w.ends[k, 1 - e, 1]
        if distance(kx - ex, ky - ey) <= lim.wall_gap and \
                _collinear(w, lim, i, k, ex, ey, kx, ky):
            return True
    return False


@kernel
def _corner_doorway(sc: _Beams, w: _Walls, lim: _Limits, i: int, j: int, ax: float,
                    ay: float, bx: float, by: float) -> int:
    """A doorway at a corner between the left end ``a`` of wall ``i`` and the right end
    ``b`` of wall ``j`` (module docstring): ``b`` within ``collinear_dist`` of the line of
    ``i`` (or ``a`` of the line of ``j``), the other wall at 30° or more to it, the door's
    wall bounding the room at its far end. Returns the disposition code (left or right:
    the doorway abuts the other wall), −1 for none."""
    ci, si = math.cos(w.alpha[i]), math.sin(w.alpha[i])
    cj, sj = math.cos(w.alpha[j]), math.sin(w.alpha[j])
    if abs(ci * sj - si * cj) < _SIN30:
        return -1
    left_b = math.atan2(by - sc.oy, bx - sc.ox) > math.atan2(ay - sc.oy, ax - sc.ox)
    if abs(bx * ci + by * si - w.rho[i]) <= lim.collinear_dist:
        # the door in the line of wall i, abutting wall j where j ends
        if _length(w, i) >= lim.min_wall_abutting and _bounded_end(sc, w, lim, i, 0):
            return 1 if left_b else 2
    elif abs(ax * cj + ay * sj - w.rho[j]) <= lim.collinear_dist:
        if _length(w, j) >= lim.min_wall_abutting and _bounded_end(sc, w, lim, j, 1):
            return 2 if left_b else 1
    return -1


@kernel
def _runs_on(
    sc: _Beams, lim: _Limits, bx: float, by: float, njx: float, njy: float, rho_j: float,
    dnx: float, dny: float, behind: float, within: float,
) -> bool:
    """Whether a return on the line (n_j, ρ_j) lies more than ``behind`` behind the line
    through ``b`` with normal ``dn`` and within ``within`` of ``b``."""
    # only beams whose bearing lies within `within` of b's can reach that far
    rb = distance(bx - sc.ox, by - sc.oy)
    k0, k1 = 0, sc.valid.size
    if rb > within:
        ab = math.atan2(by - sc.oy, bx - sc.ox)
        half = math.asin(within / rb)
        k0 = np.searchsorted(sc.ang, ab - half)
        k1 = np.searchsorted(sc.ang, ab + half, side="right")
    for k in range(k0, k1):
        if not sc.valid[k]:
            continue
        px, py = sc.xy[k, 0], sc.xy[k, 1]
        qx, qy = px - bx, py - by
        on = abs(px * njx + py * njy - rho_j) <= lim.on_tol
        if on and qx * dnx + qy * dny > behind and distance(qx, qy) <= within:
            return True
    return False


@kernel
def _wall_reaches(
    w: _Walls, lim: _Limits, j: int, bx: float, by: float, dnx: float, dny: float,
    tjx: float, tjy: float,
) -> tuple[bool, bool]:
    """``(reaches, covers)``: whether segment ``j`` reaches at least ``reach`` into the
    room from the door line through ``b`` (normal ``dn``, away from the chair), and
    whether it covers ``b`` along its tangent ``tj`` (to within ``extent_tol``)."""
    q0x, q0y = w.ends[j, 0, 0] - bx, w.ends[j, 0, 1] - by
    q1x, q1y = w.ends[j, 1, 0] - bx, w.ends[j, 1, 1] - by
    depth0, depth1 = q0x * dnx + q0y * dny, q1x * dnx + q1y * dny
    s0, s1 = q0x * tjx + q0y * tjy, q1x * tjx + q1y * tjy
    reaches = min(depth0, depth1) <= -lim.reach
    covers = min(s0, s1) <= lim.extent_tol and max(s0, s1) >= -lim.extent_tol
    return reaches, covers


@kernel
def _abutting(found: _Found, nf: int, sc: _Beams, w: _Walls, lim: _Limits, jb: _Jambs,
              a: int) -> int:
    """Left and right doorways (Fig. 3a, 3c) of the jamb ``a`` (on line ``i``): a point
    ``b`` within a side wall ``j`` where the extension of the jamb's wall meets it
    (module docstring); returns the new number of rows."""
    i, side, beam = jb.line[a], jb.side[a], jb.beam[a]
    jx, jy = jb.pt[a, 0], jb.pt[a, 1]
    e = 1 if side == 1 else 0
    ux, uy = w.ends[i, e, 0] - w.ends[i, 1 - e, 0], w.ends[i, e, 1] - w.ends[i, 1 - e, 1]
    nu = distance(ux, uy)  # at least min_wall_abutting
    ux, uy = ux / nu, uy / nu  # along wall i, towards the gap
    nix, niy = math.cos(w.alpha[i]), math.sin(w.alpha[i])
    if not _bounded_end(sc, w, lim, i, 1 - e):
        return nf  # the face of something standing in the room, not a wall of it
    for j in range(w.rho.size):
        if j == i:
            continue
        if side == 1 and w.beams[j, 0] <= beam:
            continue
        if side == -1 and w.beams[j, 1] >= beam:
            continue
        njx, njy = math.cos(w.alpha[j]), math.sin(w.alpha[j])
        den = njx * ux + njy * uy
        if abs(den) < _SIN30:
            continue
        dist = (w.rho[j] - (njx * jx + njy * jy)) / den
        if not (lim.min_width <= dist <= lim.max_width):
            continue
        bx, by = jx + dist * ux, jy + dist * uy
        # the side wall j reaches into the room, is seen at b (its segment covers b, or
        # returns on its line lie near b: a wall seen at a grazing angle breaks up into
        # sparse points) and runs on behind the door line (normal dn)
        tjx, tjy = -njy, njx
        dnx, dny = uy, -ux
        if dnx * (bx - sc.ox) + dny * (by - sc.oy) < 0:
            dnx, dny = -dnx, -dny
        reaches, covers = _wall_reaches(w, lim, j, bx, by, dnx, dny, tjx, tjy)
        if not reaches:
            continue
        rho_j = w.rho[j]
        if not covers and not _runs_on(sc, lim, bx, by, njx, njy, rho_j, -dnx, -dny, 0.0,
                                       lim.cover_dist):
            continue
        if not _runs_on(sc, lim, bx, by, njx, njy, rho_j, dnx, dny, lim.side_behind,
                        lim.continue_dist):
            continue
        # covariance of b: across wall j from its line, along wall j from wall i
        vxx, vxy, vyy = _line_point_cov(w, i, bx, by, 0.0)
        s_ = abs(nix * tjx + niy * tjy)
        along = (nix * vxx + niy * vxy) * nix + (nix * vxy + niy * vyy) * niy  # n_iᵀ V n_i
        m = max(s_, 0.3)
        along = along / (m * m)
        cov_b = _line_point_cov(w, j, bx, by, along)
        cov_a = _line_point_cov(w, i, jx, jy, jb.var[a])
        left = math.atan2(by - sc.oy, bx - sc.ox) > math.atan2(jy - sc.oy, jx - sc.ox)
        nf = _add(found, nf, sc, lim, jx, jy, cov_a, bx, by, cov_b, 1 if left else 2)
    return nf


# ---------------------------------------------------------------- the scan


@kernel
def _detect(beams: tuple, walls: tuple, limits: tuple):
    """Every doorway of one scan, closest first: ``(rec, disp)`` with one row of ``rec``
    per doorway (midpoint, width, covariance, jambs, normal; ``_MID`` … ``_NORMAL``) and
    its disposition code (``_DISPOSITIONS``). The arguments are the fields of
    :class:`_Beams`, :class:`_Lines` and :class:`_Limits`."""
    sc, ln, lim = _Beams(*beams), _Lines(*walls), _Limits(*limits)
    corner = np.zeros((ln.rho.size, 2), np.int64)
    for k in range(ln.convex.size):
        kind = 2 if ln.convex[k] else 1
        corner[ln.corner_lines[k, 0], 1] = kind  # a corner joins the last end of one
        corner[ln.corner_lines[k, 1], 0] = kind  # segment and the first end of the next
    w = _Walls(ln.rho, ln.alpha, ln.cov, ln.ends, ln.beams, corner)
    jb = _jambs(sc, w, lim)
    nj, m = jb.line.size, w.rho.size
    cap = nj * (nj + m) + 1  # at most one doorway per candidate pair
    found = _Found(np.empty((cap, _NREC)), np.empty(cap, np.int64))
    nf = np.int64(0)  # not a literal 0: one specialisation of _add and _abutting
    middle = np.int64(0)
    # the middle disposition: two ends of one wall facing each other across the gap
    for a in range(nj):
        if jb.side[a] != 1:
            continue
        ax, ay = jb.pt[a, 0], jb.pt[a, 1]
        cov_a = _line_point_cov(w, jb.line[a], ax, ay, jb.var[a])
        for b in range(nj):
            if jb.side[b] != -1 or jb.beam[b] <= jb.beam[a] or jb.line[b] == jb.line[a]:
                continue
            bx, by = jb.pt[b, 0], jb.pt[b, 1]
            if not (lim.min_width <= distance(bx - ax, by - ay) <= lim.max_width):
                continue
            i, j = jb.line[a], jb.line[b]
            if _collinear(w, lim, i, j, ax, ay, bx, by):
                if not (_bounded_end(sc, w, lim, i, 0) or _bounded_end(sc, w, lim, j, 1)):
                    continue  # two things standing in the room, side by side
                code = middle
            else:
                # a corner: one wall's line runs on to the other wall's end
                code = _corner_doorway(sc, w, lim, i, j, ax, ay, bx, by)
                if code < 0:
                    continue
            cov_b = _line_point_cov(w, j, bx, by, jb.var[b])
            nf = _add(found, nf, sc, lim, ax, ay, cov_a, bx, by, cov_b, code)
    # left and right: a wall end and a point within a side wall
    for a in range(nj):
        if _length(w, jb.line[a]) >= lim.min_wall_abutting:
            nf = _abutting(found, nf, sc, w, lim, jb, a)
    # closest first (a stable sort: equally far doorways stay in the order found)
    key = np.empty(nf)
    for d in range(nf):
        key[d] = distance(found.rec[d, _MID] - sc.ox, found.rec[d, _MID + 1] - sc.oy)
    order = np.argsort(key, kind="mergesort")
    return found.rec[order], found.disp[order]
