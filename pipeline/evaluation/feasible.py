"""Does a footprint-clear way through the doorway exist at all? An oracle for sweeps.

A sweep with people asks the pipeline to cross in ≥ 98 % of the runs *in which a
footprint-clear path exists within the time limit* (issue 13); that set must not be
defined by the pipeline's own success. This module decides it from the scenario alone
(the room's true walls and furniture, every person's true path), for generated rooms.

**Configuration space.** The chair is its rectangle (``rear`` behind the axle, ``front``
ahead, ``half`` each side). On a grid of the rooms (``cell`` m) and ``headings`` headings
ψ_k, a pose (x, y, ψ_k) of the axle is *free* when the rectangle keeps ``wall`` from every
wall and box and ``person`` from every person's outline. The obstacles of heading k are
the obstacle cells correlated with the rectangle at ψ_k grown by the margin (the
Minkowski sum, by FFT: :func:`scipy.signal.fftconvolve`, one per heading) — the
configuration-space obstacles of Lozano-Pérez (1983). A differential drive turns in place
and drives along its heading; it is small-time locally controllable, so wherever a
collision-free path of the rectangle exists in the open free space, one the chair can
drive exists too (Laumond et al., 1994: with reversing allowed, as here). The question is
therefore whether the start pose and a goal pose lie in one connected component of the
free (x, y, ψ) cells, ψ wrapping round (:func:`scipy.ndimage.label` on the 3-D grid).

A goal pose has the whole rectangle beyond the far face of the door wall (the metric's
``crossed``: the footprint past the door line by more than the wall's thickness).

**Time.** The chair moves at most ``speed`` m/s and turns at most ``turn_rate`` rad/s;
people walk their true paths. The poses the chair can be in at time t_n = n ``dt`` form a
set R_n of free cells: R_0 is the start, and R_{n+1} is R_n grown inside the cells free
at t_{n+1} (people at their positions then) by ``speed``·``dt``/``cell`` unit moves of
one cell in x and y and one heading in ψ (:func:`scipy.ndimage.binary_dilation` with a
mask, ψ wrapping): the chair cannot jump across an obstacle, and it turns at up to one
heading a cell. A clear path *exists within the time limit* when some R_n with t_n +
``settle`` no later than the time limit holds a goal pose. Waiting is free (R_n ⊂
R_{n+1} where nothing moved in), so a person who stands in the way for a while and walks
on leaves the way open after they go. Once nobody moves any more the rest is
connectivity: does a free component hold a reached pose and a goal pose
(:func:`scipy.ndimage.label`)?

**Generous, not strict.** Every margin is reduced by half a cell's diagonal (the grid
never makes a pose look blocked that is free), headings are 360°/``headings`` apart
(a thin obstacle between two of them is not seen), the step box is larger than the
chair's reach in ``dt`` along every direction (and the time after the last person
stopped is not counted), people are tested at the instants t_n
only, and a path through the free space
may need manoeuvres the planner does not make (a three-point turn): the set of runs
counted feasible is a superset of those the chair can cross, a hard denominator for the
pipeline. Room openings (recesses, a second door) are left out: generated people rooms
have none (``twin.clutter``); with them the walls are taken whole.

:func:`disc_path_exists` is the older, looser test kept for comparison: a disc of the
chair's half width instead of the rectangle (it lets the chair slip between a person and
the door where the rectangle cannot turn in).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.signal import fftconvolve


@dataclass(frozen=True)
class ChairShape:
    """The rectangle of the oracle (m): the default chair's footprint (models/chair)."""

    rear: float = 0.25
    front: float = 0.75
    half: float = 0.31

    @property
    def reach(self) -> float:
        return math.hypot(max(self.rear, self.front), self.half)


def _grid(scenario, cell: float):
    room = scenario.room
    W, D, B, t = room.width, room.depth, room.beyond, room.wall_thickness
    x0, y0 = -0.3, -0.3
    nx, ny = int(math.ceil((W + 0.6) / cell)), int(math.ceil((D + t + B + 0.6) / cell))
    xs = x0 + (np.arange(nx) + 0.5) * cell
    ys = y0 + (np.arange(ny) + 0.5) * cell
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    return X, Y, x0, y0


def _start_in_room(scenario) -> tuple[float, float, float]:
    """The chair's start pose (x, y, ψ) in the room's frame."""
    room = scenario.room
    sx, sy = room.to_room(np.asarray(scenario.start[:2], float))
    return float(sx), float(sy), float(scenario.start[2]) - room.rotation


def _static_solid(scenario, X, Y) -> np.ndarray:
    """Walls (outside the rooms, the door wall but its opening) and furniture, room frame."""
    room = scenario.room
    W, D, B, t = room.width, room.depth, room.beyond, room.wall_thickness
    solid = (X < 0) | (X > W) | (Y < 0) | (Y > D + t + B)
    xl, xr = sorted(float(v) for v in room.to_room(scenario.door.jambs)[:, 0])
    solid |= (Y >= D) & (Y <= D + t) & ((X < xl) | (X > xr))
    for b in room.furniture:
        if b.shape == "cylinder":
            solid |= (X - b.x) ** 2 + (Y - b.y) ** 2 <= b.sx * b.sx
        else:
            solid |= (np.abs(X - b.x) <= b.sx) & (np.abs(Y - b.y) <= b.sy)
    return solid


