"""The bridge to the C++ core: the core's copies of a World, a Scenario and Margins."""
from __future__ import annotations

import numpy as np

from .. import _core
from .scenario import Margins, Scenario

__all__ = ["core_world", "core_scenario", "core_margins"]

_WORLD_CACHE: dict = {}


def core_world(world) -> "_core.World":
    """The core's copy of a Python World (built once per World object)."""
    key = id(world)
    hit = _WORLD_CACHE.get(key)
    if hit is not None and hit[0] is world:
        return hit[1]
    cw = _core.World(np.ascontiguousarray(world.elevation, dtype=float),
                     np.ascontiguousarray(world.drivable, dtype=bool), float(world.cell_size),
                     (float(world.origin[0]), float(world.origin[1])),
                     [np.asarray(p, dtype=float) for p in world.nofly])
    _WORLD_CACHE.clear()  # one world at a time is the common case; keep memory bounded
    _WORLD_CACHE[key] = (world, cw)
    return cw


def core_scenario(sc: Scenario) -> "_core.Scenario":
    c = _core.Scenario()
    c.start_uav = np.asarray(sc.start_uav, dtype=float)
    c.goal_uav = np.asarray(sc.goal_uav, dtype=float)
    c.start_ugv = np.asarray(sc.start_ugv, dtype=float)
    c.goal_ugv = np.asarray(sc.goal_ugv, dtype=float)
    c.heading_uav = float(sc.heading_uav or 0.0)
    c.heading_ugv = float(sc.heading_ugv or 0.0)
    c.speed_uav, c.pitch_uav = float(sc.speed_uav), float(sc.pitch_uav)
    c.speed_ugv, c.steer_ugv = float(sc.speed_ugv), float(sc.steer_ugv)
    c.N = int(sc.N)
    c.dt = float(sc.dt)
    L, cl = sc.limits, _core.Limits()
    cl.uav_v_max, cl.ugv_v_max = L.uav_v_max, L.ugv_v_max
    cl.uav_a_max, cl.ugv_a_max = L.uav_a_max, L.ugv_a_max
    cl.h_min_m, cl.h_max_m = L.h_min_m, L.h_max_m
    cl.uav_clearance_m, cl.ugv_clearance_m = L.uav_clearance_m, L.ugv_clearance_m
    cl.link_max_m = L.link_max_m
    cl.uav_pitch_rate_max, cl.uav_yaw_rate_max = L.uav_pitch_rate_max, L.uav_yaw_rate_max
    cl.uav_pitch_max, cl.ugv_steer_max = L.uav_pitch_max, L.ugv_steer_max
    cl.ugv_steer_rate_max, cl.wheelbase_m = L.ugv_steer_rate_max, L.wheelbase_m
    cl.ugv_lat_acc_max, cl.uav_bank_max = L.ugv_lat_acc_max, L.uav_bank_max
    c.limits = cl
    w = _core.Weights()
    w.b1, w.b2, w.b3, w.b4, w.b5 = sc.weights.as_tuple()
    c.weights = w
    c.penalty_weight = float(sc.penalty_weight)
    c.terminal_weight = float(sc.terminal_weight)
    return c


def core_margins(m: Margins) -> "_core.Margins":
    c = _core.Margins()
    c.band, c.clearance, c.nofly, c.link, c.lat, c.bank = (
        m.band, m.clearance, m.nofly, m.link, m.lat, m.bank)
    return c

