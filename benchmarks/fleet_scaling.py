"""How a fleet's planning time grows with its size: 1, 2, 4 and 8 UAV-UGV pairs.

The pairs (`--set roads`, the default) are drawn on the built-in world's roads with a
fixed seed (benchmarks/road_points.py's draw: two road points at least 400 m apart and
joined by the road), kept only when its start and goal lie at least --spacing m from
every start and goal kept before; the UAV flies 15-29 m over its UGV's start and goal. The
fleet of k pairs is the first k, so each fleet holds the smaller ones. `--set experiments`
is the paper's four experiments and the same driven back (their goals lie 8.6 m apart:
refused by Fleet.validate from 4 pairs on).

Each fleet is planned by `agplan.plan_fleet` at the given budget (default: the paper's
600 x 1000) with one seed. The table: wall time, and per iteration of the swarm; the
swarm's share (every pair plan's time, replans included) and the coordination's; pair
plans made; the fleet's F, the verifier's verdict, the delays; and whether quality holds:
each pair's F in the fleet (delays included) over its F planned alone (the same call
with the same seed, which is the fleet's first plan of that pair: a pair that was not
planned again is its own reference). Then the exponent of time in the number of vehicles
(least squares, log-log) and each fleet's time over one pair's.

    python benchmarks/fleet_scaling.py [--pairs 1,2,4,8] [--iterations 1000] [--seed 1]
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

import agplan
from agplan.model.fleet import Fleet, Vehicle
from bench_exp1 import cpu_model, fit_exponent   # benchmarks/ is this script's folder
from road_points import draw_pairs

DRAW_SEED = 18
CANDIDATES = 40


def road_pairs(world, k: int, spacing: float):
    """k (start (x, y), goal (x, y)) on the roads, every start and goal at least `spacing`
    from every other's."""
    keep = []
    for sc, _ in draw_pairs(world, CANDIDATES, 400.0, 18.0, DRAW_SEED):
        s, g = tuple(sc.start_ugv[:2]), tuple(sc.goal_ugv[:2])
        if all(math.dist(p, q) >= spacing for ks, kg in keep for p in (s, g) for q in (ks, kg)):
            keep.append((s, g))
        if len(keep) == k:
            return keep
    raise RuntimeError(f"only {len(keep)} of {k} road pairs {spacing:g} m apart in "
                       f"{CANDIDATES} draws")


def fleet_of(k: int, world, which: str = "roads", spacing: float = 25.0) -> Fleet:
    vehicles = []
    if which == "roads":
        ends = road_pairs(world, k, spacing)
    for j in range(k):
        g, a = f"g{j + 1}", f"a{j + 1}"
        if which == "roads":
            (s, e), h = ends[j], 15.0 + 2.0 * j
            s_uav = (*s, float(world.height(*s)) + h)
            g_uav = (*e, float(world.height(*e)) + h)
            s_ugv, g_ugv = s, e
        else:
            sc = agplan.experiment(1 + j % 4)
            back = j >= 4
            s_ugv, g_ugv = (sc.goal_ugv, sc.start_ugv) if back else (sc.start_ugv, sc.goal_ugv)
            s_uav, g_uav = (sc.goal_uav, sc.start_uav) if back else (sc.start_uav, sc.goal_uav)
        vehicles.append(Vehicle(name=g, kind="ugv", start=tuple(s_ugv[:2]), goal=tuple(g_ugv[:2])))
        vehicles.append(Vehicle(name=a, kind="uav", start=tuple(s_uav), goal=tuple(g_uav), escorts=g))
    return Fleet(vehicles=tuple(vehicles), name=f"{k}-pairs")


def alone_F(res, fleet, world, seed, plan_kw) -> list:
    """Each pair's F planned alone (its first plan in the fleet, seed + k)."""
    out = []
    for k, (c, p) in enumerate(zip(res.coordination, res.pairs)):
        if "replanned_seed" in c:    # the fleet kept another plan: plan the first again
            sc = next(q.scenario for q in fleet.pairs() if q.uav == c["uav"])
            p = agplan.plan(sc, world, seed=seed + k, **plan_kw)
        out.append(float(p.objective["F"]))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--pairs", default="1,2,4,8")
    ap.add_argument("--set", choices=("roads", "experiments"), default="roads")
    ap.add_argument("--spacing", type=float, default=25.0,
                    help="--set roads: least distance between any two ends (m)")
    ap.add_argument("--particles", type=int, default=600)
    ap.add_argument("--iterations", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    world = agplan.paper_world()
    plan_kw = dict(particles=a.particles, iterations=a.iterations, progress=False)
    rows = []
    for k in (int(v) for v in a.pairs.split(",")):
        try:
            fleet = fleet_of(k, world, a.set, a.spacing)
            t = time.perf_counter()
            res = agplan.plan_fleet(fleet, world, seed=a.seed, **plan_kw)
            wall = time.perf_counter() - t
        except ValueError as e:   # e.g. two ends closer than the separation
            rows.append({"pairs": k, "error": str(e)})
            print(f"{k} pairs: refused: {e}", file=sys.stderr)
            continue
        keys = [f"{c['uav']}/{c['ugv']}" for c in res.coordination]
        in_fleet = [float(res.objective["pairs"][key]["F"]) for key in keys]
        ratio = np.array(in_fleet) / np.array(alone_F(res, fleet, world, a.seed, plan_kw))
        row = {"pairs": k, "vehicles": 2 * k, "wall_s": wall, "per_iteration_ms": 1e3 * wall / a.iterations,
               "swarm_s": res.runtime_s["planning"], "coordination_s": res.runtime_s["coordination"],
               "pair_plans": res.runtime_s["plans"], "F": float(res.objective["F"]),
               "feasible": bool(res.feasible), "violations": len(res.violations),
               "delays_s": [c["delay_s"] for c in res.coordination],
               "F_over_alone_median": float(np.median(ratio)), "F_over_alone_max": float(ratio.max())}
        rows.append(row)
        print(f"{k} pairs: {row}", file=sys.stderr, flush=True)
    ok = [r for r in rows if "error" not in r]
    print(f"{a.set}, {a.particles} x {a.iterations}, seed {a.seed}, {cpu_model()}\n")
    print("| pairs | vehicles | wall s | ms per iteration | swarm s | coordination s | pair plans "
          "| F | feasible | violations | delays s | pair F / alone, median (max) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        if "error" in r:
            print(f"| {r['pairs']} | refused: {r['error']} |||||||||||")
            continue
        print(f"| {r['pairs']} | {r['vehicles']} | {r['wall_s']:.1f} | {r['per_iteration_ms']:.1f} | "
              f"{r['swarm_s']:.1f} | {r['coordination_s']:.2f} | {r['pair_plans']} | "
              f"{r['F']:,.0f} | {r['feasible']} | {r['violations']} | "
              f"{', '.join(f'{d:g}' for d in r['delays_s'])} | "
              f"{r['F_over_alone_median']:.4f} ({r['F_over_alone_max']:.4f}) |")
    if len(ok) >= 2:
        v = [r["vehicles"] for r in ok]
        print(f"\nexponent in vehicles: wall time {fit_exponent(v, [r['wall_s'] for r in ok]):.2f}, "
              f"the swarm's {fit_exponent(v, [r['swarm_s'] for r in ok]):.2f}")
        one = next((r for r in ok if r["pairs"] == 1), None)
        if one:
            for r in ok:
                print(f"{r['pairs']} pairs: {r['wall_s'] / one['wall_s']:.2f}x the time of one "
                      f"pair (swarm {r['swarm_s'] / one['swarm_s']:.2f}x)")
    if a.json:
        a.json.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
