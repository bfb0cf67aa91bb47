"""Cost of one simulated step in each encoding, measured side by side in one run.

Runs the core's swarm (AIWPSO, guided seeds, one thread) in the paper's per-step encoding
and in the tracker encoding, alternately, --rounds times each, and reports the CPU time of
the kernel's `iterate` phase per particle and horizon step (the minimum over the rounds:
on a shared machine the minimum is the least disturbed run). Two figures per encoding:
* per horizon step: iterate time / (particles x iterations x N), what the run costs;
* per integrated step: the same over the lane-steps the kernel actually integrated (a
  tracker plan is finished once it stands still, and the plans still moving are
  regrouped every 32 steps; padding lanes of the last block count), what a step costs.

    python benchmarks/step_cost.py [--experiment 1] [--particles 600] [--iterations 1000]
    python benchmarks/step_cost.py --kernels avx512,avx2,generic   # each ISA, side by side

With --kernels every named kernel variant runs in a process of its own (AGPLAN_KERNEL),
in rounds that alternate between them, and one table compares them per integrated step,
also per lane width (AVX-512 holds 16 floats, AVX2 8, the generic SSE2 build 4).

The defaults are the paper's settings: the share of the horizon a tracker rollout needs
depends on how far the swarm has converged, so a short run overstates it.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from agplan import Status, _core, experiment, paper_world, planners
from agplan.planners.guided import resolve_headings
from agplan.planners.swarm import route_for, tracker_seeds
from agplan.scenario import Margins
from bench_exp1 import cpu_model   # benchmarks/ is this script's folder


def run(encoding: str, ctx, cw, csc, cm, initial, route, n: int, iters: int) -> dict:
    cfg = _core.PsoConfig()
    cfg.particles, cfg.iterations, cfg.threads, cfg.seed = n, iters, 1, ctx.seed
    cfg.encoding = getattr(_core.Encoding, encoding)
    args = (cw, csc, cm, initial, float("inf"), None) + ((route,) if encoding == "tracker" else ())
    out = _core.SwarmPlanner(cfg).plan(*args)
    if Status.of(out.status) is not Status.solved:
        raise RuntimeError(f"{encoding}: core run ended {Status.of(out.status)}: {out.message}")
    prof = dict(out.profile)
    horizon_steps = n * iters * csc.N
    simulated = prof.get("simulated_steps", float(horizon_steps))
    return {"iterate_s": prof["iterate"], "ns_per_horizon_step": prof["iterate"] / horizon_steps * 1e9,
            "ns_per_simulated_step": prof["iterate"] / simulated * 1e9,
            "simulated_fraction": simulated / horizon_steps, "F": out.best_cost}


LANES = {"avx512": 16, "avx2": 8, "generic": 4}


def compare_kernels(a, kernels) -> int:
    import os
    import subprocess
    import tempfile
    best: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(a.rounds):
            for k in kernels:
                out = Path(tmp) / f"{k}-{r}.json"
                cmd = [sys.executable, __file__, "--experiment", str(a.experiment), "--particles",
                       str(a.particles), "--iterations", str(a.iterations), "--rounds", "1",
                       "--seed", str(a.seed), "--json", str(out)]
                proc = subprocess.run(cmd, env=dict(os.environ, AGPLAN_KERNEL=k),
                                      capture_output=True, text=True)
                if proc.returncode != 0:
                    print(f"{k}: {proc.stderr.strip()[-500:]}", file=sys.stderr)
                    return 1
                doc = json.loads(out.read_text())
                if doc.get("kernel") != k:
                    print(f"{k}: the core ran {doc.get('kernel')} (this CPU lacks {k}?)", file=sys.stderr)
                    return 1
                t = doc["best"]["tracker"]
                if k not in best or t["ns_per_simulated_step"] < best[k]["ns_per_simulated_step"]:
                    best[k] = dict(t, controls=doc["best"]["controls"]["ns_per_simulated_step"])
    print(f"Experiment {a.experiment}, {a.particles} particles x {a.iterations} iterations, 1 thread, "
          f"on {cpu_model()}, min of {a.rounds} rounds per kernel")
    print("| kernel | tracker ns / integrated step | x generic | ns x lanes / 8 (per AVX2 width) "
          "| controls ns / step | tracker F |")
    print("|---|---|---|---|---|---|")
    g = best.get("generic", {}).get("ns_per_simulated_step", float("nan"))
    for k in kernels:
        b = best[k]
        ns = b["ns_per_simulated_step"]
        print(f"| {k} | {ns:.1f} | {g / ns:.2f} | {ns * LANES.get(k, 8) / 8:.1f} | "
              f"{b['controls']:.1f} | {b['F']:,.1f} |")
    if a.json:
        a.json.write_text(json.dumps({"cpu": cpu_model(), "best": best}, indent=1))
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--experiment", type=int, default=1)
    ap.add_argument("--particles", type=int, default=600)
    ap.add_argument("--iterations", type=int, default=1000)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", type=Path, help="also write the numbers here")
    ap.add_argument("--kernels", help="compare these kernel variants, e.g. avx512,avx2,generic")
    a = ap.parse_args(argv)
    if a.kernels:
        return compare_kernels(a, [k.strip() for k in a.kernels.split(",") if k.strip()])
    world = paper_world()
    sc = resolve_headings(world, experiment(a.experiment))
    margins = Margins()
    ctx = planners.PlanContext(world=world, scenario=sc, particles=a.particles,
                               iterations=a.iterations, seed=a.seed, init="guided",
                               guided_fraction=0.15, threads=1, time_limit_s=None,
                               margins=margins, progress=False)
    cw, csc, cm = planners.core_world(world), planners.core_scenario(sc), planners.core_margins(margins)
    tcfg = _core.PsoConfig()
    seeds = {"controls": planners.guided_seeds(ctx, a.particles),
             "tracker": tracker_seeds(ctx, tcfg, a.particles)}
    route = route_for(world, sc)[1]
    runs: dict[str, list[dict]] = {"controls": [], "tracker": []}
    for _ in range(a.rounds):
        for enc in runs:
            runs[enc].append(run(enc, ctx, cw, csc, cm, seeds[enc], route, a.particles, a.iterations))
    best = {enc: min(r, key=lambda x: x["iterate_s"]) for enc, r in runs.items()}
    print(f"Experiment {a.experiment}, {a.particles} particles x {a.iterations} iterations, "
          f"N = {csc.N}, 1 thread, kernel {_core.kernel_isa()}, min of {a.rounds} rounds")
    print("| encoding | ns / horizon step | ns / integrated step | lane-steps integrated / horizon steps | F |")
    print("|---|---|---|---|---|")
    for enc, b in best.items():
        print(f"| {enc} | {b['ns_per_horizon_step']:.2f} | {b['ns_per_simulated_step']:.2f} | "
              f"{100 * b['simulated_fraction']:.1f} % | {b['F']:,.1f} |")
    c, t = best["controls"], best["tracker"]
    ratio_h = t["ns_per_horizon_step"] / c["ns_per_horizon_step"]
    ratio_s = t["ns_per_simulated_step"] / c["ns_per_simulated_step"]
    print(f"tracker / controls: {ratio_h:.2f}x per horizon step, {ratio_s:.2f}x per integrated step")
    if a.json:
        a.json.write_text(json.dumps({"kernel": _core.kernel_isa(), "best": best, "runs": runs,
                                      "ratio_horizon": ratio_h,
                                      "ratio_simulated": ratio_s}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
