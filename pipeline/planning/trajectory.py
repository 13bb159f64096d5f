"""C² path through planner nodes and its comfort-limited time law h_d(t), ḣ_d, ḧ_d.

Geometry (paper §II-C, "joined by a sp-Line … a path that belongs to C²"). The points
p_0 (start) … p_n are joined by a cubic spline p(s) (``scipy.interpolate.CubicSpline``)
over the chord-length parameter s; a cubic spline is C² at its knots by construction. The
start tangent is clamped to the current direction of motion (or the chair's heading when at
rest) so that a replanned path leaves in the direction the chair already moves; the end
is natural (p'' = 0, the chair arrives straight).

A replan of a chair in motion (desired speed at least ``curvature_from``) also matches
the curvature κ₀ = (ḣ_d × ḧ_d)/|ḣ_d|³ of the trajectory it leaves: p''(0) = κ₀ n (n the
unit normal; the chord parameter is arc length to first order at the start). A cubic
takes one condition at each end, so that spline is a quintic (``make_interp_spline``,
k = 5: p', p'' at the start, p'' = p''' = 0 at the end), C⁴ and still through every
point. Without it the normal acceleration v₀²κ jumped at the replan to whatever the new
spline's first curve asked for (0.29 → 1.63 m/s² in one period), a jerk the comfort
limits forbid; with it the whole desired acceleration ḧ_d is continuous. Such a replan
also skips the nodes (but the last) it would reach within ``lead`` s at v₀ (and, as every
path, those within ``min_first``): the tangent is clamped, and a node 0.35 m ahead and
0.15 m aside at 0.7 m/s asks for a curve the time law cannot slow for (the start is
faster than the curvature's cap: 2 m/s² sideways).

Time law. Let σ be arc length, σ(s) = ∫|p'| ds. The speed σ̇ is bounded by a cap

    σ̇ ≤ c(σ) = min(v_max, √(a_lat / κ), w_max / κ, ∛(j_lat / |dκ/dσ|),
                   v_slow near the given points)

(κ the curvature; a_lat the centripetal-acceleration limit). The normal acceleration
v²κ changes at d(v²κ)/dt = 2vσ̈κ + v³ dκ/dσ: the first term is bounded through σ̈ and κ;
the second, the jerk of the curvature's change where the spline goes from straight into
a curve (a node Δd = 0.2 m aside asks for dκ/dσ of several 1/m²), only by the cube-root
cap. The cap cannot act at a moving replan's start, where the speed is v₀ and the new
spline's dκ/dσ is not the old one's; the planner refuses a replan whose start swings ḧ_d
faster than the comfort limit (``pipeline.planning.around.kinked``). A forward/backward
pass with
a linear acceleration a_raw = a_max/2 gives the fastest profile r(σ) from σ̇(0) = v0 to
σ̇(L) = 0 (vectorised: r² = min_k (c_k² + 2 a |σ − σ_k|), a cumulative minimum). In time,
r(t) is Lipschitz with constant a_raw; its moving average over τ = 2 a_raw / j_max,

    S(t) = (1/τ) ∫ r over [t − τ/2, t + τ/2],

keeps |Ṡ| ≤ a_raw and makes S̈ = (ṙ(t+τ/2) − ṙ(t−τ/2))/τ, i.e. |jerk| ≤ 2 a_raw/τ; τ is
set so that this is j_max/1.2 (the 20 % absorb the 0.01 s grid's interpolation ripple),
and moves a velocity minimum up by at most a_raw τ/4 (subtracted from the cap beforehand).
r is held at v0 for the first τ/2 (so that S(0) = v0 and Ṡ(0) = 0 on a fresh start).
Continuity at replanning: S is corrected by a cubic Hermite blend over τ_b so that
σ̇(0) = v0 and σ̈(0) = a0 exactly (the previous desired speed and tangential
acceleration), and scaled by a factor solved in closed form so that the distance is exactly
L. The other half of a_max is the reserve that absorbs the blend.

Derivatives (chain rule, with ṡ = σ̇ / |p'|, since σ̇ = |p'| ṡ and hence
σ̈ = |p'| s̈ + (p'·p'')/|p'| ṡ²)::

    ḣ_d = p' ṡ,     ḧ_d = p'' ṡ² + p' s̈,     s̈ = (σ̈ − (p'·p'')/|p'| ṡ²) / |p'|

Comfort defaults (``Limits``). Planned at 0.8 m/s² and 1.5 m/s³, below the comfort limits
that runs are judged by (``pipeline.evaluation.comfort``: 1.5 m/s², 5 m/s³), which leaves
room for the controller's corrections (the random-room tests of ``tests/pipeline/test_loop.py``
check the judged peaks). Values commonly used for powered-wheelchair ride comfort: peak
linear acceleration ≈ 1.0 m/s² and jerk ≈ 2 m/s³ (passenger-comfort literature, e.g. ISO
2631-1 discusses acceleration exposure; wheelchair studies put comfortable starts/stops
below ~1 m/s²);
speed near a door 0.4–0.5 m/s; indoor cruise 0.8 m/s, below the 6 km/h (1.67 m/s) of an
EN 12184 class A/B indoor chair. They are defaults to be overridden from a gains file,
not sourced standards values.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import BSpline, CubicSpline, PPoly, make_interp_spline


@dataclass
class Limits:
    """Comfort and safety limits of the desired trajectory (SI units; module doc).

    Attributes:
        v_max: cruise speed of h (m/s).
        v_slow: speed within ``slow_radius`` of each slow point (a doorway, a person)
            (m/s).
        slow_radius: radius of the slow zone (m).
        a_max: linear (tangential) acceleration limit (m/s²).
        j_max: linear jerk limit (m/s³).
        a_lat: centripetal acceleration limit v²κ (m/s²).
        w_max: path yaw-rate limit v κ (rad/s).
        blend: duration τ_b of the continuity blend at replanning (s).
        j_lat: limit on the jerk of the curvature's change, v³·|dκ/dσ| (m/s³).
        min_first: nodes (but the last) closer than this to the start are dropped (m).
        lead: a moving replan also drops the nodes (but the last) it would reach within
            this time at its start speed (s).
        curvature_from: a replan at this desired speed or faster starts on the curvature
            of the trajectory it leaves (m/s).
        dt: time grid of the time law (s).
        ds: arc-length grid of the cap (m).
        kink_accel: a plan whose h accelerates by more than this in its first
            ``KINK_WINDOW`` s is refused (m/s²; ``pipeline.planning.around.kinked``).
        kink_jerk: one whose h's acceleration changes faster than this there is refused
            (m/s³). Both are the comfort limits a run is judged by; ``load_gains`` sets
            them from the file's ``[criteria]`` (``peak_accel_mps2``, ``peak_jerk_mps3``),
            whose defaults these are.
    """

    v_max: float = 0.8
    v_slow: float = 0.45
    slow_radius: float = 1.0
    a_max: float = 0.8
    j_max: float = 1.5
    a_lat: float = 0.8
    w_max: float = 1.0
    j_lat: float = 1.5
    blend: float = 2.0
    min_first: float = 0.3
    lead: float = 0.7
    curvature_from: float = 0.05
    dt: float = 0.01
    ds: float = 0.01
    kink_accel: float = 1.5
    kink_jerk: float = 5.0


@dataclass(frozen=True)
class DesiredState:
    """h_d (m), ḣ_d (m/s), ḧ_d (m/s²) at time t (s), global frame."""

    t: float
    h: np.ndarray
    dh: np.ndarray
    ddh: np.ndarray


@dataclass
class Trajectory:
    """h_d(t) along a C² spline with a time law σ(t); evaluate with ``state(t)``."""

    t0: float
    spline: PPoly  # p(s), s chord-length parameter: a CubicSpline, quintic after a replan
    s_of_sigma: CubicSpline  # inverse of the arc length
    sigma_of_t: BSpline  # time law σ(t), t relative to t0
    length: float
    duration: float
    knots: np.ndarray = field(repr=False)  # (k, 2) the points joined

    def __post_init__(self) -> None:
        self._pieces: tuple[_Pieces, _Pieces, _Pieces] | None = None  # made on first use

    def state(self, t: float) -> DesiredState:
        """Desired state at absolute time ``t`` (held at the end, before t0 at the start).

        The three splines are evaluated as piecewise polynomials in plain floats
        (:class:`_Pieces`): the closed loop asks for a state every period and the
        planner's checks many more; scipy's per-call overhead was most of the cost.
        """
        sig_t, s_sig, p_s = self._pieces_made()
        tau = min(max(t - self.t0, 0.0), self.duration)
        sig, dsig, ddsig = sig_t.eval(tau)
        sig = min(max(sig, 0.0), self.length)
        if t - self.t0 < 0.0:
            dsig, ddsig = sig_t.eval(0.0)[1:]
        elif tau >= self.duration:
            dsig = ddsig = 0.0
        s = s_sig.eval(sig)[0]
        (px, d1x, d2x), (py, d1y, d2y) = p_s.eval2(s)
        n1 = math.hypot(d1x, d1y)
        ds = dsig / n1
        dds = (ddsig - (d1x * d2x + d1y * d2y) / n1 * ds * ds) / n1
        return DesiredState(float(t), np.array((px, py)), np.array((d1x * ds, d1y * ds)),
                            np.array((d2x * ds * ds + d1x * dds, d2y * ds * ds + d1y * dds)))

    def positions(self, ts: np.ndarray) -> np.ndarray:
        """(k, 2) desired positions h_d at the absolute times ``ts``: ``state(t).h`` of
        each, evaluated for all at once (the same arithmetic, element by element)."""
        sig_t, s_sig, p_s = self._pieces_made()
        tau = np.clip(np.asarray(ts, float) - self.t0, 0.0, self.duration)
        sig = np.clip(sig_t.values(tau)[0], 0.0, self.length)
        return p_s.values(s_sig.values(sig)[0]).T

    def _pieces_made(self) -> tuple[_Pieces, _Pieces, _Pieces]:
        if self._pieces is None:
            self._pieces = (_Pieces(PPoly.from_spline(self.sigma_of_t)),
                            _Pieces(self.s_of_sigma), _Pieces(self.spline))
        return self._pieces

    def done(self, t: float) -> bool:
        return t - self.t0 >= self.duration

    def sample(self, dt: float = 0.02) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(t, h, ḣ, ḧ) on a grid over the whole trajectory."""
        ts = self.t0 + np.arange(0.0, self.duration + 1e-9, dt)
        st = [self.state(t) for t in ts]
        return ts, np.array([s.h for s in st]), np.array([s.dh for s in st]), np.array(
            [s.ddh for s in st]
        )


