"""Does a footprint-clear way through the doorway exist at all? An oracle for sweeps.

A sweep with people asks the pipeline to cross in ≥ 98 % of the runs *in which a clear
path exists within the time limit*; that set must not be defined by the pipeline's own
success. This module decides it from the scenario alone (the room's true walls and
furniture, every person's true path), for generated rooms:

The chair contains a disc of its half width w/2 (its narrowest dimension), so wherever
the chair can go with margin m, that disc can go with margin m. On a 5 cm grid of the
room and the room beyond the doorway, the free cells of such a disc are those farther
than w/2 + ``wall`` from every wall and box, and farther than w/2 + ``person`` + r from
every position a person takes during a time window. A clear path *exists within the time
limit* when, for some window [t, t + ``window``] with t + ``window`` + ``settle`` no
later than the time limit (windows start every ``step`` s), the disc's free cells
connect its start (the centre of the chair's footprint at the start pose) to the far
room, ``beyond`` past the door line (the footprint's centre there puts the whole chair
through). People are frozen as the union of their positions over the window — a
window's length is the time the chair needs to get through the region where they walk,
so a person who walks across and away leaves a window free.

This is a necessary condition only for the static part (a disc passes where the chair
does), an approximation for people; it counts a run as feasible more often than the
chair can manage, never less for the walls: a harder denominator for the pipeline.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage


def clear_path_exists(scenario, *, half_width: float = 0.31, wall: float = 0.05,
                      person: float = 0.2, cell: float = 0.05, window: float = 6.0,
                      step: float = 1.0, settle: float = 15.0, beyond: float = 0.6) -> bool:
    """Whether a clear way exists within the time limit (module doc). Generated rooms
    only (``scenario.room``); a scenario without a doorway has none."""
    room, door = scenario.room, scenario.door
    if room is None or door is None:
        return False
    W, D, B, t = room.width, room.depth, room.beyond, room.wall_thickness
    x0, y0 = -0.3, -0.3
    nx, ny = int(math.ceil((W + 0.6) / cell)), int(math.ceil((D + t + B + 0.6) / cell))
    xs = x0 + (np.arange(nx) + 0.5) * cell
    ys = y0 + (np.arange(ny) + 0.5) * cell
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    solid = (X < 0) | (X > W) | (Y < 0) | (Y > D + t + B)
    (xl, _), (xr, _) = door.jambs
    solid |= (Y >= D) & (Y <= D + t) & ((X < xl) | (X > xr))
    for b in room.furniture:
        solid |= (np.abs(X - b.x) <= b.sx) & (np.abs(Y - b.y) <= b.sy)
    free_static = ndimage.distance_transform_edt(~solid) * cell > half_width + wall
    sx, sy, spsi = (float(v) for v in scenario.start)
    centre = (sx + 0.25 * math.cos(spsi), sy + 0.25 * math.sin(spsi))
    i0 = min(max(int((centre[0] - x0) / cell), 0), nx - 1)
    j0 = min(max(int((centre[1] - y0) / cell), 0), ny - 1)
    goal = Y >= D + t + beyond
    last = scenario.time_limit - window - settle
    for start in np.arange(0.0, max(last, 0.0) + 1e-9, step):
        free = free_static.copy()
        for p in scenario.people:
            grow = half_width + person + p.radius
            for tt in np.arange(start, start + window + 1e-9, 0.25):
                cx, cy = p.position(tt)
                free &= (X - cx) ** 2 + (Y - cy) ** 2 > grow * grow
        if not free[i0, j0]:
            continue
        labels, _ = ndimage.label(free)
        if labels[i0, j0] and np.any(labels[goal] == labels[i0, j0]):
            return True
    return False
