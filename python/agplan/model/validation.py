"""Input validation before the core is called: every error names the field and the value.

The bounds of a scenario are the core's to check (Scenario.validate() calls it); what is
checked here is what needs the world (points on the map, on the road, clear of terrain
and no-fly zones, within the link) and the run's settings."""
from __future__ import annotations

import math

import numpy as np

from .fields import checked
from .scenario import Scenario

__all__ = ["validate_problem", "validate_settings", "nearest_road_point", "uav_z_range",
           "describe_nearest", "ROAD_ROOM_M"]

# Extra EDT a suggested road point has beyond the UGV clearance: the guided seeding's
# road search (roads.road_path) starts only on cells with that much room.
ROAD_ROOM_M = 1.5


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
                             f"non-drivable cell, needs {L.ugv_clearance_m:g} m; "
                             + describe_nearest(world, p, L))
    for name, p, ground_xy in (("start_uav", su, sg), ("goal_uav", gu, gg)):
        terrain = float(world.height(p[0], p[1]))
        lo, hi = uav_z_range(world, p, ground_xy, L)
        if p[2] - terrain < L.uav_clearance_m:
            raise ValueError(f"{name} {_fmt(p)} is {p[2] - terrain:.2f} m above the terrain "
                             f"({terrain:.2f} m), needs {L.uav_clearance_m:g} m; "
                             f"{_z_hint(lo, hi)}")
        h = p[2] - float(world.height(ground_xy[0], ground_xy[1]))
        if not (L.h_min_m <= h <= L.h_max_m):
            raise ValueError(f"{name} {_fmt(p)} is {h:.2f} m over the ground under the UGV, "
                             f"outside the band [{L.h_min_m:g}, {L.h_max_m:g}] m (z is "
                             f"absolute); {_z_hint(lo, hi)}")
        if bool(world.in_nofly(p[0], p[1])):
            raise ValueError(f"{name} {_fmt(p)} is inside a no-fly zone")
    h0 = su[2] - float(world.height(sg[0], sg[1]))
    sep = math.sqrt((su[0] - sg[0]) ** 2 + (su[1] - sg[1]) ** 2 + h0 ** 2)
    if sep > L.link_max_m:
        raise ValueError(f"start separation of UAV {_fmt(su)} and UGV {_fmt(sg)} is {sep:.2f} m, "
                         f"above the link range {L.link_max_m:g} m")


def nearest_road_point(world, xy, limits):
    """(x, y, distance m) of the cell centre nearest to xy where both vehicles may start:
    EDT >= the UGV clearance + ROAD_ROOM_M (or at least the clearance, where no cell has
    the room), outside every no-fly zone. None when the world has no such cell."""
    edt = world.edt_grid
    need = limits.ugv_clearance_m
    ok = edt >= need + ROAD_ROOM_M
    if not ok.any():
        ok = edt >= need
    ok = ok & ~world.nofly_mask
    if not ok.any():
        return None
    rows, cols = np.nonzero(ok)
    x0, y0 = world.origin
    xs, ys = x0 + cols * world.cell_size, y0 + rows * world.cell_size
    d2 = (xs - float(xy[0])) ** 2 + (ys - float(xy[1])) ** 2
    k = int(np.argmin(d2))
    return float(xs[k]), float(ys[k]), math.sqrt(float(d2[k]))


def uav_z_range(world, uav_xy, ugv_xy, limits):
    """(lowest, highest) absolute z of a UAV over uav_xy with its UGV at ugv_xy: inside
    the band over the ground under the UGV and the clearance over the terrain below it."""
    ground = float(world.height(float(ugv_xy[0]), float(ugv_xy[1])))
    terrain = float(world.height(float(uav_xy[0]), float(uav_xy[1])))
    return (max(ground + limits.h_min_m, terrain + limits.uav_clearance_m),
            ground + limits.h_max_m)


def _z_hint(lo: float, hi: float) -> str:
    if lo > hi:
        return "no z satisfies both the band and the terrain clearance there"
    return f"here z must be in [{lo:.2f}, {hi:.2f}] m"


def describe_nearest(world, xy, limits) -> str:
    """Words naming the nearest valid road point to xy and the z a UAV needs over it."""
    near = nearest_road_point(world, xy, limits)
    if near is None:
        return "the world has no road cell with that clearance"
    x, y, d = near
    lo, hi = uav_z_range(world, (x, y), (x, y), limits)
    ground = float(world.height(x, y))
    return (f"the nearest valid road point is ({x:g}, {y:g}), {d:.2f} m away; a UAV over it "
            f"flies {lo - ground:g}-{hi - ground:g} m over the ground there, absolute z in "
            f"[{lo:.2f}, {hi:.2f}] m")


def _drivable_at(world, p) -> bool:
    x0, y0 = world.origin
    c = int(round((p[0] - x0) / world.cell_size))
    r = int(round((p[1] - y0) / world.cell_size))
    rows, cols = world.drivable.shape
    return 0 <= r < rows and 0 <= c < cols and bool(world.drivable[r, c])


def validate_settings(particles, iterations, seed, threads, time_limit_s) -> None:
    """The run's settings, by the one scheme for what users type (model.fields)."""
    checked("particles", particles, "integer", minimum=2)
    checked("iterations", iterations, "integer", minimum=1)
    checked("seed", seed, "integer", minimum=0, below=2**64, optional=True)
    checked("threads", threads, "integer", minimum=0, note="(0 = all cores)")
    checked("time_limit_s", time_limit_s, "number", minimum=0, optional=True)
