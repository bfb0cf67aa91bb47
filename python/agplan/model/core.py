"""The bridge to the C++ core: the core's copies of a World, a Scenario and Margins, and
the core's exact rollout and judgement of finished states, the source of every reported F."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .. import _core
from .scenario import Limits, Margins, Scenario

__all__ = ["core_world", "core_scenario", "core_limits", "core_margins", "exact_rollout",
           "evaluate_states", "without_lateral", "OBJECTIVE_KEYS"]

# The objective's terms, as result.json's "objective" lists them.
OBJECTIVE_KEYS = ("F", "F_plain_sum", "F_UAV_H", "F_UAV_E", "F_UAV_D", "F_UGV_E", "F_UGV_D",
                  "punish_uav", "punish_ugv", "punish_constraints")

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
    c.limits = core_limits(sc.limits)
    w = _core.Weights()
    w.b1, w.b2, w.b3, w.b4, w.b5 = sc.weights.as_tuple()
    c.weights = w
    c.penalty_weight = float(sc.penalty_weight)
    c.terminal_weight = float(sc.terminal_weight)
    return c


def core_limits(L: Limits) -> "_core.Limits":
    cl = _core.Limits()
    cl.uav_v_max, cl.ugv_v_max = L.uav_v_max, L.ugv_v_max
    cl.uav_a_max, cl.ugv_a_max = L.uav_a_max, L.ugv_a_max
    cl.h_min_m, cl.h_max_m = L.h_min_m, L.h_max_m
    cl.uav_clearance_m, cl.ugv_clearance_m = L.uav_clearance_m, L.ugv_clearance_m
    cl.link_max_m = L.link_max_m
    cl.uav_pitch_rate_max, cl.uav_yaw_rate_max = L.uav_pitch_rate_max, L.uav_yaw_rate_max
    cl.uav_pitch_max, cl.ugv_steer_max = L.uav_pitch_max, L.ugv_steer_max
    cl.ugv_steer_rate_max, cl.wheelbase_m = L.ugv_steer_rate_max, L.wheelbase_m
    cl.ugv_lat_acc_max, cl.uav_bank_max = L.ugv_lat_acc_max, L.uav_bank_max
    return cl


def core_margins(m: Margins) -> "_core.Margins":
    c = _core.Margins()
    c.band, c.clearance, c.nofly, c.link, c.lat, c.bank = (
        m.band, m.clearance, m.nofly, m.link, m.lat, m.bank)
    return c



def without_lateral(L: Limits) -> Limits:
    """The limits with the lateral-acceleration and bank limits switched off (the paper's
    exact setting, `lateral_limits=False`): infinity switches a limit off in the core."""
    return replace(L, ugv_lat_acc_max=math.inf, uav_bank_max=math.inf)


def _objective(terms) -> dict:
    return {k: float(terms[k]) for k in OBJECTIVE_KEYS}


def exact_rollout(world, sc: Scenario, controls):
    """The core's double-precision rollout of commanded controls (N, 5): (uav, ugv,
    effective controls, objective dict keyed by OBJECTIVE_KEYS), the objective as
    reported (its penalty measured as the verifier checks)."""
    roll = _core.simulate(core_world(world), core_scenario(sc),
                          np.ascontiguousarray(controls, dtype=float), _core.Margins.zero())
    return roll["uav"], roll["ugv"], roll["controls"], _objective(roll["terms"])


def evaluate_states(world, sc: Scenario, uav, ugv, lateral_limits: bool = True):
    """(controls (N, 5) by finite differences, objective dict keyed by OBJECTIVE_KEYS) of
    finished states uav (N+1, 7), ugv (N+1, 5), judged by the core exactly as
    exact_rollout judges a rollout. Raises ValueError on a shape that does not fit."""
    if not lateral_limits:
        sc = sc.with_(limits=without_lateral(sc.limits))
    out = _core.evaluate_states(core_world(world), core_scenario(sc),
                                np.ascontiguousarray(uav, dtype=float),
                                np.ascontiguousarray(ugv, dtype=float), _core.Margins.zero())
    return np.asarray(out["controls"]), _objective(out["terms"])
