"""The swarm planners: AIWPSO (the paper's, default) and standard PSO (Experiment 5),
with the guided initialisation that seeds part of the swarm."""
from __future__ import annotations

import numpy as np

from .. import _core
from ..model.core import core_limits, core_margins, core_scenario, core_world
from ..model.status import Status
from . import interrupts
from .registry import PlanContext, RawPlan, apply_options, register
from .runner import run_interruptible

__all__ = ["guided_seeds", "jittered_seeds", "swarm_config", "SWARM_OPTIONS", "PSO_DEFAULTS"]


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

# The core's defaults (Table 2 of the paper), for plan()'s and the CLI's defaults.
PSO_DEFAULTS = _core.PsoConfig()


def _swarm(adaptive: bool):
    name = "aiwpso" if adaptive else "pso"

    def run(ctx: PlanContext) -> RawPlan:
        # The core's copy of the world first: a run cancelled while seeding still needs
        # it, and then it is not on the way out.
        cw, csc, cm = core_world(ctx.world), core_scenario(ctx.scenario), core_margins(ctx.margins)
        cfg = apply_options(name, ctx.options, swarm_config(ctx, adaptive), SWARM_OPTIONS)
        initial, note = [], ""
        if ctx.init == "guided":
            interrupts.phase("seeding")
            try:
                initial = guided_seeds(ctx, ctx.particles)
            except ValueError as e:  # e.g. the goal is cut off: search anyway, say so
                note = f"guided seeds unavailable ({e}); uniform initialisation only. "
        solver = _core.SwarmPlanner(cfg)
        interrupts.phase("optimising")
        out = run_interruptible(
            lambda prog: solver.plan(cw, csc, cm, initial, ctx.time_limit, prog),
            ctx.iterations, ctx.progress)
        settings = {"c1": cfg.c1, "c2": cfg.c2, "w_max": cfg.w_max, "w_min": cfg.w_min,
                    "w_fixed": None if adaptive else cfg.w_fixed,
                    "velocity_clamp": cfg.velocity_clamp, "kernel": _core.kernel_isa(),
                    "guided_seeds": len(initial)}
        status = Status.of(out.status)
        return RawPlan(status=status, controls=np.asarray(out.controls) if status.has_plan else None,
                       history=np.asarray(out.history), iterations=int(out.iterations),
                       evaluations=int(out.evaluations), runtime_s=float(out.runtime_s),
                       message=note + out.message, settings=settings)
    return run


register("aiwpso", _swarm(True))
register("pso", _swarm(False))
