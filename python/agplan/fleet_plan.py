"""`agplan.plan_fleet`: a fleet planned pair by pair with today's planner, then coordinated.

What is joint and what is not yet (docs/fleet.md): each UAV and the UGV it escorts are
planned together by `agplan.plan` (the default planner). A UGV escorted by
more UAVs keeps the plan of its first pair (planned unsmoothed, so that it is the
tracker's own rollout); each further UAV is a "sibling": the first pair's knots with the
UAV's channels (height, lead) moved and rolled out by the tracker for
that UAV, which leaves the UGV's states untouched, the candidate that keeps every
constraint with the least F kept. Coordination is prioritised: in a priority order (the
file's first, then others), a pair that comes closer than the separation to a pair
placed before it (or breaks an extra link) waits at its start, the whole plan shifted in
time, by the least delay that clears the conflicts within the horizon's slack (a vehicle
that stands still at its goal can start later).
Whatever conflict remains is the fleet verifier's to report: `feasible` is its verdict.
"""
from __future__ import annotations

import itertools
import math
import secrets
import time
from dataclasses import dataclass, field
from typing import Dict, List, Optional

import numpy as np

from .api import PlanResult, plan
from .check.fleet_verify import fleet_metrics, verify_between, verify_fleet
from . import interrupts
from .model import bridge
from .model.fleet import Fleet, Separation, delayed_states
from .model.status import Status

__all__ = ["FleetResult", "plan_fleet", "DELAYS_S", "VEHICLE_TERMS", "ConflictTable"]

# A pair that no delay clears is planned again (at most `replans` times) from its seed +
# this times the attempt.
REPLAN_SEED = 1000
# Coordination keeps this much more than the separation, so that a plan does not pass the
# verifier by its tolerance alone (m).
SEPARATION_MARGIN_M = 0.5
# Up to this many UGVs, every priority order is tried (4! = 24); beyond, the file order
# and its reverse.
MAX_ORDERS_GROUPS = 4
# Delays (s) a conflicting pair may wait at its start, tried in this order.
DELAYS_S = (1, 2, 3, 4, 5, 6, 8, 10, 12, 15, 20, 25, 30, 40, 50, 60)
# The objective's terms that belong to each kind of vehicle (Eq. 4, 10).
VEHICLE_TERMS = {"uav": ("F_UAV_H", "F_UAV_E", "F_UAV_D", "punish_uav"),
                 "ugv": ("F_UGV_E", "F_UGV_D", "punish_ugv")}
# A UGV's first UAV flies this much below (above) the ceiling (floor) of its band when its
# further UAVs all start and end above (below) it (m).
SIBLING_LAYER_M = 12.0
# A sibling UAV's height channel is moved by these (m), its lead by these (m).
_SIBLING_HEIGHT = (12.0, -12.0, 15.0, -15.0, 18.0, -18.0)
_SIBLING_LEAD = (0.0, 15.0, -15.0)


@dataclass
class FleetResult:
    """A planned fleet. `states[name]`: a UAV's (N+1, 7) or a UGV's (N+1, 5) states;
    `controls[name]`: the controls applied from each step, a UAV's (N, 3) a, pitch rate,
    yaw rate, a UGV's (N, 2) a, steering rate. `feasible` is the fleet verifier's verdict;
    `pairs` holds each pair's own PlanResult as planned (before any delay)."""
    fleet: Fleet
    planner: str
    seed: int
    status: Status
    feasible: bool
    violations: list
    states: Dict[str, np.ndarray]
    controls: Dict[str, np.ndarray]
    objective: dict
    metrics: Dict[str, dict]
    fleet_metrics: dict
    runtime_s: dict
    coordination: List[dict]
    pairs: List[PlanResult]
    settings: dict = field(default_factory=dict)
    world_source: dict = field(default_factory=dict)
    message: str = ""
    world: object = None         # the world planned on (not saved; the CSVs' UGV z)

    def __repr__(self) -> str:
        return (f"<FleetResult {len(self.fleet.vehicles)} vehicles {self.planner} "
                f"status={self.status} feasible={self.feasible} F={self.objective['F']:.6g} "
                f"violations={len(self.violations)}>")

    def save(self, out_dir, *, force: bool = False) -> None:
        """DIR/result.json and DIR/vehicles/NAME.csv, atomically (io.fleet_results)."""
        from .io.fleet_results import save_fleet_result
        save_fleet_result(self, out_dir, force=force)


def _pair_objective(world, sc, uav, ugv, lateral_limits: bool) -> dict:
    return bridge.evaluate_states(world, sc, uav, ugv, lateral_limits=lateral_limits)[1]


