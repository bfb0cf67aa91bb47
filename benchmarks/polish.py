#!/usr/bin/env python3
"""Time to quality of `--polish` (issue 22): each way of setting up the polish's NLP
against the best plan known, on the swarm's plans of one experiment.

For each swarm size and seed it runs the default `agplan.plan` without smoothing (the plan
`--polish` starts from, timed end to end), then polishes that same plan with every
variant (agplan.planners.ipopt.polish, the verifier's verdict included), and prints one
row per run: variant, swarm s, polish s, total s, F, F over the best plan known, feasible
(by agplan's verifier), IPOPT iterations and the seconds of polish until the best F was
within 1.02x and 1.01x of the best known. Finally it times the real thing,
`agplan.plan(..., polish=True)` at default settings, once per seed.

    python benchmarks/polish.py --experiment 1 --seeds 1-3 --out out/polish

About 15 s per variant and seed (the budgets below) plus the swarms. Times are wall
clock: compare them within one run and say what else ran (docs/results.md, "Timing on a
busy machine").
"""
from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

import agplan
from agplan import planners
from agplan.model.scenario import Margins
from agplan.planners import ipopt
from agplan.planners.guided import resolve_headings
from agplan.reproduce.stats import parse_seeds

# The best plans known (F): an NLP of the full per-step controls run for minutes (see
# docs/results.md "Polish" for how each was found).
BEST_KNOWN = {1: 59_576.0, 4: 47_947.0}

D = ipopt.DEFAULT_POLISH
ONE_STAGE = replace(D, coarse_iter=0, clearance_margin=0.3, stall_iter=200)
VARIANTS = {
    # name: (settings, budget s); each adds to the one before it unless it says otherwise
    "full horizon (before)": (ipopt.FULL_HORIZON_POLISH, 15.0),
    "active horizon": (replace(ipopt.FULL_HORIZON_POLISH, horizon_slack=D.horizon_slack), 15.0),
    "+ objective scale 1e-3": (replace(ONE_STAGE, ipopt_options=()), 15.0),
    "+ monotone mu 1e-2 and bound push 1e-2": (ONE_STAGE, 15.0),
    "+ coarse 150 + clearance 0.45 (default)": (D, 15.0),
    "default with coarse 100": (replace(D, coarse_iter=100), 15.0),
    "default with clearance 0.3": (replace(D, clearance_margin=0.3), 15.0),
    "default with clearance 0.35": (replace(D, clearance_margin=0.35), 15.0),
    "default with clearance 0.4": (replace(D, clearance_margin=0.4), 15.0),
    "one stage with exact Hessian": (replace(ONE_STAGE, hessian="exact"), 15.0),
    "one stage on the full horizon": (replace(ONE_STAGE, horizon_slack=None), 15.0),
}
SWARMS = {"default": (planners.PSO_DEFAULTS.particles, planners.PSO_DEFAULTS.iterations),
          "300 x 300": (300, 300)}


def first_within(history, times, target):
    """Seconds until the history (best F per iteration) first came within target."""
    for h, t in zip(history, times):
        if h <= target:
            return float(t)
    return None


def swarm_plan(exp, seed, particles, iterations):
    t = time.perf_counter()
    res = agplan.plan(agplan.experiment(exp), seed=seed, particles=particles,
                      iterations=iterations, smooth=False, progress=False)
    return res, time.perf_counter() - t


def polish_once(world, sc, res, settings, budget, seed):
    ctx = planners.PlanContext(world=world, scenario=sc, particles=0, iterations=0, seed=seed,
                               init="guided", guided_fraction=0.15, threads=0,
                               time_limit_s=None, margins=Margins(), progress=False)
    raw = planners.RawPlan(status=res.status, controls=np.asarray(res.controls, float))
    t = time.perf_counter()
    out = ipopt.polish(ctx, raw, budget, settings=settings).extra["polish"]
    return out, time.perf_counter() - t


