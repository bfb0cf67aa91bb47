"""Replanning during the mission (issue 20): `replan()` plans the rest of a mission from the
state a plan has reached, for the world with the events known by then, within a wall-clock
budget; `simulate()` executes a plan step by step and replans at each event.

A plan here is an ordinary PlanResult whose states start at mission time `t0_s`
(`res.extra["t0_s"]`, 0 for the first plan) on the base world, with the events known
when it was made (`res.extra["events"]`): the world it was planned on is the base world
with those zones (`world_with`). A replan

- starts exactly at the reached state (position, speeds, headings, pitch, steering: every
  start-state field of Scenario), so the executed trajectory is continuous;
- holds the pair first where a delay is in force: the UGV brakes at once along its planned
  path and stands still until the delay ends, the UAV brakes along its own planned path so
  as to stay where the plan had it at the moment the UGV has reached (link and band as
  planned), then hovers;
- plans the rest with the swarm, warm-started from the current plan: the route is the
  current plan's own UGV path from the reached state (or, where a block cuts it, the road
  graph's detour from the nearest road point), and the first particles are the current
  plan's tracker knots shifted to the part of the route that is left, and knots that ride
  the plan's own speeds and heights on the new route;
- keeps the current plan where it still holds in the world as known now (the core's
  judgement) and costs less than the plan found;
- stops safely where the goal can no longer be reached (no road, or no plan the core
  judges feasible): the hold to the end of the horizon, status no_solution with the reason.

`wall_s` is the time from the event to the plan the vehicles follow (route, search, exact
rollout); the verifier's judgement of it (`verify_s`) comes after and is recorded apart.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Optional, Sequence

import numpy as np

from . import interrupts, planners
from .api import PlanResult, finish, plan
from .check.verify import metrics as compute_metrics, verify
from .io.events_file import PAIR_VEHICLES, events_of
from .model import bridge
from .model.angles import wrap
from .model.constants import GRAVITY
from .model.events import ZONE_KINDS, Event
from .model.fields import checked
from .model.scenario import Margins, Scenario
from .model.status import Status

__all__ = ["replan", "simulate", "SimulationResult", "world_with", "state_scenario",
           "hold_controls", "DEFAULT_BUDGET_S", "REPLAN_PARTICLES"]

DEFAULT_BUDGET_S = 0.2
# The share of a replan's budget kept for what follows the swarm (see _search).
_CHOICE_RESERVE = 0.125
# The swarm of a budgeted replan: small enough for many iterations within 0.2 s.
REPLAN_PARTICLES = 40
REPLAN_ITERATIONS = 400
# Cells of the world within this many cells of a block's polygon become undrivable: the
# optimiser's clearance (EDT of cell centres, bilinear) then keeps the exact distance.
_BLOCK_DILATION_CELLS = 1.5
_EPS_T = 1e-9
# How far along its planned path a replan looks for a point the road graph starts from.
_JOIN_M = 80.0


# ---------------------------------------------------------------------------- the world
_WORLDS: dict = {}


def world_with(world, events: Sequence[Event]):
    """The base `world` with the zones of `events`: a nofly polygon joins its no-fly zones,
    a block's cells (and those within 1.5 cells of it) become undrivable. The same world
    object for the same events (its grids are computed once)."""
    zones = tuple(e for e in events if e.kind in ZONE_KINDS)
    if not zones:
        return world
    key = (id(world), zones)
    hit = _WORLDS.get(key)
    if hit is not None and hit[0] is world:
        return hit[1]
    from .world import World
    from .world.polygons import signed_distance
    drivable = np.array(world.drivable, dtype=bool)
    X, Y = world.cell_centres()
    pts = np.column_stack([X.ravel(), Y.ravel()])
    for e in zones:
        if e.kind == "block":
            sd = signed_distance(pts, [np.asarray(e.polygon, float)])
            drivable &= ~(sd <= _BLOCK_DILATION_CELLS * world.cell_size).reshape(drivable.shape)
    nofly = list(world.nofly) + [np.asarray(e.polygon, float) for e in zones if e.kind == "nofly"]
    w = World(world.elevation, drivable, world.cell_size, world.origin, nofly)
    w.crs = world.crs
    w.source = {"kind": "user"}
    if len(_WORLDS) > 8:
        _WORLDS.clear()
    _WORLDS[key] = (world, w)
    return w


# ---------------------------------------------------------------------------- states
def state_scenario(sc: Scenario, uav_row, ugv_row, steps: int) -> Scenario:
    """`sc` starting from the states uav_row (7,), ugv_row (5,) with `steps` steps left:
    every start-state field (position, speed, heading, UAV pitch, UGV steering)."""
    u, g = np.asarray(uav_row, float), np.asarray(ugv_row, float)
    return sc.with_(start_uav=(float(u[0]), float(u[1]), float(u[2])),
                    start_ugv=(float(g[0]), float(g[1])), N=int(steps),
                    heading_uav=float(u[6]), heading_ugv=float(g[3]), speed_uav=float(u[3]),
                    pitch_uav=float(u[5]), speed_ugv=float(g[2]), steer_ugv=float(g[4]))


def _arc(P) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(np.asarray(P)[:, :2], axis=0).T))])


def _at(P, tau: float) -> np.ndarray:
    """The position of the states P (M, >= 3) at fractional index tau, linearly."""
    k0 = min(int(tau), len(P) - 2)
    f = tau - k0
    return (1 - f) * P[k0, :3] + f * P[k0 + 1, :3]


def hold_controls(sc: Scenario, uav_plan, ugv_plan, steps: int) -> np.ndarray:
    """Controls (steps, 5) that bring the pair to a stand from the start of `sc` and hold it:
    the UGV brakes at 90 % of its bound along its planned path `ugv_plan` (states from
    now on), steering as the plan steers at the same arc length; the UAV flies to where
    `uav_plan` had it at the moment the UGV has now reached along its path (so the link
    and the band stay as planned) and comes to rest there, within 90-97 % of its bounds.
    The states are the caller's to roll out (bridge.exact_rollout)."""
    L, dt = sc.limits, float(sc.dt)
    P_g, P_u = np.asarray(ugv_plan, float), np.asarray(uav_plan, float)
    s_plan = _arc(P_g)
    idx = np.arange(len(P_g), dtype=float)
    s_key = s_plan + 1e-9 * idx            # increasing where the plan stands still too
    g = np.array([sc.start_ugv[0], sc.start_ugv[1], sc.speed_ugv, sc.heading_ugv, sc.steer_ugv])
    q = np.array([sc.start_uav[0], sc.start_uav[1], sc.start_uav[2], sc.speed_uav, 0.0,
                  sc.pitch_uav, sc.heading_uav])
    b_g = 0.9 * L.ugv_a_max
    a_u = 0.9 * L.uav_a_max
    bank = min(L.uav_bank_max, math.radians(80.0))
    out = np.zeros((steps, 5))
    s = 0.0
    for i in range(steps):
        # UGV: brake, steer as the plan does at the arc length reached.
        x, y, v, h, st = g
        a = max(-b_g, -v / dt)
        s1 = s + v * dt
        v1 = v + a * dt
        target = float(np.interp(s1, s_plan, P_g[:, 4])) if v1 > 0 else st
        w = float(np.clip((target - st) / dt, -0.97 * L.ugv_steer_rate_max, 0.97 * L.ugv_steer_rate_max))
        w = float(np.clip(w, (-0.99 * L.ugv_steer_max - st) / dt, (0.99 * L.ugv_steer_max - st) / dt))
        g = np.array([x + v * math.cos(h) * dt, y + v * math.sin(h) * dt, v1,
                      h + v * math.tan(st) / L.wheelbase_m * dt, st + w * dt])
        s2 = s1 + v1 * dt
        s = s1
        # Where the UGV comes to rest: its Euler hops at this braking, summed.
        m = math.floor(v1 / (b_g * dt)) if v1 > 0 else -1
        s_rest = s1 + dt * ((m + 1) * v1 - b_g * dt * m * (m + 1) / 2.0)
        # UAV: at step i + 2 where the plan had it when the UGV was at arc length s2, and
        # at rest where the plan had it when the UGV was where it stops.
        T, T_rest = (_at(P_u, float(np.interp(a, s_key, idx))) for a in (s2, s_rest))
        xq, yq, zq, vq, _, pq, yawq = q
        p1 = np.array([xq + vq * math.cos(pq) * math.cos(yawq) * dt,
                       yq + vq * math.cos(pq) * math.sin(yawq) * dt, zq + vq * math.sin(pq) * dt])
        d = T - p1
        dist = float(np.linalg.norm(d))
        horiz = float(math.hypot(d[0], d[1]))
        # Toward the target as fast as it can still stop there, only while heading to it
        # (a target behind or beside: brake and turn); within 0.3 m of it, come to rest.
        err = wrap(math.atan2(d[1], d[0]) - yawq) if horiz > 0.3 else 0.0
        d_rest = float(np.linalg.norm(T_rest - p1))
        v_want = (min(dist / dt, math.sqrt(2.0 * 0.8 * L.uav_a_max * d_rest)) * max(0.0, math.cos(err))
                  if dist > 0.3 else 0.0)
        acc = float(np.clip((v_want - vq) / dt, -a_u, a_u))
        acc = float(np.clip(acc, -vq / dt, (L.uav_v_max - vq) / dt))
        r_max = 0.97 * L.uav_yaw_rate_max
        if vq > 0:
            r_max = min(r_max, math.tan(0.97 * bank) * GRAVITY / (vq * math.cos(pq)))
        r = float(np.clip(err / dt, -r_max, r_max))
        pitch_want = math.atan2(d[2], horiz) if dist > 0.3 else 0.0
        pitch_want = float(np.clip(pitch_want, -0.97 * L.uav_pitch_max, 0.97 * L.uav_pitch_max))
        qr = float(np.clip((pitch_want - pq) / dt, -0.97 * L.uav_pitch_rate_max,
                           0.97 * L.uav_pitch_rate_max))
        q = np.array([p1[0], p1[1], p1[2], vq + acc * dt, 0.0, pq + qr * dt, yawq + r * dt])
        out[i] = (acc, qr, r, a, w)
    return out


