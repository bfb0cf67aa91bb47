"""How a fleet's planning time grows with its size: 1, 2, 4 and 8 UAV-UGV pairs.

The pairs are the paper's four experiments and the same four driven back (goal to start),
on the built-in world, in that order: 1 pair is Experiment 1, 2 pairs Experiments 1 and 2,
4 pairs all four, 8 pairs all four both ways (head-on meetings included). Each fleet is
planned by `agplan.plan_fleet` at the given budget (default: the paper's 600 x 1000), the
same seed; the table gives the wall time, the sum of the pairs' optimisation times (the
swarm's share), the fleet's F, the verifier's verdict and the delays the coordination
chose, then the exponent of time in the number of vehicles (least squares, log-log).

    python benchmarks/fleet_scaling.py [--pairs 1,2,4,8] [--iterations 1000] [--seed 1]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


import agplan
from agplan.model.fleet import Fleet, Vehicle
from bench_exp1 import fit_exponent   # benchmarks/ is this script's folder


def fleet_of(k: int, world) -> Fleet:
    vehicles = []
    for j in range(k):
        sc = agplan.experiment(1 + j % 4)
        back = j >= 4
        s_ugv, g_ugv = (sc.goal_ugv, sc.start_ugv) if back else (sc.start_ugv, sc.goal_ugv)
        s_uav, g_uav = (sc.goal_uav, sc.start_uav) if back else (sc.start_uav, sc.goal_uav)
        g, a = f"g{j + 1}", f"a{j + 1}"
        vehicles.append(Vehicle(name=g, kind="ugv", start=tuple(s_ugv[:2]), goal=tuple(g_ugv[:2])))
        vehicles.append(Vehicle(name=a, kind="uav", start=tuple(s_uav), goal=tuple(g_uav), escorts=g))
    return Fleet(vehicles=tuple(vehicles), name=f"{k}-pairs")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--pairs", default="1,2,4,8")
    ap.add_argument("--particles", type=int, default=600)
    ap.add_argument("--iterations", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    world = agplan.paper_world()
    rows = []
    for k in (int(v) for v in a.pairs.split(",")):
        fleet = fleet_of(k, world)
        try:
            t = time.perf_counter()
            res = agplan.plan_fleet(fleet, world, seed=a.seed, particles=a.particles,
                                    iterations=a.iterations, progress=False)
            wall = time.perf_counter() - t
        except ValueError as e:   # e.g. two starts closer than the separation
            rows.append({"pairs": k, "error": str(e)})
            print(f"{k} pairs: refused: {e}", file=sys.stderr)
            continue
        opt = sum(float(p.runtime_s.get("optimize", 0.0)) for p in res.pairs)
        delays = [c.get("delay_s") for c in res.coordination if "delay_s" in c]
        row = {"pairs": k, "vehicles": 2 * k, "wall_s": wall, "optimize_s": opt,
               "pair_plans": len(res.pairs), "F": float(res.objective["F"]),
               "feasible": bool(res.feasible), "violations": len(res.violations),
               "delays_s": delays}
        rows.append(row)
        print(f"{k} pairs: {row}", file=sys.stderr, flush=True)
    ok = [r for r in rows if "error" not in r]
    print("| pairs | vehicles | wall s | pairs' optimisation s | pair plans | F | feasible | violations |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        if "error" in r:
            print(f"| {r['pairs']} | refused: {r['error']} |||||||")
            continue
        print(f"| {r['pairs']} | {r['vehicles']} | {r['wall_s']:.1f} | {r['optimize_s']:.1f} | "
              f"{r['pair_plans']} | {r['F']:,.0f} | {r['feasible']} | {r['violations']} |")
    if len(ok) >= 2:
        v = [r["vehicles"] for r in ok]
        print(f"\nexponent of wall time in vehicles: {fit_exponent(v, [r['wall_s'] for r in ok]):.2f}; "
              f"of the optimisation: {fit_exponent(v, [r['optimize_s'] for r in ok]):.2f}")
        one = next((r for r in ok if r["pairs"] == 1), None)
        if one:
            for r in ok:
                print(f"{r['pairs']} pairs: {r['wall_s'] / one['wall_s']:.2f}x the time of one pair")
    if a.json:
        a.json.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