def _conflicts(world, fleet: Fleet, fixed: dict, new: dict) -> int:
    """Steps at which the `new` vehicles break a separation (widened by
    SEPARATION_MARGIN_M) or a link with each other or with the `fixed` ones (the pairs'
    own constraints are not looked at)."""
    sep = fleet.separation
    fleet = fleet.with_(separation=Separation(sep.uav_m + SEPARATION_MARGIN_M,
                                              sep.ugv_m + SEPARATION_MARGIN_M))
    return sum(v.count for v in verify_between(world, fleet, dict(fixed, **new), max_listed=1,
                                               involving=new))


def _sibling(world, fleet, pair, first: PlanResult, fixed: dict, k: int, lateral_limits: bool):
    """A further UAV of an already planned UGV (delayed k steps, as that UGV is):
    (uav states, note), or (None, why not)."""
    from .check.verify import verify
    from .model.scenario import Margins
    from .planners.guided import resolve_headings
    from .planners.swarm import rollout_knots, tracker_bounds, tracker_config
    knots = first.extra.get("knots")
    if knots is None:
        return None, "the first pair has no tracker knots (not the tracker encoding)"
    sc = resolve_headings(world, pair.scenario)
    cfg = tracker_config(first.settings)
    lo, hi = tracker_bounds(cfg, sc, Margins())
    base = np.asarray(knots, dtype=float)
    best, tried = None, 0
    for dh in _SIBLING_HEIGHT:
        for dl in _SIBLING_LEAD:
            kn = base.copy()
            kn[:, 4] = np.clip(kn[:, 4] + dh, lo[4], hi[4])
            kn[:, 2] = np.clip(kn[:, 2] + dl, lo[2], hi[2])
            uav, ugv = rollout_knots(world, sc, cfg, kn)
            tried += 1
            if not np.array_equal(ugv, first.ugv):
                return None, "the tracker's UGV differs on this UAV's route"
            uav_k = delayed_states(uav, k)
            if (uav_k is None or verify(world, sc, uav, ugv, lateral_limits=lateral_limits)
                    or _conflicts(world, fleet, fixed, {pair.uav: uav_k})):
                continue
            F = _pair_objective(world, sc, uav, ugv, lateral_limits)["F"]
            if best is None or F < best[2]:
                best = (uav_k, f"sibling: the knots of its UGV's first pair, height "
                               f"{dh:+g} m, lead {dl:+g} m", F)
    if best is None:
        return None, f"none of {tried} sibling candidates keeps every constraint"
    return best[0], best[1]


class ConflictTable:
    """Conflicting steps (as _conflicts counts them) between two groups' plans at given
    delays, each combination computed once: a count over the new vehicles is the sum of
    its counts against each fixed group (every check is between two vehicles), so the
    priority orders, delays and replans of the coordination look them up. A plan is any
    object with `uav` and `ugv` states (kept alive here, as its id is the key)."""

    def __init__(self, world, fleet: Fleet):
        sep = fleet.separation
        self.world = world
        self.fleet = fleet.with_(separation=Separation(sep.uav_m + SEPARATION_MARGIN_M,
                                                       sep.ugv_m + SEPARATION_MARGIN_M))
        self._counts: Dict[tuple, int] = {}
        self._plans: Dict[int, object] = {}

    def _states(self, g, res, k) -> dict:
        self._plans[id(res)] = res
        return {g.uav: delayed_states(res.uav, k), g.ugv: delayed_states(res.ugv, k)}

    def own(self, g, res, k: int) -> int:
        """The group's own links (between its UAV and UGV, if the fleet lists one)."""
        key = (id(res), k)
        if key not in self._counts:
            self._counts[key] = sum(v.count for v in verify_between(
                self.world, self.fleet, self._states(g, res, k), max_listed=1))
        return self._counts[key]

    def between(self, g, res, k: int, h, res_h, k_h) -> int:
        """Steps at which group g (plan res, delay k) conflicts with group h."""
        key = (id(res), k, id(res_h), k_h) if id(res) < id(res_h) else (id(res_h), k_h, id(res), k)
        if key not in self._counts:
            new, fixed = self._states(g, res, k), self._states(h, res_h, k_h)
            self._counts[key] = sum(
                v.count for v in verify_between(self.world, self.fleet, dict(fixed, **new),
                                                max_listed=1, involving=new)
                if set(v.vehicles) & set(fixed))
        return self._counts[key]

    def count(self, g, res, k: int, placed) -> int:
        """Group g's conflicting steps with the `placed` ones [(group, plan, delay), ...]."""
        return self.own(g, res, k) + sum(self.between(g, res, k, h, r, kh) for h, r, kh in placed)