# ---------------------------------------------------------------------------- routes
def _tail(P_g, start_xy):
    """The planned UGV path from the point nearest `start_xy` on, with start_xy first and
    the standing-still points dropped."""
    P = np.asarray(P_g, float)[:, :2]
    j = int(np.argmin(np.hypot(*(P - np.asarray(start_xy, float)[:2]).T)))
    rest = P[j + 1:]
    if len(rest):
        keep = np.concatenate([[True], np.hypot(*np.diff(rest, axis=0).T) > 1e-3])
        rest = rest[keep]
        rest = rest[np.hypot(*(rest - start_xy[:2]).T) > 0.5] if len(rest) else rest
    return np.vstack([np.asarray(start_xy, float)[:2], rest])


class _Zones:
    """A world's terrain with only some of its no-fly zones (what a detour must go round)."""

    def __init__(self, world, polys):
        self.nofly, self.height = list(polys), world.height


def _paths_from_state(world, new_zones, sc: Scenario, uav_plan, ugv_plan):
    """(UGV road (k, 2), UAV corridor (k, 2) or None, whether the road is the plan's own
    path) from the start of `sc` to its goal on
    `world`: the current plan's own paths where its UGV path reaches the goal and keeps its
    clearance on this world (the UAV's pushed round the zones `new_zones` where it meets
    them), else the road graph's path from the nearest road point along it (and the
    corridor found round every zone). ValueError when there is no road."""
    from .planners.guided import uav_reference_path
    from .world.roads import resample, road_path
    L = sc.limits
    start, goal = np.asarray(sc.start_ugv, float)[:2], np.asarray(sc.goal_ugv, float)[:2]
    P = np.asarray(ugv_plan, float)
    j = int(np.argmin(np.hypot(*(P[:, :2] - start).T)))
    tail = resample(_tail(P, start), 1.0)
    reaches = float(np.hypot(*(tail[-1] - goal))) <= 1.0
    if reaches and len(tail) >= 3 and float(np.min(world.clearance(tail[:, 0], tail[:, 1]))) \
            >= L.ugv_clearance_m + 0.1:
        tail[-1] = goal
        # The UAV where the plan had it when its UGV was at each point of the road.
        s_plan = _arc(P)
        idx = np.arange(len(P), dtype=float)
        tau = np.interp(_arc(tail) + s_plan[j], s_plan + 1e-9 * idx, idx)
        U = np.asarray(uav_plan, float)
        Q = np.column_stack([np.interp(tau, idx, U[:, 0]), np.interp(tau, idx, U[:, 1])])
        if new_zones:
            z_mid = 0.5 * (L.h_min_m + L.h_max_m)
            try:
                Q = uav_reference_path(_Zones(world, new_zones), Q, z_mid)[0]
            except ValueError:
                return tail, None, True
            if float(np.min(world.nofly_sdf(Q[:, 0], Q[:, 1]))) < -world.cell_size:
                return tail, None, True  # the detour meets another zone: find one round all
        return tail, Q, True
    # The road graph from the first point along the path whose cell it takes as a start
    # (road_path's own test: the nearest cell's EDT at least clearance + 1.5 m).
    need = L.ugv_clearance_m + 1.5
    rows, cols = world.shape
    c = np.clip(np.rint((tail[:, 0] - world.origin[0]) / world.cell_size), 0, cols - 1).astype(int)
    r = np.clip(np.rint((tail[:, 1] - world.origin[1]) / world.cell_size), 0, rows - 1).astype(int)
    ok = np.nonzero((world.edt_grid[r, c] >= need) & (_arc(tail) <= _JOIN_M))[0]
    if not len(ok):
        raise ValueError(f"no road from the UGV at ({start[0]:.1f}, {start[1]:.1f}): no point "
                         f"of its path within {_JOIN_M:g} m has {need:g} m of clearance")
    i = int(ok[0])
    try:
        road = road_path(world, tail[i], goal, clearance=L.ugv_clearance_m)
    except ValueError as e:
        raise ValueError(f"no road from the UGV at ({start[0]:.1f}, {start[1]:.1f}) to its goal "
                         f"({goal[0]:.1f}, {goal[1]:.1f}) with {L.ugv_clearance_m:g} m clearance "
                         f"({e})") from None
    return np.vstack([tail[:i], road]), None, False