class _Pieces:
    """A scipy ``PPoly`` (``CubicSpline`` is one) as plain Python floats: value, first and
    second derivative at one point by Horner's rule, the interval found by bisection, the
    end intervals extended (as ``PPoly`` extrapolates)."""

    def __init__(self, pp: PPoly) -> None:
        self.x = pp.x.tolist()
        self._x = np.asarray(pp.x, float)  # the same breakpoints, for :meth:`values`
        self.c = np.asarray(pp.c, float)  # (order, intervals[, 2]), high → low
        self.last = self.c.shape[1] - 1
        self._coef = np.moveaxis(self.c, 1, 0).tolist()  # per interval, as plain floats

    def _interval(self, v: float) -> tuple[list, float]:
        i = min(max(bisect.bisect_right(self.x, v) - 1, 0), self.last)
        return self._coef[i], v - self.x[i]

    def eval(self, v: float) -> tuple[float, float, float]:
        """(p, p', p'') of a scalar piecewise polynomial at ``v``."""
        coef, z = self._interval(v)
        p = dp = ddp = 0.0
        for a in coef:
            ddp = ddp * z + dp
            dp = dp * z + p
            p = p * z + a
        return p, dp, 2.0 * ddp

    def values(self, v: np.ndarray) -> np.ndarray:
        """p at each of the points ``v``, by Horner's rule as :meth:`eval` (one row per
        component: (1, k) for a scalar polynomial, (2, k) for a planar curve)."""
        i = np.clip(np.searchsorted(self._x, v, side="right") - 1, 0, self.last)
        z = v - self._x[i]
        coef = self.c[:, i]  # (order, k[, 2])
        p = np.zeros(coef.shape[1:])
        for a in coef:
            p = p * (z if p.ndim == 1 else z[:, None]) + a
        return p[None, :] if p.ndim == 1 else p.T

    def eval2(self, v: float) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """(p, p', p'') of each of the two components of a planar curve at ``v``."""
        coef, z = self._interval(v)
        p = dp = ddp = q = dq = ddq = 0.0
        for a, b in coef:
            ddp = ddp * z + dp
            dp = dp * z + p
            p = p * z + a
            ddq = ddq * z + dq
            dq = dq * z + q
            q = q * z + b
        return (p, dp, 2.0 * ddp), (q, dq, 2.0 * ddq)


