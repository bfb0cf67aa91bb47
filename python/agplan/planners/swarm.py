"""The swarm planners: AIWPSO (the paper's, default) and standard PSO (Experiment 5),
with the guided initialisation that seeds part of the swarm."""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from .. import _core
from ..model.bridge import core_limits, core_margins, core_scenario, core_value, core_world
from ..model.status import Status
from .. import interrupts
from .registry import PlanContext, RawPlan, apply_options, register
from .route import core_route
from .runner import run_interruptible

__all__ = ["guided_seeds", "jittered_seeds", "swarm_config", "swarm_options", "tracker_seeds",
           "tracker_bounds", "centreline_knots", "tracker_config", "rollout_knots",
           "route_for", "SWARM_OPTIONS", "TRACKER_OPTIONS", "ENCODINGS", "PSO_DEFAULTS"]


def guided_seeds(ctx: PlanContext, n: int) -> list:
    """The guided initialisation: closed-loop tracking of the road path at several cruise
    speeds (distinct seeds are what a swarm can combine), plus jittered copies."""
    from ..world.roads import road_path
    from .guided import guided_plan, uav_reference_path
    sc = ctx.scenario
    k = max(1, int(round(ctx.guided_fraction * n)))
    scales = np.linspace(0.7, 1.6, min(k, 7))
    base = []
    try:
        # The paths do not depend on the speed: found once, tracked at every speed.
        road = road_path(ctx.world, sc.start_ugv[:2], sc.goal_ugv[:2],
                         clearance=sc.limits.ugv_clearance_m)
        z_mid = 0.5 * (sc.limits.h_min_m + sc.limits.h_max_m)
        qpath = uav_reference_path(ctx.world, road, z_mid)[0] if len(road) >= 3 else None
        for s in scales:
            try:
                base.append(guided_plan(ctx.world, sc, speed_scale=float(s), road=road,
                                        uav_path=qpath).controls)
            except ValueError:
                continue
    except ValueError:
        pass
    except interrupts.Interrupted:
        pass   # the seeds so far; the core then returns the best of its first swarm
    if not base:
        if interrupts.current() is not None and interrupts.current().requested:
            return []
        raise ValueError("no road path connects start_ugv and goal_ugv with the UGV clearance")
    return jittered_seeds(base, k, np.random.default_rng(ctx.seed), sc.limits)


def jittered_seeds(base: list, k: int, rng, limits) -> list:
    """`base` plus copies with 1 % noise (of each control's range) up to k seeds."""
    box = np.asarray(core_limits(limits).control_box())
    seeds = list(base)
    while len(seeds) < k:
        u = base[len(seeds) % len(base)] + rng.normal(0.0, 0.01, size=base[0].shape) * box
        seeds.append(np.clip(u, -box, box))
    return seeds


def swarm_config(ctx: PlanContext, adaptive: bool) -> "_core.PsoConfig":
    cfg = _core.PsoConfig()
    cfg.particles, cfg.iterations, cfg.threads, cfg.seed = (
        ctx.particles, ctx.iterations, ctx.threads, ctx.seed)
    cfg.adaptive_inertia = adaptive
    return cfg


# The swarm's own coefficients a run may override through options= (or the CLI's
# --option KEY=VALUE); PsoConfig.validate() checks the values and names the field.
SWARM_OPTIONS = ("c1", "c2", "w_max", "w_min", "w_fixed", "velocity_clamp")
# aiwpso and pso also take swarm_terms=True: result extra["swarm_terms"] holds every
# particle's personal-best terms at the end (the final swarm, e.g. for its Pareto front).
# What a particle is, and the tracker encoding's knots (TrackerConfig.validate()).
ENCODINGS = ("tracker", "controls")
TRACKER_OPTIONS = ("knots", "lead_max", "offset_max", "speed_min", "speed_max", "lost_clearance")

# The core's defaults (Table 2 of the paper), for plan()'s and the CLI's defaults.
PSO_DEFAULTS = _core.PsoConfig()