def _shifted_knots(result: PlanResult, k: int, tracker) -> list:
    """The current plan's tracker knots for the part of its route left after step k: the
    knots are evenly spaced in the UGV's progress, which the plan's own path stands for
    (its arc length at step k over the whole). Two: as they are, and with the offsets and
    the lead taken as 0 (the new route is the plan's own paths, offsets and lead included)."""
    kn = result.extra.get("knots")
    if not kn:
        return []
    kn = np.asarray(kn, dtype=float)
    s = _arc(result.ugv)
    total = float(s[-1])
    if not total > 0:
        return []
    u = np.linspace(0.0, 1.0, len(kn))
    lo = float(s[min(k, len(s) - 1)]) / total
    new_u = lo + (1.0 - lo) * np.linspace(0.0, 1.0, tracker.knots)
    shifted = np.column_stack([np.interp(new_u, u, kn[:, c]) for c in range(kn.shape[1])])
    flat = shifted.copy()
    flat[:, 1:4] = 0.0
    return [flat, shifted]


def _seed_on_route(world, route, tracker, sc, margins, uav_plan, ugv_plan) -> np.ndarray:
    """Knots that ride the route (the current plan's own paths) as the plan does: at each
    knot the UGV's speed of the plan there over the route's limit, no offset, no lead, the
    plan's UAV height over the ground under its UGV."""
    from .planners.swarm import tracker_bounds
    P = np.asarray(ugv_plan, float)
    U = np.asarray(uav_plan, float)
    s_plan = _arc(P)
    idx = np.arange(len(P), dtype=float)
    j0 = int(np.argmin(np.hypot(*(P[:, :2] - np.asarray(sc.start_ugv, float)[:2]).T)))
    s_knot = np.linspace(0.0, route.length, tracker.knots)
    tau = np.interp(s_knot + s_plan[j0], s_plan + 1e-9 * idx, idx)
    lo, hi = tracker_bounds(tracker, sc, margins or Margins())
    kn = np.zeros((tracker.knots, 5))
    v = np.interp(tau, idx, P[:, 2])
    kn[:, 0] = v / np.maximum(np.interp(s_knot, route.s, route.v_limit), 1e-6)
    gx, gy = np.interp(tau, idx, P[:, 0]), np.interp(tau, idx, P[:, 1])
    kn[:, 4] = np.interp(tau, idx, U[:, 2]) - world.height(gx, gy)
    return np.clip(kn, lo, hi)


