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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--experiment", type=int, default=1)
    ap.add_argument("--particles", type=int, default=600)
    ap.add_argument("--iterations", type=int, default=1000)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", type=Path, help="also write the numbers here")
    a = ap.parse_args(argv)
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
        a.json.write_text(json.dumps({"best": best, "runs": runs, "ratio_horizon": ratio_h,
                                      "ratio_simulated": ratio_s}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