def fmt(x, spec):
    return "-" if x is None else format(x, spec)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--experiment", type=int, default=1)
    ap.add_argument("--seeds", default="1-3")
    ap.add_argument("--variants", default=",".join(VARIANTS),
                    help="comma-separated names of VARIANTS")
    ap.add_argument("--swarms", default=",".join(SWARMS), help="comma-separated names of SWARMS")
    ap.add_argument("--budget", type=float, default=None,
                    help="every variant's polish budget, s (default: each variant's own)")
    ap.add_argument("--best", type=float, default=None,
                    help="F of the best plan known (default: BEST_KNOWN of the experiment)")
    ap.add_argument("--no-end-to-end", action="store_true",
                    help="skip timing agplan.plan(polish=True) itself")
    ap.add_argument("--out", type=Path, default=None, help="write OUT/polish.json")
    a = ap.parse_args(argv)
    best = a.best if a.best is not None else BEST_KNOWN.get(a.experiment)
    if best is None:
        ap.error(f"--best is needed for experiment {a.experiment} (no best plan known)")
    names = [v.strip() for v in a.variants.split(",") if v.strip()]
    for n in names:
        if n not in VARIANTS:
            ap.error(f"--variants: unknown variant {n!r}; choose from {', '.join(VARIANTS)}")
    swarms = [v.strip() for v in a.swarms.split(",") if v.strip()]
    for n in swarms:
        if n not in SWARMS:
            ap.error(f"--swarms: unknown swarm {n!r}; choose from {', '.join(SWARMS)}")
    world = agplan.paper_world()
    sc = resolve_headings(world, agplan.experiment(a.experiment))
    rows = []
    head = (f"{'variant':44s} {'swarm':9s} {'seed':>4s} {'swarm s':>7s} {'polish s':>8s} "
            f"{'total s':>7s} {'F':>9s} {'x best':>7s} {'feasible':>8s} {'iter':>5s} "
            f"{'1.02x s':>7s} {'1.01x s':>7s} {'M':>4s}")
    print(f"Experiment {a.experiment}, best known F {best:,.0f}")
    print(head)
    for sw in swarms:
        particles, iterations = SWARMS[sw]
        for seed in parse_seeds(a.seeds):
            res, swarm_s = swarm_plan(a.experiment, seed, particles, iterations)
            for n in names:
                settings, budget = VARIANTS[n]
                budget = budget if a.budget is None else a.budget
                doc, polish_s = polish_once(world, sc, res, settings, budget, seed)
                F = doc["F_after"] if doc["accepted"] else doc["F_before"]
                feasible = doc["feasible_after"] if doc["accepted"] else doc["feasible_before"]
                hist, ts = doc.get("history", []), doc.get("history_s", [])
                row = {"variant": n, "swarm": sw, "seed": seed, "swarm_s": swarm_s,
                       "polish_s": polish_s, "total_s": swarm_s + polish_s, "F": F,
                       "ratio": F / best, "feasible": bool(feasible),
                       "accepted": bool(doc["accepted"]), "iterations": doc.get("iterations"),
                       "t_102": first_within(hist, ts, 1.02 * best),
                       "t_101": first_within(hist, ts, 1.01 * best),
                       "horizon": doc.get("horizon"), "swarm_F": doc["F_before"],
                       "settings": settings.describe(), "budget_s": budget}
                rows.append(row)
                print(f"{n:44s} {sw:9s} {seed:4d} {swarm_s:7.2f} {polish_s:8.2f} "
                      f"{row['total_s']:7.2f} {F:9.1f} {row['ratio']:7.4f} "
                      f"{str(row['feasible']):>8s} {fmt(row['iterations'], '5d')} "
                      f"{fmt(row['t_102'], '7.2f')} {fmt(row['t_101'], '7.2f')} "
                      f"{fmt(row['horizon'], '4d')}", flush=True)
    if not a.no_end_to_end:
        print(f"\nagplan.plan(experiment({a.experiment}), seed=S, polish=True) at default "
              f"settings ({ipopt.DEFAULT_POLISH_TIME_S:g} s polish budget):")
        for seed in parse_seeds(a.seeds):
            t = time.perf_counter()
            r = agplan.plan(agplan.experiment(a.experiment), seed=seed, polish=True,
                            progress=False)
            total = time.perf_counter() - t
            F = r.objective["F"]
            rows.append({"variant": "end to end", "seed": seed, "total_s": total, "F": F,
                         "ratio": F / best, "feasible": bool(r.feasible),
                         "swarm_s": r.runtime_s["optimize"], "polish_s": r.runtime_s["polish"]})
            print(f"  seed {seed}: swarm {r.runtime_s['optimize']:.2f} s + polish "
                  f"{r.runtime_s['polish']:.2f} s, total {total:.2f} s, F {F:,.1f} "
                  f"({F / best:.4f}x), feasible {r.feasible}", flush=True)
    if a.out is not None:
        a.out.mkdir(parents=True, exist_ok=True)
        (a.out / "polish.json").write_text(json.dumps(
            {"experiment": a.experiment, "best_known": best, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
