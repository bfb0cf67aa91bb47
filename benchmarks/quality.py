#!/usr/bin/env python3
"""Time to quality: how close each planner gets to the best plan known, and how fast.

For Experiments 1-4 and --pairs road pairs drawn on the built-in world (the draw of
benchmarks/road_points.py), over --seeds:

1. the best plan known for each scenario: the lowest F among every feasible plan this
   benchmark makes, including `--polish` of the default's plan on --best-seeds and, with
   --ipopt, planner "ipopt" (its source is named in the table);
2. each method's F over that best plan, and its wall time to reach 1.10x and 1.05x of it
   (from its convergence history, whose iterations are taken as evenly spread over the
   optimisation time; "-" when it never gets there);
3. the methods other than the default run for the default's median optimisation time on
   the same scenario (their iterations are not capped: the time limit binds), so that
   they compare at equal wall time;
4. a rank test (two-sided Mann-Whitney U) of the default's F against each other method's,
   over all scenarios and seeds as ratios to the best known.

Results are saved after every run (a rerun with the same --out skips what is done) and
summarised in OUT/quality.md.

    python benchmarks/quality.py --seeds 1-10 --pairs 10 --methods default,aiwpso,pso,cmaes

Method names are planner names (`agplan.planners.names()`); "default" is agplan.plan's
default planner and settings (AIWPSO over the route classes), "aiwpso" and "pso" the swarm
alone on the scenario's one route, "aiwpso-paper" the paper's per-step encoding.
--best-from DIR takes the polish and ipopt runs of an earlier --out as candidates for the
best plan known (they do not depend on the default). Other work on
the machine moves every time: the load is printed before and after.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import agplan  # noqa: E402
from agplan import planners  # noqa: E402
from agplan.reproduce.stats import parse_seeds, rank_test, untested  # noqa: E402
from road_points import scenario_set  # noqa: E402

RATIOS = (1.10, 1.05)


def scenarios(world, pairs: int, draw_seed: int):
    return [(f"{kind}{k}", sc) for kind, k, sc in scenario_set(world, (1, 2, 3, 4), pairs,
                                                               draw_seed)]


def method_kwargs(method: str, time_s):
    if method == "default":
        return {}
    if method == "aiwpso-paper":
        kw = {"planner": "aiwpso", "options": {"encoding": "controls"}}
    elif method in ("aiwpso", "pso"):   # the swarm alone, on the one route
        kw = {"planner": method, "classes": False}
    else:
        kw = {"planner": method}
    if time_s is not None:
        kw.update(iterations=1_000_000, time_limit_s=float(time_s))
    return kw


def run(world, sc, method, seed, time_s=None, polish=False) -> dict:
    kw = method_kwargs(method, time_s)
    t = time.perf_counter()
    res = agplan.plan(sc, world, seed=seed, progress=False, polish=polish, **kw)
    wall = time.perf_counter() - t
    return {"F": float(res.objective["F"]), "feasible": bool(res.feasible),
            "status": str(res.status), "optimize_s": float(res.runtime_s["optimize"]),
            "polish_s": float(res.runtime_s.get("polish", 0.0)), "wall_s": wall,
            "history": [float(h) for h in res.history]}


def time_to(r: dict, target: float):
    """Seconds of optimisation until the history first reaches `target` (None: never)."""
    h = np.asarray(r["history"], dtype=float)
    if not r["feasible"] or h.size == 0:
        return None
    hit = np.flatnonzero(h <= target)
    if hit.size == 0:
        return None
    return r["optimize_s"] * float(hit[0]) / max(1, h.size - 1)


def _fmt_t(xs):
    got = [x for x in xs if x is not None]
    if not got:
        return "-"
    med = statistics.median(got)
    return f"{med:.2f} s" + ("" if len(got) == len(xs) else f" ({len(got)}/{len(xs)})")


def best_known(doc, name):
    runs = [(r["F"], src) for src, r in doc["runs"].get(name, {}).items() if r["feasible"]]
    return min(runs) if runs else (None, None)


def report(doc, methods, out: Path) -> str:
    lines = ["| scenario | best known (source) | method | feasible | F / best (median, min-max) | "
             "to 1.10x | to 1.05x | optimise s (median) |", "|---|---|---|---|---|---|---|---|"]
    ratios = {m: [] for m in methods}
    for name in doc["order"]:
        best, src = best_known(doc, name)
        if best is None:
            continue
        for m in methods:
            rs = [r for k, r in doc["runs"][name].items() if k.split("@")[0] == m]
            if not rs:
                continue
            q = [r["F"] / best for r in rs]
            ratios[m] += q
            feas = sum(r["feasible"] for r in rs)
            lines.append(
                f"| {name} | {best:,.0f} ({src.replace('@', ' seed ')}) | {m} | {feas}/{len(rs)} | "
                f"{statistics.median(q):.3f} ({min(q):.3f}-{max(q):.3f}) | "
                f"{_fmt_t([time_to(r, 1.10 * best) for r in rs])} | "
                f"{_fmt_t([time_to(r, 1.05 * best) for r in rs])} | "
                f"{statistics.median(r['optimize_s'] for r in rs):.2f} |")
    lines += ["", "| method | scenarios x seeds | median F / best | max | vs default: U, p |",
              "|---|---|---|---|---|"]
    for m in methods:
        q = ratios[m]
        if not q:
            continue
        if m == methods[0]:
            test = "-"
        else:
            t = rank_test(ratios[methods[0]], q)
            test = (f"U = {t['U']:.0f}, p = {t['p']:.2g}" if t else
                    untested(ratios[methods[0]], q, (methods[0], m)))
        lines.append(f"| {m} | {len(q)} | {statistics.median(q):.3f} | {max(q):.3f} | {test} |")
    text = "\n".join(lines) + "\n"
    (out / "quality.md").write_text(text)
    return text


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1-10")
    ap.add_argument("--pairs", type=int, default=10)
    ap.add_argument("--draw-seed", type=int, default=2026)
    ap.add_argument("--methods", default="default,aiwpso,pso")
    ap.add_argument("--best-seeds", default="1", help="seeds of the default to polish")
    ap.add_argument("--ipopt", action="store_true", help="planner ipopt once per scenario")
    ap.add_argument("--only", default="", help="scenario names, comma-separated")
    ap.add_argument("--best-from", type=Path, default=None, metavar="DIR")
    ap.add_argument("--out", type=Path, default=Path("out/quality"))
    args = ap.parse_args(argv)
    seeds = parse_seeds(args.seeds)
    methods = [m for m in args.methods.split(",") if m]
    known = set(planners.names()) | {"default", "aiwpso-paper"}
    bad = [m for m in methods if m not in known]
    if bad or not methods or methods[0] != "default":
        ap.error(f"--methods: {bad or methods} (the first must be 'default'; known: "
                 f"{', '.join(sorted(known))})")
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "quality.json"
    doc = json.loads(path.read_text()) if path.exists() else {"runs": {}}
    if args.best_from is not None:
        earlier = json.loads((args.best_from / "quality.json").read_text())["runs"]
        for name, runs in earlier.items():
            for key, r in runs.items():
                if key.split("@")[0] in ("polish", "ipopt"):
                    doc["runs"].setdefault(name, {}).setdefault(key, r)
    world = agplan.paper_world()
    todo = scenarios(world, args.pairs, args.draw_seed)
    if args.only:
        keep = set(args.only.split(","))
        todo = [(n, sc) for n, sc in todo if n in keep]
    doc["order"] = [n for n, _ in todo]
    print(f"load before: {' '.join(f'{x:.1f}' for x in os.getloadavg())}", flush=True)

    def once(name, key, make):
        runs = doc["runs"].setdefault(name, {})
        if key not in runs:
            runs[key] = make()
            path.write_text(json.dumps(doc))
            r = runs[key]
            print(f"{name} {key}: F {r['F']:,.1f} feasible {r['feasible']} "
                  f"optimise {r['optimize_s']:.2f} s", flush=True)
        return runs[key]

    for name, sc in todo:
        for s in seeds:
            once(name, f"default@{s}", lambda: run(world, sc, "default", s))
        t_eq = statistics.median(doc["runs"][name][f"default@{s}"]["optimize_s"] for s in seeds)
        for m in methods[1:]:
            for s in seeds:
                once(name, f"{m}@{s}", lambda: run(world, sc, m, s, time_s=t_eq))
        for s in (parse_seeds(args.best_seeds, "--best-seeds") if args.best_seeds else []):
            once(name, f"polish@{s}", lambda: run(world, sc, "default", s, polish=True))
        if args.ipopt and "ipopt" in planners.names():
            once(name, "ipopt@1", lambda: run(world, sc, "ipopt", 1))
    print(f"load after: {' '.join(f'{x:.1f}' for x in os.getloadavg())}")
    print(report(doc, methods, args.out))


if __name__ == "__main__":
    main()