def _least_delay(table: ConflictTable, fleet: Fleet, placed, g, res):
    """(conflict steps, delay steps) of the least delay in DELAYS_S that clears group g's
    plan `res` of its conflicts with the `placed` groups [(group, plan, delay), ...], or
    of the delay that leaves the fewest."""
    best = (table.count(g, res, 0, placed), 0)
    for d in DELAYS_S:
        if best[0] == 0:
            break
        k = int(round(d / fleet.dt))
        if k >= fleet.N or delayed_states(res.uav, k) is None or delayed_states(res.ugv, k) is None:
            break           # the plan has no slack for this delay (nor a longer one)
        c = table.count(g, res, k, placed)
        if c < best[0]:
            best = (c, k)
    return best


def _placed(groups, planned, delays, skip=None) -> dict:
    """The states of every group's pair at its delay (but `skip`'s), by vehicle name."""
    out = {}
    for g in groups:
        if g.ugv != skip:
            res, k = planned[g.ugv], delays[g.ugv]
            out[g.uav], out[g.ugv] = delayed_states(res.uav, k), delayed_states(res.ugv, k)
    return out


def _others(groups, planned, delays, skip):
    return [(h, planned[h.ugv], delays[h.ugv]) for h in groups if h.ugv != skip]


def _in_order(world, fleet, order, planned, table: Optional[ConflictTable] = None):
    """Prioritised delays: each group, in `order`, takes the least delay that clears its
    conflicts with the groups before it. (total conflicting steps, delays, each group's
    conflicting steps with the groups before it)."""
    table = table or ConflictTable(world, fleet)
    placed, delays, blame, total = [], {}, {}, 0
    for g in order:
        res = planned[g.ugv]
        c, k = _least_delay(table, fleet, placed, g, res)
        delays[g.ugv], blame[g.ugv], total = k, c, total + c
        placed.append((g, res, k))
    return total, delays, blame


def _coordinate(world, fleet, groups, planned, delays, table: Optional[ConflictTable] = None,
                blame: Optional[dict] = None) -> dict:
    """Delays by priority: the file order first, then (up to MAX_ORDERS_GROUPS groups)
    every other order, until one leaves no conflict (a convoy whose file order puts the
    last vehicle first needs the front one to go first); the order with the fewest
    conflicting steps, then the least waiting, is kept. Updates `delays` (and `blame`:
    each group's conflicting steps with the groups before it in the kept order); returns
    each group's conflicting steps with the others."""
    table = table or ConflictTable(world, fleet)
    orders = (itertools.permutations(groups) if len(groups) <= MAX_ORDERS_GROUPS
              else (groups, groups[::-1]))
    best = None
    for order in orders:
        total, d, b = _in_order(world, fleet, order, planned, table)
        key = (total, sum(d.values()))
        if best is None or key < best[0]:
            best = (key, d, b)
        if total == 0:
            break
    delays.update(best[1])
    if blame is not None:
        blame.clear()
        blame.update(best[2])
    return {g.ugv: table.count(g, planned[g.ugv], delays[g.ugv],
                               _others(groups, planned, delays, g.ugv))
            for g in groups}


def _layered(world, fleet: Fleet, pair):
    """The first pair of a UGV that more UAVs escort, planned in a height layer that leaves
    its siblings SIBLING_LAYER_M above (or below) it inside the band, when all their
    heights at start and goal lie above (below) its own: (scenario, note)."""
    from dataclasses import replace as _replace
    sc, L = pair.scenario, pair.scenario.limits
    g = fleet.vehicle(pair.ugv)
    ground = (float(world.height(*g.start)), float(world.height(*g.goal)))

    def heights(v):
        return (v.start[2] - ground[0], v.goal[2] - ground[1])

    mine = heights(fleet.vehicle(pair.uav))
    others = [h for v in fleet.escorts_of(pair.ugv)[1:] for h in heights(v)]
    lo, hi = L.h_min_m, L.h_max_m
    if min(others) > max(mine):
        hi = L.h_max_m - SIBLING_LAYER_M
    elif max(others) < min(mine):
        lo = L.h_min_m + SIBLING_LAYER_M
    if (lo, hi) == (L.h_min_m, L.h_max_m) or not (lo + 5.0 <= hi and lo <= min(mine)
                                                  and max(mine) <= hi):
        return sc, "no height layer"
    return sc.with_(limits=_replace(L, h_min_m=lo, h_max_m=hi)), f"in the layer {lo:g}-{hi:g} m"


