"""Route classes: the different ways a plan can go from its start to its goal.

A no-fly zone the road runs under or beside can be passed by the UAV on either side, as
long as the UAV keeps its link to the UGV on the road; a road network with loops offers
the UGV more than one road. A swarm started on one route's corridor stays on that side of
every zone (the corridor's free width ends at the zone, docs/tracker.md), so a choice the
route made once is a choice the optimiser never revisits. A class is one road path
(world.roads.road_paths) with one side of each zone within reach (guided.zone_passages);
each class has its own route, and the planner is run on the most promising ones.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from .. import _core
from ..model.bridge import core_scenario, core_world
from ..world.roads import road_paths
from .guided import detour_path, zone_passages
from .route import ROUTE_ARRAYS, Route, build_route_from_path, core_route, stored_file

__all__ = ["RouteClass", "enumerate_classes", "stored_classes", "plan_classes", "ClassSearch",
           "uses_classes", "class_seed", "CLASS_PLANNERS", "link_reach", "seed_knots",
           "LENGTH_FACTOR", "MAX_ROADS", "MAX_CLASSES"]

# Road paths up to this factor of the shortest one's cost, at most MAX_ROADS of them, and
# at most MAX_CLASSES classes in all (the most promising first).
LENGTH_FACTOR = 1.3
MAX_ROADS = 3
MAX_CLASSES = 8
# Metres kept from the link's horizontal reach for tracking: a side whose detour needs a
# lateral offset beyond the reach less this is out of the UAV's reach.
_REACH_SLACK_M = 2.0
# The speed scales (of the route's limit) of the centreline seeds a class is judged by:
# those of the swarm's guided initialisation (swarm.tracker_seeds).
SEED_SCALES = (1.0, 0.8, 0.6, 1.2)


@dataclass(frozen=True)
class RouteClass:
    """One class: road path `road` (k, 2; `road_index` 0 is the shortest) and the UAV's
    side of each passage near a zone (`sides`: passage index -> +1 left of the road, -1
    right; only the passages where both sides are within reach), the UAV's corridor
    `uav_path` (k, 2), the route built along both, `description` in words and `seed_F`,
    the lowest F of the guided seeds on it (inf when none is finite); `default` marks
    the class of the scenario's one route (the one planned without classes)."""
    road_index: int
    sides: tuple            # ((passage index, side), ...)
    road: np.ndarray
    uav_path: np.ndarray
    route: Route
    description: str
    seed_F: float
    default: bool = False   # the scenario's one route (road 0, each zone on the side
                            # guided.uav_reference_path takes)

    @property
    def key(self) -> tuple:
        return (self.road_index, self.sides)


def link_reach(limits) -> float:
    """The largest horizontal distance (m) of the UAV from the UGV that keeps the link at
    the bottom of the height band."""
    return math.sqrt(max(limits.link_max_m ** 2 - limits.h_min_m ** 2, 0.0))


def _compass(v) -> str:
    """The compass word of a direction (x east, y north)."""
    if abs(v[0]) >= abs(v[1]):
        return "east" if v[0] >= 0 else "west"
    return "north" if v[1] >= 0 else "south"


def _describe(world, road_index: int, road, roads_n: int, length_m: float, passages, sides,
              offset) -> str:
    road_word = "shortest" if road_index == 0 else f"alternative {road_index}"
    parts = [f"road {road_index} ({road_word}, {length_m:.0f} m)" if roads_n > 1
             else f"road ({length_m:.0f} m)"]
    seen = {}
    for i, side in sides:
        p = passages[i]
        centre = np.asarray(world.nofly[p.zone], float).mean(axis=0)
        k = p.a + int(np.argmax(np.abs(offset[p.a:p.b])))
        n_t = np.gradient(np.asarray(road, float), axis=0)[k]
        normal = np.array([-n_t[1], n_t[0]]) / max(float(np.hypot(*n_t)), 1e-12)
        where = np.asarray(road, float)[k] + offset[k] * normal - centre
        again = " again" if p.zone in seen else ""
        seen[p.zone] = True
        parts.append(f"zone {p.zone}{again}: {_compass(where)} "
                     f"({'left' if side > 0 else 'right'})")
    return "; ".join(parts)


