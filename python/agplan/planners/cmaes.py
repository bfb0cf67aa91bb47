"""CMA-ES on the tracker encoding (`--planner cmaes`):
the same knots, box and route as the swarm planners (docs/tracker.md), each generation's
samples rolled out as the swarm's particles are (`evaluate_tracker_batch`: the float
tracker kernel in passes, regrouped, on the core's threads; a seed gives the same plan on
one thread or two) and every new best re-simulated exactly in double, as the swarm's
incumbent is.

The strategy is the (mu/mu_w, lambda)-CMA-ES of Hansen's tutorial (2016) with a diagonal
covariance (sep-CMA-ES), in the box scaled to [0, 1] per dimension; a sample outside the
box is repaired onto it and the repaired point is what the update sees."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .. import _core
from ..model.bridge import core_margins, core_scenario, core_world
from ..model.status import Status
from .registry import PlanContext, RawPlan, apply_options, register
from .route import core_route
from .runner import run_interruptible

__all__ = ["CmaOptions", "KnotObjective", "cma_search", "CMA_OPTIONS"]


@dataclass
class CmaOptions:
    """The strategy's own options (plan(options=...), --option KEY=VALUE)."""
    popsize: int = 100     # lambda, samples per generation
    sigma: float = 0.2     # initial step, a fraction of each knot's range

    def validate(self):
        if not 4 <= self.popsize <= 100000:
            raise ValueError(f"popsize must be in [4, 100000], got {self.popsize}")
        if not (math.isfinite(self.sigma) and 1e-6 <= self.sigma <= 1.0):
            raise ValueError(f"sigma must be in [1e-6, 1], got {self.sigma}")


CMA_OPTIONS = ("popsize", "sigma")
# Knots per channel: twice the swarm's. CMA-ES gains from the finer encoding where the
# swarm loses (benchmarks/optimiser.py --variants, docs/results.md "Optimiser").
DEFAULT_KNOTS = 32


class KnotObjective:
    """F of knot sets (n, K*5) by the float tracker kernel, and exactly (double)."""

    def __init__(self, ctx: PlanContext, route, tracker: "_core.TrackerConfig"):
        self.cw, self.csc = core_world(ctx.world), core_scenario(ctx.scenario)
        self.cm, self.route, self.tracker = core_margins(ctx.margins), route, tracker
        self.K = int(tracker.knots)
        lo, hi = (np.asarray(b, float) for b in _core.tracker_box(
            tracker, self.csc.limits, self.cm))
        self.lo, self.hi = np.tile(lo, self.K), np.tile(hi, self.K)
        self.threads = int(ctx.threads)
        self.evaluations = 0

    def fast(self, X: np.ndarray) -> np.ndarray:
        """F of each row of X (n, K*5) by the swarm's own float evaluation (the same on any
        number of threads)."""
        self.evaluations += len(X)
        return np.asarray(_core.evaluate_tracker_batch(
            self.cw, self.csc, self.route, self.tracker, X.reshape(-1, 5), self.cm, self.threads))

    def exact(self, x: np.ndarray, margins=None) -> dict:
        return _core.simulate_tracker(self.cw, self.csc, self.route, self.tracker,
                                      np.asarray(x, float).reshape(self.K, 5),
                                      self.cm if margins is None else margins)