def plan_fleet(fleet: Fleet, world=None, planner: str = "aiwpso", *, seed: Optional[int] = None,
               lateral_limits: bool = True, smooth: bool = True, replans: int = 2,
               refine: bool = True, cancel: Optional[interrupts.CancelToken] = None, **plan_kw) -> FleetResult:
    """Plan every vehicle of `fleet` on `world` (default: the built-in world): the first
    pair of the k-th UGV by `agplan.plan(pair_scenario, world, planner, seed=seed + k,
    ...)`, then delays by priority, siblings, as the module says; a pair that no delay
    clears is planned again from another seed, at most `replans` times, and its plan with
    the fewest conflicting steps kept; when conflicts remain (and `refine`), the pairs'
    tracker knots are refined jointly by the core's fleet swarm (planners.fleet_refine);
    then the fleet verifier's
    verdict. `plan_kw` go to
    every plan() (particles, iterations, options, polish, ...). Raises ValueError on bad
    input (naming the vehicle)."""
    t0 = time.perf_counter()
    token = cancel if cancel is not None else interrupts.CancelToken()
    if world is None:
        from .world import paper_world
        world = paper_world()
        world_source = {"kind": "builtin", "name": "paper", "cell_size": float(world.cell_size)}
    else:
        world_source = getattr(world, "source", None) or {"kind": "user"}
    fleet.validate(world)
    if seed is None:
        seed = secrets.randbits(62)
    seed = int(seed)
    if planner == "ipopt" and len(fleet.pairs()) > 1:
        res = _plan_joint_nlp(fleet, world, seed=seed, lateral_limits=lateral_limits,
                              smooth=smooth, replans=replans, token=token, t0=t0, **plan_kw)
        res.world_source = world_source
        return res
    objectives: Dict[str, dict] = {}
    coordination: List[dict] = []
    results_tried: List[PlanResult] = []
    own: Dict[str, np.ndarray] = {}      # a pair planned and not delayed: its own controls
    from .planners.guided import resolve_headings
    # Each pair's scenario with its headings resolved, as plan() judges it.
    judged = {p.uav: resolve_headings(world, p.scenario) for p in fleet.pairs()}
    groups = [p for p in fleet.pairs() if fleet.escorts_of(p.ugv)[0].name == p.uav]
    index = {g.ugv: i for i, g in enumerate(groups)}
    planned: Dict[str, PlanResult] = {}      # the plan of each UGV's first pair, by UGV
    chosen: Dict[str, int] = {}              # which attempt it is
    n_plans: Dict[str, int] = {}
    layer: Dict[str, str] = {}

    def plan_group(g, attempt):
        shares = len(fleet.escorts_of(g.ugv)) > 1
        sc, layer[g.ugv] = _layered(world, fleet, g) if shares else (g.scenario, "")
        n_plans[g.ugv] = n_plans.get(g.ugv, 0) + 1
        # Each pair on its one route: the fleet's coordination works on those, and route
        # classes would multiply each pair's planning.
        res = plan(sc, world, planner, seed=seed + index[g.ugv] + REPLAN_SEED * attempt,
                   lateral_limits=lateral_limits, smooth=smooth and not shares,
                   cancel=token, **{"classes": False, **plan_kw})
        results_tried.append(res)
        return res

    for g in groups:
        planned[g.ugv], chosen[g.ugv] = plan_group(g, 0), 0
    delays = {g.ugv: 0 for g in groups}
    t_coord = time.perf_counter()
    table, blame = ConflictTable(world, fleet), {}
    conflicts = _coordinate(world, fleet, groups, planned, delays, table, blame)
    conflicts = _raw_where_smoothing_conflicts(world, fleet, groups, planned, delays, table,
                                               blame, conflicts)
    coordination_s = time.perf_counter() - t_coord
    for attempt in range(1, replans + 1):
        # A plan that no delay clears is planned again from another seed: its lateral
        # offsets and speeds differ, and two pairs that must pass each other may then.
        # Only the groups the kept order could not clear are: in a conflict of two, the
        # later one (the earlier one's plan stays where the later one's delays found it).
        bad = [g for g in groups if blame.get(g.ugv, 0) > 0]
        if not bad or token.requested:
            break
        for g in bad:
            res = plan_group(g, attempt)
            t_coord = time.perf_counter()
            c, k = _least_delay(table, fleet, _others(groups, planned, delays, g.ugv), g, res)
            if c < conflicts[g.ugv]:
                planned[g.ugv], chosen[g.ugv], delays[g.ugv] = res, attempt, k
            coordination_s += time.perf_counter() - t_coord
        t_coord = time.perf_counter()
        conflicts = _coordinate(world, fleet, groups, planned, delays, table, blame)
        conflicts = _raw_where_smoothing_conflicts(world, fleet, groups, planned, delays,
                                                   table, blame, conflicts)
        coordination_s += time.perf_counter() - t_coord
    refined = None
    if refine and any(c > 0 for c in conflicts.values()) and not token.requested:
        t_ref = time.perf_counter()
        refined = _refine(world, fleet, groups, planned, delays, judged, seed,
                          lateral_limits, token)
        refined["runtime_s"] = time.perf_counter() - t_ref
    states = _placed(groups, planned, delays)
    results = [planned[g.ugv] for g in groups]
    statuses = [Status.of(r.status) for r in results]
    delay_of = {u: k * fleet.dt for u, k in delays.items()}
    for pair in fleet.pairs():
        res, k = planned[pair.ugv], delays[pair.ugv]
        entry = {"uav": pair.uav, "ugv": pair.ugv, "delay_s": k * fleet.dt}
        key = pair.uav + "/" + pair.ugv
        if pair.uav != fleet.escorts_of(pair.ugv)[0].name:
            uav, note = _sibling(world, fleet, pair, res, _without(states, pair.uav), k,
                                 lateral_limits)
            if uav is None:     # stands in, and the verifier says what it breaks
                uav = delayed_states(res.uav, k)
                note = f"sibling failed ({note}): the first UAV's track stands in"
            states[pair.uav] = uav
            objectives[key] = _pair_objective(world, judged[pair.uav], uav, states[pair.ugv],
                                              lateral_limits)
            entry["how"] = note
        else:
            if k == 0:
                own[pair.uav] = own[pair.ugv] = np.asarray(res.controls, dtype=float)
            # A plan made in a height layer (a shared UGV's first pair) was scored against
            # the layer's band: its terms are the pair's own scenario's, from its states.
            objectives[key] = (res.objective if k == 0 and not layer[pair.ugv] else
                               _pair_objective(world, judged[pair.uav], states[pair.uav],
                                               states[pair.ugv], lateral_limits))
            a = chosen[pair.ugv]
            entry.update(plans=n_plans[pair.ugv], how="planned"
                         + (f" (seed +{REPLAN_SEED * a})" if a else "")
                         + (f", waits {k * fleet.dt:g} s at its start" if k else "")
                         + (f" ({layer[pair.ugv]}; planned unsmoothed: its UGV is shared)"
                            if len(fleet.escorts_of(pair.ugv)) > 1 else ""))
            if a:
                entry["replanned_seed"] = seed + index[pair.ugv] + REPLAN_SEED * a
            if refined is not None and refined.get("accepted"):
                entry["how"] += "; knots refined jointly with the other pairs"
        coordination.append(entry)
    if smooth and not token.requested:
        for g in groups:
            if len(fleet.escorts_of(g.ugv)) > 1:
                note = _smooth_shared(world, fleet, g.ugv, states, judged, planned[g.ugv],
                                      lateral_limits)
                for entry in coordination:
                    if entry["ugv"] == g.ugv:
                        if note.startswith("smoothed"):
                            own.pop(entry["uav"], None)
                            own.pop(entry["ugv"], None)
                            objectives[entry["uav"] + "/" + g.ugv] = _pair_objective(
                                world, judged[entry["uav"]], states[entry["uav"]],
                                states[g.ugv], lateral_limits)
                        entry["smoothing"] = note
    for entry in coordination:
        mine = {entry["uav"], entry["ugv"]}
        entry["conflict_steps"] = sum(
            v.count for v in verify_between(world, fleet, states, max_listed=1)
            if mine & set(v.vehicles))

    states = {n: states[n] for n in fleet.names}
    controls = _controls(world, fleet, states, lateral_limits, own, judged)
    violations = verify_fleet(world, fleet, states, lateral_limits=lateral_limits)
    per, whole = fleet_metrics(world, fleet, states)
    for name, m in per.items():
        if fleet.vehicle(name).kind == "ugv":
            m["delay_s"] = delay_of[name]
    objective = _fleet_objective(fleet, objectives)
    status = _worst(statuses)
    if token.requested and status is not Status.interrupted:
        status = Status.interrupted
    return FleetResult(fleet=fleet, planner=planner, seed=seed, status=status,
                       feasible=not violations, violations=violations, states=states,
                       controls=controls, objective=objective, metrics=per,
                       fleet_metrics=whole,
                       runtime_s={"total": time.perf_counter() - t0,
                                  "pairs": [float(r.runtime_s["total"]) for r in results],
                                  "plans": len(results_tried),
                                  "planning": sum(float(r.runtime_s["total"])
                                                  for r in results_tried),
                                  "coordination": coordination_s,
                                  **({"refinement": refined["runtime_s"]} if refined else {})},
                       coordination=coordination, pairs=results, world_source=world_source,
                       settings=dict(results[0].settings if results else {},
                                     lateral_limits=lateral_limits, smooth=smooth,
                                     **({"refinement": refined} if refined else {}),
                                     seeds=[seed + k for k in range(len(results))]),
                       world=world)