def seed_knots(tracker, scenario, margins) -> list:
    """The centreline knots a class is judged by (SEED_SCALES of the route's limit)."""
    from .swarm import centreline_knots
    return [centreline_knots(tracker, scenario, margins, s) for s in SEED_SCALES]


def _seed_F(world, scenario, croute, tracker, knots) -> float:
    cw, cs = core_world(world), core_scenario(scenario)
    best = math.inf
    for kn in knots:
        out = _core.simulate_tracker(cw, cs, croute, tracker, np.ascontiguousarray(kn),
                                     _core.Margins.zero())
        F = float(out["terms"]["F"])
        if math.isfinite(F):
            best = min(best, F)
    return best


def enumerate_classes(world, scenario, margins, tracker: Optional["_core.TrackerConfig"] = None,
                      *, length_factor: float = LENGTH_FACTOR, max_roads: int = MAX_ROADS,
                      max_classes: int = MAX_CLASSES) -> list:
    """The classes of `scenario` (headings resolved) on `world`, the most promising first:
    by the lowest F of the guided seeds on each class's route (ties: the default choice
    first). At most `max_classes`: of each road's side choices, those that depart least
    from the default side rule (guided.uav_reference_path's) are built first. A choice
    whose detour leads into another zone is left out. Raises ValueError when no road joins
    the UGV's start and goal."""
    lim = scenario.limits
    tracker = _core.TrackerConfig() if tracker is None else tracker
    z_mid = 0.5 * (lim.h_min_m + lim.h_max_m)
    reach = link_reach(lim) - _REACH_SLACK_M
    roads = road_paths(world, scenario.start_ugv[:2], scenario.goal_ugv[:2],
                       clearance=lim.ugv_clearance_m, length_factor=length_factor,
                       max_paths=max_roads)
    knots = seed_knots(tracker, scenario, margins)
    found = []
    for ri, road in enumerate(roads):
        if len(found) >= max_classes:
            break
        if len(road) < 3:
            continue
        passages = zone_passages(world, road, z_mid)
        # Passages with a choice: both sides within the link's reach (the default rule's
        # preferred side first).
        choice = [i for i, p in enumerate(passages)
                  if sum(p.reach(s) <= reach for s in p.sides) == 2]
        fixed = {i: next((s for s in p.sides if p.reach(s) <= reach), p.sides[0])
                 for i, p in enumerate(passages) if i not in choice}
        # Fewest departures from the preferred sides first, then the smallest cost of them.
        combos = sorted(itertools.product((0, 1), repeat=len(choice)),
                        key=lambda c: (sum(c), sum(_departure_cost(passages[i], b)
                                                   for i, b in zip(choice, c))))
        length = float(np.sum(np.hypot(*np.diff(road, axis=0).T)))
        for combo in combos:
            if len(found) >= max_classes:
                break
            sides = dict(fixed)
            sides.update({i: passages[i].sides[b] for i, b in zip(choice, combo)})
            try:
                Q, off = detour_path(world, road, passages, sides)
                route = build_route_from_path(world, scenario, road, uav_path=Q)
            except ValueError:
                continue   # e.g. this side's detour leads into another zone
            chosen = tuple((i, sides[i]) for i in choice)
            found.append(RouteClass(
                road_index=ri, sides=chosen, road=np.asarray(road, float), uav_path=Q,
                route=route,
                description=_describe(world, ri, road, len(roads), length, passages,
                                      chosen, off),
                seed_F=_seed_F(world, scenario, core_route(route), tracker, knots),
                default=ri == 0 and not any(combo)))
    order = sorted(range(len(found)), key=lambda k: (found[k].seed_F, k))
    return [found[k] for k in order]


