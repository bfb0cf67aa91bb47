#!/usr/bin/env python3
"""Route classes against the one route: what planning both sides of every zone buys.

For Experiments --experiments and seeds --seeds, plans each with `agplan.plan` at the
default settings (or --particles x --iterations) twice, side by side in one process:
with the route classes (the default) and without them (classes=False: the scenario's one
route, the default before them). Prints per run the classes found with each class's F
(its screening or final plan), the class chosen, and F with and without classes with the
optimisation's wall time; then a summary table in Markdown (docs/results.md, "Route
classes"). Runs one plan at a time; nice it on a shared machine.

    nice python benchmarks/classes.py --seeds 1-5
    nice python benchmarks/classes.py --experiments 1 --seeds 1-3 --finalists 2
"""
from __future__ import annotations

import argparse
import math
import statistics

import agplan


def _range(text: str) -> list:
    out = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out.extend(range(int(lo), int(hi or lo) + 1))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--experiments", default="1-4", help="e.g. 1-4 or 1,4")
    ap.add_argument("--seeds", default="1-5", help="e.g. 1-5")
    ap.add_argument("--particles", type=int, default=None)
    ap.add_argument("--iterations", type=int, default=None)
    ap.add_argument("--finalists", type=int, default=None, help="classes planned in full")
    ap.add_argument("--screen-fraction", type=float, default=None,
                    help="share of the budget the screening takes")
    ap.add_argument("--warm-start", action="store_true",
                    help="start each finalist from its screening's best plan")
    ap.add_argument("--no-baseline", action="store_true",
                    help="skip the runs without classes")
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--timing", type=int, default=0, metavar="R",
                    help="only time the first experiment and seed: R runs with and R without "
                         "classes, alternating; wall and CPU seconds of the optimisation")
    args = ap.parse_args(argv)
    world = agplan.paper_world()
    budget = {k: v for k, v in (("particles", args.particles), ("iterations", args.iterations))
              if v is not None}
    search = {k: v for k, v in (("finalists", args.finalists),
                                ("screen_fraction", args.screen_fraction)) if v is not None}
    if args.warm_start:
        search["warm_start"] = True
    classes = agplan.ClassSearch(**search)
    if args.timing:
        return _timing(world, agplan.experiment(_range(args.experiments)[0]),
                       _range(args.seeds)[0], args, budget, classes)
    rows = []
    for n in _range(args.experiments):
        sc = agplan.experiment(n)
        for seed in _range(args.seeds):
            res = agplan.plan(sc, world, seed=seed, progress=False, smooth=False,
                              threads=args.threads, classes=classes, **budget)
            one = None
            if not args.no_baseline:
                one = agplan.plan(sc, world, seed=seed, progress=False, smooth=False,
                                  threads=args.threads, classes=False, **budget)
            alts = res.extra.get("alternatives", [])
            chosen = next((a["class"] for a in alts if a["chosen"]), "-")
            F1 = one.objective["F"] if one else math.nan
            t1 = one.runtime_s["optimize"] if one else math.nan
            print(f"exp {n} seed {seed}: F {res.objective['F']:,.0f} with classes "
                  f"({res.runtime_s['optimize']:.2f} s, feasible {res.feasible}), "
                  f"{F1:,.0f} without ({t1:.2f} s, feasible {one and one.feasible})", flush=True)
            for a in alts:
                mark = ("*" if a["chosen"] else " ") + ("d" if a["default"] else " ")
                print(f"   {mark} {a['stage']:6s} F {a['F']:>10,.0f}  screened {a['screen_F'] or 0:>10,.0f}"
                      f"  seed F {a['seed_F']:>10,.0f}  {a['class']}", flush=True)
            rows.append({"exp": n, "seed": seed, "F": res.objective["F"], "F1": F1,
                         "t": res.runtime_s["optimize"], "t1": t1, "feasible": res.feasible,
                         "feasible1": bool(one and one.feasible), "chosen": chosen,
                         "count": len(alts)})
    print()
    print("| exp | seed | classes | chosen | F with classes | F without | ratio | "
          "optimise s (with / without) |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['exp']} | {r['seed']} | {r['count']} | {r['chosen']} | {r['F']:,.0f}"
              f"{'' if r['feasible'] else ' (infeasible)'} | {r['F1']:,.0f}"
              f"{'' if r['feasible1'] else ' (infeasible)'} | {r['F'] / r['F1']:.3f} | "
              f"{r['t']:.2f} / {r['t1']:.2f} |")
    print()
    print("| exp | median F with classes | median F without | median ratio | "
          "median optimise s (with / without) |")
    print("|---|---|---|---|---|")
    for n in sorted({r["exp"] for r in rows}):
        rs = [r for r in rows if r["exp"] == n]
        med = lambda k: statistics.median(r[k] for r in rs)
        print(f"| {n} | {med('F'):,.0f} | {med('F1'):,.0f} | "
              f"{statistics.median(r['F'] / r['F1'] for r in rs):.3f} | "
              f"{med('t'):.2f} / {med('t1'):.2f} |")
    return 0


def _timing(world, sc, seed, args, budget, classes) -> int:
    import os
    times = {"with": [], "without": []}
    for _ in range(args.timing):
        for name, c in (("with", classes), ("without", False)):
            cpu = os.times()
            res = agplan.plan(sc, world, seed=seed, progress=False, smooth=False,
                              threads=args.threads, classes=c, **budget)
            after = os.times()
            times[name].append((res.runtime_s["optimize"],
                                after.user + after.system - cpu.user - cpu.system,
                                res.settings["evaluations"]))
    print(f"load average before/after: {os.getloadavg()[0]:.1f}")
    for name, ts in times.items():
        walls, cpus = sorted(t[0] for t in ts), sorted(t[1] for t in ts)
        print(f"{name} classes: optimise wall min {walls[0]:.2f} s, median "
              f"{statistics.median(walls):.2f} s; CPU (plan(), every thread) min {cpus[0]:.2f} s,"
              f" median {statistics.median(cpus):.2f} s; evaluations {ts[0][2]:,}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
