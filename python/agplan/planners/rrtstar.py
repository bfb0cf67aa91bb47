"""The RRT* baseline (docs/model.md §7) as planner "rrtstar": OMPL's RRTstar in two stages,
the UGV first, then the UAV given the UGV's plan. Returns finished states (no controls);
plan() verifies them as they are (and smooths them where a smoother is installed)."""
from __future__ import annotations

import numpy as np

from .. import _core, planners
from ..model.status import Status
from . import interrupts

DEFAULT_STAGE_TIME_S = 10.0
OPTIONS = ("iterations", "time_limit_s", "range", "goal_bias", "goal_tolerance",
           "steps_per_edge", "dt", "k_steer", "k_speed", "k_pitch", "ugv_speed", "uav_speed",
           "land_tolerance", "land_heading_tolerance")


def config(ctx: planners.PlanContext) -> "_core.RrtStarConfig":
    """The core's options struct for the run: the seed, a per-stage time budget of half of
    ctx.time_limit_s (default DEFAULT_STAGE_TIME_S per stage) and ctx.options."""
    cfg = _core.RrtStarConfig()
    cfg.seed = int(ctx.seed) % (1 << 63)
    cfg.time_limit_s = (DEFAULT_STAGE_TIME_S if ctx.time_limit_s is None
                        else max(1e-3, float(ctx.time_limit_s) / 2))
    return planners.apply_options("rrtstar", ctx.options, cfg, OPTIONS)


def run(ctx: planners.PlanContext) -> planners.RawPlan:
    cfg = config(ctx)
    planner = _core.RrtStarPlanner(cfg)
    cw = planners.core_world(ctx.world)
    csc = planners.core_scenario(ctx.scenario)
    cm = planners.core_margins(ctx.margins)
    interrupts.phase("rrtstar")
    out = planners.run_interruptible(
        lambda prog: planner.plan(cw, csc, cm, ctx.time_limit, prog),
        2 * cfg.iterations, ctx.progress, desc="rrtstar")
    settings = {k: getattr(cfg, k) for k in OPTIONS}
    extra = {"ugv_path_length_m": out.ugv_length, "uav_path_length_m": out.uav_length,
             "ugv_tree_nodes": out.ugv_nodes, "uav_tree_nodes": out.uav_nodes,
             "ugv_samples": out.ugv_iterations, "uav_samples": out.uav_iterations,
             "ugv_stage_s": out.ugv_runtime_s, "uav_stage_s": out.uav_runtime_s,
             "ugv_cost_history_m": list(out.ugv_history)}
    status = Status.of(out.status)
    has = out.uav.shape[0] > 0
    return planners.RawPlan(status=status, uav=np.asarray(out.uav) if has else None,
                            ugv=np.asarray(out.ugv) if has else None,
                            # RRT*'s own cost: the UAV tree's best path length after
                            # each improvement (the UGV tree's is in extra).
                            history=np.asarray(out.uav_history, dtype=float),
                            iterations=int(out.ugv_iterations + out.uav_iterations),
                            runtime_s=float(out.runtime_s), message=out.message,
                            settings=settings, extra=extra)


planners.register("rrtstar", run, settings=("time_limit_s",))