def stored_classes(world, scenario, margins, tracker, *, length_factor: float = LENGTH_FACTOR,
                   max_roads: int = MAX_ROADS, max_classes: int = MAX_CLASSES) -> list:
    """enumerate_classes(...), kept in the cache folder of the built-in worlds as the
    routes are (route.stored_file): an experiment's classes are the same for every run
    of it, and finding them (each side's detour, each class's route) costs about as much
    as the default route."""
    import json
    extra = repr(("classes", length_factor, max_roads, max_classes, margins,
                  [(k, getattr(tracker, k)) for k in sorted(dir(tracker))
                   if not k.startswith("_") and isinstance(getattr(tracker, k), (int, float))]))
    path = stored_file(world, scenario, "classes", ".npz", extra)
    if path is not None and path.is_file():
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                out = []
                for k, m in enumerate(meta):
                    route = Route(ds=float(z[f"{k}_ds"]),
                                  **{a: np.array(z[f"{k}_{a}"]) for a in ROUTE_ARRAYS})
                    out.append(RouteClass(m["road_index"], tuple(tuple(x) for x in m["sides"]),
                                          np.array(z[f"{k}_road"]), np.array(z[f"{k}_uav_path"]),
                                          route, m["description"], float(m["seed_F"]),
                                          bool(m["default"])))
            return out
        except (OSError, ValueError, KeyError, TypeError):
            pass   # damaged: found again, and stored anew
    out = enumerate_classes(world, scenario, margins, tracker, length_factor=length_factor,
                            max_roads=max_roads, max_classes=max_classes)
    if path is not None:
        from ..world.worldgen import store_in_cache
        arrays = {}
        for k, c in enumerate(out):
            arrays[f"{k}_ds"] = np.float64(c.route.ds)
            arrays[f"{k}_road"], arrays[f"{k}_uav_path"] = c.road, c.uav_path
            arrays.update({f"{k}_{a}": np.asarray(getattr(c.route, a), float) for a in ROUTE_ARRAYS})
        meta = [{"road_index": c.road_index, "sides": [list(x) for x in c.sides],
                 "description": c.description, "seed_F": c.seed_F, "default": c.default}
                for c in out]
        store_in_cache(path, lambda f: np.savez(f, meta=np.array(json.dumps(meta)), **arrays))
    return out


def _departure_cost(p, b: int) -> float:
    """How much worse than the preferred side of passage `p` its side `b` (0: preferred) is."""
    if b == 0:
        return 0.0
    s0, s1 = p.sides
    return (p.score[s1] - p.score[s0]) + (1000.0 if p.flyable[s0] and not p.flyable[s1] else 0.0)


# ----------------------------------------------------------------------------- planning
# The planners that take a class's route (PlanContext.route) and whose encoding uses it.
CLASS_PLANNERS = ("aiwpso", "pso")


@dataclass(frozen=True)
class ClassSearch:
    """How plan() shares its budget among the classes: every class (at most `max_classes`)
    is screened by a swarm of particles/4 for its share of `screen_fraction` of the
    run's particle-iterations, then the `finalists` best screened classes are planned
    with the run's particles and the rest of its iterations, shared among them (so the
    run costs about the particle-iterations of one plan). `workers` class runs at a time
    (0: as many as the run's threads, each run's threads divided among them), on the Dask
    cluster at `scheduler` when one is given. With `warm_start` a finalist's swarm starts
    with its screening's best plan among its seeds.

    The defaults are measured (benchmarks/classes.py, docs/results.md "Route classes"):
    a screening this short tells the sides of a zone apart where they differ by a few per
    cent (Experiment 4's second zone) but not where they differ by less than the swarm's
    spread over seeds (Experiment 1's first zone, 0.5 % at the optimum): two finalists
    keep both such sides, and starting them from their screening makes up for their half
    budgets."""
    max_classes: int = MAX_CLASSES
    screen_fraction: float = 0.15
    finalists: int = 2
    workers: int = 0
    scheduler: Optional[str] = None
    length_factor: float = LENGTH_FACTOR
    max_roads: int = MAX_ROADS
    warm_start: bool = True

    def validate(self) -> None:
        from ..model.fields import checked
        checked("classes.max_classes", self.max_classes, "integer", minimum=1)
        checked("classes.screen_fraction", self.screen_fraction, "number", above=0, below=1)
        checked("classes.finalists", self.finalists, "integer", minimum=1)
        checked("classes.workers", self.workers, "integer", minimum=0)
        checked("classes.length_factor", self.length_factor, "number", minimum=1, finite=True)
        checked("classes.max_roads", self.max_roads, "integer", minimum=1)
        checked("classes.warm_start", self.warm_start, "bool")
        if self.scheduler is not None and not isinstance(self.scheduler, str):
            raise ValueError(f"classes.scheduler must be an address like tcp://host:8786, "
                             f"got {self.scheduler!r}")


