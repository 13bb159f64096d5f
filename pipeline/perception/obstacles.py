"""Memory of what the laser no longer sees, and the people it sees move.

The laser sits ahead of the axle and sees the front half-plane (paper §II-A: 181 beams
over 180°); the jambs of a doorway, a person the chair passes, the wall it backs towards
are behind the fan when they matter. Two pieces keep them, both in the SLAM (global)
frame, fed one scan and the pose estimate at a time:

**Static memory** — the *obstacle layer* of ROS ``costmap_2d`` (marking and clearing), on
a sparse grid. Each return marks its 5 cm cell (the cell keeps the mean of its hits, so
the memory is as precise as the returns, not as the cells); a cell's evidence rises by
one per hit up to ``max_evidence``. Clearing is costmap's ray tracing done backwards:
every remembered cell inside the fan is projected into the scan, and if the beams at its
bearing (it and its two neighbours) all reach ``clear_tol`` beyond it, the laser looks
through it and its evidence drops by ``clear_step``; a cell at zero is forgotten, and so
is one farther than ``keep_radius`` from the chair (a rolling window). Cells behind the
fan are neither marked nor cleared: they are the memory. A cell counts as an obstacle
once it has ``occupied`` hits or was hit in this scan; a person walking by marks each
cell once or twice and leaves no trail, one standing still is remembered like a wall —
with one difference: a cell last marked by the blob of a confirmed track (a person
standing) is forgotten once it lies inside the fan, hidden by something nearer (every
beam at its bearing ends before it), and has not been hit for ``person_cell_fade`` s (the
person who stood there behind a jamb or beyond the doorway may have gone, and a wall
made of them would close the doorway for good). Beside and behind the chair it is kept.
And a cell whose latest hits came from the blob of one track (tentative or standing: the
first scans of a walker, before its track is confirmed and found moving, mark cells like
anyone's) is forgotten as soon as that track, confirmed, is seen again farther than its
radius + ``gone_after`` from the cell: the person who made it is elsewhere. Without that, the
first metre of every walker's path stayed in the memory behind the fan for good, and a
chair searching for its doorway could not turn towards the ghost that blocked its turn
to see through it. A walker met at the edge of the fan, or too close to be cut from
what stands behind it, marks cells before any track holds it: a new track claims the
cells no blob made that were first hit within the last ``claim_window`` s within its
radius + 0.1 m, so that they go with it.

**People** — detection and tracking of moving objects (DATMO) as in laser people
trackers: the scan is cut into clusters where neighbouring ranges jump by more than
``blob_gap``; a cluster at most ``blob_max`` across that stands in front of both its
neighbours is a *blob* (a person, or a pole: both get the person margin). A blob's
centre is the mean of its points pushed back by 0.6 of its radius (the visible arc of a
cylinder). A cluster whose points lie within ``straight`` of one line is a piece of wall
(a person's outline is an arc: 0.22 m across, its middle bulges 5–10 cm), and one at a
jamb of the doorway (the loop gives their estimates) is the jamb. Each track is a
constant-velocity Kalman filter (state x, y, vx, vy; white acceleration of density
``accel_sigma``²); blobs are given to the predicted tracks by
global nearest neighbour within ``gate``; a blob no track takes starts a tentative track,
confirmed after ``confirm`` hits (a cluster cut by the edge of the fan starts none: the
end of a wall seen sideways looks like one). Such a cluster may update a track (a person
half in view), unless half its points or more fall on cells of the static world — no
blob's, ``occupied``, first hit more than ``static_age`` s ago: without that, the track
of a walker who left the fan by the end of a wall took the wall for its person and stood
there for good, behind the wall, where no beam could see through it. A track no blob
takes is *contradicted* if the laser sees through the place it predicts (then it is
dropped after ``miss_limit`` such scans) and *unseen* otherwise (behind the fan or
occluded): it coasts with its velocity decaying (time constant ``coast_tau``) and fades
after ``fade_unseen`` s. The returns of a blob
whose track moves faster than ``moving_speed`` are not marked in the static memory: the
track, predicted along its velocity, stands for them.

Nothing here reads ground truth: the inputs are the scan and the pose estimate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from wheelchair_twin.twin.observation import Scan


def _cell_keys(x: np.ndarray, y: np.ndarray, cell: float) -> np.ndarray:
    """The sparse grid's key of the cell of each point (x, y): column << 32 + row."""
    return (np.floor(x / cell).astype(np.int64) << 32) + \
        (np.floor(y / cell).astype(np.int64) & 0xFFFFFFFF)


