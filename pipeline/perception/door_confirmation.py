"""Doorways confirmed over several scans in a fixed frame (issue 14; paper §II-B, §II-D).

One scan cannot tell every piece of furniture from a wall (:mod:`.doorway`), and a false
doorway sends the chair at a wall. A doorway the pipeline acts on is therefore one seen
*at the same place in a fixed frame* in several scans: the paper keeps the doorway's
middle point in the global frame with its covariance (§II-B, §II-D); here each candidate
doorway is kept in whatever fixed frame the caller's poses are in — the SLAM frame in the
closed loop (:mod:`pipeline.loop`), the odometry frame of a chair that has no map yet.

Per scan (:meth:`DoorConfirmation.update`), with the chair's pose ``(x, y, ψ)`` in the
fixed frame and the scan's doorways in the chair frame:

1. each doorway's middle point and covariance go to the fixed frame
   (``m = p + R(ψ) m_c``, ``Σ = R Σ_c Rᵀ + σ_pose² I``);
2. each is associated to the nearest candidate whose middle point lies within ``gate``
   (and whose width and door normal agree within ``width_tol`` and ``normal_tol``), each
   candidate taking at most one doorway; unassociated doorways start new candidates;
3. an associated candidate fuses the observation (information-weighted mean of the
   middle points, the covariance the inverse of the summed information) and counts a hit;
4. a candidate not seen although *in view* — its middle point within ``view_range`` of the
   chair, inside the field of view, the chair on the room side of its door line — counts a
   miss; ``forget_misses`` misses in a row, or more misses than hits, drop it;
5. a candidate is **confirmed** once it has ``confirm_hits`` hits (and stays so until
   dropped).

A doorway that a single scan invents from furniture usually does not survive the next
scans from a little further on or turned a little; a real doorway is re-detected in each.
The pose's own error over the few scans a confirmation takes (dead reckoning drifts
centimetres over a second) is covered by ``sigma_pose`` and the gate. No ground truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from wheelchair_twin.pipeline.geometry import wrap
from wheelchair_twin.pipeline.perception.doorway import Doorway


@dataclass(frozen=True)
class ConfirmParams:
    """Tuning of :class:`DoorConfirmation` (SI units).

    Attributes:
        gate: a doorway within this of a candidate's middle point is the same doorway (m).
        width_tol: … when the widths agree within this (m) …
        normal_tol: … and the door normals within this (rad).
        confirm_hits: scans that must see a doorway before it is confirmed.
        forget_misses: consecutive in-view scans without it that drop a candidate.
        view_range: a candidate is in view within this of the chair (m) …
        half_fov: … and within this of the chair's heading (rad; the 180° laser less a
            margin for jambs at its edge).
        sigma_pose: standard deviation added to each observation for the pose's error
            over a confirmation (m).
    """

    gate: float = 0.25
    width_tol: float = 0.25
    normal_tol: float = math.radians(30.0)
    confirm_hits: int = 3
    forget_misses: int = 2
    view_range: float = 7.0
    half_fov: float = math.radians(80.0)
    sigma_pose: float = 0.03


@dataclass
class Candidate:
    """A doorway kept in the fixed frame.

    Attributes:
        ident: a number unique within its :class:`DoorConfirmation`.
        midpoint: (2,) the fused middle point (m).
        covariance: (2, 2) its covariance (m²).
        width: the last width seen (m).
        normal: (2,) the last door normal seen, away from the chair (fixed frame).
        jambs: (2, 2) the last jambs seen (fixed frame).
        disposition: the last disposition seen.
        hits: scans that saw it.
        misses: in-view scans that did not, in a row.
        missed: in-view scans that did not, in all.
        first_t, last_t: times of the first and last scan that saw it (s).
        confirmed: whether it has been seen in ``confirm_hits`` scans.
    """

    ident: int
    midpoint: np.ndarray
    covariance: np.ndarray
    width: float
    normal: np.ndarray
    jambs: np.ndarray
    disposition: str
    hits: int = 1
    misses: int = 0
    missed: int = 0
    first_t: float = 0.0
    last_t: float = 0.0
    confirmed: bool = False

    def in_chair_frame(self, pose: np.ndarray) -> Doorway:
        """This candidate as a :class:`Doorway` in the chair frame at ``pose``."""
        p, rot = np.asarray(pose[:2], float), _rot(float(pose[2]))
        jambs = (self.jambs - p) @ rot
        return Doorway((self.midpoint - p) @ rot, float(self.width),
                       rot.T @ self.covariance @ rot, self.disposition, jambs,
                       self.normal @ rot)


def _rot(psi: float) -> np.ndarray:
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s], [s, c]])


@dataclass
class DoorConfirmation:
    """Candidate doorways in a fixed frame, confirmed over several scans (module
    docstring)."""

    params: ConfirmParams = field(default_factory=ConfirmParams)
    candidates: list[Candidate] = field(default_factory=list)
    _next: int = 0

    @property
    def confirmed(self) -> list[Candidate]:
        """The confirmed candidates, the most often seen first."""
        return sorted((c for c in self.candidates if c.confirmed), key=lambda c: -c.hits)

    def update(self, t: float, pose: np.ndarray, doors: list[Doorway]) -> list[Candidate]:
        """Fuse one scan's doorways (chair frame) seen from ``pose`` (x, y, ψ of the chair
        in the fixed frame); returns, for each doorway in ``doors``, the candidate it
        updated or started."""
        par = self.params
        pose = np.asarray(pose, float)
        p, rot = pose[:2], _rot(float(pose[2]))
        obs = [((rot @ d.midpoint) + p, rot @ d.covariance @ rot.T
                + par.sigma_pose**2 * np.eye(2), rot @ d.normal, d) for d in doors]
        # nearest pairs first, each candidate and each doorway at most once
        pairs = []
        for k, (m, _, nrm, d) in enumerate(obs):
            for c in self.candidates:
                dist = float(np.hypot(*(m - c.midpoint)))
                if dist <= par.gate and abs(d.width - c.width) <= par.width_tol and \
                        float(nrm @ c.normal) >= math.cos(par.normal_tol):
                    pairs.append((dist, k, c.ident))
        pairs.sort()
        by_id = {c.ident: c for c in self.candidates}
        taken: dict[int, Candidate] = {}
        used: set[int] = set()
        for _, k, ident in pairs:
            if k in taken or ident in used:
                continue
            taken[k] = by_id[ident]
            used.add(ident)
        out = []
        for k, (m, cov, nrm, d) in enumerate(obs):
            jambs = d.jambs @ rot.T + p
            c = taken.get(k)
            if c is None:
                c = Candidate(self._next, m, cov, float(d.width), nrm, jambs, d.disposition,
                              first_t=t, last_t=t)
                self._next += 1
                self.candidates.append(c)
                used.add(c.ident)
            else:
                i_old, i_new = np.linalg.inv(c.covariance), np.linalg.inv(cov)
                c.covariance = np.linalg.inv(i_old + i_new)
                c.midpoint = c.covariance @ (i_old @ c.midpoint + i_new @ m)
                c.width, c.normal, c.jambs, c.disposition = float(d.width), nrm, jambs, \
                    d.disposition
                c.hits += 1
                c.misses = 0
                c.last_t = t
            c.confirmed = c.confirmed or c.hits >= par.confirm_hits
            out.append(c)
        for c in self.candidates:
            if c.ident not in used and self._in_view(c, pose):
                c.misses += 1
                c.missed += 1
        self.candidates = [c for c in self.candidates
                           if c.misses < par.forget_misses and c.missed <= c.hits]
        return out

    def _in_view(self, c: Candidate, pose: np.ndarray) -> bool:
        d = c.midpoint - pose[:2]
        if float(np.hypot(*d)) > self.params.view_range or float(d @ c.normal) <= 0.0:
            return False
        return abs(wrap(math.atan2(d[1], d[0]) - pose[2])) <= self.params.half_fov
