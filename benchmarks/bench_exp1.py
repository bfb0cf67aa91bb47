#!/usr/bin/env python3
"""Speed of the optimiser on Experiment 1 at the paper's settings.

Times, in one process and one run so that the ratios are fair on a shared machine:

* the C++ core's AIWPSO loop (600 particles x 1000 iterations x 500 steps), median of
  --repeats runs, guided seeds prepared beforehand (not timed);
* the NumPy reference of the same algorithm (agplan.model.reference's objective, vectorised over
  particles, and the same swarm update in NumPy) for --reference-iterations iterations,
  scaled to the full budget by its measured per-iteration time (it is linear in K);
* the core at smaller n, K and N, to fit the exponent of runtime against each.

Prints a table and writes OUT/bench.json. `make bench` runs it with the defaults.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from agplan import Status, _core, experiment, paper_world, planners
from agplan.model import reference
from agplan.planners.guided import resolve_headings
from agplan.scenario import Margins


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


class Problem:
    def __init__(self, seed: int):
        self.world = paper_world()
        self.scenario = resolve_headings(self.world, experiment(1))
        self.margins = Margins()
        self.cworld = planners.core_world(self.world)
        self.cmargins = planners.core_margins(self.margins)
        self.seed = seed

    def core_scenario(self, N: int):
        sc = self.scenario.with_(N=N)
        return sc, planners.core_scenario(sc)

    def seeds(self, n: int):
        ctx = planners.PlanContext(
            world=self.world, scenario=self.scenario, particles=n, iterations=1,
            seed=self.seed, init="guided", guided_fraction=0.15, threads=0,
            time_limit_s=None, margins=self.margins, progress=False)
        return planners.guided_seeds(ctx, n)


def time_core(pb: Problem, n: int, K: int, N: int, threads: int, initial) -> tuple:
    """Seconds of one core run (its own clock, setup included), its best cost and its
    per-phase profile."""
    _, csc = pb.core_scenario(N)
    cfg = _core.PsoConfig()
    cfg.particles, cfg.iterations, cfg.threads, cfg.seed = n, K, threads, pb.seed
    # The paper's per-step encoding, which the NumPy reference implements (the tracker
    # encoding is timed by benchmarks/step_cost.py and optimiser.py).
    cfg.encoding = _core.Encoding.controls
    out = _core.SwarmPlanner(cfg).plan(pb.cworld, csc, pb.cmargins, initial, float("inf"), None)
    if Status.of(out.status) is not Status.solved:
        raise RuntimeError(f"core run ended {Status.of(out.status)}: {out.message}")
    return float(out.runtime_s), float(out.best_cost), dict(out.profile)


def reference_pso(pb: Problem, n: int, K: int, initial, seed: int) -> tuple:
    """The same AIWPSO loop in NumPy (Eq. 24-26 with velocity clamping, the core's
    defaults). Returns (seconds of the K iterations, seconds of the initial evaluation)."""
    sc = pb.scenario
    box = reference.control_box(sc.limits)            # (5,)
    lo, hi, vmax = -box, box, planners.PSO_DEFAULTS.velocity_clamp * 2 * box
    rng = np.random.default_rng(seed)
    X = rng.uniform(lo, hi, size=(n, sc.N, 5))
    for j, u in enumerate(initial[:n]):
        X[j] = np.clip(u, lo, hi)
    V = np.zeros_like(X)
    t0 = time.perf_counter()
    f = reference.objective(pb.world, sc, X, pb.margins)["F"]
    t_init = time.perf_counter() - t0
    P, pf = X.copy(), f.copy()
    g = int(np.argmin(pf))
    pso = planners.PSO_DEFAULTS
    w_max, w_min, c1, c2 = pso.w_max, pso.w_min, pso.c1, pso.c2
    t0 = time.perf_counter()
    for _ in range(K):
        fmin, favg = f.min(), f.mean()
        span = favg - fmin
        w = np.full(n, w_max)
        below = f <= favg
        w[below] = w_min + (w_max - w_min) * ((f[below] - fmin) / span if span > 0 else 0.0)
        r1 = rng.random(X.shape)
        r2 = rng.random(X.shape)
        V = w[:, None, None] * V + c1 * r1 * (P - X) + c2 * r2 * (P[g] - X)
        np.clip(V, -vmax, vmax, out=V)
        X = np.clip(X + V, lo, hi)
        f = reference.objective(pb.world, sc, X, pb.margins)["F"]
        better = f < pf
        P[better], pf[better] = X[better], f[better]
        g = int(np.argmin(pf))
    return time.perf_counter() - t0, t_init


def fit_exponent(xs, ys) -> float:
    return float(np.polyfit(np.log(xs), np.log(ys), 1)[0])


def median_time(fn, repeats: int) -> tuple:
    """Median seconds, every run's seconds, and every run's (best cost, profile)."""
    runs = [fn() for _ in range(repeats)]
    secs = [r[0] for r in runs]
    return statistics.median(secs), secs, [r[1:] for r in runs]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="out/bench", help="directory for bench.json")
    ap.add_argument("--repeats", type=int, default=5, help="core runs at paper settings")
    ap.add_argument("--scaling-repeats", type=int, default=3)
    ap.add_argument("--reference-iterations", type=int, default=10,
                    help="iterations of the NumPy reference actually run (scaled to 1000)")
    ap.add_argument("--threads", type=int, default=0, help="core threads (0: all cores)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--quick", action="store_true", help="small sizes, for a smoke test")
    args = ap.parse_args(argv)
    for name in ("repeats", "scaling_repeats", "reference_iterations"):
        if getattr(args, name) < 1:
            ap.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")

    n, K, N = (600, 1000, 500) if not args.quick else (128, 20, 500)
    pb = Problem(args.seed)
    initial = pb.seeds(n)
    rss0 = peak_rss_mib()
    print(f"agplan bench: Experiment 1, n={n} K={K} N={N}, kernel {_core.kernel_isa()}, "
          f"threads {args.threads or os.cpu_count()}, {cpu_model()}", file=sys.stderr)

    # 1. The core at the paper's settings.
    core_med, core_runs, core_rest = median_time(
        lambda: time_core(pb, n, K, N, args.threads, initial), args.repeats)
    rss_core = peak_rss_mib()
    core_best = [r[0] for r in core_rest]
    profile = core_rest[-1][1]   # of the last paper-settings run
    core_1t = time_core(pb, n, max(1, K // 10), N, 1, initial)[0]
    core_2t = time_core(pb, n, max(1, K // 10), N, 2, initial)[0]

    # 2. Scaling of the core (random initialisation: the cost per step does not depend on
    # where the particles drive), one size varied at a time around n = 600, K = 800,
    # N = 500 (long enough that the fixed cost of a run, ~30 ms, does not bend the fit). Particle counts are whole blocks (32): a partial block costs a full one,
    # which would read as a sub-linear exponent. Each point is the fastest of its repeats
    # (interference on a shared machine only ever adds time).
    sizes = {"n": [160, 320, 640], "K": [200, 400, 800], "N": [125, 250, 500]}
    base = {"n": n, "K": 800, "N": N}
    if args.quick:
        sizes = {"n": [32, 64, 128], "K": [5, 10, 20], "N": [125, 250, 500]}
        base = {"n": n, "K": 10, "N": N}
    scaling = {}
    for var, values in sizes.items():
        times = []
        for v in values:
            p = dict(base, **{var: v})
            runs = [time_core(pb, p["n"], p["K"], p["N"], args.threads, [])[0]
                    for _ in range(args.scaling_repeats)]
            times.append(min(runs))
        scaling[var] = {"values": values, "seconds": times,
                        "exponent": fit_exponent(values, times)}

    # 3. The NumPy reference on the same problem, in the same run.
    k_ref = min(args.reference_iterations, K)
    ref_secs, ref_init = reference_pso(pb, n, k_ref, initial, args.seed)
    ref_per_iter = ref_secs / k_ref
    ref_total = ref_init + ref_per_iter * K
    rss_end = peak_rss_mib()

    steps = n * (K + 1) * N      # the initial evaluation plus one per iteration
    result = {
        "experiment": 1, "particles": n, "iterations": K, "N": N,
        "kernel": _core.kernel_isa(), "threads": args.threads or os.cpu_count(),
        "cpu": cpu_model(), "repeats": args.repeats,
        "exp1_core_s": core_med, "exp1_core_runs_s": core_runs,
        "exp1_core_best_cost": core_best,
        "exp1_reference_s": ref_total,
        "reference_iterations_run": k_ref, "reference_s_per_iteration": ref_per_iter,
        "ratio_reference_over_core": ref_total / core_med,
        "evaluations_per_s": n * (K + 1) / core_med,
        "ns_per_step_wall": core_med / steps * 1e9,
        "ns_per_step_per_thread": core_med / steps * 1e9 * (args.threads or os.cpu_count()),
        "thread_speedup_2_over_1": core_1t / core_2t,
        "peak_rss_mib": {"before_core": rss0, "after_core": rss_core, "end": rss_end},
        "swarm_state_mib": 3 * N * 5 * ((n + 63) // 64 * 64) * 4 / 2**20,
        "scaling": scaling,
        "profile_last_run_s": profile,
        "paper_matlab_s": 275.08,
    }
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench.json").write_text(json.dumps(result, indent=2) + "\n")

    rows = [
        ("core: Experiment 1, paper settings (median)", f"{core_med:.3f} s",
         "runs " + ", ".join(f"{s:.2f}" for s in core_runs)),
        ("NumPy reference, same problem", f"{ref_total:.1f} s",
         f"{k_ref} iterations run, {ref_per_iter:.3f} s each, scaled to {K}"),
        ("ratio reference / core", f"{ref_total / core_med:.1f}x", "target >= 40x"),
        ("paper (MATLAB) / core", f"{275.08 / core_med:.1f}x", "275.08 s in the paper"),
        ("fitness evaluations per second", f"{result['evaluations_per_s']:.3g}", ""),
        ("ns per vehicle-pair step (wall)", f"{result['ns_per_step_wall']:.2f}",
         f"{result['ns_per_step_per_thread']:.2f} per thread"),
        ("2 threads over 1 (K/10 iterations)", f"{core_1t / core_2t:.2f}x", ""),
        ("peak RSS after the core runs", f"{rss_core:.0f} MiB",
         f"swarm state {result['swarm_state_mib']:.1f} MiB; {rss_end:.0f} MiB after NumPy"),
    ]
    wall = core_runs[-1]
    cpu = profile.get("iterate", 0.0) + profile.get("keep_best", 0.0)
    rows.append(("profile of the last run (s)",
                 f"{wall:.3f}",
                 f"update+rollout {profile.get('iterate', 0):.2f} CPU-s, keep_best "
                 f"{profile.get('keep_best', 0):.2f} CPU-s (over {profile.get('threads', 0):.0f} "
                 f"threads: {cpu / max(profile.get('threads', 1), 1):.2f} s each), serial "
                 f"{profile.get('serial', 0):.3f} s, setup {profile.get('setup', 0):.3f} s, "
                 f"initial evaluation {profile.get('init_evaluate', 0):.3f} s"))
    for var, s in scaling.items():
        rows.append((f"runtime exponent in {var}", f"{s['exponent']:.3f}",
                     ", ".join(f"{v}: {t:.3f} s" for v, t in zip(s["values"], s["seconds"]))))
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    print(f"{'measure':<{w0}}  {'value':>{w1}}  notes")
    print(f"{'-' * w0}  {'-' * w1}  -----")
    for a, b, c in rows:
        print(f"{a:<{w0}}  {b:>{w1}}  {c}")
    print(f"wrote {out / 'bench.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
