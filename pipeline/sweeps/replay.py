"""Replay files: a generated sweep scenario written back as a scenario TOML file, so that
``wheelchair-twin run FILE.toml`` replays a sweep run bit for bit."""

from __future__ import annotations

import math


def _deg_exact(rad: float) -> float:
    """A degree value whose ``math.radians`` is exactly ``rad`` (for bit-exact replay)."""
    d = math.degrees(rad)
    for _ in range(64):
        r = math.radians(d)
        if r == rad:
            return d
        d = math.nextafter(d, math.inf if r < rad else -math.inf)
    return math.degrees(rad)


def scenario_toml(sc) -> str:
    """A scenario file (``twin.scenario`` format) that loads back into ``sc``'s run:
    ``wheelchair-twin run FILE.toml`` replays a sweep run bit for bit."""
    r = sc.room
    if r is None:
        raise ValueError("scenario_toml writes generated rooms only")
    lines = [f"# replay of {sc.source}", f'name = "{sc.name}"', f"seed = {sc.seed}",
             f"time_limit = {sc.time_limit!r}", "", "[room]",
             f"width = {r.width!r}", f"depth = {r.depth!r}",
             f"wall_thickness = {r.wall_thickness!r}", f"wall_height = {r.wall_height!r}"]
    if r.door_width is None:
        lines.append("no_door = true")
    else:
        lines.append(f"door_width = {r.door_width!r}")
    lines += [f'disposition = "{r.disposition}"', f"door_offset = {r.door_offset!r}",
              f"beyond = {r.beyond!r}"]
    if r.rotation != 0.0:
        lines.append(f"rotation_deg = {_deg_exact(r.rotation)!r}")
    if r.door_reveal != 0.0:
        lines.append(f"door_reveal = {r.door_reveal!r}")
    for key, boxes in (("furniture", r.furniture), ("patches", r.patches)):
        for b in boxes:
            fields = [f"x = {b.x!r}", f"y = {b.y!r}", f"sx = {b.sx!r}", f"sy = {b.sy!r}",
                      f"height = {b.height!r}", f"friction = {b.friction!r}"]
            if key == "furniture":
                fields.append(f'shape = "{b.shape}"')
            lines += ["", f"[[room.{key}]]", *fields]
    for o in r.openings:
        lines += ["", "[[room.openings]]", f'wall = "{o.wall}"', f"at = {o.at!r}",
                  f"width = {o.width!r}", f"depth = {o.depth!r}"]
    lines += ["", "[start]", f"x = {float(sc.start[0])!r}",
              f"y = {float(sc.start[1])!r}", f"psi_deg = {_deg_exact(float(sc.start[2]))!r}"]
    for person in sc.people:
        wps = ", ".join("[" + ", ".join(repr(float(x)) for x in w) + "]"
                        for w in person.waypoints)
        lines += ["", "[[people]]", f"waypoints = [{wps}]", f"radius = {person.radius!r}"]
    n = sc.noise
    lines += ["", "[sensor]", f"range_sigma = {n.range_sigma!r}", f"dropout = {n.dropout!r}",
              f"max_range = {n.max_range!r}", f"beams = {n.beams}", f"fov_deg = {n.fov_deg!r}",
              f"encoder_ticks = {n.encoder_ticks}", "", "[chair]",
              f"occupant_mass = {float(sc.occupant_mass)!r}", ""]
    return "\n".join(lines)