# ---------------------------------------------------------------------------- replan
def _known(result: PlanResult, events, t: float) -> list:
    """The events known at mission time t: the plan's own and those of `events` up to t."""
    have = [Event.from_dict(d) for d in result.extra.get("events", ())]
    for e in events or ():
        if e.t <= t + _EPS_T and e not in have:
            have.append(e)
    return sorted(have, key=lambda e: e.t)


def _step_of(result: PlanResult, t: float) -> int:
    t0 = float(result.extra.get("t0_s", 0.0))
    N = result.scenario.N
    k = int(math.ceil((t - t0) / result.scenario.dt - 1e-9))
    if not 0 <= k < N:
        raise ValueError(f"t must be within the plan's horizon [{t0:g}, "
                         f"{t0 + N * result.scenario.dt:g}) s, got {t!r}")
    return k


def replan(result: PlanResult, t: float, events: Sequence = (), budget_s: float = DEFAULT_BUDGET_S,
           *, world=None, seed: Optional[int] = None, particles: int = REPLAN_PARTICLES,
           iterations: int = REPLAN_ITERATIONS, margins: Optional[Margins] = None,
           cancel: Optional[interrupts.CancelToken] = None, warm: bool = True) -> PlanResult:
    """The plan from the state of `result` at mission time t (the first step at or after
    it) to the end of its horizon, for the world with the events known by t (those of
    `result` and of `events` with their t <= t), within about `budget_s` seconds of wall
    time (see the module's docstring). `world` is the base world (default result.world).

    The result is an ordinary PlanResult: its status is the swarm's (timeout when the budget
    cut it), or no_solution for a safe stop; `extra` holds `t0_s`, the events known and
    `replan` (`wall_s`, `verify_s`, `budget_s`, `F_before`, `F_after`, `safe_stop`).

    `budget_s=None` sets no deadline (the swarm runs its iterations) and `warm=False`
    starts the swarm without the current plan's knots: a cold plan from the same state
    and world, on the same route, the benchmarks' reference."""
    t_world = time.perf_counter()
    budget_s = checked("budget_s", budget_s, "number", above=0, finite=True, optional=True,
                       note="(seconds)")
    base = world if world is not None else result.world
    if base is None:
        raise ValueError("replan needs the world: pass world= (the result does not hold one)")
    sc0 = result.scenario
    fresh = events_of(list(events or ()), base, math.inf, PAIR_VEHICLES)
    k = _step_of(result, t)
    t0 = float(result.extra.get("t0_s", 0.0))
    t_now = t0 + k * sc0.dt
    known = _known(result, fresh, t_now)
    # The world as known now, its grids and the core's copy: the map's update, timed apart.
    w = world_with(base, known)
    w.edt_grid, w.sdf_grid, bridge.core_world(w)
    new_zones = [np.asarray(e.polygon, float) for e in known if e.kind == "nofly"
                 and e not in [Event.from_dict(d) for d in result.extra.get("events", ())]]
    world_s = time.perf_counter() - t_world
    t_start = time.perf_counter()
    sc_k = state_scenario(sc0, result.uav[k], result.ugv[k], sc0.N - k)
    uav_plan, ugv_plan = result.uav[k:], result.ugv[k:]
    token = cancel if cancel is not None else interrupts.CancelToken()
    # A delay in force: the pair holds until it ends (it is not planned round).
    hold_end = max([e.end for e in known if e.kind == "delay" and e.t <= t_now + _EPS_T
                    and e.end > t_now + _EPS_T] or [t_now])
    n_hold = min(sc_k.N, int(math.ceil((hold_end - t_now) / sc0.dt - 1e-9)))
    hold = hold_controls(sc_k, uav_plan, ugv_plan, n_hold) if n_hold else np.zeros((0, 5))

    reason, raw, ctx = "", None, None
    sc_rest = sc_k
    if n_hold:
        hu, hg, _, _ = bridge.exact_rollout(w, sc_k.with_(N=n_hold), hold)
        sc_rest = state_scenario(sc0, hu[-1], hg[-1], sc_k.N - n_hold)
    if sc_rest.N < 1:
        reason = "the horizon ends during the hold"
    else:
        try:
            raw, ctx = _search(result, k, w, new_zones, sc_rest, uav_plan, ugv_plan, budget_s,
                               t_start, seed, particles, iterations, margins, token, warm)
        except ValueError as e:
            reason = str(e)
    # The current plan's remainder in the world as known now: F before, and a candidate
    # where no hold comes first (it starts at the reached state).
    before = bridge.exact_rollout(w, sc_k, result.controls[k:])[3]
    controls, status, message = _chosen(w, sc_k, hold, raw, reason, uav_plan, ugv_plan,
                                        None if n_hold or not warm else (result.controls[k:], before))
    safe_stop = status is Status.no_solution
    wall = time.perf_counter() - t_start
    if ctx is None:
        ctx = _context(w, sc_k, 1, 1, seed or 0, None, margins)
    ctx = replace(ctx, scenario=sc_k)
    done = planners.RawPlan(status=status, controls=controls, message=message,
                            iterations=raw.iterations if raw is not None else 0,
                            evaluations=raw.evaluations if raw is not None else 0,
                            runtime_s=raw.runtime_s if raw is not None else 0.0,
                            history=raw.history if raw is not None else np.zeros(0),
                            settings=dict(raw.settings) if raw is not None else {},
                            extra=dict(raw.extra) if raw is not None and not safe_stop else {})
    with interrupts.active(token):
        res = finish(ctx, "aiwpso", done, result.world_source, True, t_start, smooth=False)
    res.violations = verify(base, sc_k, res.uav, res.ugv, events=known, t0=t_now)
    res.feasible = not res.violations
    res.world = base
    res.extra.update(t0_s=t_now, events=[e.to_dict() for e in known], replan={
        "wall_s": wall, "world_s": world_s, "verify_s": time.perf_counter() - t_start - wall,
        "budget_s": None if budget_s is None else float(budget_s),
        "F_before": float(before["F"]), "F_after": float(res.objective["F"]),
        "safe_stop": bool(safe_stop), "hold_steps": int(n_hold)})
    return res