def _plan_joint_nlp(fleet: Fleet, world, *, seed, lateral_limits, smooth, replans, token, t0,
                    options=None, time_limit_s=None, progress=None, **plan_kw) -> FleetResult:
    """Planner "ipopt" on a fleet of several pairs: the joint NLP of every vehicle
    (planners.fleet_ipopt), warm-started from the coordinated plan of the default planner
    (delays included) at the given swarm settings; `options` and `time_limit_s` are the
    NLP's. The result goes through the fleet verifier as any fleet plan."""
    from dataclasses import replace as _replace
    from .planners import fleet_ipopt
    from .planners.guided import resolve_headings
    opts = fleet_ipopt.options_of(options or {})
    warm = plan_fleet(fleet, world, seed=seed, lateral_limits=lateral_limits, smooth=smooth,
                      replans=replans, cancel=token, progress=progress, **plan_kw)
    judged = {p.uav: resolve_headings(world, p.scenario) for p in fleet.pairs()}
    interrupts.phase("nlp")
    out = fleet_ipopt.solve_fleet(
        world, fleet, judged, warm.states, warm.controls, F_warm=float(warm.objective["F"]),
        feasible_warm=warm.feasible, lateral_limits=lateral_limits,
        time_limit_s=math.inf if time_limit_s is None else float(time_limit_s),
        max_iter=opts.max_iter, tol=opts.tol, hessian=opts.hessian, stall_iter=opts.stall_iter,
        stall_rtol=opts.stall_rtol, progress=progress, cancelled=lambda: token.requested)
    nlp = {k: out[k] for k in ("returned", "status", "ipopt_status", "iterations", "F_warm",
                               "F", "build_s", "runtime_s", "rows")}
    settings = dict(warm.settings, **fleet_ipopt.settings_of(opts),
                    warm_start=f"the coordinated plan of {warm.planner} (delays included)",
                    joint_nlp=nlp)
    runtime = {"total": time.perf_counter() - t0, "warm_start": warm.runtime_s["total"],
               "nlp": out["runtime_s"], "pairs": warm.runtime_s["pairs"],
               "plans": warm.runtime_s["plans"]}
    status = Status.of(out["status"]) if out["status"] != "solved" else warm.status
    if token.requested:
        status = Status.interrupted
    coordination = [dict(c, how=f"joint NLP from the coordinated plan ({c['how']})")
                    for c in warm.coordination]
    if out["states"] is None:
        return _replace(warm, planner="ipopt", status=status, settings=settings,
                        runtime_s=runtime, coordination=coordination,
                        message=f"No IPOPT iterate that the fleet verifier accepts has a lower "
                                f"F than the coordinated plan's ({warm.objective['F']:.6g}): "
                                f"that plan is returned.")
    states = {n: out["states"][n] for n in fleet.names}
    violations = verify_fleet(world, fleet, states, lateral_limits=lateral_limits)
    per, whole = fleet_metrics(world, fleet, states)
    for c in coordination:
        per[c["ugv"]]["delay_s"] = c["delay_s"]
    for c in coordination:
        mine = {c["uav"], c["ugv"]}
        c["conflict_steps"] = sum(v.count for v in verify_between(world, fleet, states, max_listed=1)
                                  if mine & set(v.vehicles))
    return _replace(warm, planner="ipopt", status=status, feasible=not violations,
                    violations=violations, states=states,
                    controls={n: out["controls"][n] for n in fleet.names},
                    objective=_fleet_objective(fleet, out["objectives"]), metrics=per,
                    fleet_metrics=whole, runtime_s=runtime, coordination=coordination,
                    settings=settings,
                    message=f"IPOPT on the joint NLP: fleet F {warm.objective['F']:.6g} -> "
                            f"{out['F']:.6g} ({out['returned']}).")