def _kernels(shape: ChairShape, margin: float, cell: float, headings: int) -> list[np.ndarray]:
    """For each heading, the offsets (obstacle − axle) that break ``margin``: cells within
    ``margin`` − half a diagonal of the rectangle, as a square array centred on the axle
    and flipped for :func:`fftconvolve` (correlation)."""
    m = max(margin - 0.5 * math.sqrt(2.0) * cell, 0.0)
    R = int(math.ceil((shape.reach + m) / cell)) + 1
    o = np.arange(-R, R + 1) * cell
    DX, DY = np.meshgrid(o, o, indexing="ij")
    out = []
    for k in range(headings):
        psi = 2.0 * math.pi * k / headings
        c, s = math.cos(psi), math.sin(psi)
        lx, ly = c * DX + s * DY, -s * DX + c * DY
        ex = np.abs(lx - 0.5 * (shape.front - shape.rear)) - 0.5 * (shape.front + shape.rear)
        ey = np.abs(ly) - shape.half
        gap = np.where((ex > 0) & (ey > 0), np.hypot(ex, ey), np.maximum(ex, ey))
        out.append((gap < m).astype(float)[::-1, ::-1])
    return out


def _blocked(occ: np.ndarray, kernels: list[np.ndarray]) -> np.ndarray:
    """(headings, nx, ny): axle poses whose grown rectangle meets an ``occ`` cell."""
    if not occ.any():
        return np.zeros((len(kernels), *occ.shape), bool)
    o = occ.astype(float)
    return np.stack([fftconvolve(o, k, mode="same") > 0.5 for k in kernels])


def _person_kernels(shape: ChairShape, radius: float, margin: float, cell: float,
                    headings: int) -> np.ndarray:
    """(headings, 2R+1, 2R+1): axle cells (relative to a person's cell) whose rectangle at
    heading k comes within ``margin`` of the person's outline; the margin less a cell's
    diagonal (the person rounded to its cell, and the grid)."""
    m = max(radius + margin - math.sqrt(2.0) * cell, 0.0)
    R = int(math.ceil((shape.reach + m) / cell)) + 1
    o = np.arange(-R, R + 1) * cell
    DX, DY = np.meshgrid(o, o, indexing="ij")  # axle − person
    out = np.zeros((headings, 2 * R + 1, 2 * R + 1), bool)
    for k in range(headings):
        psi = 2.0 * math.pi * k / headings
        c, s = math.cos(psi), math.sin(psi)
        lx, ly = -(c * DX + s * DY), -(-s * DX + c * DY)  # the person in the chair's frame
        ex = np.abs(lx - 0.5 * (shape.front - shape.rear)) - 0.5 * (shape.front + shape.rear)
        ey = np.abs(ly) - shape.half
        gap = np.where((ex > 0) & (ey > 0), np.hypot(ex, ey), np.maximum(ex, ey))
        out[k] = gap < m
    return out


def _paste(blocked: np.ndarray, kernel: np.ndarray, i: int, j: int) -> None:
    """``blocked[:, i-R:i+R+1, j-R:j+R+1] |= kernel``, clipped to the grid."""
    R = kernel.shape[1] // 2
    _, nx, ny = blocked.shape
    a0, a1, b0, b1 = max(i - R, 0), min(i + R + 1, nx), max(j - R, 0), min(j + R + 1, ny)
    if a0 >= a1 or b0 >= b1:
        return
    blocked[:, a0:a1, b0:b1] |= kernel[:, a0 - (i - R):a1 - (i - R), b0 - (j - R):b1 - (j - R)]


def _grow(reach: np.ndarray, free: np.ndarray, steps: int) -> np.ndarray:
    """``reach`` grown by ``steps`` unit moves (one cell in x and y, one heading) inside
    ``free``: :func:`scipy.ndimage.binary_dilation` with a mask, on the heading axis padded
    by ``steps`` layers from its other end so that ψ wraps round."""
    K = reach.shape[0]
    P = min(steps, K)
    idx = np.arange(-P, K + P) % K
    grown = ndimage.binary_dilation(reach[idx], _CUBE, iterations=steps, mask=free[idx])
    out = grown[P:P + K].copy()
    out[K - P:] |= grown[:P]
    out[:P] |= grown[P + K:]
    return out & free


def _joined(reach: np.ndarray, free: np.ndarray, goal: np.ndarray) -> bool:
    """Does a component of ``free`` (6-connected, ψ wrapping) hold a ``reach`` cell and a
    ``goal`` cell?"""
    labels, n = ndimage.label(free)
    parent = np.arange(n + 1)

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = int(parent[a])
        return a

    both = free[0] & free[-1]
    for la, lb in set(zip(labels[0][both].tolist(), labels[-1][both].tolist(), strict=True)):
        ra, rb = find(la), find(lb)
        if ra != rb:
            parent[ra] = rb
    start = {find(int(v)) for v in np.unique(labels[reach & free]) if v}
    return any(find(int(v)) in start for v in np.unique(labels[goal & free]) if v)