def _holds(obj, sc) -> bool:
    """Whether the core's objective says feasible and on both goals (within 1 m)."""
    return obj["punish_constraints"] <= 0 and obj["punish_uav"] + obj["punish_ugv"] <= sc.terminal_weight


def _chosen(w, sc_k, hold, raw, reason, uav_plan, ugv_plan, kept=None):
    """(controls from the start of sc_k, status, message): the hold then the plan found,
    where the core judges it feasible and on its goals (or the current plan's remainder
    `kept` = (controls, objective), where it holds and costs less); else the safe stop
    (the hold to the end of the horizon), status no_solution with the reason, unless the
    stop is no safer than the plan found."""
    cand = None
    # No plan found (e.g. the pair is already on its goals, so no route is left to plan):
    # the current plan's remainder is still kept where it holds in the world known now.
    if (raw is None or raw.controls is None) and kept is not None and _holds(kept[1], sc_k):
        return kept[0], Status.solved, (f"the current plan is kept: it holds in the world as "
                                        f"known now ({reason or 'no replan was needed'})")
    if raw is not None and raw.controls is not None:
        cand = np.vstack([hold, np.asarray(raw.controls, float)])
        obj = bridge.exact_rollout(w, sc_k, cand)[3]
        if kept is not None and _holds(kept[1], sc_k) and (kept[1]["F"] <= obj["F"] or not _holds(obj, sc_k)):
            return kept[0], Status.solved, (f"the current plan is kept: it holds in the world "
                                            f"as known now and costs less (F {kept[1]['F']:.6g} "
                                            f"against {obj['F']:.6g})")
        if _holds(obj, sc_k):
            return cand, Status.of(raw.status), raw.message
        reason = (f"the replanned plan {'breaks a constraint' if obj['punish_constraints'] > 0 else 'misses the goal'}"
                  f" (core penalty {obj['punish_constraints']:.3g}, F {obj['F']:.6g})")
    # Stand still before whatever stopped the plan; the horizon is held to its end.
    stop = hold_controls(sc_k, uav_plan, ugv_plan, sc_k.N)
    if cand is not None:
        p_stop = bridge.exact_rollout(w, sc_k, stop)[3]["punish_constraints"]
        if p_stop > 0 and bridge.exact_rollout(w, sc_k, cand)[3]["punish_constraints"] <= p_stop:
            return cand, Status.no_solution, f"safe stop impossible, the plan kept: {reason}"
    return stop, Status.no_solution, f"safe stop: {reason}"