def _smooth_shared(world, fleet: Fleet, ugv: str, states: dict, judged: dict,
                   first: PlanResult, lateral_limits: bool) -> str:
    """Smooth a UGV that several UAVs escort, with them (its pairs were planned unsmoothed,
    so that its further UAVs could reuse its first pair's knots): the first pair by the
    path method, then each further UAV alone against that smoothed UGV. `states` takes
    the smoothed ones only if every UAV's pair verifies and the fleet's verifier finds no
    more violations than in the raw plan; what happened, in words."""
    from .check.verify import verify
    from .planners.smoothing import smooth as smooth_pair
    encoding = (first.settings or {}).get("encoding")
    if encoding != "tracker":
        return f"not smoothed: the shared UGV's plan is not the tracker encoding's ({encoding})"
    uavs = [v.name for v in fleet.escorts_of(ugv)]
    s = smooth_pair(world, judged[uavs[0]], states[uavs[0]], states[ugv],
                    lateral_limits=lateral_limits, encoding=encoding)
    if s.outcome == "fallback_raw":
        return f"not smoothed: {s.reason}"
    new = dict(states)
    new[uavs[0]], new[ugv] = s.uav, s.ugv
    for name in uavs[1:]:
        r = smooth_pair(world, judged[name], states[name], s.ugv, lateral_limits=lateral_limits,
                        encoding=encoding, keep_ugv=True)
        new[name] = r.uav
        if r.outcome == "fallback_raw" and verify(world, judged[name], r.uav, s.ugv,
                                                 lateral_limits=lateral_limits):
            return (f"not smoothed: {name}'s raw track breaks its band or link over the "
                    f"smoothed UGV")
    if len(verify_fleet(world, fleet, new, lateral_limits=lateral_limits)) > len(
            verify_fleet(world, fleet, states, lateral_limits=lateral_limits)):
        return "not smoothed: the smoothed UGV and UAVs break more of the fleet's constraints"
    states.update(new)
    return f"smoothed with its {len(uavs)} UAVs ({s.reason})"