@dataclass(frozen=True)
class MemoryParams:
    """Parameters of :class:`ObstacleMemory` (SI units; module doc)."""

    cell: float = 0.05
    keep_radius: float = 8.0
    max_evidence: int = 8
    occupied: int = 2
    clear_step: int = 2
    clear_tol: float = 0.12
    blob_gap: float = 0.2
    blob_max: float = 0.8
    gate: float = 0.7
    accel_sigma: float = 0.5
    meas_sigma: float = 0.05
    confirm: int = 3
    miss_limit: int = 2
    coast_tau: float = 1.0
    fade_unseen: float = 6.0
    moving_speed: float = 0.25
    straight: float = 0.025
    max_sigma: float = 0.15  # m: most a track's outline grows by its position's 1-σ
    person_cell_fade: float = 4.0  # s a person's cell hidden inside the fan is kept
    gone_after: float = 0.25  # m beyond its radius a track is seen from the cells it made
    claim_window: float = 0.5  # s: a new track claims the anonymous cells this new
    static_age: float = 1.0  # s: an edge blob on cells no blob made, this old, is a wall


@dataclass
class Track:
    """One tracked blob: Kalman state (x, y, vx, vy) and covariance, global frame."""

    x: np.ndarray
    P: np.ndarray
    radius: float
    t: float  # time of the state
    hits: int = 1
    misses: int = 0
    seen: float = 0.0  # last time a blob was assigned
    id: int = -1  # unique within its memory: the owner of the cells its blobs marked

    @property
    def speed(self) -> float:
        return float(math.hypot(self.x[2], self.x[3]))