def _context(w, sc, particles, iterations, seed, time_limit_s, margins, **kw):
    return planners.PlanContext(world=w, scenario=sc, particles=particles, iterations=iterations,
                                seed=int(seed), init="guided", guided_fraction=0.15, threads=1,
                                time_limit_s=time_limit_s, margins=margins or Margins(),
                                progress=False, **kw)


def _search(result, k, w, new_zones, sc, uav_plan, ugv_plan, budget_s, t_start, seed,
            particles, iterations, margins, token, warm=True):
    """(raw plan, context) of the swarm from the start of `sc` on `w`, warm-started and
    stopped at the budget's deadline. ValueError when there is no road or the start is
    not a valid one on this world (the caller stops safely)."""
    from .model.validation import validate_problem
    from .planners.route import build_route_from_path
    from .planners.swarm import tracker_config
    validate_problem(w, sc)
    road, corridor, own = _paths_from_state(w, new_zones, sc, uav_plan, ugv_plan)
    route = build_route_from_path(w, sc, road, uav_path=corridor)
    tracker = tracker_config(result.settings)
    initial = []
    if warm:
        if own:
            initial.append(_seed_on_route(w, route, tracker, sc, margins, uav_plan, ugv_plan))
        initial += _shifted_knots(result, k, tracker)
    # The swarm stops at the deadline, with what the choice after it takes left over: the
    # iteration running at the deadline and the exact rollouts of the plan found and of the
    # kept one (about 25 ms of a 0.2 s budget, measured in benchmarks/replan.py).
    limit = None if budget_s is None else max(
        0.01, budget_s - (time.perf_counter() - t_start) - _CHOICE_RESERVE * budget_s)
    ctx = _context(w, sc, particles, iterations,
                   result.seed + k + 1 if seed is None else seed,
                   limit, margins, initial=initial, route=route)
    run = planners.get("aiwpso")
    with interrupts.active(token):
        return run(ctx), ctx