def _unsmoothed(res: PlanResult, why: str) -> PlanResult:
    """The plan as the planner returned it, before smoothing (res.raw)."""
    from dataclasses import replace as _replace
    raw = res.raw
    return _replace(res, uav=raw["uav"], ugv=raw["ugv"], controls=raw["controls"],
                    objective=raw["objective"], metrics=raw["metrics"],
                    feasible=raw["feasible"], violations=raw["violations"],
                    smoothing=dict(res.smoothing, returned="raw", reason=why))


def _raw_where_smoothing_conflicts(world, fleet, groups, planned, delays, table, blame,
                                   conflicts) -> dict:
    """Smoothing judges a pair alone: it may pull a UGV off the side of the road its plan
    kept to pass another (head-on on one road). Where the coordination leaves a conflict,
    a smoothed pair goes back to its raw plan and the delays are found again; the raw
    plans are kept only if that leaves fewer conflicting steps."""
    swap = {g.ugv: planned[g.ugv] for g in groups
            if conflicts[g.ugv] > 0 and planned[g.ugv].smoothing.get("returned") == "smoothed"
            and planned[g.ugv].raw}
    if not swap:
        return conflicts
    before = (dict(planned), dict(delays), dict(blame))
    for u, res in swap.items():
        planned[u] = _unsmoothed(res, "smoothed, but the fleet's coordination needs the raw "
                                      "plan (the smoothed one conflicts with another pair)")
    again = _coordinate(world, fleet, groups, planned, delays, table, blame)
    if sum(again.values()) < sum(conflicts.values()):
        return again
    planned.update(before[0]), delays.update(before[1])
    blame.clear(), blame.update(before[2])
    return conflicts


def _conflict_steps(world, fleet: Fleet, states: dict) -> tuple:
    """(steps the fleet verifier rejects between vehicles, steps within
    SEPARATION_MARGIN_M of a separation): how a plan of the whole fleet ranks."""
    sep = fleet.separation
    widened = fleet.with_(separation=Separation(sep.uav_m + SEPARATION_MARGIN_M,
                                                sep.ugv_m + SEPARATION_MARGIN_M))
    return tuple(sum(v.count for v in verify_between(world, f, states, max_listed=1))
                 for f in (fleet, widened))