_CUBE = np.ones((3, 3, 3), bool)


def _stops(person) -> float:
    """When ``person`` stands still for good: the time of the last waypoint that moved."""
    w = np.asarray(person.waypoints, float)
    moved = np.flatnonzero(np.hypot(*np.diff(w[:, :2], axis=0).T) > 1e-9)
    return float(w[moved[-1] + 1, 2]) if len(moved) else 0.0


def clear_path_exists(scenario, *, shape: ChairShape = ChairShape(), wall: float = 0.05,
                      person: float = 0.2, cell: float = 0.05, headings: int = 48,
                      dt: float = 0.5, speed: float = 0.8, settle: float = 5.0) -> bool:
    """Whether a footprint-clear way through the doorway exists within the time limit
    (module doc). Generated rooms only (``scenario.room``); no doorway, no way."""
    if scenario.room is None or scenario.door is None:
        return False
    room, (X, Y, x0, y0) = scenario.room, _grid(scenario, cell)
    nx, ny = X.shape
    D, t = room.depth, room.wall_thickness
    static_free = ~_blocked(_static_solid(scenario, X, Y), _kernels(shape, wall, cell,
                                                                     headings))
    # goal: the whole rectangle beyond the door wall's far face
    psis = 2.0 * math.pi * np.arange(headings) / headings
    low = np.array([min(math.sin(p) * lx + math.cos(p) * ly
                        for lx in (-shape.rear, shape.front) for ly in (-shape.half, shape.half))
                    for p in psis])
    goal = (Y[None, :, :] + low[:, None, None] > D + t + 0.02) & static_free
    if not goal.any():
        return False
    sx, sy, spsi = _start_in_room(scenario)
    start = (int(round((spsi % (2 * math.pi)) / (2 * math.pi) * headings)) % headings,
             min(max(int((sx - x0) / cell), 0), nx - 1),
             min(max(int((sy - y0) / cell), 0), ny - 1))
    kernels = {}
    for p in scenario.people:
        if p.radius not in kernels:
            kernels[p.radius] = _person_kernels(shape, p.radius, person, cell, headings)

    def free_at(tt: float) -> np.ndarray:
        blocked = np.zeros_like(static_free)
        for p in scenario.people:
            cx, cy = room.to_room(np.asarray(p.position(tt), float))
            _paste(blocked, kernels[p.radius], int(round((cx - x0) / cell - 0.5)),
                   int(round((cy - y0) / cell - 0.5)))
        return static_free & ~blocked

    still = max([_stops(p) for p in scenario.people] + [0.0])
    steps = max(1, int(math.ceil(speed * dt / cell)))
    reach = np.zeros_like(static_free)
    reach[start] = static_free[start]
    n_steps = int(math.floor((scenario.time_limit - settle) / dt + 1e-9))
    for n in range(1, n_steps + 1):
        tt = n * dt
        if tt >= still:  # nobody moves any more: the rest is connectivity
            return _joined(reach, free_at(tt), goal)
        reach = _grow(reach, free_at(tt), steps)
        if not reach.any():
            return False
        if (reach & goal).any():
            return True
    return False


def disc_path_exists(scenario, *, half_width: float = 0.31, wall: float = 0.05,
                     person: float = 0.2, cell: float = 0.05, window: float = 6.0,
                     step: float = 1.0, settle: float = 15.0, beyond: float = 0.6) -> bool:
    """The older test (module doc): a disc of radius ``half_width`` whose centre (the
    footprint's centre at the start) reaches ``beyond`` past the door line."""
    if scenario.room is None or scenario.door is None:
        return False
    room, (X, Y, x0, y0) = scenario.room, _grid(scenario, cell)
    nx, ny = X.shape
    D, t = room.depth, room.wall_thickness
    free_static = ndimage.distance_transform_edt(~_static_solid(scenario, X, Y)) * cell \
        > half_width + wall
    sx, sy, spsi = _start_in_room(scenario)
    centre = (sx + 0.25 * math.cos(spsi), sy + 0.25 * math.sin(spsi))
    i0 = min(max(int((centre[0] - x0) / cell), 0), nx - 1)
    j0 = min(max(int((centre[1] - y0) / cell), 0), ny - 1)
    goal = Y >= D + t + beyond
    last = scenario.time_limit - window - settle
    for t0 in np.arange(0.0, max(last, 0.0) + 1e-9, step):
        free = free_static.copy()
        for p in scenario.people:
            grow = half_width + person + p.radius
            for tt in np.arange(t0, t0 + window + 1e-9, 0.25):
                cx, cy = room.to_room(np.asarray(p.position(tt), float))
                free &= (X - cx) ** 2 + (Y - cy) ** 2 > grow * grow
        if not free[i0, j0]:
            continue
        labels, _ = ndimage.label(free)
        if labels[i0, j0] and np.any(labels[goal] == labels[i0, j0]):
            return True
    return False