# ---------------------------------------------------------------------------- simulate
@dataclass
class SimulationResult:
    """A simulated mission: `executed`, the trajectory flown (a PlanResult on the base
    world, judged with the events from their times on; extra holds `events` and
    `replans`), `plans` (the first plan, then one per event) and `replans` (one entry per
    event, as result.json's `replans` holds them)."""
    executed: PlanResult
    plans: list
    replans: list
    events: list = field(default_factory=list)

    @property
    def status(self):
        return self.executed.status

    @property
    def feasible(self) -> bool:
        return self.executed.feasible

    def save(self, out_dir, *, force: bool = False) -> None:
        from .io.results import save_simulation
        save_simulation(self, out_dir, force=force)


def simulate(scenario: Scenario, world=None, events: Sequence = (), *,
             budget_s: float = DEFAULT_BUDGET_S, first: Optional[PlanResult] = None,
             replan_particles: int = REPLAN_PARTICLES, replan_iterations: int = REPLAN_ITERATIONS,
             cancel=None, **plan_kw) -> SimulationResult:
    """Plan `scenario` on `world` as plan() does (`plan_kw`), or take the plan `first`,
    then execute it step by step; at each event (Event objects or mappings as an events
    file has them) replan from the state reached (replan()), and go on with the new plan.
    ValueError on bad events (naming the event) before anything is planned. Each replan
    runs `replan_particles` x `replan_iterations` at most, stopped at `budget_s`: with a
    budget that does not bind, a run is reproducible (a deadline depends on the machine)."""
    if world is None:
        from .world import paper_world
        world = paper_world()
    evs = events_of(list(events or ()), world, scenario.N * scenario.dt, PAIR_VEHICLES)
    if first is None:
        first = plan(scenario, world, cancel=cancel, **plan_kw)
    first.extra.setdefault("t0_s", 0.0)
    first.extra.setdefault("events", [])
    sc = first.scenario
    N, dt = sc.N, sc.dt
    plans, entries = [first], []
    uav, ugv, ctl = np.zeros((N + 1, 7)), np.zeros((N + 1, 5)), np.zeros((N, 5))
    cur, k_cur = first, 0          # the plan followed, and the mission step it starts at

    def follow(until: int) -> None:
        a, b = k_cur, until
        uav[a:b + 1] = cur.uav[:b - a + 1]
        ugv[a:b + 1] = cur.ugv[:b - a + 1]
        ctl[a:b] = cur.controls[:b - a]

    for j, ev in enumerate(evs):
        if cancel is not None and cancel.requested:
            break              # interrupted: the plan in hand is flown to the end
        k = min(N - 1, max(k_cur, int(math.ceil(ev.t / dt - 1e-9))))
        follow(k)
        new = replan(cur, k * dt, [ev], budget_s, world=world, particles=replan_particles,
                     iterations=replan_iterations, cancel=cancel)
        info = new.extra["replan"]
        entries.append({"t": ev.t, "event": ev.to_dict(), "wall_s": info["wall_s"],
                        "budget_s": info["budget_s"], "status": str(new.status),
                        "feasible": bool(new.feasible), "F_before": info["F_before"],
                        "F_after": info["F_after"], "plan": f"plans/{j + 1}",
                        "t_replan": k * dt, "world_s": info["world_s"],
                        "verify_s": info["verify_s"],
                        "safe_stop": info["safe_stop"], "message": new.message})
        plans.append(new)
        cur, k_cur = new, k
    follow(N)
    executed = _executed(first, plans, world, sc, uav, ugv, ctl, evs, entries, budget_s,
                         replan_particles)
    if cancel is not None and cancel.requested:
        executed.status = Status.interrupted
    return SimulationResult(executed=executed, plans=plans, replans=entries, events=evs)