def _refine(world, fleet, groups, planned, delays, judged, seed, lateral_limits, token) -> dict:
    """The joint refinement of every pair's knots at their delays, in the core
    (planners.fleet_refine), seeded from the coordinated plan. Its plans (the knots'
    rollouts, unsmoothed) replace the pairs' only if the fleet verifier finds fewer
    conflicting steps between the vehicles (then fewer within the margin) and no pair
    loses its own feasibility. What it did, for settings["refinement"]."""
    from dataclasses import replace as _replace
    from .check.verify import verify
    from .planners import fleet_refine
    from .planners.swarm import rollout_knots, tracker_config
    if any(len(fleet.escorts_of(g.ugv)) > 1 for g in groups):
        return {"accepted": False, "reason": "a UGV with several UAVs (not yet refined)"}
    if any(planned[g.ugv].extra.get("knots") is None for g in groups):
        return {"accepted": False, "reason": "a pair has no tracker knots"}
    if len(groups) > fleet_refine.MAX_PAIRS:
        return {"accepted": False, "reason": f"{len(groups)} pairs: the core refines at most "
                                             f"{fleet_refine.MAX_PAIRS}"}
    trackers = [tracker_config(planned[g.ugv].settings) for g in groups]
    if len({t.knots for t in trackers}) > 1:
        return {"accepted": False, "reason": "the pairs' trackers have different knot counts"}
    scs = [judged[g.uav] for g in groups]
    out = fleet_refine.refine_knots(world, fleet, groups, scs, trackers,
                                    [delays[g.ugv] for g in groups],
                                    [planned[g.ugv].extra["knots"] for g in groups],
                                    seed=seed, token=token)
    doc = {k: out[k] for k in ("cost", "F", "metres", "start_cost", "start_F",
                               "start_metres", "evaluations", "status", "runtime_core_s")}
    doc.update(particles=fleet_refine.PARTICLES, iterations=fleet_refine.ITERATIONS,
               core="FleetSwarmPlanner")
    before = _conflict_steps(world, fleet, _placed(groups, planned, delays))
    refined = {}
    for g, sc, t, kn in zip(groups, scs, trackers, out["knots"]):
        res = planned[g.ugv]
        uav, ugv = rollout_knots(world, sc, t, kn)
        vio = verify(world, sc, uav, ugv, lateral_limits=lateral_limits)
        if vio and res.feasible:
            # Fewer conflicts bought with a pair's own constraint: not a better plan.
            return dict(doc, accepted=False,
                        reason=f"{g.uav}/{g.ugv} would break {vio[0].constraint}")
        if (delayed_states(uav, delays[g.ugv]) is None
                or delayed_states(ugv, delays[g.ugv]) is None):
            return dict(doc, accepted=False,
                        reason=f"{g.uav}/{g.ugv} no longer stands still for its delay")
        controls, objective = bridge.evaluate_states(world, sc, uav, ugv,
                                                     lateral_limits=lateral_limits)
        refined[g.ugv] = _replace(
            res, uav=uav, ugv=ugv, controls=np.asarray(controls, float), objective=objective,
            feasible=not vio, violations=vio, extra=dict(res.extra, knots=kn.tolist()),
            smoothing=dict(res.smoothing, returned="raw", outcome="refined_jointly"))
    after = _conflict_steps(world, fleet, _placed(groups, dict(planned, **refined), delays))
    doc["conflict_steps"] = {"before": list(before), "after": list(after)}
    if not after < before:
        return dict(doc, accepted=False, reason="no fewer conflicting steps")
    planned.update(refined)
    return dict(doc, accepted=True, reason="fewer conflicting steps")


def _without(d: dict, key: str) -> dict:
    return {k: v for k, v in d.items() if k != key}


def _controls(world, fleet, states, lateral_limits, own, judged):
    """Each vehicle's controls: a pair's own where it was planned and not moved, else by
    finite differences of the states (the core's, as for any finished plan); a shared
    UGV's from its first pair."""
    out = {}
    for pair in fleet.pairs():
        c = own.get(pair.uav)
        if c is None:
            c = bridge.evaluate_states(world, judged[pair.uav], states[pair.uav], states[pair.ugv],
                                     lateral_limits=lateral_limits)[0]
        c = np.asarray(c, dtype=float)
        out[pair.uav] = c[:, :3].copy()            # a, pitch rate, yaw rate
        out.setdefault(pair.ugv, c[:, 3:].copy())  # a, steering rate
    return {n: out[n] for n in fleet.names}


def _fleet_objective(fleet: Fleet, objectives: Dict[str, dict]) -> dict:
    """F of the fleet: each vehicle's terms once (a UGV's from its first pair), weighted as
    Eq. 4 and 10, plus every pair's constraint penalty. A 1 + 1 fleet's F is its pair's."""
    w = fleet.weights
    beta = {"F_UAV_H": w.b1, "F_UAV_E": w.b2, "F_UAV_D": w.b3, "F_UGV_E": w.b4, "F_UGV_D": w.b5,
            "punish_uav": 1.0, "punish_ugv": 1.0}
    per_vehicle: Dict[str, dict] = {}
    penalty = 0.0
    for key, obj in objectives.items():
        uav, ugv = key.split("/")
        per_vehicle[uav] = {t: obj[t] for t in VEHICLE_TERMS["uav"]}
        per_vehicle.setdefault(ugv, {t: obj[t] for t in VEHICLE_TERMS["ugv"]})
        penalty += obj["punish_constraints"]
    F = penalty + sum(beta[t] * v for terms in per_vehicle.values() for t, v in terms.items())
    if len(objectives) == 1:
        F = next(iter(objectives.values()))["F"]   # the pair's own sum, to the last bit
    return {"F": F, "punish_constraints": penalty,
            "vehicles": {n: per_vehicle[n] for n in fleet.names},
            "pairs": objectives}


def _worst(statuses) -> Status:
    for s in (Status.interrupted, Status.no_solution, Status.timeout):
        if s in statuses:
            return s
    return Status.solved
