#!/usr/bin/env python3
"""How well the swarm optimises (docs/tracker.md): AIWPSO and PSO in the tracker encoding
on Experiments 1-4, against the guided seed of the per-step encoding and, when CasADi is
installed, the gradient-based reference (`--planner ipopt`, a local optimum from the guided
seed) and `--polish`.

For each experiment and seed it runs the default `agplan.plan` (AIWPSO, tracker encoding,
600 x 1000, smoothing on) and the same with standard PSO, records F, the five terms,
feasibility, the optimisation time and the exact history, then writes OUT/optimiser.json,
OUT/optimiser.md (median and min-max per experiment, ratios to ipopt's F and the seed, a
Mann-Whitney rank test of AIWPSO against PSO) and OUT/convergence_expN.png (median
history of both with their ranges). Results are saved after every run, and a rerun with
the same OUT skips what is already there.

    python benchmarks/optimiser.py --experiments 1-4 --seeds 1-10 --out out/optimiser

`--variants NAME,...` compares optimisers side by side instead (VARIANTS below: planner,
budget, options), seed by seed in turn so that a busy machine slows them alike, on the
experiments and on `--pairs K` held-out road pairs (benchmarks/road_points.py's draw with
`--pair-seed`, a seed no test or table uses). OUT/variants.md: per scenario and variant the
evaluations, the optimisation's wall seconds (the planner's clock), the CPU seconds of the
whole plan() call (all threads), the median F over the seeds, that over the best plan known
(BEST_KNOWN; on a drawn pair, the best F any variant reached there) and how many verified
feasible, with the machine's load average.

    python benchmarks/optimiser.py --variants aiwpso,cmaes --experiments 1-4 --pairs 3 \
        --seeds 1-3 --out out/variants
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import agplan
from agplan import _core
from agplan.model.bridge import exact_rollout
from agplan.planners.guided import guided_controls, resolve_headings
from agplan.reproduce.stats import describe, parse_seeds as span, rank_test, untested

TERMS = ("F", "F_UAV_H", "F_UAV_E", "F_UAV_D", "F_UGV_E", "F_UGV_D")

# The best plans known (docs/results.md, FACTS): Experiment 1 and 4 an NLP of the full
# per-step controls; 2 and 3 `--planner ipopt` from the guided seed.
BEST_KNOWN = {"1": 59_576.0, "2": 58_505.2, "3": 61_521.0, "4": 47_947.0}
# name: agplan.plan keywords (planner, budget, options) of one optimiser set-up.
VARIANTS = {
    "aiwpso": {},
    "pso": {"planner": "pso"},
    "aiwpso-k32": {"options": {"knots": 32}},
    "cmaes-k16": {"planner": "cmaes", "options": {"knots": 16}},
    "cmaes-k24": {"planner": "cmaes", "options": {"knots": 24}},
    "cmaes": {"planner": "cmaes"},
    "cmaes-k48": {"planner": "cmaes", "options": {"knots": 48}},
    # Equal wall time: each stops on the clock (status timeout), whatever its budget.
    "aiwpso@2.5s": {"iterations": 100000, "time_limit_s": 2.5},
    "cmaes@2.5s": {"planner": "cmaes", "iterations": 100000, "time_limit_s": 2.5},
}




def run_one(exp, planner, seed, particles, iterations, polish=False):
    t = time.perf_counter()
    kw = {"polish": True} if polish else {}
    res = agplan.plan(agplan.experiment(exp), planner=planner, seed=seed, particles=particles,
                      iterations=iterations, progress=False, **kw)
    return {"F": res.objective["F"], "terms": {k: res.objective[k] for k in TERMS},
            "feasible": bool(res.feasible), "status": res.status,
            "optimize_s": res.runtime_s["optimize"], "total_s": time.perf_counter() - t,
            "history": [float(h) for h in res.history], "smoothing": res.smoothing["returned"],
            "arrival_ugv_s": res.metrics["arrival_time_ugv_s"]}


def guided_seed_F(exp):
    world = agplan.paper_world()
    sc = resolve_headings(world, agplan.experiment(exp))
    return exact_rollout(world, sc, guided_controls(world, sc))[3]["F"]


def stats(xs):
    d = describe(xs)
    return d["median"], d["min"], d["max"]


def report(doc, out: Path):
    lines = ["| exp | planner | feasible | F median | F min-max | / ipopt | / guided seed | "
             "optimise s (median) | history falls |", "|---|---|---|---|---|---|---|---|---|"]
    tests = []
    for exp, d in sorted(doc["experiments"].items()):
        ceil = d.get("ipopt", {}).get("F")
        seed_F = d.get("guided_seed_F")
        for planner in ("aiwpso", "pso", "aiwpso+polish"):
            runs = list(d.get(planner, {}).values())
            if not runs:
                continue
            F = [r["F"] for r in runs]
            med, lo, hi = stats(F)
            falls = sum(r["history"][-1] < r["history"][0] for r in runs)
            ratio_c = f"{med / ceil:.3f}" if ceil else "-"
            ratio_s = f"{med / seed_F:.3f}" if seed_F else "-"
            t_opt = stats([r["optimize_s"] for r in runs])[0]
            lines.append(f"| {exp} | {planner} | {sum(r['feasible'] for r in runs)}/{len(runs)} | "
                         f"{med:,.0f} | {lo:,.0f}-{hi:,.0f} | {ratio_c} | {ratio_s} | "
                         f"{t_opt:.2f} | {falls}/{len(runs)} |")
        if ceil:
            lines.append(f"| {exp} | ipopt (from the guided seed) | {d['ipopt']['feasible']} | "
                         f"{ceil:,.0f} | | 1.000 | {ceil / seed_F:.3f} | "
                         f"{d['ipopt']['optimize_s']:.0f} | |")
        a = [r["F"] for r in d.get("aiwpso", {}).values()]
        p = [r["F"] for r in d.get("pso", {}).values()]
        if len(a) >= 3 and len(p) >= 3:
            u = rank_test(a, p)
            diff = 100.0 * (np.median(a) - np.median(p)) / np.median(p)
            tests.append(f"| {exp} | {len(a)} / {len(p)} | {diff:+.2f} % | "
                         + (f"{u['U']:.0f} | {u['p']:.3g} |" if u else
                            f"- | {untested(a, p, ('AIWPSO', 'PSO'))} |"))
    text = "\n".join(lines)
    if tests:
        text += ("\n\nAIWPSO against PSO (tracker encoding), median F difference and "
                 "Mann-Whitney U (two-sided); the paper claims -4.48 %.\n\n"
                 "| exp | runs A / P | median dF | U | p |\n|---|---|---|---|---|\n"
                 + "\n".join(tests))
    (out / "optimiser.md").write_text(text + "\n")
    return text


def figures(doc, out: Path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    for exp, d in doc["experiments"].items():
        fig, ax = plt.subplots(figsize=(6.4, 4))
        for planner, colour in (("aiwpso", "C0"), ("pso", "C1")):
            runs = list(d.get(planner, {}).values())
            if not runs:
                continue
            H = np.array([r["history"] for r in runs if len(r["history"]) == len(runs[0]["history"])])
            it = np.arange(H.shape[1])
            ax.fill_between(it, H.min(axis=0), H.max(axis=0), color=colour, alpha=0.2)
            ax.plot(it, np.median(H, axis=0), color=colour,
                    label=f"{planner.upper()} (median of {len(H)} seeds, range shaded)")
        if "ipopt" in d:
            ax.axhline(d["ipopt"]["F"], color="k", ls="--", lw=1, label="ipopt from the guided seed (a local optimum)")
        ax.set_xlabel("iteration")
        ax.set_ylabel("best F so far (exact, double precision)")
        ax.set_title(f"Experiment {exp}: tracker encoding, 600 particles")
        ax.legend()
        fig.tight_layout()
        fig.savefig(out / f"convergence_exp{exp}.png", dpi=120)
        plt.close(fig)


def scenarios(experiments: str, pairs: int, pair_seed: int):
    """name: Scenario, the experiments first, then the drawn road pairs."""
    from road_points import scenario_set   # benchmarks/ is this script's folder
    return {str(k) if kind == "exp" else f"pair{pair_seed}-{k + 1}": sc
            for kind, k, sc in scenario_set(agplan.paper_world(),
                                            span(experiments) if experiments else [],
                                            pairs, pair_seed)}


def run_variant(sc, variant: dict, seed: int) -> dict:
    import os
    kw = dict(variant)
    c0, t0 = time.process_time(), time.perf_counter()
    res = agplan.plan(sc, seed=seed, progress=False, smooth=False, **kw)
    return {"F": res.objective["F"], "feasible": bool(res.feasible),
            "evaluations": int(res.settings.get("evaluations") or 0),
            "optimize_s": res.runtime_s["optimize"], "total_s": time.perf_counter() - t0,
            "cpu_s": time.process_time() - c0, "load": os.getloadavg()[0]}


def variants_report(doc, out: Path) -> str:
    lines = ["| scenario | variant | evaluations | wall s | CPU s | median F | x best known | "
             "feasible | load |", "|---|---|---|---|---|---|---|---|---|"]
    for name, d in doc["scenarios"].items():
        best = BEST_KNOWN.get(name)
        label = "x best known"
        if best is None:   # a drawn pair: the best any variant reached
            fs = [r["F"] for v in d.values() for r in v.values() if r["feasible"]]
            best, label = (min(fs) if fs else None), "x best seen"
        for variant, runs in d.items():
            rs = list(runs.values())
            med = float(np.median([r["F"] for r in rs]))
            ratio = f"{med / best:.3f}" + ("" if label == "x best known" else " (seen)") if best else "-"
            lines.append(
                f"| {name} | {variant} | {np.median([r['evaluations'] for r in rs]):,.0f} | "
                f"{np.median([r['optimize_s'] for r in rs]):.2f} | "
                f"{np.median([r['cpu_s'] for r in rs]):.2f} | {med:,.0f} | {ratio} | "
                f"{sum(r['feasible'] for r in rs)}/{len(rs)} | "
                f"{np.median([r['load'] for r in rs]):.1f} |")
    text = "\n".join(lines)
    (out / "variants.md").write_text(text + "\n")
    return text


def compare_variants(args):
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "variants.json"
    doc = json.loads(path.read_text()) if path.exists() else {"scenarios": {}}
    doc["machine"] = {"kernel": _core.kernel_isa()}
    names = args.variants.split(",")
    for bad in set(names) - set(VARIANTS):
        raise SystemExit(f"--variants: unknown variant {bad!r}; one of {', '.join(VARIANTS)}")
    for name, sc in scenarios(args.experiments, args.pairs, args.pair_seed).items():
        d = doc["scenarios"].setdefault(name, {})
        for seed in span(args.seeds):
            for v in names:
                runs = d.setdefault(v, {})
                if str(seed) in runs:
                    continue
                runs[str(seed)] = r = run_variant(sc, VARIANTS[v], seed)
                print(f"{name} {v} seed {seed}: F {r['F']:,.0f} feasible {r['feasible']} "
                      f"{r['evaluations']:,} evaluations, {r['optimize_s']:.2f} s "
                      f"(CPU {r['cpu_s']:.2f} s, load {r['load']:.1f})", flush=True)
                path.write_text(json.dumps(doc, indent=1))
    print(variants_report(doc, args.out))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--experiments", default="1-4")
    ap.add_argument("--seeds", default="1-10")
    ap.add_argument("--particles", type=int, default=600)
    ap.add_argument("--iterations", type=int, default=1000)
    ap.add_argument("--planners", default="aiwpso,pso")
    ap.add_argument("--ipopt", action="store_true", help="planner ipopt, once per experiment")
    ap.add_argument("--polish-seeds", default="", help="seeds to rerun with --polish")
    ap.add_argument("--out", type=Path, default=Path("out/optimiser"))
    ap.add_argument("--variants", default="", help="compare these VARIANTS side by side")
    ap.add_argument("--pairs", type=int, default=0, help="held-out road pairs (--variants)")
    ap.add_argument("--pair-seed", type=int, default=2027)
    args = ap.parse_args(argv)
    if args.variants:
        return compare_variants(args)
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "optimiser.json"
    doc = json.loads(path.read_text()) if path.exists() else {"experiments": {}}
    doc["machine"] = {"kernel": _core.kernel_isa()}

    def save():
        path.write_text(json.dumps(doc, indent=1))

    jobs = []
    for exp in span(args.experiments):
        d = doc["experiments"].setdefault(str(exp), {})
        if "guided_seed_F" not in d:
            d["guided_seed_F"] = guided_seed_F(exp)
        for seed in span(args.seeds):
            for planner in args.planners.split(","):
                jobs.append((exp, planner, seed, False))
        for seed in span(args.polish_seeds) if args.polish_seeds else []:
            jobs.append((exp, "aiwpso", seed, True))
        if args.ipopt:
            jobs.append((exp, "ipopt", 1, False))
    for exp, planner, seed, polish in jobs:
        d = doc["experiments"][str(exp)]
        if planner == "ipopt":
            if "ipopt" in d:
                continue
            d["ipopt"] = run_one(exp, "ipopt", seed, args.particles, args.iterations)
            print(f"exp {exp} ipopt F {d['ipopt']['F']:,.0f} in {d['ipopt']['optimize_s']:.0f} s",
                  flush=True)
            save()
            continue
        key = planner + ("+polish" if polish else "")
        if str(seed) in d.setdefault(key, {}):
            continue
        r = run_one(exp, planner, seed, args.particles, args.iterations, polish=polish)
        d[key][str(seed)] = r
        print(f"exp {exp} {key} seed {seed}: F {r['F']:,.0f} feasible {r['feasible']} "
              f"optimise {r['optimize_s']:.2f} s total {r['total_s']:.1f} s", flush=True)
        save()
    save()
    print(report(doc, args.out))
    figures(doc, args.out)


if __name__ == "__main__":
    main()