def _quintic(chord: np.ndarray, pts: np.ndarray, tangent: np.ndarray,
             second: np.ndarray) -> PPoly:
    """The C⁴ quintic interpolating spline p(s) of a replan (module doc): p'(0) the
    unit ``tangent``, p''(0) = ``second`` (κ₀ times the unit normal), p'' = p''' = 0 at
    the end; as a ``PPoly`` (scipy's ``from_spline`` takes one component at a time), its
    zero-length end intervals dropped."""
    b = make_interp_spline(chord, pts, k=5, bc_type=([(1, tangent), (2, second)],
                                                      [(2, np.zeros(2)), (3, np.zeros(2))]))
    parts = [PPoly.from_spline(BSpline(b.t, b.c[:, i], b.k)) for i in range(2)]
    x = parts[0].x
    keep = np.diff(x) > 0.0
    c = np.stack([q.c for q in parts], axis=-1)[:, keep]
    return PPoly(c, np.concatenate([x[:-1][keep], x[-1:]]))


def _profile_sq(sigma: np.ndarray, cap_sq: np.ndarray, a: float) -> np.ndarray:
    """v²(σ) = min over k of cap_k² + 2a|σ − σ_k| (forward and backward passes)."""
    fwd = np.minimum.accumulate(cap_sq - 2 * a * sigma) + 2 * a * sigma
    bwd = (np.minimum.accumulate((cap_sq + 2 * a * sigma)[::-1]))[::-1] - 2 * a * sigma
    return np.minimum(fwd, bwd)