def swarm_options(name: str, ctx: PlanContext, cfg: "_core.PsoConfig") -> "_core.PsoConfig":
    """The run's options on the swarm's config: `encoding` ("tracker", the default, or the
    paper's per-step "controls"), the swarm's coefficients and the tracker's knots."""
    opts = dict(ctx.options)
    enc = opts.pop("encoding", "tracker")
    if enc not in ENCODINGS:
        raise ValueError(f"{name} option encoding must be one of {', '.join(ENCODINGS)}, "
                         f"got {enc!r}")
    cfg.encoding = getattr(_core.Encoding, enc)
    tracker = {k: opts.pop(k) for k in list(opts) if k in TRACKER_OPTIONS}
    apply_options(name, opts, cfg, SWARM_OPTIONS + TRACKER_OPTIONS + ("encoding",))
    cfg.tracker = apply_options(name, tracker, cfg.tracker, TRACKER_OPTIONS)
    return cfg


def tracker_bounds(tracker: "_core.TrackerConfig", scenario, margins):
    """(lo, hi) arrays (5,) of the tracker's channels for this scenario."""
    return tuple(np.asarray(b, dtype=float) for b in _core.tracker_box(
        tracker, core_scenario(scenario).limits, core_margins(margins)))


def centreline_knots(tracker: "_core.TrackerConfig", scenario, margins,
                     scale: float = 1.0) -> np.ndarray:
    """Knots (K, 5) that ride `scale` times the route's speed limit on the centreline,
    the UAV over the UGV (no lead, no offset) in the middle of its band."""
    lo, hi = tracker_bounds(tracker, scenario, margins)
    kn = np.zeros((tracker.knots, 5))
    kn[:, 0] = min(max(scale, lo[0]), hi[0])
    kn[:, 4] = 0.5 * (lo[4] + hi[4])
    return kn


def tracker_config(settings: dict) -> "_core.TrackerConfig":
    """The tracker's configuration with the options a run's settings record (the rest at
    their defaults)."""
    cfg = _core.TrackerConfig()
    for key in TRACKER_OPTIONS:
        if key in settings:
            setattr(cfg, key, settings[key])
    return cfg


def rollout_knots(world, scenario, tracker: "_core.TrackerConfig", knots):
    """(UAV states (N+1, 7), UGV states (N+1, 5)): the tracker's rollout of `knots` (K, 5)
    along the scenario's route, without margins (the exact model)."""
    out = _core.simulate_tracker(core_world(world), core_scenario(scenario),
                                 route_for(world, scenario)[1], tracker,
                                 np.ascontiguousarray(knots, dtype=float), _core.Margins.zero())
    return np.asarray(out["uav"]), np.asarray(out["ugv"])


def tracker_seeds(ctx: PlanContext, cfg: "_core.PsoConfig", n: int) -> list:
    """Knots that ride the route's own speed limit at a few scales of it, on the
    centreline, the UAV over the UGV in the middle of its band; plus jittered copies
    (2 % of each channel's range) up to guided_fraction of the swarm."""
    K = cfg.tracker.knots
    lo, hi = tracker_bounds(cfg.tracker, ctx.scenario, ctx.margins)
    base = [centreline_knots(cfg.tracker, ctx.scenario, ctx.margins, scale)
            for scale in (1.0, 0.8, 0.6, 1.2)]
    k = max(len(base), int(round(ctx.guided_fraction * n)))
    rng = np.random.default_rng(ctx.seed)
    seeds = list(base)
    while len(seeds) < k:
        kn = base[len(seeds) % len(base)] + rng.normal(0.0, 0.02, size=(K, 5)) * (hi - lo)
        seeds.append(np.clip(kn, lo, hi))
    return seeds


_ROUTE_CACHE: dict = {}


