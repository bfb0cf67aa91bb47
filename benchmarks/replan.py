#!/usr/bin/env python3
"""Replanning within a budget (issue 20): on Experiments 1-4, several events per mission
(a zone ahead of the UAV, a delayed UGV, a zone on the UAV's way later on), each replanned
by agplan.replan with the budget (warm-started, stopped at the deadline) and, from the same
state and world on the same route, by a cold plan (no warm start, no deadline, the paper's
600 x 1000). Prints, and writes OUT/replan.json and OUT/replan.md with:

- the budgeted replan's wall time (the event to the plan followed): median and max
  against the budget, and its ratio to the cold plan's timed in the same run;
- the remaining F of the budgeted replan over the cold plan's (goal: <= 1.1);
- the verdicts (every replan feasible with the events known), and the world's update
  with the event (`world_s`), timed apart.

    python benchmarks/replan.py --experiments 1-4 --budget 0.2 --out out/replan
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import agplan
from agplan.mission import replan
from agplan.model.events import Event
from agplan.reproduce.stats import parse_seeds as span


def _box(c, h):
    c = np.asarray(c, float)[:2]
    return [tuple(c + d) for d in ((-h, -h), (h, -h), (h, h), (-h, h))]


def events_for(first):
    """Three events on the first plan's own way: a zone 6 s ahead of the UAV at 10 s, the
    UGV held 5 s at 14 s, a zone 8 s ahead at 24 s."""
    u = first.uav
    return [Event.nofly(10.0, _box(u[80], 15)), Event.delay(14.0, "ugv", 5.0),
            Event.nofly(24.0, _box(u[160], 12))]


def run(exp, budget, seed, cold_particles, cold_iterations, world):
    first = agplan.plan(agplan.experiment(exp), world, seed=seed, progress=False)
    rows = []
    for ev in events_for(first):
        warm = replan(first, ev.t, [ev], budget, world=world)
        t = time.perf_counter()
        cold = replan(first, ev.t, [ev], None, world=world, particles=cold_particles,
                      iterations=cold_iterations, warm=False)
        cold_s = time.perf_counter() - t - cold.extra["replan"]["verify_s"]
        info = warm.extra["replan"]
        rows.append({"experiment": exp, "event": ev.to_dict(), "wall_s": info["wall_s"],
                     "world_s": info["world_s"], "budget_s": budget,
                     "cold_wall_s": cold.extra["replan"]["wall_s"], "cold_total_s": cold_s,
                     "F": warm.objective["F"], "F_cold": cold.objective["F"],
                     "F_ratio": warm.objective["F"] / cold.objective["F"],
                     "feasible": bool(warm.feasible), "feasible_cold": bool(cold.feasible),
                     "status": str(warm.status), "iterations_run": warm.settings["iterations_run"]})
        r = rows[-1]
        print(f"exp {exp} {ev.kind:5s} t={ev.t:4.1f}: wall {r['wall_s']:.3f} s "
              f"(cold {r['cold_wall_s']:.2f} s), F {r['F']:.1f} / cold {r['F_cold']:.1f} = "
              f"{r['F_ratio']:.3f}, feasible {r['feasible']}/{r['feasible_cold']}", flush=True)
    return rows


def table(rows, budget) -> str:
    lines = ["| experiment | replans | wall median (s) | wall max (s) | median / budget | "
             "wall / cold plan | F / cold F median (max), feasible ones | feasible | "
             "safe stops | world update median (s) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    groups = sorted({r["experiment"] for r in rows})
    for g in groups + ["all"]:
        rs = [r for r in rows if g == "all" or r["experiment"] == g]
        w = np.array([r["wall_s"] for r in rs])
        c = np.array([r["cold_wall_s"] for r in rs])
        f = np.array([r["F_ratio"] for r in rs if r["feasible"] and r["feasible_cold"]])
        ratio = f"{np.median(f):.3f} ({f.max():.3f})" if len(f) else "-"
        lines.append(f"| {g} | {len(rs)} | {np.median(w):.3f} | {w.max():.3f} | "
                     f"{np.median(w) / budget:.2f} | {np.median(w / c):.3f} | {ratio} | "
                     f"{sum(r['feasible'] for r in rs)}/{len(rs)} | "
                     f"{sum(r['status'] == 'no_solution' for r in rs)} | "
                     f"{np.median([r['world_s'] for r in rs]):.3f} |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--experiments", default="1-4")
    ap.add_argument("--budget", type=float, default=0.2)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--cold-particles", type=int, default=600)
    ap.add_argument("--cold-iterations", type=int, default=1000)
    ap.add_argument("--out", type=Path, default=Path("out/replan"))
    ap.add_argument("--table-only", action="store_true",
                    help="rebuild OUT/replan.md from OUT/replan.json")
    args = ap.parse_args(argv)
    if args.table_only:
        text = table(json.loads((args.out / "replan.json").read_text()), args.budget)
        (args.out / "replan.md").write_text(text + "\n")
        print(text)
        return
    world = agplan.paper_world()
    rows = []
    for exp in span(args.experiments):
        rows += run(exp, args.budget, args.seed, args.cold_particles, args.cold_iterations, world)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "replan.json").write_text(json.dumps(rows, indent=2) + "\n")
    text = table(rows, args.budget)
    (args.out / "replan.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