def build_trajectory(
    points: np.ndarray,
    limits: Limits | None = None,
    t0: float = 0.0,
    start: DesiredState | None = None,
    heading: float | None = None,
    slow_points: np.ndarray | None = None,
) -> Trajectory:
    """Trajectory through ``points`` (k, 2) that starts at rest or from ``start``.

    Args:
        points: (k, 2) global points in travel order. With ``start`` the first point is
            replaced by ``start.h`` (continuity).
        limits: ``Limits``.
        t0: absolute start time (s).
        start: desired state to continue from (replanning): position, speed and tangential
            acceleration are matched exactly, and at speed (``curvature_from``) the
            curvature too; the direction of ``start.dh`` clamps the spline's start
            tangent.
        heading: start tangent direction (rad) when at rest (e.g. the chair's ψ).
        slow_points: (m, 2) points (doorways, people) around which the speed is ``v_slow``.
    """
    lim = limits or Limits()
    pts = np.asarray(points, float).reshape(-1, 2)
    v0, a0, tangent, curvature = 0.0, 0.0, None, None
    if start is not None:
        pts = np.vstack([start.h, pts[1:]]) if len(pts) > 1 else np.vstack([start.h, pts])
        v0 = float(np.hypot(*start.dh))
        if v0 > 1e-6:
            tangent = np.asarray(start.dh, float) / v0
            a0 = float(np.asarray(start.ddh) @ tangent)
        if v0 > lim.curvature_from:  # κ = (ḣ × ḧ)/|ḣ|³ of the trajectory being left
            dh, ddh = np.asarray(start.dh, float), np.asarray(start.ddh, float)
            curvature = float(dh[0] * ddh[1] - dh[1] * ddh[0]) / v0 ** 3
    if tangent is None and heading is not None:
        tangent = np.array([np.cos(heading), np.sin(heading)])
    # drop points too close to their predecessor (the spline would kink), and, but the
    # last, those within ``min_first`` of the start (a clamped tangent into a close knot
    # makes a tight first curve)
    keep = [0]
    for i in range(1, len(pts)):
        gap = np.hypot(*(pts[i] - pts[keep[-1]]))
        near_start = np.hypot(*(pts[i] - pts[0])) < max(lim.min_first, lim.lead * v0) and \
            i < len(pts) - 1
        if gap > 0.05 and not near_start:
            keep.append(i)
    pts = pts[keep]
    if len(pts) < 2:
        pts = np.vstack([pts[0], pts[0] + 1e-3 * (tangent if tangent is not None else [1, 0])])
    chord = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    if curvature is not None:
        spline = _quintic(chord, pts, tangent, curvature * np.array([-tangent[1], tangent[0]]))
    else:
        bc_start = (1, tangent) if tangent is not None else (2, np.zeros(2))
        spline = CubicSpline(chord, pts, bc_type=(bc_start, (2, np.zeros(2))))

    # arc length on a fine grid
    n = max(20, int(np.ceil(chord[-1] / lim.ds)) * 2)
    s = np.linspace(0.0, chord[-1], n + 1)
    d1, d2, d3 = spline(s, 1), spline(s, 2), spline(s, 3)
    speed = np.hypot(d1[:, 0], d1[:, 1])
    sigma = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(s))])
    L = float(sigma[-1])
    n1 = np.maximum(speed, 1e-9)
    cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    kappa = np.abs(cross) / n1**3
    # dκ/dσ = (1/|p'|) d/ds [p' × p'' / |p'|³]
    #       = (p' × p‴ / |p'|³ − 3 (p' × p'') (p'·p'') / |p'|⁵) / |p'|
    dkappa = np.abs((d1[:, 0] * d3[:, 1] - d1[:, 1] * d3[:, 0]) / n1**3
                    - 3.0 * cross * np.sum(d1 * d2, axis=1) / n1**5) / n1

    a_raw = 0.5 * lim.a_max
    tau = 2.4 * a_raw / lim.j_max  # bound 2 a_raw/τ = j_max/1.2: headroom for the grid
    margin = a_raw * tau / 4.0
    with np.errstate(divide="ignore"):
        cap = np.minimum.reduce(
            [
                np.full_like(sigma, lim.v_max),
                np.sqrt(lim.a_lat / np.maximum(kappa, 1e-12)),
                lim.w_max / np.maximum(kappa, 1e-12),
                np.cbrt(lim.j_lat / np.maximum(dkappa, 1e-12)),
            ]
        )
    if slow_points is not None and len(slow_points):
        p = spline(s)
        sp = np.asarray(slow_points, float).reshape(-1, 2)
        dmin = np.min(np.hypot(*(p[:, None, :] - sp[None, :, :]).transpose(2, 0, 1)), axis=1)
        cap = np.where(dmin <= lim.slow_radius, np.minimum(cap, lim.v_slow), cap)
    cap = np.maximum(cap - margin, 0.05)
    cap_sq = cap**2
    cap_sq[-1] = 0.0
    cap_sq[0] = v0**2
    v_sq = _profile_sq(sigma, cap_sq, a_raw)
    # a start faster than the cap: decelerate at a_raw rather than jump (the cap is
    # exceeded for (v0² − c²)/(2 a_raw) metres; continuity wins)
    v_sq = np.maximum(v_sq, np.minimum(v0**2 - 2 * a_raw * sigma, _profile_sq(
        sigma, np.where(np.arange(sigma.size) == sigma.size - 1, 0.0, np.inf), a_raw)))
    v = np.sqrt(np.maximum(v_sq, 0.0))
    v[0] = v0

    # raw time law r(t)
    vm = 0.5 * (v[1:] + v[:-1])
    dt_seg = np.diff(sigma) / np.maximum(vm, 1e-6)
    t_raw = np.concatenate([[0.0], np.cumsum(dt_seg)])
    g = lim.dt
    nb = max(1, int(round(tau / g)))
    hold = 0.5 * nb * g  # r is held at v0 for τ/2 first, so that S(0) = v0, Ṡ(0) = 0
    tg = np.arange(0.0, t_raw[-1] + hold + (nb + 2) * g, g)
    r = np.interp(tg - hold, t_raw, v, left=v0, right=0.0)
    # moving average: past padded with v0, future with 0
    padded = np.concatenate([np.full(nb, v0), r, np.zeros(nb)])
    kernel = np.ones(nb + 1) / (nb + 1)
    S = np.convolve(padded, kernel, mode="same")[nb:-nb]
    dS0 = (S[1] - S[0]) / g

    # Hermite blend c = Δv B0 + Δa B1 over τ_b, and the scale that makes the distance L
    x = np.clip(tg / lim.blend, 0.0, 1.0)
    B0 = 2 * x**3 - 3 * x**2 + 1
    B1 = (x**3 - 2 * x**2 + x) * lim.blend
    I0, I1, IS = (np.trapezoid(f, tg) for f in (B0, B1, S))
    denom = IS - S[0] * I0 - dS0 * I1
    k = (L - v0 * I0 - a0 * I1) / denom if denom > 1e-9 else 1.0
    vel = np.maximum(k * S + (v0 - k * S[0]) * B0 + (a0 - k * dS0) * B1, 0.0)
    sig_t = np.concatenate([[0.0], np.cumsum(0.5 * (vel[1:] + vel[:-1]) * g)])
    moving = np.nonzero(vel > 0.0)[0]
    end = min(max(int(moving[-1]) + 1 if moving.size else 2, 2), len(tg) - 1)
    sig_t = np.minimum(sig_t[: end + 1], L)
    sig_t[-1] = L
    # quintic interpolant: σ̇(0) = v0 and σ̈(0) = a0 exactly, σ̇ = σ̈ = 0 at the end, C⁴
    sigma_of_t = make_interp_spline(
        tg[: end + 1], sig_t, k=5, bc_type=([(1, v0), (2, a0)], [(1, 0.0), (2, 0.0)])
    )
    s_of_sigma = CubicSpline(sigma, s) if L > 1e-9 else CubicSpline([0, 1], [0, 0])
    return Trajectory(
        t0=float(t0),
        spline=spline,
        s_of_sigma=s_of_sigma,
        sigma_of_t=sigma_of_t,
        length=L,
        duration=float(tg[end]),
        knots=pts,
    )
