"""Input validation before the core is called: every error names the field and the value.

The bounds of a scenario are the core's to check (Scenario.validate() calls it); what is
checked here is what needs the world (points on the map, on the road, clear of terrain
and no-fly zones, within the link) and the run's settings."""
from __future__ import annotations

import math

import numpy as np

from .scenario import Scenario

__all__ = ["validate_problem", "validate_settings"]


def _fmt(p) -> str:
    return "(" + ", ".join(f"{float(v):g}" for v in p) + ")"


def validate_problem(world, sc: Scenario) -> None:
    """Raise ValueError naming the field when `sc` cannot be planned on `world`: first the
    scenario's own bounds (the core's validate(), the one definition of them), then its
    points against the world."""
    sc.validate()
    L = sc.limits
    su, gu, sg, gg = (np.asarray(p, dtype=float).reshape(-1)
                      for p in (sc.start_uav, sc.goal_uav, sc.start_ugv, sc.goal_ugv))
    xmin, xmax, ymin, ymax = world.bounds
    for name, p in (("start_uav", su), ("goal_uav", gu), ("start_ugv", sg), ("goal_ugv", gg)):
        if not (xmin <= p[0] <= xmax and ymin <= p[1] <= ymax):
            raise ValueError(f"{name} {_fmt(p)} is outside the map x [{xmin:g}, {xmax:g}], "
                             f"y [{ymin:g}, {ymax:g}]")
    for name, p in (("start_ugv", sg), ("goal_ugv", gg)):
        clr = float(world.clearance(p[0], p[1]))
        if clr < L.ugv_clearance_m:
            where = "off the road" if not _drivable_at(world, p) else "too close to terrain"
            raise ValueError(f"{name} {_fmt(p)} is {where}: {clr:.2f} m from the nearest "
                             f"non-drivable cell, needs {L.ugv_clearance_m:g} m")
    for name, p, ground_xy in (("start_uav", su, sg), ("goal_uav", gu, gg)):
        terrain = float(world.height(p[0], p[1]))
        if p[2] - terrain < L.uav_clearance_m:
            raise ValueError(f"{name} {_fmt(p)} is {p[2] - terrain:.2f} m above the terrain "
                             f"({terrain:.2f} m), needs {L.uav_clearance_m:g} m")
        h = p[2] - float(world.height(ground_xy[0], ground_xy[1]))
        if not (L.h_min_m <= h <= L.h_max_m):
            raise ValueError(f"{name} {_fmt(p)} is {h:.2f} m over the ground under the UGV, "
                             f"outside the band [{L.h_min_m:g}, {L.h_max_m:g}] m")
        if bool(world.in_nofly(p[0], p[1])):
            raise ValueError(f"{name} {_fmt(p)} is inside a no-fly zone")
    h0 = su[2] - float(world.height(sg[0], sg[1]))
    sep = math.sqrt((su[0] - sg[0]) ** 2 + (su[1] - sg[1]) ** 2 + h0 ** 2)
    if sep > L.link_max_m:
        raise ValueError(f"start separation of UAV {_fmt(su)} and UGV {_fmt(sg)} is {sep:.2f} m, "
                         f"above the link range {L.link_max_m:g} m")


def _drivable_at(world, p) -> bool:
    x0, y0 = world.origin
    c = int(round((p[0] - x0) / world.cell_size))
    r = int(round((p[1] - y0) / world.cell_size))
    rows, cols = world.drivable.shape
    return 0 <= r < rows and 0 <= c < cols and bool(world.drivable[r, c])


def validate_settings(particles, iterations, seed, threads, time_limit_s) -> None:
    if isinstance(particles, bool) or not isinstance(particles, (int, np.integer)) or particles < 2:
        raise ValueError(f"particles must be an integer >= 2, got {particles!r}")
    if isinstance(iterations, bool) or not isinstance(iterations, (int, np.integer)) or iterations < 1:
        raise ValueError(f"iterations must be an integer >= 1, got {iterations!r}")
    if seed is not None and (not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**64):
        raise ValueError(f"seed must be an integer in [0, 2^64), got {seed!r}")
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 0:
        raise ValueError(f"threads must be an integer >= 0 (0 = all cores), got {threads!r}")
    if time_limit_s is not None and (isinstance(time_limit_s, bool)
                                     or not isinstance(time_limit_s, (int, float, np.number))
                                     or not time_limit_s >= 0):
        raise ValueError(f"time_limit_s must be >= 0, got {time_limit_s!r}")