@dataclass
class ObstacleMemory:
    """Static memory and people tracks (module doc); ``update(scan, pose)`` each scan."""

    params: MemoryParams = field(default_factory=MemoryParams)

    def __post_init__(self) -> None:
        self.keys = np.zeros(0, np.int64)  # sorted cell keys
        self.sums = np.zeros((0, 2))  # sum of the hits' positions per cell
        self.count = np.zeros(0)  # hits per cell (for the mean)
        self.evidence = np.zeros(0, np.int64)
        self.fresh = np.zeros(0, bool)  # hit by the latest scan
        self.personal = np.zeros(0, bool)  # last hit by a standing person's blob
        self.hit_t = np.zeros(0)  # time of the last hit
        self.owner = np.zeros(0, np.int64)  # id of the track whose blob hit it last, or -1
        self.born = np.zeros(0)  # time of the first hit
        self.tracks: list[Track] = []
        self._next_id = 0
        self.assigned: list[tuple[Track, tuple[int, int]]] = []  # (track, its blob's beams)
        self.t = 0.0
        self.exclude: list[tuple[float, float, float]] = []  # (x, y, r): no people here

    # ---------------------------------------------------------------- queries
    def points(self) -> np.ndarray:
        """(m, 2) mean points of the cells that count as obstacles (module doc)."""
        ok = (self.evidence >= self.params.occupied) | self.fresh
        return self.sums[ok] / self.count[ok, None]

    def people(self, confirmed: bool = True) -> np.ndarray:
        """(n, 6) tracks as (x, y, vx, vy, radius, σ_v) at the latest scan's time: the
        radius grown by the position's 1-σ (at most ``max_sigma``: a track coasting
        unseen behind the fan has a σ that grows without bound, and a person it stands
        for does not), σ_v the velocity's 1-σ (m/s); a track
        slower than ``moving_speed`` stands (velocity and σ_v 0: what the filter has
        is noise, and replanning every period answers a person who sets off)."""
        p = self.params
        rows = [(t.x[0], t.x[1], *((t.x[2], t.x[3], math.sqrt(max(t.P[2, 2], t.P[3, 3])))
                                   if t.speed > p.moving_speed else (0.0, 0.0, 0.0)),
                 t.radius + min(math.sqrt(max(t.P[0, 0], t.P[1, 1])), p.max_sigma))
                for t in self.tracks if t.hits >= p.confirm or not confirmed]
        rows = [(x, y, vx, vy, r, g) for x, y, vx, vy, g, r in rows]
        return np.array(rows, float).reshape(-1, 6)

    def moved(self, pose_from: np.ndarray, pose_to: np.ndarray) -> None:
        """Carry the memory into another frame: the chair's pose is ``pose_from`` (x, y, ψ)
        in the frame the memory is in and ``pose_to`` in the new one (e.g. dead reckoning
        before the doorway is found, then the SLAM frame that starts there). Cells are
        keyed again by their moved means (two that fall into one cell are merged), tracks
        move with their covariances."""
        xf, yf, pf = (float(v) for v in pose_from)
        xt, yt, pt = (float(v) for v in pose_to)
        d = pt - pf
        c, s = math.cos(d), math.sin(d)
        R = np.array([[c, -s], [s, c]])
        off = np.array([xt, yt]) - R @ np.array([xf, yf])
        if self.keys.size:
            n = self.count[:, None]
            means = (self.sums / n) @ R.T + off
            keys = _cell_keys(means[:, 0], means[:, 1], self.params.cell)
            uk, inv = np.unique(keys, return_inverse=True)
            sums = means * n
            self.sums = np.column_stack((np.bincount(inv, sums[:, 0], uk.size),
                                         np.bincount(inv, sums[:, 1], uk.size)))
            self.count = np.bincount(inv, self.count, uk.size)
            ev = np.zeros(uk.size, np.int64)
            np.maximum.at(ev, inv, self.evidence)
            fresh = np.zeros(uk.size, bool)
            np.logical_or.at(fresh, inv, self.fresh)
            personal = np.ones(uk.size, bool)
            np.logical_and.at(personal, inv, self.personal)
            hit_t = np.full(uk.size, -np.inf)
            np.maximum.at(hit_t, inv, self.hit_t)
            owner = np.full(uk.size, np.iinfo(np.int64).max)
            np.minimum.at(owner, inv, np.where(self.owner < 0, -1, self.owner))
            mixed = np.zeros(uk.size, np.int64)  # cells of two owners merged: nobody's
            np.maximum.at(mixed, inv, self.owner)
            owner[mixed != owner] = -1
            born = np.full(uk.size, np.inf)
            np.minimum.at(born, inv, self.born)
            self.keys, self.evidence, self.fresh = uk, ev, fresh
            self.personal, self.hit_t, self.owner, self.born = personal, hit_t, owner, born
        B = np.zeros((4, 4))
        B[:2, :2] = B[2:, 2:] = R
        for tr in self.tracks:
            tr.x = B @ tr.x
            tr.x[:2] += off
            tr.P = B @ tr.P @ B.T

    # ---------------------------------------------------------------- the update
    def update(self, scan: Scan, pose: np.ndarray,
               exclude: list[tuple[float, float, float]] = ()) -> None:
        """Fold one scan taken at the axle pose ``pose`` (x, y, ψ; global) in. No blob
        is taken within r of any (x, y, r) of ``exclude`` (the doorway's jambs: known
        features of the SLAM state)."""
        self.exclude = list(exclude)
        t = float(scan.t)
        dt = t - self.t if self.tracks else 0.0
        self.t = t
        x, y, psi = (float(v) for v in pose)
        c, s = math.cos(psi), math.sin(psi)
        mx, my = (float(v) for v in scan.mount)
        ox, oy = x + c * mx - s * my, y + s * mx + c * my  # laser origin, global
        r = np.asarray(scan.ranges, float)
        ang = np.asarray(scan.angles, float)
        finite = np.isfinite(r)
        rf = np.where(finite, r, 0.0)  # no-returns (inf, nan) placed at the laser, unused
        gx = ox + rf * np.cos(ang + psi)
        gy = oy + rf * np.sin(ang + psi)

        blobs = self._blobs(r, finite, gx, gy, ox, oy)
        moving_beams, standing_beams, owners = self._track(blobs, r, ang, psi, ox, oy, t, dt,
                                                           scan)
        mark = finite & ~moving_beams
        self._clear(r, ang, psi, ox, oy, scan, t)
        self._mark(gx[mark], gy[mark], standing_beams[mark], owners[mark], t)
        self._gone()
        self._forget(x, y)

    # ---------------------------------------------------------------- static memory
    def _mark(self, gx: np.ndarray, gy: np.ndarray, personal: np.ndarray,
              owners: np.ndarray, t: float) -> None:
        p = self.params
        self.fresh[:] = False
        if gx.size == 0:
            return
        keys = _cell_keys(gx, gy, p.cell)
        uk, inv = np.unique(keys, return_inverse=True)
        sx = np.bincount(inv, gx, uk.size)
        sy = np.bincount(inv, gy, uk.size)
        n = np.bincount(inv, None, uk.size)
        who = np.bincount(inv, personal.astype(float), uk.size) >= n  # all hits a person's
        lo = np.full(uk.size, np.iinfo(np.int64).max)
        np.minimum.at(lo, inv, owners)
        hi = np.full(uk.size, -1, np.int64)
        np.maximum.at(hi, inv, owners)
        owner = np.where(lo == hi, hi, -1)  # one blob's hits only, or nobody's
        pos = np.searchsorted(self.keys, uk)
        pos_c = np.minimum(pos, max(self.keys.size - 1, 0))
        old = (self.keys.size > 0) & (self.keys[pos_c] == uk) if self.keys.size else \
            np.zeros(uk.size, bool)
        i = pos_c[old]
        self.sums[i, 0] += sx[old]
        self.sums[i, 1] += sy[old]
        self.count[i] += n[old]
        self.evidence[i] = np.minimum(self.evidence[i] + 1, p.max_evidence)
        self.fresh[i] = True
        self.personal[i] = who[old]
        self.hit_t[i] = t
        self.owner[i] = owner[old]
        new = ~old
        if new.any():
            at = pos[new]
            self.keys = np.insert(self.keys, at, uk[new])
            self.sums = np.insert(self.sums, at, np.column_stack((sx[new], sy[new])), axis=0)
            self.count = np.insert(self.count, at, n[new])
            self.evidence = np.insert(self.evidence, at, 1)
            self.fresh = np.insert(self.fresh, at, True)
            self.personal = np.insert(self.personal, at, who[new])
            self.hit_t = np.insert(self.hit_t, at, t)
            self.owner = np.insert(self.owner, at, owner[new])
            self.born = np.insert(self.born, at, t)

    def _clear(self, r, ang, psi, ox, oy, scan: Scan, t: float) -> None:
        p = self.params
        if self.keys.size == 0 or r.size < 3:
            return
        pts = self.sums / self.count[:, None]
        dx, dy = pts[:, 0] - ox, pts[:, 1] - oy
        rng = np.hypot(dx, dy)
        bearing = np.arctan2(dy, dx) - psi
        bearing = (bearing + np.pi) % (2 * np.pi) - np.pi
        step = (ang[-1] - ang[0]) / (ang.size - 1)
        idx = np.rint((bearing - ang[0]) / step).astype(np.int64)
        inside = (idx >= 1) & (idx <= ang.size - 2) & (rng > 0.1) & \
            (rng < scan.max_range - p.clear_tol)
        if not inside.any():
            return
        k = np.flatnonzero(inside)
        j = idx[k]
        rr = np.where(np.isnan(r), -np.inf, r)  # a dropout sees nothing: never clears
        beyond = np.minimum(np.minimum(rr[j - 1], rr[j]), rr[j + 1])
        through = k[beyond > rng[k] + p.clear_tol]
        if through.size:
            self.evidence[through] -= p.clear_step
        # a standing person's cell hidden inside the fan for long: gone (module doc);
        # hidden: the beams at its bearing all end nearer (a dropout hides nothing)
        rn = np.where(np.isnan(r), np.inf, r)
        nearer = np.maximum(np.maximum(rn[j - 1], rn[j]), rn[j + 1]) < rng[k] - p.clear_tol
        stale = k[nearer & self.personal[k] & (t - self.hit_t[k] > p.person_cell_fade)]
        if stale.size:
            self.evidence[stale] = 0

    def _forget(self, x: float, y: float) -> None:
        p = self.params
        if self.keys.size == 0:
            return
        pts = self.sums / self.count[:, None]
        far = (pts[:, 0] - x) ** 2 + (pts[:, 1] - y) ** 2 > p.keep_radius ** 2
        drop = (self.evidence <= 0) | far
        if drop.any():
            keep = ~drop
            self.keys, self.sums, self.count = self.keys[keep], self.sums[keep], \
                self.count[keep]
            self.evidence, self.fresh = self.evidence[keep], self.fresh[keep]
            self.personal, self.hit_t = self.personal[keep], self.hit_t[keep]
            self.owner, self.born = self.owner[keep], self.born[keep]

    def _gone(self) -> None:
        """Forget the cells made by the blobs of a track that this scan sees elsewhere:
        farther than its radius + ``gone_after`` from them (module doc)."""
        if self.keys.size == 0 or not self.assigned:
            return
        owned = np.flatnonzero(self.owner >= 0)  # few: the cells of people's blobs
        if owned.size == 0:
            return
        pts = self.sums[owned] / self.count[owned, None]
        for tr, _beams in self.assigned:
            if tr.hits < self.params.confirm:
                continue  # a tentative track may be a flicker of clutter, given a new blob
            mine = self.owner[owned] == tr.id
            if not mine.any():
                continue
            d2 = (pts[mine, 0] - tr.x[0]) ** 2 + (pts[mine, 1] - tr.x[1]) ** 2
            self.evidence[owned[mine][d2 > (tr.radius + self.params.gone_after) ** 2]] = 0

    # ---------------------------------------------------------------- people
    def _blobs(self, r, finite, gx, gy, ox, oy) -> list[tuple[np.ndarray, int, int]]:
        """((centre x, y, radius, 1 if cut by the fan's edge), first beam, last beam) of
        each blob of the scan (module doc); a blob cut by the edge of the fan (its
        neighbour there unknown: the end of a wall seen sideways, or a person half in
        view) may update a track but starts none."""
        p = self.params
        n = r.size
        if n < 3 or not finite.any():
            return []
        # dropouts (nan) are left out of the segmentation: a wall with a dropout is one
        # cluster, not two blobs; a no-return (inf) is a real gap
        keep = np.flatnonzero(~np.isnan(r))
        if keep.size < 3:
            return []
        rr = np.where(finite, r, np.inf)[keep]
        fin = finite[keep]
        with np.errstate(invalid="ignore"):  # inf − inf: no return on both sides
            jump = ~(fin[1:] & fin[:-1]) | (np.abs(np.diff(rr)) > p.blob_gap)
        starts = np.concatenate(([0], np.flatnonzero(jump) + 1))
        ends = np.concatenate((starts[1:] - 1, [keep.size - 1]))
        out = []
        for a, b in zip(starts.tolist(), ends.tolist(), strict=True):
            if not fin[a]:
                continue
            ka, kb = int(keep[a]), int(keep[b])  # beams of the scan
            extent = math.hypot(gx[kb] - gx[ka], gy[kb] - gy[ka])
            if extent > p.blob_max:
                continue
            near = float(rr[a:b + 1].min())
            edge = ka == 0 or kb == n - 1  # one neighbour is outside the fan: unknown
            left = rr[a - 1] if a > 0 else np.inf
            right = rr[b + 1] if b < keep.size - 1 else np.inf
            if not (left > near + p.blob_gap and right > near + p.blob_gap):
                continue
            idx = keep[a:b + 1]
            cx, cy = float(gx[idx].mean()), float(gy[idx].mean())
            if b - a >= 4:  # a straight piece is a wall seen in part, not a person
                q = np.column_stack((gx[idx] - cx, gy[idx] - cy))
                _, sv, vt = np.linalg.svd(q, full_matrices=False)
                if np.abs(q @ vt[1]).max() < p.straight:
                    continue
            if any((cx - ex) ** 2 + (cy - ey) ** 2 < er * er for ex, ey, er in self.exclude):
                continue
            if edge and self._static_share(gx[idx], gy[idx]) >= 0.5:
                continue  # the end of a wall long remembered, cut by the fan (module doc)
            radius = min(max(0.5 * extent, 0.15), 0.4)
            d = math.hypot(cx - ox, cy - oy)
            if d > 1e-6:
                cx += 0.6 * radius * (cx - ox) / d
                cy += 0.6 * radius * (cy - oy) / d
            out.append((np.array([cx, cy, radius, float(edge)]), ka, kb))
        return out

    def _static_share(self, gx: np.ndarray, gy: np.ndarray) -> float:
        """The share of the points (gx, gy) that fall in cells of the static world: no
        blob's (owner −1), ``occupied``, first hit more than ``static_age`` s ago."""
        p = self.params
        if self.keys.size == 0 or gx.size == 0:
            return 0.0
        keys = _cell_keys(gx, gy, p.cell)
        pos = np.minimum(np.searchsorted(self.keys, keys), self.keys.size - 1)
        i = pos[self.keys[pos] == keys]
        static = (self.owner[i] < 0) & (self.evidence[i] >= p.occupied) & \
            (self.born[i] <= self.t - p.static_age)
        return float(np.count_nonzero(static)) / gx.size

    def _track(self, blobs, r, ang, psi, ox, oy, t, dt, scan: Scan
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Predict, associate, update, fade; the beams of moving blobs and those of the
        standing blobs of confirmed tracks (two masks), and each beam's track id (the
        track its blob went to or started; -1: no blob's)."""
        p = self.params
        q = p.accel_sigma ** 2
        F = np.eye(4)
        if dt > 0:
            F[0, 2] = F[1, 3] = dt
            G = np.array([[dt ** 3 / 3, dt ** 2 / 2], [dt ** 2 / 2, dt]]) * q
            Q = np.zeros((4, 4))
            Q[np.ix_([0, 2], [0, 2])] = G
            Q[np.ix_([1, 3], [1, 3])] = G
            for tr in self.tracks:
                tr.x = F @ tr.x
                tr.P = F @ tr.P @ F.T + Q
                tr.t = t
        # global nearest neighbour within the gate
        pairs = []
        for i, tr in enumerate(self.tracks):
            for j, (b, _a, _b) in enumerate(blobs):
                d = math.hypot(tr.x[0] - b[0], tr.x[1] - b[1])
                if d < p.gate:
                    pairs.append((d, i, j))
        pairs.sort()
        taken_t, taken_b = set(), set()
        assigned: dict[int, int] = {}
        for _d, i, j in pairs:
            if i in taken_t or j in taken_b:
                continue
            taken_t.add(i)
            taken_b.add(j)
            assigned[i] = j
        R = np.eye(2) * p.meas_sigma ** 2
        H = np.zeros((2, 4))
        H[0, 0] = H[1, 1] = 1.0
        moving = np.zeros(r.size, bool)
        standing = np.zeros(r.size, bool)
        owners = np.full(r.size, -1, np.int64)
        keep: list[Track] = []
        self.assigned = []
        for i, tr in enumerate(self.tracks):
            if i in assigned:
                b, a0, b0 = blobs[assigned[i]]
                S = H @ tr.P @ H.T + R
                K = tr.P @ H.T @ np.linalg.inv(S)
                tr.x = tr.x + K @ (b[:2] - tr.x[:2])
                tr.P = (np.eye(4) - K @ H) @ tr.P
                tr.radius = 0.7 * tr.radius + 0.3 * float(b[2])
                tr.hits += 1
                tr.misses = 0
                tr.seen = t
                owners[a0:b0 + 1] = tr.id
                if tr.hits >= p.confirm:
                    (moving if tr.speed > p.moving_speed else standing)[a0:b0 + 1] = True
                keep.append(tr)
                self.assigned.append((tr, (a0, b0)))
                continue
            if tr.hits < p.confirm:
                continue  # a tentative track not seen again
            if self._seen_through(tr, r, ang, psi, ox, oy, scan):
                tr.misses += 1
                if tr.misses >= p.miss_limit:
                    continue
            elif dt > 0:
                decay = math.exp(-dt / p.coast_tau)
                tr.x[2:] *= decay
            if t - tr.seen > p.fade_unseen:
                continue
            keep.append(tr)
        for j, (b, a0, b0) in enumerate(blobs):
            if j in taken_b or b[3] > 0:  # a cluster cut by the fan's edge starts no track
                continue
            P0 = np.diag([p.meas_sigma ** 2, p.meas_sigma ** 2, 1.0, 1.0])
            keep.append(Track(np.array([b[0], b[1], 0.0, 0.0]), P0, float(b[2]), t, seen=t,
                              id=self._next_id))
            owners[a0:b0 + 1] = self._next_id
            self._claim(self._next_id, float(b[0]), float(b[1]), float(b[2]) + 0.1, t)
            self._next_id += 1
        self.tracks = keep
        return moving, standing, owners

    def _claim(self, tid: int, x: float, y: float, r: float, t: float) -> None:
        """Give track ``tid``, new at (x, y), the cells within ``r`` of it that no blob made
        and that were first hit within ``claim_window`` s (module doc)."""
        if self.keys.size == 0:
            return
        cand = np.flatnonzero((self.owner < 0) & (self.born >= t - self.params.claim_window))
        if cand.size == 0:
            return
        pts = self.sums[cand] / self.count[cand, None]
        near = (pts[:, 0] - x) ** 2 + (pts[:, 1] - y) ** 2 <= r * r
        self.owner[cand[near]] = tid

    def _seen_through(self, tr: Track, r, ang, psi, ox, oy, scan: Scan) -> bool:
        """Does the laser see past the place where ``tr`` is predicted?"""
        dx, dy = tr.x[0] - ox, tr.x[1] - oy
        d = math.hypot(dx, dy)
        if d < 0.2 or d > scan.max_range:
            return False
        b = math.atan2(dy, dx) - psi
        b = (b + math.pi) % (2 * math.pi) - math.pi
        half = math.asin(min(1.0, 0.5 * tr.radius / d))
        sel = (ang >= b - half) & (ang <= b + half)
        if not sel.any() or b - half < ang[0] or b + half > ang[-1]:
            return False
        rs = r[sel]
        if np.isnan(rs).any():
            return False
        return bool(np.all(rs > d + tr.radius))