def cma_search(obj: KnotObjective, x0: np.ndarray, sigma: float, popsize: int, evaluations: int,
               rng: np.random.Generator, deadline: float = math.inf, cancelled=lambda: False):
    """CMA-ES from x0 (K*5 knots) for about `evaluations` float rollouts, stopping at
    `deadline` (time.perf_counter()) or when cancelled(). Returns (best x, its exact F
    with the optimiser's margins, the history of that per generation, why it stopped:
    "done", "timeout" or "interrupted")."""
    lo, span = obj.lo, obj.hi - obj.lo
    n = x0.size
    lam = int(popsize)
    mu = lam // 2
    w = np.log(mu + 0.5) - np.log(np.arange(1, mu + 1))
    w /= w.sum()
    mueff = 1.0 / np.sum(w * w)
    cc = (4 + mueff / n) / (n + 4 + 2 * mueff / n)
    cs = (mueff + 2) / (n + mueff + 5)
    # Diagonal covariance (sep-CMA-ES, Ros & Hansen 2008): its learning rates are (n+2)/3
    # times the full matrix's. It needs no linear algebra (which would share the cores
    # with the rollouts' threads) and ranked better here than the full matrix.
    c1 = min(1.0, 2 / ((n + 1.3) ** 2 + mueff) * (n + 2) / 3)
    cmu = min(1 - c1, 2 * (mueff - 2 + 1 / mueff) / ((n + 2) ** 2 + mueff) * (n + 2) / 3)
    damps = 1 + 2 * max(0.0, math.sqrt((mueff - 1) / (n + 1)) - 1) + cs
    chin = math.sqrt(n) * (1 - 1 / (4 * n) + 1 / (21 * n * n))
    m = np.clip((x0 - lo) / span, 0.0, 1.0)
    pc, ps, var = np.zeros(n), np.zeros(n), np.ones(n)

    best_x = lo + m * span
    best = float(obj.exact(best_x)["terms"]["F"])
    best_fast = float(obj.fast(best_x[None])[0])
    history = [best]
    used, g, why = 1, 0, "done"
    while used + lam <= evaluations:
        if cancelled():
            why = "interrupted"
            break
        if time.perf_counter() >= deadline:
            why = "timeout"
            break
        d = np.sqrt(var)
        x = np.clip(m + sigma * d * rng.standard_normal((lam, n)), 0.0, 1.0)
        y = (x - m) / sigma
        F = obj.fast(lo + x * span)
        F = np.where(np.isfinite(F), F, 1e30)
        used += lam
        g += 1
        order = np.argsort(F, kind="stable")
        if F[order[0]] < best_fast:   # a new best by the float kernel: ranked exactly
            cand = lo + x[order[0]] * span
            exact = float(obj.exact(cand)["terms"]["F"])
            best_fast = F[order[0]]
            if exact < best:
                best, best_x = exact, cand
        history.append(best)
        yk = y[order[:mu]]
        yw = w @ yk
        m = m + sigma * yw
        ps = (1 - cs) * ps + math.sqrt(cs * (2 - cs) * mueff) * yw / d
        hs = float(np.linalg.norm(ps) / math.sqrt(1 - (1 - cs) ** (2 * g)) / chin
                   < 1.4 + 2 / (n + 1))
        pc = (1 - cc) * pc + hs * math.sqrt(cc * (2 - cc) * mueff) * yw
        var = ((1 - c1 - cmu) * var + c1 * (pc * pc + (1 - hs) * cc * (2 - cc) * var)
               + cmu * (w @ (yk * yk)))
        sigma *= math.exp((cs / damps) * (np.linalg.norm(ps) / chin - 1))
        if sigma * math.sqrt(var.max()) < 1e-9:   # converged: nothing left to sample
            break
    return best_x, best, history, why


def tracker_route(ctx: PlanContext):
    """The core route a tracker planner of ctx follows: the replan's, else the scenario's."""
    from .swarm import route_for
    return route_for(ctx.world, ctx.scenario)[1] if ctx.route is None else core_route(ctx.route)


def run(ctx: PlanContext) -> RawPlan:
    from .swarm import TRACKER_OPTIONS, centreline_knots
    t0 = time.perf_counter()
    opts = dict(ctx.options)
    tracker_opts = {k: opts.pop(k) for k in list(opts) if k in TRACKER_OPTIONS}
    cma = apply_options("cmaes", opts, CmaOptions(), CMA_OPTIONS)
    tracker = _core.TrackerConfig()
    tracker.knots = DEFAULT_KNOTS
    tracker = apply_options("cmaes", tracker_opts, tracker, TRACKER_OPTIONS)
    try:
        route = tracker_route(ctx)
    except ValueError as e:
        return RawPlan(status=Status.no_solution, message=f"no route for the tracker: {e}")
    obj = KnotObjective(ctx, route, tracker)
    rng = np.random.default_rng(ctx.seed)
    if ctx.initial:
        x0 = np.asarray(ctx.initial[0], float)
        if x0.shape != (tracker.knots, 5):
            raise ValueError(f"cmaes: an initial plan must be the tracker's knots, "
                             f"{tracker.knots} x 5, got {x0.shape[0] if x0.ndim else 0} x "
                             f"{x0.shape[1] if x0.ndim > 1 else 1}")
        x0 = x0.ravel()
    elif ctx.init == "guided":
        x0 = centreline_knots(tracker, ctx.scenario, ctx.margins, 1.0).ravel()
    else:
        x0 = obj.lo + rng.random(obj.lo.size) * (obj.hi - obj.lo)
    deadline = t0 + ctx.time_limit
    evaluations = cma.popsize * ctx.iterations + 1
    best_x, _, history, why = run_interruptible(
        lambda prog: cma_search(obj, x0, cma.sigma, cma.popsize, evaluations, rng,
                                deadline, lambda: prog.cancelled),
        ctx.iterations, False, desc="cmaes")
    roll = obj.exact(best_x, _core.Margins.zero())
    history[-1] = min(history[-1], float(roll["terms"]["F"]))
    status = {"done": Status.solved, "timeout": Status.timeout,
              "interrupted": Status.interrupted}[why]
    settings = {"popsize": cma.popsize, "sigma": cma.sigma, "kernel": _core.kernel_isa(),
                "encoding": "tracker"}
    settings.update({k: getattr(tracker, k) for k in TRACKER_OPTIONS})
    return RawPlan(status=status, controls=np.asarray(roll["controls"]),
                   history=np.asarray(history), iterations=len(history) - 1,
                   evaluations=obj.evaluations, runtime_s=time.perf_counter() - t0,
                   settings=settings, extra={"knots": best_x.reshape(-1, 5).tolist()})


register("cmaes", run, settings=("iterations", "init", "threads", "time_limit_s"))