# The smallest budget at which plan() screens the classes unasked (classes=None): below
# it a screening swarm is too small to tell classes apart, and its share of the budget
# is better spent on the one route.
AUTO_MIN_PARTICLES = 160
AUTO_MIN_BUDGET = 100_000     # particles x iterations


def uses_classes(planner: str, ctx, asked: bool = False) -> bool:
    """Whether plan() searches the classes for this run: a planner of CLASS_PLANNERS in
    the tracker encoding, on the scenario's own route (not a replan's warm start), and,
    unless `asked`, a budget of at least AUTO_MIN_PARTICLES particles and AUTO_MIN_BUDGET
    particle-iterations."""
    return (planner in CLASS_PLANNERS and ctx.options.get("encoding", "tracker") == "tracker"
            and ctx.route is None and not ctx.initial
            and (asked or (ctx.particles >= AUTO_MIN_PARTICLES
                           and ctx.particles * ctx.iterations >= AUTO_MIN_BUDGET)))


def class_seed(seed: int, k: int) -> int:
    """The seed of the k-th class's screening run (k >= 1 for a second finalist's)."""
    return int(np.random.SeedSequence([int(seed), int(k)]).generate_state(1, np.uint64)[0] >> 1)


@dataclass
class _Run:
    cls: RouteClass
    stage: str               # "screen" | "final"
    raw: object = None       # RawPlan
    F: float = math.inf
    feasible: bool = False