def route_for(world, scenario):
    """The scenario's route and its core copy, built once per (world, start, goal, limits)."""
    from .route import build_route, core_route
    sc = scenario
    key = (id(world), tuple(np.round(sc.start_ugv, 9)), tuple(np.round(sc.goal_ugv, 9)),
           tuple(np.round(sc.start_uav, 9)), tuple(np.round(sc.goal_uav, 9)), repr(sc.limits))
    hit = _ROUTE_CACHE.get(key)
    if hit is not None and hit[0] is world:
        return hit[1], hit[2]
    r = build_route(world, sc)
    cr = core_route(r)
    _ROUTE_CACHE.clear()  # one scenario at a time is the common case
    _ROUTE_CACHE[key] = (world, r, cr)
    return r, cr


def _swarm(adaptive: bool):
    name = "aiwpso" if adaptive else "pso"

    def run(ctx: PlanContext) -> RawPlan:
        # The core's copy of the world first: a run cancelled while seeding still needs
        # it, and then it is not on the way out.
        cw, csc, cm = core_world(ctx.world), core_scenario(ctx.scenario), core_margins(ctx.margins)
        opts = dict(ctx.options)
        want_terms = core_value(f"{name} option swarm_terms", opts.pop("swarm_terms", False), False)
        cfg = swarm_options(name, replace(ctx, options=opts), swarm_config(ctx, adaptive))
        cfg.swarm_terms = want_terms
        tracker = cfg.encoding == _core.Encoding.tracker
        initial, note, route = [], "", None
        interrupts.phase("seeding")
        if tracker:
            try:
                route = (route_for(ctx.world, ctx.scenario)[1] if ctx.route is None
                         else core_route(ctx.route))
            except ValueError as e:
                return RawPlan(status=Status.no_solution, message=f"no route for the tracker: {e}")
            if ctx.init == "guided":
                initial = tracker_seeds(ctx, cfg, ctx.particles)
        elif ctx.init == "guided":
            try:
                initial = guided_seeds(ctx, ctx.particles)
            except ValueError as e:  # e.g. the goal is cut off: search anyway, say so
                note = f"guided seeds unavailable ({e}); uniform initialisation only. "
        if ctx.initial:   # a warm start first, then the usual seeds up to the swarm's size
            initial = [np.asarray(p, dtype=float) for p in ctx.initial] + list(initial)
            initial = initial[:ctx.particles]
        solver = _core.SwarmPlanner(cfg)
        interrupts.phase("optimising")
        out = run_interruptible(
            lambda prog: solver.plan(cw, csc, cm, initial, ctx.time_limit, prog, route),
            ctx.iterations, ctx.progress)
        settings = {"c1": cfg.c1, "c2": cfg.c2, "w_max": cfg.w_max, "w_min": cfg.w_min,
                    "w_fixed": None if adaptive else cfg.w_fixed,
                    "velocity_clamp": cfg.velocity_clamp, "kernel": _core.kernel_isa(),
                    "encoding": "tracker" if tracker else "controls",
                    "guided_seeds": len(initial)}
        prof = dict(out.profile)
        # How the core's threads shared the passes (cpp/src/work_pool.hpp): a pass runs on
        # the calling thread alone where the other threads were found not to pay.
        extra = {"threads": {"used": int(prof.get("threads", 1)), "passes": int(prof.get("passes", 0)),
                             "solo_passes": int(prof.get("solo_passes", 0))}}
        if tracker:
            settings.update({k: getattr(cfg.tracker, k) for k in TRACKER_OPTIONS})
            if _core.has_plan(out.status):
                extra["knots"] = np.asarray(out.knots).tolist()
        if want_terms:
            # One list per term, particle p at index p (the final swarm's personal bests).
            extra["swarm_terms"] = {k: np.asarray(out.swarm_terms)[:, i].tolist()
                                    for i, k in enumerate(_core.TERM_KEYS)}
        status = Status.of(out.status)
        return RawPlan(status=status, controls=np.asarray(out.controls) if status.has_plan else None,
                       history=np.asarray(out.history), iterations=int(out.iterations),
                       evaluations=int(out.evaluations), runtime_s=float(out.runtime_s),
                       message=note + out.message, settings=settings, extra=extra)
    return run


register("aiwpso", _swarm(True))
register("pso", _swarm(False))
