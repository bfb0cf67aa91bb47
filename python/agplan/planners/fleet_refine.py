"""A joint refinement of a fleet's tracker knots: the first step of the joint objective of
docs/fleet.md, in Python over the core's tracker rollout.

A particle is every pair's knots side by side (pairs x K x 5: speed, UGV offset, lead,
UAV offset, height). Its cost is the fleet's: each pair's knots rolled out by the tracker
(`swarm.rollout_knots`), shifted by that pair's start delay, and judged by the core
(`bridge.evaluate_states`, the pair's F), plus the separation and the extra links charged
as the fleet verifier measures them, at penalty_weight per metre: UAV-UAV 3-D and UGV-UGV
2-D shortfall below the separation (plus SEPARATION_MARGIN_M) at each step's exact
closest approach, and the extra links' excess over their limit at every state. A plain
PSO over that cost, seeded with the coordinated plan's knots, refines them jointly: the
swarm can then trade one pair's lane offset or speed against another's, which delays at
the start cannot. `plan_fleet` runs it when the coordination leaves a conflict.
"""
from __future__ import annotations

import math
from typing import Callable, List, Optional, Sequence

import numpy as np

from ..model import bridge
from ..model.fleet import Fleet, closest_approach, delayed_states, vehicle_positions
from ..model.scenario import Margins
from .swarm import rollout_knots, route_for, tracker_bounds

__all__ = ["FleetKnots", "refine_knots", "SEPARATION_MARGIN_M", "PARTICLES", "ITERATIONS"]

SEPARATION_MARGIN_M = 0.5
PARTICLES = 30
ITERATIONS = 60
# PSO coefficients (constriction form), the velocity clamp as a fraction of each range.
_W, _C1, _C2, _VMAX = 0.72, 1.49, 1.49, 0.2
# The seeds around the coordinated knots: this fraction of each channel's range.
_JITTER = 0.05
# A pair that no longer stands still long enough for its delay (the cost of that).
_NO_SLACK = 1e12


class FleetKnots:
    """The cost of a fleet's concatenated knots. `pairs`: the EscortPairs (one per UGV),
    `scenarios`: each one's scenario with resolved headings (what the tracker rolls out and
    the core judges), `trackers`: each one's TrackerConfig, `delays`: each one's start
    delay in steps."""

    def __init__(self, world, fleet: Fleet, pairs, scenarios, trackers, delays: Sequence[int]):
        self.world, self.fleet, self.pairs = world, fleet, list(pairs)
        self.scenarios, self.trackers = list(scenarios), list(trackers)
        self.delays = [int(k) for k in delays]
        bounds = [tracker_bounds(t, sc, Margins()) for t, sc in zip(self.trackers, self.scenarios)]
        self.K = [int(t.knots) for t in self.trackers]
        self.lo = np.concatenate([np.tile(lo, k) for (lo, _), k in zip(bounds, self.K)])
        self.hi = np.concatenate([np.tile(hi, k) for (_, hi), k in zip(bounds, self.K)])
        self.sizes = [5 * k for k in self.K]
        # route_for keeps one scenario's route: each pair's is built once here.
        self.routes = [route_for(world, sc)[1] for sc in self.scenarios]

    def split(self, x) -> List[np.ndarray]:
        out, i = [], 0
        for n, k in zip(self.sizes, self.K):
            out.append(np.asarray(x[i:i + n], float).reshape(k, 5))
            i += n
        return out

    def rollouts(self, x):
        """Each pair's (uav, ugv) states, delayed (None where the delay does not fit)."""
        out = []
        for kn, sc, t, k, r in zip(self.split(x), self.scenarios, self.trackers, self.delays,
                                   self.routes):
            uav, ugv = rollout_knots(self.world, sc, t, kn, r)
            out.append((delayed_states(uav, k), delayed_states(ugv, k)))
        return out

    def between(self, states: dict) -> float:
        """Metres of separation shortfall (over the steps) and of link excess (over the
        states) among the vehicles of `states`."""
        fleet, world = self.fleet, self.world
        pos = {n: vehicle_positions(world, fleet.vehicle(n).kind, s) for n, s in states.items()}
        total = 0.0
        for kind, d in (("uav", 3), ("ugv", 2)):
            least = fleet.separation.of(kind) + SEPARATION_MARGIN_M
            names = [v.name for v in fleet.of_kind(kind) if v.name in pos]
            for i, a in enumerate(names):
                for b in names[i + 1:]:
                    dist, _ = closest_approach(pos[a][:, :d], pos[b][:, :d])
                    total += float(np.maximum(least - dist, 0.0).sum())
        for a, b in fleet.links:
            if a in pos and b in pos:
                dist = np.linalg.norm(pos[a] - pos[b], axis=1)
                total += float(np.maximum(dist - fleet.link_limit(a, b), 0.0).sum())
        return total

    def cost(self, x) -> tuple:
        """(cost, the pairs' F sum, metres charged between vehicles)."""
        states, F = {}, 0.0
        for p, sc, (uav, ugv) in zip(self.pairs, self.scenarios, self.rollouts(x)):
            if uav is None or ugv is None:
                return _NO_SLACK, math.inf, math.inf
            F += bridge.evaluate_states(self.world, sc, uav, ugv)[1]["F"]
            states[p.uav], states[p.ugv] = uav, ugv
        metres = self.between(states)
        return F + self.fleet.penalty_weight * metres, F, metres


def refine_knots(cost: FleetKnots, knots: Sequence[np.ndarray], *, seed: int,
                 particles: int = PARTICLES, iterations: int = ITERATIONS,
                 cancelled: Optional[Callable[[], bool]] = None) -> dict:
    """A PSO over the concatenated knots, one particle the coordinated plan's `knots`
    exactly and the others jittered around them. Returns `knots` (per pair) of the best
    particle, its `cost`, `F` and `metres` (charged between vehicles), those of the start,
    and `evaluations`."""
    rng = np.random.default_rng(seed)
    x0 = np.clip(np.concatenate([np.asarray(k, float).ravel() for k in knots]), cost.lo, cost.hi)
    span = cost.hi - cost.lo
    X = np.clip(x0 + rng.normal(0.0, _JITTER, size=(particles, x0.size)) * span, cost.lo, cost.hi)
    X[0] = x0
    V = np.zeros_like(X)
    scores = [cost.cost(x) for x in X]
    start = scores[0]
    P, Pc = X.copy(), np.array([s[0] for s in scores])
    g = int(np.argmin(Pc))
    best = (P[g].copy(), scores[g])
    evaluations = particles
    for _ in range(iterations):
        if cancelled is not None and cancelled():
            break
        r1, r2 = rng.random(X.shape), rng.random(X.shape)
        V = _W * V + _C1 * r1 * (P - X) + _C2 * r2 * (best[0] - X)
        V = np.clip(V, -_VMAX * span, _VMAX * span)
        X = np.clip(X + V, cost.lo, cost.hi)
        for i, x in enumerate(X):
            s = cost.cost(x)
            evaluations += 1
            if s[0] < Pc[i]:
                P[i], Pc[i] = x, s[0]
                if s[0] < best[1][0]:
                    best = (x.copy(), s)
    return {"knots": cost.split(best[0]), "cost": best[1][0], "F": best[1][1],
            "metres": best[1][2], "start_cost": start[0], "start_F": start[1],
            "start_metres": start[2], "evaluations": evaluations}
