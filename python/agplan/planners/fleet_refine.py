"""The joint refinement of a fleet's tracker knots: one swarm in the core over every
pair's knots side by side (`_core.FleetSwarmPlanner`, FleetKnots in cpp/src/pso.cpp; the
joint objective of docs/fleet.md).

A particle is every pair's knots (K x 5P: speed, UGV offset, lead, UAV offset, height per
pair). Its cost is the fleet's: each pair's F (its tracker rollout, judged as the pair's
swarm judges it), plus penalty_weight per metre of UAV-UAV (3-D) and UGV-UGV (2-D)
shortfall below the separation (plus SEPARATION_MARGIN_M) at each step's exact closest
approach, of the extra links' excess over their limit at every state, and of motion a
pair's start delay would cut off its end. Every pair's delay is held. The swarm starts
from the coordinated plan's knots (one particle exactly those, the others jittered
around them), so it can trade one pair's lane offset or speed against another's, which
delays at the start cannot. `plan_fleet` runs it when the coordination leaves a conflict.
"""
from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np

from .. import _core, interrupts
from ..model.bridge import core_margins, core_scenario, core_world
from ..model.fleet import Fleet
from ..model.scenario import Margins
from .runner import run_interruptible
from .swarm import route_for

__all__ = ["refine_knots", "SEPARATION_MARGIN_M", "PARTICLES", "ITERATIONS", "JITTER"]

SEPARATION_MARGIN_M = 0.5
PARTICLES = 64
ITERATIONS = 120
# The most pairs a particle holds (the core's kFleetMaxPairs).
MAX_PAIRS = _core.FLEET_MAX_PAIRS
# PSO coefficients (constriction form, standard PSO), the velocity clamp as a fraction of
# each range: a search near its seed.
_W, _C1, _C2, _VMAX = 0.72, 1.49, 1.49, 0.2
# The particles past the seed: moved by up to this fraction of each channel's range.
JITTER = 0.08


def refine_knots(world, fleet: Fleet, pairs, scenarios, trackers, delays: Sequence[int],
                 knots: Sequence[np.ndarray], *, seed: int, particles: int = PARTICLES,
                 iterations: int = ITERATIONS,
                 token: Optional[interrupts.CancelToken] = None) -> dict:
    """The core's joint swarm over the pairs' concatenated knots. `pairs`: the EscortPairs
    (one per UGV), `scenarios`: each one's scenario with resolved headings, `trackers`:
    each one's TrackerConfig, `delays`: each one's start delay in steps, `knots`: the
    coordinated plan's (K, 5) per pair. Returns the best particle's `knots` (per pair), its
    reported `cost` (F of the pairs plus the metres between them, as the verifier measures
    them) and `F` (the pairs' sum), `metres` (with the optimiser's margins) and those of
    the start, `evaluations` and the core's `status`."""
    cfg = _core.PsoConfig()
    cfg.particles, cfg.iterations, cfg.seed = int(particles), int(iterations), int(seed)
    cfg.adaptive_inertia, cfg.w_fixed, cfg.c1, cfg.c2 = False, _W, _C1, _C2
    cfg.velocity_clamp = _VMAX
    # route_for keeps one scenario's route: each pair's core copy is held here.
    routes = [route_for(world, sc)[1] for sc in scenarios]
    index = {}
    for k, p in enumerate(pairs):
        index[p.uav], index[p.ugv] = 2 * k, 2 * k + 1
    links = [(index[a], index[b], float(fleet.link_limit(a, b))) for a, b in fleet.links
             if a in index and b in index]
    margins = Margins()
    x0 = np.ascontiguousarray(np.hstack([np.asarray(kn, dtype=float) for kn in knots]))
    planner = _core.FleetSwarmPlanner()
    cw, scs = core_world(world), [core_scenario(sc) for sc in scenarios]

    def run(prog):
        return planner.plan(cw, scs, routes, list(trackers), [int(d) for d in delays], cfg,
                            core_margins(margins), links, fleet.separation.uav_m,
                            fleet.separation.ugv_m, SEPARATION_MARGIN_M, margins.link,
                            fleet.penalty_weight, [x0], JITTER, math.inf, prog)

    with interrupts.active(token or interrupts.CancelToken()):
        out = run_interruptible(run, int(iterations), False, desc="refining")
    if out.status == _core.Status.invalid_input:
        raise ValueError(f"joint refinement: {out.message}")
    w = fleet.penalty_weight
    K = np.asarray(out.knots)
    return {"knots": [K[:, 5 * k:5 * k + 5].copy() for k in range(len(scs))],
            "cost": float(out.best_cost),
            "F": float(sum(t["F"] for t in out.pair_terms)),
            "metres": float(sum(out.metres.values())),
            "start_cost": float(out.start_cost),
            "start_F": float(out.start_cost - w * sum(out.start_reported.values())),
            "start_metres": float(sum(out.start_metres.values())),
            "evaluations": int(out.evaluations), "status": _core.status_name(out.status),
            "runtime_core_s": float(out.runtime_s)}
