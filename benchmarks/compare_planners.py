#!/usr/bin/env python3
"""Every planner on the same problem, seeds and verifier (Experiments 5 and 7).

Runs each planner for each seed (the PSO family both with the paper's random
initialisation and with agplan's guided default), saves every run under OUT/runs/, and
writes OUT/compare.json and OUT/compare.md: the median and range over seeds of F, the five
terms, goal deviations, heading changes and runtime, beside the paper's claims, plus one
top-view figure of the first seed of each planner.

    python benchmarks/compare_planners.py --experiment 1 --seeds 1-5 --out out/compare
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


import agplan
from agplan import planners
from agplan.reproduce.stats import describe, fmt_stat, parse_seeds, pct_change

TERMS = agplan._core.TERM_KEYS[:7]   # F, F_plain_sum and the five sub-objectives
METRICS = ("goal_deviation_uav_m", "goal_deviation_ugv_m", "heading_change_ugv_rad",
           "heading_change_uav_rad", "max_link_m")
PSO_FAMILY = ("aiwpso", "pso", "apso")
PAPER = {
    "AIWPSO F below PSO": "4.48 %",
    "APSO goal deviation UGV / UAV": "19.38 m / 10.61 m",
    "RRT* F_UGV_D over AIWPSO": "+59.1 %",
    "RRT* F_UAV_H over AIWPSO": "+120.4 %",
}


def run_one(world, scenario, planner, init, seed, args, out_dir: Path) -> dict:
    kw = dict(seed=seed, progress=False)
    if planner in PSO_FAMILY:
        kw.update(particles=args.particles, iterations=args.iterations, init=init)
    if args.time_limit and planner == "rrtstar":
        kw["time_limit_s"] = args.time_limit
    res = agplan.plan(scenario, world, planner=planner, **kw)
    res.save(out_dir, force=True)   # a re-run replaces its own earlier result
    row = {"planner": planner, "init": init, "seed": seed, "status": res.status,
           "feasible": bool(res.feasible), "runtime_s": res.runtime_s.get("total"),
           "optimize_s": res.runtime_s.get("optimize"), "dir": str(out_dir)}
    row.update({k: res.objective.get(k) for k in TERMS})
    row.update({k: res.metrics.get(k) for k in METRICS})
    return row


def summarise(rows: list) -> dict:
    groups: dict = {}
    for r in rows:
        groups.setdefault((r["planner"], r["init"]), []).append(r)
    out = {}
    for key, rs in groups.items():
        s = {"runs": len(rs), "feasible": sum(r["feasible"] for r in rs),
             "status": sorted({r["status"] for r in rs})}
        # Costs of the feasible runs only (a failed run's penalty would swamp the median);
        # all runs when none is feasible.
        ok = [r for r in rs if r["feasible"]] or rs
        for k in TERMS + METRICS + ("runtime_s",):
            s[k] = describe(r[k] for r in (rs if k == "runtime_s" else ok))
        out[f"{key[0]}/{key[1]}"] = s
    return out


def fmt(stat, digits=1) -> str:
    return fmt_stat(stat, digits)


def ratio(a, b) -> str:
    p = pct_change(a and a["median"], b and b["median"])
    return "n/a" if p is None else f"{p:+.1f} %"


def markdown(summary: dict, args) -> str:
    cols = [("F", 1), ("F_plain_sum", 1), ("F_UAV_H", 1), ("F_UAV_E", 1), ("F_UAV_D", 1),
            ("F_UGV_E", 1), ("F_UGV_D", 1), ("goal_deviation_uav_m", 3),
            ("goal_deviation_ugv_m", 3), ("heading_change_ugv_rad", 2),
            ("heading_change_uav_rad", 2), ("runtime_s", 1)]
    lines = [f"Experiment {args.experiment}, seeds {args.seeds}: median [min–max] over the "
             f"feasible seeds (all seeds where none is); runtime over all seeds; "
             f"PSO family at {args.particles} particles x {args.iterations} iterations.", ""]
    lines.append("| planner / init | feasible | status | " + " | ".join(c for c, _ in cols) + " |")
    lines.append("|" + " --- |" * (3 + len(cols)))
    for key, s in summary.items():
        lines.append(f"| {key} | {s['feasible']}/{s['runs']} | {', '.join(s['status'])} | "
                     + " | ".join(fmt(s[c], d) for c, d in cols) + " |")
    g = lambda name, k: (summary.get(name) or {}).get(k)  # noqa: E731
    lines += ["", "| claim | paper | agplan (guided init) | agplan (random init) |",
              "| --- | --- | --- | --- |"]
    lines.append(f"| AIWPSO F relative to PSO | -4.48 % | {ratio(g('aiwpso/guided', 'F'), g('pso/guided', 'F'))} "
                 f"| {ratio(g('aiwpso/random', 'F'), g('pso/random', 'F'))} |")
    lines.append("| APSO goal deviation UGV / UAV | 19.38 m / 10.61 m | "
                 f"{fmt(g('apso/guided', 'goal_deviation_ugv_m'), 2)} / {fmt(g('apso/guided', 'goal_deviation_uav_m'), 2)} | "
                 f"{fmt(g('apso/random', 'goal_deviation_ugv_m'), 2)} / {fmt(g('apso/random', 'goal_deviation_uav_m'), 2)} |")
    lines.append(f"| RRT* F_UGV_D relative to AIWPSO | +59.1 % | {ratio(g('rrtstar/-', 'F_UGV_D'), g('aiwpso/guided', 'F_UGV_D'))} | |")
    lines.append(f"| RRT* F_UAV_H relative to AIWPSO | +120.4 % | {ratio(g('rrtstar/-', 'F_UAV_H'), g('aiwpso/guided', 'F_UAV_H'))} | |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--experiment", type=int, default=1)
    ap.add_argument("--seeds", default="1-5")
    ap.add_argument("--planners", default=None, help="comma list (default: every registered)")
    ap.add_argument("--inits", default="guided,random")
    ap.add_argument("--particles", type=int, default=planners.PSO_DEFAULTS.particles)
    ap.add_argument("--iterations", type=int, default=planners.PSO_DEFAULTS.iterations)
    ap.add_argument("--time-limit", type=float, default=None, help="RRT* budget (s)")
    ap.add_argument("--out", default="out/compare")
    args = ap.parse_args(argv)
    try:
        seeds = parse_seeds(args.seeds)
        names = args.planners.split(",") if args.planners else planners.names()
        for n in names:
            planners.get(n)
    except ValueError as e:
        ap.error(str(e))
    world = agplan.paper_world()
    scenario = agplan.experiment(args.experiment)
    out = Path(args.out)
    rows = []
    for name in names:
        inits = args.inits.split(",") if name in PSO_FAMILY else ["-"]
        for init in inits:
            for seed in seeds:
                d = out / "runs" / f"{name}_{init}_s{seed}"
                row = run_one(world, scenario, name, init if init != "-" else "guided", seed,
                              args, d)
                row["init"] = init
                rows.append(row)
                print(f"{name:8s} {init:7s} seed {seed}: {row['status']:12s} feasible "
                      f"{row['feasible']!s:5s} F {row['F']:.1f} dev {row['goal_deviation_ugv_m']:.3f}/"
                      f"{row['goal_deviation_uav_m']:.3f} m  {row['runtime_s']:.1f} s", file=sys.stderr)
    summary = summarise(rows)
    out.mkdir(parents=True, exist_ok=True)
    (out / "compare.json").write_text(json.dumps({"rows": rows, "summary": summary,
                                                  "paper": PAPER}, indent=2) + "\n")
    md = markdown(summary, args)
    (out / "compare.md").write_text(md)
    firsts = {}
    for r in rows:
        firsts.setdefault((r["planner"], r["init"]), r["dir"])
    keys = [k for k in firsts if k[1] in ("guided", "-")]
    if keys:
        from agplan.report.plots import plot_comparison
        plot_comparison([firsts[k] for k in keys], [k[0] for k in keys], out / "topview_compare.png",
                        title=f"Experiment {args.experiment}, seed {seeds[0]}: every planner")
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
