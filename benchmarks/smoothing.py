#!/usr/bin/env python3
"""What the smoothing stage does to the default planner's plans (README "Smoothing").

Plans Experiments 1-4 at default settings (AIWPSO, tracker encoding) with smoothing off,
once per seed, and caches each raw plan in CACHE (a pickle per run: the scenario as
planned, the raw states, the run's settings and its optimisation time). Then it smooths
every cached plan with agplan.smooth, has the verifier judge the result, and prints per
experiment: how many seeds verified, the heading changes (UGV + UAV, the result's
heading_change_ugv_rad + heading_change_uav_rad) and F before and after (medians over the
seeds, the raw plan standing in where smoothing fell back), the per-run change of each
(median, min, max), and the smoothing time (agplan.smooth alone) against the optimisation
time the cached run recorded. A second run with the same CACHE only smooths.

    python benchmarks/smoothing.py --experiments 1-4 --seeds 1-10 --cache /tmp/agplan-smooth
    python benchmarks/smoothing.py --method pchip      # the paper's fit on the same plans
"""
from __future__ import annotations

import argparse
import pickle
import time
from pathlib import Path

import numpy as np

import agplan
from agplan.check.verify import metrics, verify
from agplan.model import bridge
from agplan.reproduce.stats import parse_seeds

HEADING = ("heading_change_ugv_rad", "heading_change_uav_rad")


def cached_plan(cache: Path, world, exp: int, seed: int, particles, iterations) -> dict:
    """The raw default plan of (exp, seed), planned once and kept in `cache`."""
    tag = "" if particles is None else f"_{particles}x{iterations}"
    path = cache / f"exp{exp}_seed{seed}{tag}.pkl"
    if path.exists():
        return pickle.loads(path.read_bytes())
    kw = {} if particles is None else {"particles": particles, "iterations": iterations}
    res = agplan.plan(agplan.experiment(exp), world, seed=seed, smooth=False, progress=False, **kw)
    doc = {"scenario": res.scenario, "uav": res.uav, "ugv": res.ugv, "settings": res.settings,
           "feasible": res.feasible, "optimize_s": res.runtime_s["optimize"],
           "extra": {"knots": res.extra.get("knots")}}
    cache.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_bytes(pickle.dumps(doc))
    tmp.replace(path)
    return doc


def smooth_one(world, doc: dict, params) -> dict:
    sc = doc["scenario"]
    before = metrics(world, sc, doc["uav"], doc["ugv"])
    f_before = bridge.evaluate_states(world, sc, doc["uav"], doc["ugv"])[1]["F"]
    t = time.perf_counter()
    s = agplan.smooth(world, sc, doc["uav"], doc["ugv"], params,
                      encoding=doc["settings"].get("encoding"))
    took = time.perf_counter() - t
    ok = s.smoothed and not verify(world, sc, s.uav, s.ugv)
    after = metrics(world, sc, s.uav, s.ugv) if ok else before
    return {"verified": ok, "outcome": s.outcome, "reason": s.reason, "time_s": took,
            "optimize_s": doc["optimize_s"],
            "heading_before": sum(before[k] for k in HEADING),
            "heading_after": sum(after[k] for k in HEADING),
            "F_before": f_before, "F_after": s.objective["F"] if ok else f_before}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--experiments", default="1-4")
    ap.add_argument("--seeds", default="1-10")
    ap.add_argument("--cache", type=Path, default=Path("/tmp/agplan-smooth"))
    ap.add_argument("--method", default="auto", help="SmoothParams.method (default auto)")
    ap.add_argument("--window", type=float, default=agplan.SmoothParams().path_window_m,
                    help="SmoothParams.path_window_m (m)")
    ap.add_argument("--particles", type=int, default=None, help="default: the planner's")
    ap.add_argument("--iterations", type=int, default=None, help="default: the planner's")
    ap.add_argument("--verbose", action="store_true", help="one line per run")
    ap.add_argument("--plan-only", action="store_true", help="fill the cache, smooth nothing")
    a = ap.parse_args(argv)
    world = agplan.paper_world()
    if a.plan_only:
        for exp in parse_seeds(a.experiments):
            for seed in parse_seeds(a.seeds):
                cached_plan(a.cache, world, exp, seed, a.particles, a.iterations)
        return 0
    params = agplan.SmoothParams(method=a.method, path_window_m=a.window)
    print(f"method {a.method}, path window {a.window:g} m; medians over seeds; heading change = UGV + UAV (rad)")
    print("| exp | verified | heading before | heading after | change (min, max) | F before | "
          "F after | dF (min, max) | smoothing s (max) | optimisation s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for exp in parse_seeds(a.experiments):
        rows = []
        for seed in parse_seeds(a.seeds):
            doc = cached_plan(a.cache, world, exp, seed, a.particles, a.iterations)
            r = smooth_one(world, doc, params)
            rows.append(r)
            if a.verbose:
                print(f"  exp {exp} seed {seed}: {r['outcome']}, heading {r['heading_before']:.2f}"
                      f" -> {r['heading_after']:.2f}, F {r['F_before']:.1f} -> {r['F_after']:.1f},"
                      f" {r['time_s']:.3f} s ({r['reason']})")
        med = {k: float(np.median([r[k] for r in rows])) for k in rows[0]
               if isinstance(rows[0][k], float)}
        raised = sum(r["heading_after"] > r["heading_before"] + 1e-9 for r in rows)
        dh = [100 * (r["heading_after"] / r["heading_before"] - 1) for r in rows]
        df = [100 * (r["F_after"] / r["F_before"] - 1) for r in rows]
        print(f"| {exp} | {sum(r['verified'] for r in rows)}/{len(rows)} | "
              f"{med['heading_before']:.2f} | {med['heading_after']:.2f}"
              f"{f' (raised on {raised})' if raised else ''} | {np.median(dh):+.1f} % "
              f"({min(dh):+.1f}, {max(dh):+.1f}) | {med['F_before']:.1f} | {med['F_after']:.1f} | "
              f"{np.median(df):+.3f} % ({min(df):+.3f}, {max(df):+.3f}) | {med['time_s']:.3f} "
              f"({max(r['time_s'] for r in rows):.3f}) | {med['optimize_s']:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
