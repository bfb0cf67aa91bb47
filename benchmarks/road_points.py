#!/usr/bin/env python3
"""Planning between other road points: does the default planner work away from the four
experiments?

Draws --pairs start/goal pairs on the built-in world (a seeded uniform point snapped to
the nearest cell where both vehicles may start, the two ends at least --min-distance m
apart and joined by the road), both vehicles at --height m over the ground, and plans each
with the default `agplan.plan` (AIWPSO, tracker encoding, 600 x 1000, smoothing on). For
each pair it records feasibility, F, F against the guided seed of the per-step encoding
(the old default) and the UGV's arrival. Results are saved after every run (a rerun with
the same OUT skips what is done) and summarised in OUT/road_points.md.

    python benchmarks/road_points.py --pairs 10 --out out/road_points
"""
from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

import agplan
from agplan.model.validation import nearest_road_point
from agplan.model.bridge import exact_rollout
from agplan.planners.guided import guided_controls, resolve_headings
from agplan.world.roads import road_path


def draw_pairs(world, k: int, min_distance: float, height: float, seed: int):
    """k (scenario, metres of road) between valid road points joined by the road."""
    rng = np.random.default_rng(seed)
    limits = agplan.Limits()
    x0, x1, y0, y1 = world.bounds
    out, tries = [], 0
    while len(out) < k:
        tries += 1
        if tries > 200 * k:
            raise RuntimeError(f"found only {len(out)} of {k} pairs in {tries} draws")
        ends = []
        for _ in range(2):
            p = nearest_road_point(world, (rng.uniform(x0, x1), rng.uniform(y0, y1)), limits)
            ends.append(p[:2])
        (ax, ay), (bx, by) = ends
        if math.hypot(bx - ax, by - ay) < min_distance:
            continue
        try:
            road = road_path(world, (ax, ay), (bx, by))
        except ValueError:
            continue
        za = float(world.height(ax, ay)) + height
        zb = float(world.height(bx, by)) + height
        out.append((agplan.Scenario.from_points((ax, ay, za), (bx, by, zb)),
                    float(np.hypot(*np.diff(road, axis=0).T).sum())))
    return out


def scenario_set(world, experiments, pairs: int, seed: int):
    """(kind, number, Scenario) of the paper's `experiments` ("exp", 1-4), then `pairs`
    road pairs of draw_pairs(seed) ("pair", 0, 1, ...): the scenarios the optimiser and
    quality benchmarks compare planners on."""
    out = [("exp", e, agplan.experiment(e)) for e in experiments]
    for j, (sc, _) in enumerate(draw_pairs(world, pairs, 400.0, 18.0, seed) if pairs else []):
        out.append(("pair", j, sc))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=10)
    ap.add_argument("--min-distance", type=float, default=400.0)
    ap.add_argument("--height", type=float, default=18.0)
    ap.add_argument("--draw-seed", type=int, default=2026)
    ap.add_argument("--seed", type=int, default=1, help="the planner's seed")
    ap.add_argument("--particles", type=int, default=600)
    ap.add_argument("--iterations", type=int, default=1000)
    ap.add_argument("--out", type=Path, default=Path("out/road_points"))
    args = ap.parse_args(argv)
    for name in ("pairs", "particles", "iterations"):
        if getattr(args, name) < 1:
            ap.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "road_points.json"
    doc = json.loads(path.read_text()) if path.exists() else {"runs": {}}
    world = agplan.paper_world()
    for j, (sc, road_m) in enumerate(draw_pairs(world, args.pairs, args.min_distance, args.height,
                                      args.draw_seed)):
        key = f"{j}"
        if key in doc["runs"]:
            continue
        t = time.perf_counter()
        res = agplan.plan(sc, world, seed=args.seed, particles=args.particles,
                          iterations=args.iterations, progress=False)
        rs = resolve_headings(world, sc)
        try:
            seed_F = exact_rollout(world, rs, guided_controls(world, rs))[3]["F"]
        except ValueError:
            seed_F = None
        doc["runs"][key] = {
            "start": list(sc.start_uav), "goal": list(sc.goal_uav),
            "road_m": road_m,
            "feasible": bool(res.feasible), "status": str(res.status), "F": res.objective["F"],
            "guided_seed_F": seed_F, "arrival_ugv_s": res.metrics["arrival_time_ugv_s"],
            "optimize_s": res.runtime_s["optimize"], "total_s": time.perf_counter() - t,
            "history_falls": bool(res.history[-1] < res.history[0]),
            "violations": [str(v) for v in res.violations][:5]}
        r = doc["runs"][key]
        print(f"pair {j}: road {r['road_m']:.0f} m feasible {r['feasible']} F {r['F']:,.0f} "
              f"seed F {seed_F or float('nan'):,.0f} in {r['total_s']:.0f} s", flush=True)
        path.write_text(json.dumps(doc, indent=1))
    lines = ["| pair | start (x, y) | goal (x, y) | road m | feasible | F | / guided seed | "
             "UGV arrives s | history falls |", "|---|---|---|---|---|---|---|---|---|"]
    runs = [doc["runs"][k] for k in sorted(doc["runs"], key=int)]
    for k, r in zip(sorted(doc["runs"], key=int), runs):
        ratio = f"{r['F'] / r['guided_seed_F']:.3f}" if r["guided_seed_F"] else "-"
        lines.append(f"| {k} | {r['start'][0]:.0f}, {r['start'][1]:.0f} | {r['goal'][0]:.0f}, "
                     f"{r['goal'][1]:.0f} | {r['road_m']:.0f} | {r['feasible']} | "
                     f"{r['F']:,.0f} | {ratio} | {r['arrival_ugv_s']:.1f} | "
                     f"{r['history_falls']} |")
    ratios = [r["F"] / r["guided_seed_F"] for r in runs if r["guided_seed_F"]]
    lines.append(f"\nfeasible {sum(r['feasible'] for r in runs)}/{len(runs)}; F / guided seed "
                 f"median {np.median(ratios):.3f} (min {min(ratios):.3f}, max {max(ratios):.3f})"
                 if ratios else "")
    text = "\n".join(lines)
    (args.out / "road_points.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
