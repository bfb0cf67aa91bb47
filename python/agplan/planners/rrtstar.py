"""The RRT* baseline (docs/model.md §7) as planner "rrtstar".

OMPL's RRTstar grows the UGV's geometric path (path length is its cost, as in the paper),
which is smoothed inside the road (a moving average over `smooth_m` either side, pulled back
wherever it would lose the clearance: the tree's path is a chain of pursuit arcs whose
kinks would otherwise set the speed limit); a route is built along that path (planners/route.py: its speed limit is the
forward-backward time-parameterisation under the speed, acceleration and lateral limits,
from rest to rest), and the swarm's closed-loop tracker follows it at the route's own
limit on the centreline, the UAV over the UGV in the middle of its band by the same
route-relative law (docs/tracker.md). The plan is that one rollout: its controls, which
plan() re-simulates exactly.

The tree's budget is a sample count (`iterations`), so a seed gives the same plan; a tree
none of whose branches has reached the goal by then grows on up to `max_iterations`
samples (on Experiment 4 one seed in ten needs about twice the default). A time limit
(`time_limit_s`, or plan()'s) cuts it only when asked, and the status then says `timeout`.
"""
from __future__ import annotations

import math

import numpy as np

from .. import _core, planners
from ..model.fields import checked
from ..model.status import Status
from .. import interrupts
from ..world.roads import resample, smooth_within
from .route import build_route_from_path, core_route
from .swarm import centreline_knots

DEFAULT_SAMPLES = 15000
MAX_SAMPLES = 4 * DEFAULT_SAMPLES
# The follower's options (the rest are the tree's, RrtStarConfig).
FOLLOW_OPTIONS = ("speed_scale", "smooth_m")
_FOLLOW_DEFAULTS = {"speed_scale": 1.0, "smooth_m": 20.0}
_TREE_OPTIONS = ("iterations", "max_iterations", "time_limit_s", "range", "goal_bias", "goal_tolerance",
                 "steps_per_edge", "dt", "k_steer", "k_speed", "ugv_speed", "land_tolerance",
                 "land_heading_tolerance")
OPTIONS = _TREE_OPTIONS + FOLLOW_OPTIONS
HISTORY = "the UGV tree's best path length (m) after each improvement"


def config(ctx: planners.PlanContext) -> "_core.RrtStarConfig":
    """The core's options struct: the seed, DEFAULT_SAMPLES samples (up to MAX_SAMPLES
    until a branch reaches the goal), no time limit unless plan()'s time_limit_s or the
    option asks for one, and ctx.options."""
    cfg = _core.RrtStarConfig()
    cfg.seed = int(ctx.seed) % (1 << 63)
    cfg.iterations = DEFAULT_SAMPLES
    cfg.max_iterations = MAX_SAMPLES
    cfg.time_limit_s = math.inf if ctx.time_limit_s is None else max(1e-3, float(ctx.time_limit_s))
    opts = {k: v for k, v in ctx.options.items() if k not in FOLLOW_OPTIONS}
    return planners.apply_options("rrtstar", opts, cfg, OPTIONS)


def follow_options(ctx) -> dict:
    """speed_scale (> 0: the multiple of the route's limit the tracker rides) and
    smooth_m (>= 0: the smoothing half-window, m)."""
    out = dict(_FOLLOW_DEFAULTS)
    for key in FOLLOW_OPTIONS:
        if key not in ctx.options:
            continue
        bound = {"above": 0} if key == "speed_scale" else {"minimum": 0}
        out[key] = checked(f"rrtstar option {key}", ctx.options[key], "number", finite=True,
                           **bound)
    return out


def run(ctx: planners.PlanContext) -> planners.RawPlan:
    cfg = config(ctx)
    follow = follow_options(ctx)
    planner = _core.RrtStarPlanner(cfg)
    cw = planners.core_world(ctx.world)
    csc = planners.core_scenario(ctx.scenario)
    cm = planners.core_margins(ctx.margins)
    interrupts.phase("rrtstar")
    out = planners.run_interruptible(
        lambda prog: planner.plan(cw, csc, cm, ctx.time_limit, prog),
        cfg.iterations, ctx.progress, desc="rrtstar")
    tracker = _core.TrackerConfig()
    settings = {k: getattr(cfg, k) for k in _TREE_OPTIONS}
    if math.isinf(cfg.time_limit_s):
        settings["time_limit_s"] = None   # a sample budget only
    settings.update(follow)
    settings.update({"knots": tracker.knots, "follower": "tracker",
                     "history": HISTORY})
    extra = {"ugv_path_length_m": out.ugv_length, "ugv_tree_nodes": out.ugv_nodes,
             "ugv_samples": out.ugv_iterations, "ugv_stage_s": out.ugv_runtime_s}
    status = Status.of(out.status)
    history = np.asarray(out.ugv_history, dtype=float)
    common = dict(history=history, iterations=int(out.ugv_iterations),
                  runtime_s=float(out.runtime_s), settings=settings, extra=extra)
    path = np.asarray(out.ugv_path)
    if path.shape[0] < 2:
        return planners.RawPlan(status=status, message=out.message, **common)
    # The tree's path is the pursuit controller's trajectory along its edges; the route
    # wants it at its own 1 m samples, ending exactly on the goal.
    road = resample(path, 1.0)
    road[0], road[-1] = ctx.scenario.start_ugv[:2], ctx.scenario.goal_ugv[:2]
    half = int(round(follow["smooth_m"]))
    if half > 0 and len(road) > 2 * half + 2:
        clr = ctx.scenario.limits.ugv_clearance_m
        road = smooth_within(ctx.world, road, np.asarray(ctx.world.edt_grid) >= clr,
                             clr + 0.25, half, 1.0)
    try:
        route = build_route_from_path(ctx.world, ctx.scenario, road)
    except ValueError as e:
        return planners.RawPlan(status=Status.no_solution, message=f"rrtstar route: {e}", **common)
    knots = centreline_knots(tracker, ctx.scenario, ctx.margins, follow["speed_scale"])
    roll = _core.simulate_tracker(cw, csc, core_route(route), tracker, knots)
    extra["route_length_m"] = route.length
    extra["ugv_path"] = road.tolist()
    return planners.RawPlan(status=status, controls=np.asarray(roll["controls"]),
                            message=out.message + "; tracked at the route's speed limit"
                            f" x {follow['speed_scale']:g}", **common)


planners.register("rrtstar", run, settings=("time_limit_s",))
