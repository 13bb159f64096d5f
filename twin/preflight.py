"""What a scenario file cannot say by its fields alone, checked on the compiled scene before
a run: the chair's start pose free of walls, furniture and people, and a user room's
``[door]`` jambs at the two ends of a real gap in a wall.

:func:`check_scene` compiles the scene as the run will (so a broken MJCF is reported here
too) and raises :class:`twin.errors.InputError` naming the scenario file and the field.
"""

from __future__ import annotations

import numpy as np

from wheelchair_twin.twin.errors import InputError
from wheelchair_twin.twin.scenario import Scenario

#: height of the door test rays above the floor (m): the laser's
RAY_Z = 0.32
#: how far a jamb may be from where the gap's side really is (m)
JAMB_TOL = 0.15


def check_scene(sc: Scenario) -> None:
    """Raise :class:`InputError` if the scene of ``sc`` cannot be run (module doc)."""
    import mujoco

    from wheelchair_twin.twin.sim import Twin

    tw = Twin(sc, seed=0, laser=False)
    # the start pose itself, before the reset lets the chair settle (physics would push a
    # chair out of a wall, metres away, and the check would pass)
    mujoco.mj_resetData(tw.model, tw.data)
    tw._place_people(0.0)
    mujoco.mj_forward(tw.model, tw.data)
    clearance = tw.clearance()
    if not clearance > 0.0:
        raise InputError(sc.source, "start", "the chair at its start pose overlaps a wall, "
                         "furniture or a person; move [start] into free space")
    if sc.door is not None and sc.mjcf is not None:
        _check_user_door(tw, sc)


def _ray(tw, point: np.ndarray, direction: np.ndarray) -> float:
    """Distance to the first obstacle (laser groups) along ``direction``, inf if none."""
    import mujoco

    from wheelchair_twin.twin.sim import LASER_GROUPS

    geom = np.zeros(1, np.int32)
    pnt = np.array([point[0], point[1], RAY_Z], float)
    vec = np.array([direction[0], direction[1], 0.0], float)
    dist = mujoco.mj_ray(tw.model, tw.data, pnt, vec, LASER_GROUPS, 1, -1, geom)
    return float(dist) if dist >= 0 else float("inf")


def _check_user_door(tw, sc: Scenario) -> None:
    door = sc.door
    a, b = door.jambs
    width = door.width
    t = (b - a) / width
    inside = door.midpoint + door.normal * (door.wall_thickness / 2)
    # open: from inside the room straight through the doorway, nothing within the wall
    before = door.midpoint - 0.3 * door.normal
    if _ray(tw, before, door.normal) < 0.3 + door.wall_thickness + 0.1:
        raise InputError(sc.source, "door.jambs", "there is no gap in the wall between the "
                         "jambs: something blocks the doorway")
    # the jambs: a gap's sides are there, along the door line within the wall
    for sign, name in ((-1.0, "first"), (1.0, "second")):
        d = _ray(tw, inside, sign * t)
        if not abs(d - width / 2) <= JAMB_TOL:
            found = "no wall" if not np.isfinite(d) else f"a wall {d:.2f} m from the middle"
            raise InputError(sc.source, "door.jambs", f"the {name} jamb is not at the side "
                             f"of a gap in the room's walls ({found}, expected "
                             f"{width / 2:.2f} m)")