def _executed(first: PlanResult, plans, world, sc, uav, ugv, ctl, evs, entries, budget_s,
              particles) -> PlanResult:
    """The trajectory flown as a PlanResult: judged on the base world with every event
    from its time on."""
    _, objective = bridge.evaluate_states(world, sc, uav, ugv)
    violations = verify(world, sc, uav, ugv, events=evs)
    stops = [e for e in entries if e["safe_stop"]]
    status = Status.no_solution if stops else Status.of(first.status)
    message = (f"{len(entries)} replans; " + (f"safe stop at t = {stops[0]['t_replan']:g} s: "
                                             f"{stops[0]['message']}" if stops else "no safe stop"))
    extra = {"events": [e.to_dict() for e in evs], "replans": entries}
    settings = dict(first.settings, replan_budget_s=float(budget_s),
                    replan_particles=int(particles))
    smoothing = {"enabled": False, "returned": "raw", "outcome": "off", "tries": 0,
                 "control_points": 0, "params": first.smoothing.get("params", {}),
                 "reason": "the executed trajectory: each plan's smoothing is in plans/K"}
    runtime = {"optimize": float(first.runtime_s.get("optimize", 0.0))
               + sum(p.runtime_s.get("optimize", 0.0) for p in plans[1:]),
               "smooth": float(first.runtime_s.get("smooth", 0.0)),
               "total": float(first.runtime_s.get("total", 0.0))
               + sum(e["world_s"] + e["wall_s"] + e["verify_s"] for e in entries)}
    mets = dict(compute_metrics(world, sc, uav, ugv), smoothing_outcome="off")
    return PlanResult(planner="simulate", seed=first.seed, status=status,
                      feasible=not violations, violations=violations, scenario=sc,
                      settings=settings, uav=uav, ugv=ugv, controls=ctl,
                      objective=objective, metrics=mets, runtime_s=runtime,
                      history=np.zeros(0), message=message, world_source=first.world_source,
                      extra=extra, smoothing=smoothing, world=world)