def plan_classes(planner: str, ctx, search: ClassSearch = ClassSearch()):
    """Run `planner` (a name of CLASS_PLANNERS) on the classes of ctx's scenario and
    return the best plan as a RawPlan, with `extra["alternatives"]` (each class: `class`,
    `F`, `feasible`, `stage`, `seed_F`, `screen_F`, `default`, `chosen`) and
    `settings["classes"]`. The best is the finalist the verifier accepts with the lowest F
    (else the lowest F); the same seed gives the same choice with any number of workers
    (each run is reproducible whatever its threads, and runs are compared by F, ties by
    class order). A scenario with a single class runs the planner once, on its route."""
    import dataclasses
    import time as _time
    from .. import interrupts
    from ..model.status import Status
    from . import registry
    from .swarm import swarm_config, swarm_options
    run = registry.get(planner)
    t0 = _time.perf_counter()
    interrupts.phase("route classes")
    opts = {k: v for k, v in ctx.options.items() if k != "swarm_terms"}
    tracker = swarm_options(planner, dataclasses.replace(ctx, options=opts),
                            swarm_config(ctx, True)).tracker
    try:
        found = stored_classes(ctx.world, ctx.scenario, ctx.margins, tracker,
                               length_factor=search.length_factor,
                               max_roads=search.max_roads, max_classes=search.max_classes)
    except ValueError:
        found = []   # no road: the planner says so in its own words
    t_enum = _time.perf_counter() - t0
    if len(found) <= 1:
        # The one class's route is the scenario's (or, where the default side of a zone
        # is out of the link's reach, the side within it): built already.
        raw = run(dataclasses.replace(ctx, route=found[0].route) if found else ctx)
        if found:
            one = _Run(found[0], "final", raw)
            _judge(ctx, one)
            raw.extra = dict(raw.extra, alternatives=[dict(_entry(one, True), screen_F=None)])
            raw.settings = dict(raw.settings, classes=dict(
                _settings(search, 1, 0, 0, ctx.iterations, 1), workers=1, enumerate_s=t_enum))
        return raw
    threads = ctx.threads if ctx.threads > 0 else (_cpu_count())
    workers = search.workers if search.workers > 0 else threads
    n = len(found)
    sp = max(10, ctx.particles // 4)
    budget = float(ctx.particles) * float(ctx.iterations)
    si = max(5, int(round(search.screen_fraction * budget / (n * sp))))
    limit = ctx.time_limit_s

    def context(cls, particles, iterations, seed, share, time_limit, progress, initial=()):
        return dataclasses.replace(ctx, route=cls.route, particles=particles,
                                   iterations=iterations, seed=seed,
                                   threads=max(1, threads // share), time_limit_s=time_limit,
                                   progress=progress, initial=list(initial))

    screen = [_Run(c, "screen") for c in found]
    waves = -(-n // min(workers, n))
    _execute(planner, run, [context(r.cls, sp, si, class_seed(ctx.seed, k + 1), min(workers, n),
                                    None if limit is None else search.screen_fraction * limit / waves,
                                    False) for k, r in enumerate(screen)],
             screen, min(workers, n), search.scheduler)
    for r in screen:
        _judge(ctx, r)
    token = interrupts.current()
    stopped = token is not None and token.requested
    ranked = sorted(range(n), key=lambda k: (not screen[k].feasible, screen[k].F, k))
    finals = []
    if not stopped:
        m = min(search.finalists, n)
        fi = max(1, int(round((1.0 - search.screen_fraction) * ctx.iterations / m)))
        finals = [_Run(screen[k].cls, "final") for k in ranked[:m]]
        warm = [[np.asarray(screen[k].raw.extra["knots"], float)]
                if search.warm_start and _has_plan(screen[k].raw) and "knots" in screen[k].raw.extra
                else [] for k in ranked[:m]]
        left = None if limit is None else max(0.0, limit - (_time.perf_counter() - t0))
        _execute(planner, run, [context(r.cls, ctx.particles, fi,
                                        ctx.seed if j == 0 else class_seed(ctx.seed, n + j),
                                        min(workers, m), left, ctx.progress if j == 0 else False,
                                        warm[j])
                                for j, r in enumerate(finals)],
                 finals, min(workers, m), search.scheduler)
        for r in finals:
            _judge(ctx, r)
    else:
        fi = 0
    pool = [r for r in finals if r.raw is not None and r.raw.status is not None] or screen
    have = [r for r in pool if _has_plan(r.raw)] or pool
    best = min(have, key=lambda r: (not r.feasible, r.F, found.index(r.cls)))
    raw = best.raw
    done = {id(r.cls): r for r in screen}
    done.update({id(r.cls): r for r in finals})
    screened = {id(r.cls): r.F for r in screen}
    entries = [dict(_entry(done[id(c)], done[id(c)] is best), screen_F=screened[id(c)])
               for c in found]
    raw = dataclasses.replace(
        raw, evaluations=sum(int(r.raw.evaluations) for r in screen + finals if r.raw is not None),
        runtime_s=_time.perf_counter() - t0,
        message=f"route classes: {n}, chose {best.cls.description}. " + raw.message,
        settings=dict(raw.settings, classes=dict(
            _settings(search, n, sp, si, fi, len(finals)), enumerate_s=t_enum,
            workers=min(workers, n))),
        extra=dict(raw.extra, alternatives=entries))
    if stopped and Status.of(raw.status) is not Status.interrupted:
        raw = dataclasses.replace(raw, status=Status.interrupted)
    return raw


def _cpu_count() -> int:
    import os
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


def _has_plan(raw) -> bool:
    return raw is not None and (raw.controls is not None or raw.uav is not None)


def _settings(search, n, sp, si, fi, m) -> dict:
    return {"count": n, "max_classes": search.max_classes, "length_factor": search.length_factor,
            "screen_particles": sp, "screen_iterations": si, "finalists": m,
            "final_iterations": fi, "scheduler": search.scheduler}


def _entry(r: _Run, chosen: bool) -> dict:
    return {"class": r.cls.description, "F": r.F, "feasible": bool(r.feasible),
            "stage": r.stage, "seed_F": r.cls.seed_F, "default": r.cls.default,
            "chosen": bool(chosen)}


def _judge(ctx, r: _Run) -> None:
    """r.F and r.feasible: the exact rollout's F and the verifier's verdict on it."""
    from ..check.verify import verify
    from ..model import bridge
    if not _has_plan(r.raw):
        return
    if r.raw.controls is not None:
        uav, ugv, _, obj = bridge.exact_rollout(ctx.world, ctx.scenario, r.raw.controls)
    else:
        uav, ugv = np.asarray(r.raw.uav, float), np.asarray(r.raw.ugv, float)
        obj = bridge.evaluate_states(ctx.world, ctx.scenario, uav, ugv)[1]
    r.F = float(obj["F"])
    r.feasible = not verify(ctx.world, ctx.scenario, uav, ugv)


def _execute(planner, run, contexts, runs, workers: int, scheduler) -> None:
    """Run each context (runs[k].raw = its RawPlan), `workers` at a time: threads of this
    process (the core releases the GIL), or tasks on a Dask cluster."""
    if scheduler is not None:
        _execute_dask(planner, contexts, runs, scheduler)
        return
    import contextvars
    from concurrent.futures import ThreadPoolExecutor
    if workers <= 1 or len(contexts) == 1:
        for c, r in zip(contexts, runs):
            r.raw = run(c)
        return
    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="agplan-class") as ex:
        futures = [ex.submit(contextvars.copy_context().run, run, c) for c in contexts]
        for f, r in zip(futures, runs):
            r.raw = f.result()


def _remote(planner: str, ctx):
    """One class run on a Dask worker: the RawPlan, its status as its name."""
    import dataclasses
    from . import registry
    raw = registry.get(planner)(ctx)
    return dataclasses.replace(raw, status=str(raw.status))


def _execute_dask(planner, contexts, runs, scheduler) -> None:
    import dataclasses
    from .. import interrupts
    from ..model.status import Status
    try:
        from distributed import Client, wait
    except ImportError:
        raise ValueError("scheduler needs the extra 'dask': pip install 'agplan[dask]'") from None
    try:
        client = Client(scheduler, timeout=10)
    except (OSError, TimeoutError, ValueError) as e:
        raise ValueError(f"scheduler {scheduler}: cannot connect ({type(e).__name__}: {e})") from None
    try:
        # Progress bars and the run's cancel token stay here.
        futures = [client.submit(_remote, planner, dataclasses.replace(c, progress=False),
                                 pure=False) for c in contexts]
        pending = set(futures)
        token = interrupts.current()
        while pending:
            done, pending = wait(list(pending), timeout=0.2, return_when="FIRST_COMPLETED")
            pending = set(pending)
            if token is not None and token.requested:
                client.cancel(list(pending))
                break
        for f, r in zip(futures, runs):
            if f.status == "finished":
                raw = f.result()
                r.raw = dataclasses.replace(raw, status=Status.of(raw.status))
            elif f.status == "error":   # e.g. a worker without agplan: said, never dropped
                e = f.exception()
                raise ValueError(f"scheduler {scheduler}: the run of class "
                                 f"{r.cls.description!r} failed on a worker "
                                 f"({type(e).__name__}: {e})")
    finally:
        client.close()
