#!/usr/bin/env python3
"""Every planner on the same problems, seeds and verifier (the paper's Experiment 7 and its
RRT* comparison).

Runs each planner at its default settings for each experiment and seed (seed by seed, so
a partial run covers every planner), saves every run under OUT/runs/, and after every run
OUT/compare.json; a rerun with the same OUT skips the runs already there. Writes
OUT/compare.md: per experiment and planner the feasible count, the median and min-max over
the feasible seeds of F and its five terms, the goal deviations and the median runtime;
then the paper's claims beside ours, each with a verdict computed from the numbers, and
the ratio of APSO's runtime to AIWPSO's at the same budget.

    python benchmarks/compare_planners.py --experiments 1-4 --seeds 1-10 --out out/compare
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import agplan
from agplan import planners
from agplan.reproduce import paper
from agplan.reproduce.stats import describe, fmt_stat, parse_seeds, pct_change, rank_test

TERMS = ("F", "F_UAV_H", "F_UAV_E", "F_UAV_D", "F_UGV_E", "F_UGV_D")
METRICS = ("goal_deviation_uav_m", "goal_deviation_ugv_m")
PSO_FAMILY = ("aiwpso", "pso", "apso")
DEFAULT_PLANNERS = "aiwpso,pso,apso,rrtstar"
# The paper's claims (Sec. 5.5): RRT*'s terms relative to AIWPSO's on Experiment 1 (%),
# APSO's goal deviations (m).
PAPER_RRT = {k: pct_change(paper.RRTSTAR[k], paper.TABLE6[1][k]) for k in ("F_UGV_D", "F_UAV_H")}
PAPER_APSO_DEV = {k: paper.EXP7[k] for k in METRICS}
TIME_RATIO_MAX = 2.0   # APSO at most twice AIWPSO's time at the same budget


def run_key(exp, planner, init, seed) -> str:
    return f"{exp}/{planner}/{init}/{seed}"


def run_one(world, exp, planner, init, seed, args, out_dir: Path) -> dict:
    kw = dict(seed=seed, progress=False)
    if planner in PSO_FAMILY:
        kw.update(particles=args.particles, iterations=args.iterations, init=init)
    if args.time_limit and planner == "rrtstar":
        kw["time_limit_s"] = args.time_limit
    res = agplan.plan(agplan.experiment(exp), world, planner=planner, **kw)
    res.save(out_dir, force=True)   # a re-run replaces its own earlier result
    row = {"experiment": exp, "planner": planner, "init": init, "seed": seed,
           "status": str(res.status), "feasible": bool(res.feasible),
           "violations": sorted({v.constraint for v in res.violations}),
           "runtime_s": res.runtime_s.get("total"), "optimize_s": res.runtime_s.get("optimize"),
           "dir": str(out_dir)}
    row.update({k: res.objective.get(k) for k in TERMS})
    row.update({k: res.metrics.get(k) for k in METRICS})
    return row


def summarise(rows: list) -> dict:
    """{exp: {planner/init: summary}}; the costs over the feasible runs only (a failed
    run's penalty would swamp the median), runtimes over all runs."""
    groups: dict = {}
    for r in rows:
        groups.setdefault(str(r["experiment"]), {}).setdefault(
            f"{r['planner']}/{r['init']}", []).append(r)
    out = {}
    for exp, by in sorted(groups.items(), key=lambda kv: int(kv[0])):
        out[exp] = {}
        for key, rs in by.items():
            ok = [r for r in rs if r["feasible"]]
            s = {"runs": len(rs), "feasible": len(ok),
                 "status": sorted({r["status"] for r in rs}),
                 "infeasible": {str(r["seed"]): r["violations"] for r in rs if not r["feasible"]},
                 "runtime_s": describe(r["runtime_s"] for r in rs)}
            for k in TERMS + METRICS:
                s[k] = describe(r[k] for r in ok)
            out[exp][key] = s
    return out


def fmt_dev(s) -> str:
    """A goal deviation (m): one number where every seed lands within a millimetre."""
    return "0.000" if s is not None and s["max"] < 5e-4 else fmt_stat(s, 3)


def relative(rows, exp, planner, term, ref) -> dict | None:
    """How far the planner's term lies above the reference planner's on one experiment
    (feasible runs), in percent: the ratio of the medians, the range of each seed's value
    over the reference median, and a two-sided rank test of the two samples."""
    pick = lambda name: [r[term] for r in rows if r["experiment"] == exp  # noqa: E731
                         and r["planner"] == name and r["feasible"]]
    mine, base = describe(pick(planner)), describe(pick(ref))
    if mine is None or base is None or not base["median"]:
        return None
    pct = [pct_change(x, base["median"]) for x in pick(planner)]
    return {"median": pct_change(mine["median"], base["median"]), "min": min(pct),
            "max": max(pct), "n": len(pct), "test": rank_test(pick(planner), pick(ref))}


def verdict_relative(paper: float, ours: dict) -> str:
    """One sentence: does the paper's relative increase `paper` (%) hold in our
    per-experiment results `ours` ({exp: relative(...)})? Its size counts as reproduced
    where it lies within our per-seed range."""
    got = {e: v for e, v in ours.items() if v is not None}
    if not got:
        return "Not measured: no experiment has feasible runs of both planners."
    meds = ", ".join(f"{v['median']:+.1f} %" for v in got.values())
    inside = sum(v["min"] <= paper <= v["max"] for v in got.values())
    same = [v for v in got.values() if v["median"] * paper > 0]
    sig = sum(1 for v in same if v["test"] and v["test"]["p"] < 0.05)
    where = f"{len(got)} experiment{'s' if len(got) > 1 else ''}"
    if inside == len(got):
        return (f"Supported: the paper's {paper:+.1f} % lies within our per-seed range on all "
                f"{where} (medians {meds}).")
    if len(same) == len(got):
        size = ("larger" if all(abs(v["median"]) > abs(paper) for v in same) else
                "smaller" if all(abs(v["median"]) < abs(paper) for v in same) else "different")
        return (f"Direction supported, size not: ours is {size} than the paper's {paper:+.1f} % "
                f"on all {where} (medians {meds}; rank test p < 0.05 on {sig}).")
    if not same:
        return (f"Not supported: ours has the opposite sign to the paper's {paper:+.1f} % on all "
                f"{where} (medians {meds}).")
    return (f"Mixed: the paper's sign on {len(same)} of {where} (medians {meds}).")


def verdict_deviation(paper: dict, ours: dict) -> str:
    """One sentence on APSO's goal deviations (paper: metres, UGV and UAV) against ours
    ({exp: {metric: stat}}): supported when our medians are within a factor of 2."""
    vals = {m: [s[m] for s in ours.values() if s and s.get(m)] for m in paper}
    if not all(vals.values()):
        return "Not measured: no feasible APSO run."
    hi = {m: max(s["max"] for s in v) for m, v in vals.items()}
    med = {m: [s["median"] for s in v] for m, v in vals.items()}
    near = all(paper[m] / 2 <= x <= 2 * paper[m] for m in paper for x in med[m])
    text = (f"ours at most {hi['goal_deviation_ugv_m']:.3g} m (UGV) and "
            f"{hi['goal_deviation_uav_m']:.3g} m (UAV) over every feasible seed")
    if near:
        return f"Supported: our medians are within a factor of 2 of the paper's; {text}."
    if all(x < paper[m] / 2 for m in paper for x in med[m]):
        return (f"Not supported: APSO lands on both goals, {text}, against the paper's "
                f"{paper['goal_deviation_ugv_m']} / {paper['goal_deviation_uav_m']} m.")
    return (f"Not supported: {text}, against the paper's {paper['goal_deviation_ugv_m']} / "
            f"{paper['goal_deviation_uav_m']} m.")


def time_ratios(summary: dict) -> dict:
    """{exp: APSO's median runtime over AIWPSO's} where both ran."""
    out = {}
    for exp, by in summary.items():
        a = (by.get("apso/guided") or {}).get("runtime_s")
        b = (by.get("aiwpso/guided") or {}).get("runtime_s")
        if a and b and b["median"] > 0:
            out[exp] = a["median"] / b["median"]
    return out


def claims(rows: list, summary: dict) -> list:
    """[(claim, paper, ours, verdict)] from the numbers."""
    exps = sorted({r["experiment"] for r in rows})
    out = []
    for term, paper in PAPER_RRT.items():
        ours = {e: relative(rows, e, "rrtstar", term, "aiwpso") for e in exps}
        shown = "; ".join(
            f"Exp. {e}: {v['median']:+.1f} % [{v['min']:+.1f}…{v['max']:+.1f}]"
            + (f", p = {v['test']['p']:.2g}" if v["test"] else "")
            for e, v in ours.items() if v) or "n/a"
        out.append((f"RRT* {term} over AIWPSO", f"{paper:+.1f} %", shown,
                    verdict_relative(paper, ours)))
    dev = {e: summary[str(e)].get("apso/guided") for e in exps}
    shown = "; ".join(f"Exp. {e}: {fmt_dev(s['goal_deviation_ugv_m'])} / "
                      f"{fmt_dev(s['goal_deviation_uav_m'])} m" for e, s in dev.items()
                      if s and s["goal_deviation_ugv_m"]) or "n/a"
    out.append(("APSO goal deviation UGV / UAV",
                f"{PAPER_APSO_DEV['goal_deviation_ugv_m']} / "
                f"{PAPER_APSO_DEV['goal_deviation_uav_m']} m", shown,
                verdict_deviation(PAPER_APSO_DEV, dev)))
    ratios = time_ratios(summary)
    if ratios:
        worst = max(ratios.values())
        v = (f"Met: at most {worst:.2f}x on every experiment." if worst <= TIME_RATIO_MAX
             else f"Not met: up to {worst:.2f}x.")
        out.append(("APSO runtime / AIWPSO runtime (same particles x iterations)",
                    f"<= {TIME_RATIO_MAX:g}x (target)",
                    "; ".join(f"Exp. {e}: {x:.2f}x" for e, x in ratios.items()), v))
    return out


def markdown(rows: list, summary: dict, args) -> str:
    if not rows:
        return "No runs yet.\n"
    seeds = sorted({r["seed"] for r in rows})
    lines = [f"Seeds {seeds[0]}–{seeds[-1]} ({len(seeds)}); PSO family at {args.particles} "
             f"particles × {args.iterations} iterations (APSO: per segment), RRT* at its "
             "default sample budget. F and terms: median [min–max] over the feasible seeds; "
             "runtime: median over all seeds (wall-clock, s).", "",
             "| exp | planner | feasible | F | F_UAV_H | F_UAV_E | F_UAV_D | F_UGV_E | F_UGV_D "
             "| goal dev. UGV / UAV (m) | runtime s |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    order = {name: i for i, name in enumerate(DEFAULT_PLANNERS.split(","))}
    for exp, by in summary.items():
        for key, s in sorted(by.items(), key=lambda kv: (order.get(kv[0].split("/")[0], 99), kv[0])):
            dev = f"{fmt_dev(s['goal_deviation_ugv_m'])} / {fmt_dev(s['goal_deviation_uav_m'])}"
            rt = f"{s['runtime_s']['median']:.1f}" if s["runtime_s"] else "n/a"
            lines.append(f"| {exp} | {key.removesuffix('/guided').removesuffix('/-')} | "
                         f"{s['feasible']}/{s['runs']} | "
                         + " | ".join(fmt_stat(s[t], 0) for t in TERMS) + f" | {dev} | {rt} |")
    bad = [(e, k, seed, v) for e, by in summary.items() for k, s in by.items()
           for seed, v in s["infeasible"].items()]
    if bad:
        lines += ["", "Infeasible runs: " + "; ".join(
            f"Exp. {e} {k.split('/')[0]} seed {seed} ({', '.join(v) or 'no plan'})"
            for e, k, seed, v in bad) + "."]
    lines += ["", "| claim | paper | agplan | verdict |", "|---|---|---|---|"]
    lines += [f"| {c} | {p} | {o} | {v} |" for c, p, o, v in claims(rows, summary)]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--experiments", "--experiment", default="1")
    ap.add_argument("--seeds", default="1-5")
    ap.add_argument("--planners", default=DEFAULT_PLANNERS, help="comma list")
    ap.add_argument("--inits", default="guided", help="the PSO family's, comma list")
    ap.add_argument("--particles", type=int, default=planners.PSO_DEFAULTS.particles)
    ap.add_argument("--iterations", type=int, default=planners.PSO_DEFAULTS.iterations)
    ap.add_argument("--time-limit", type=float, default=None, help="RRT*: a time limit (s)")
    ap.add_argument("--out", type=Path, default=Path("out/compare"))
    args = ap.parse_args(argv)
    try:
        exps = parse_seeds(args.experiments, "--experiments")
        seeds = parse_seeds(args.seeds)
        names = args.planners.split(",")
        for n in names:
            planners.get(n)
        inits = args.inits.split(",")
        for i in inits:
            if i not in agplan.api.INITS:
                raise ValueError(f"--inits: unknown init {i!r}")
    except ValueError as e:
        ap.error(str(e))
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "compare.json"
    doc = json.loads(path.read_text()) if path.exists() else {}
    done = doc.get("runs", {})
    budget = {"particles": args.particles, "iterations": args.iterations,
              "time_limit": args.time_limit}
    if done and doc.get("budget") != budget:
        ap.error(f"{path} holds runs at {doc.get('budget')}, not {budget}: use another --out")
    world = agplan.paper_world()

    def save():
        rows = list(done.values())
        summary = summarise(rows)
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps({"budget": budget, "runs": done, "summary": summary},
                                  indent=1) + "\n")
        tmp.replace(path)
        (args.out / "compare.md").write_text(markdown(rows, summary, args))

    for seed in seeds:   # seed by seed: a partial run has every planner
        for exp in exps:
            for name in names:
                for init in (inits if name in PSO_FAMILY else ["-"]):
                    key = run_key(exp, name, init, seed)
                    if key in done:
                        continue
                    d = args.out / "runs" / f"exp{exp}_{name}_{init}_s{seed}"
                    row = run_one(world, exp, name, init if init != "-" else "guided", seed,
                                  args, d)
                    row["init"] = init
                    if row["status"] == "interrupted":   # not a result: rerun it next time
                        print(f"{key}: interrupted, not saved", file=sys.stderr)
                        return 130
                    done[key] = row
                    save()
                    F = row["F"] if row["F"] is not None and math.isfinite(row["F"]) else math.nan
                    print(f"exp {exp} {name:8s} {init:6s} seed {seed:2d}: {row['status']:10s} "
                          f"feasible {row['feasible']!s:5s} F {F:,.0f} "
                          f"{row['runtime_s']:.1f} s {','.join(row['violations'])}", flush=True)
    save()
    print((args.out / "compare.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
