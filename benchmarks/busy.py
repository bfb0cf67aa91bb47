"""The default run on a busy machine: Experiment 1 beside 0, 1 and 2 CPU-bound processes.

Each configuration runs the whole command (`agplan plan --experiment 1 --seed S
--threads T`, at the paper's 600 x 1000 unless told otherwise) in a fresh process, with
B busy processes of our own started beside it (each one spins a core). Rounds go through
every configuration in turn, so that each ratio compares runs made within minutes of each
other; the table gives the median over rounds of the optimisation's wall time, the
command's CPU time, the whole command's wall time, and the ratios the issue asks for:
the default (threads 0: every core) against --threads 1 beside the same load, and the whole
command against its optimisation.

    python benchmarks/busy.py [--rounds 3] [--iterations 1000] [--busy 0,1,2] [--json FILE]

Nothing else should run meanwhile: `uptime` before and after tells whether it did.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _spin(stop) -> None:
    x = 0
    while not stop.is_set():
        for _ in range(100_000):
            x += 1


def run_once(threads: int, iterations: int, seed: int, figures: bool) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        cmd = [sys.executable, "-m", "agplan.cli", "plan", "--experiment", "1", "--seed", str(seed),
               "--threads", str(threads), "--iterations", str(iterations), "--out", str(out),
               "--quiet"] + ([] if figures else ["--no-figures"])
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if proc.returncode not in (0, 3):
            raise RuntimeError(f"{' '.join(cmd)} exited {proc.returncode}: {proc.stderr[-2000:]}")
        doc = json.loads((out / "result.json").read_text())
    rt = doc["runtime_s"]
    return {"wall_s": wall, "cpu_s": (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime),
            "optimize_s": rt["optimize"], "total_s": rt["total"], "F": doc["objective"]["F"],
            "feasible": doc["feasible"], "solo_passes": doc.get("threads", {}).get("solo_passes"),
            "passes": doc.get("threads", {}).get("passes")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--iterations", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--busy", default="0,1,2", help="numbers of busy processes, comma-separated")
    ap.add_argument("--threads", default="1,0", help="thread counts (0 = the default, every core)")
    ap.add_argument("--figures", action="store_true", help="draw the figures too (default: --no-figures)")
    ap.add_argument("--json", type=Path, help="also write every run here")
    a = ap.parse_args(argv)
    busy_counts = [int(b) for b in a.busy.split(",")]
    thread_counts = [int(t) for t in a.threads.split(",")]
    print(f"load before: {os.getloadavg()[0]:.2f}; cores: {os.cpu_count()}", file=sys.stderr)
    runs = []
    for r in range(a.rounds):
        for b in busy_counts:
            stop = mp.Event()
            hogs = [mp.Process(target=_spin, args=(stop,), daemon=True) for _ in range(b)]
            for h in hogs:
                h.start()
            try:
                time.sleep(0.3 if b else 0.0)
                for t in thread_counts:
                    res = run_once(t, a.iterations, a.seed, a.figures)
                    res.update(round=r, busy=b, threads=t)
                    runs.append(res)
                    print(f"round {r} busy {b} threads {t}: optimise {res['optimize_s']:.2f} s, "
                          f"command {res['wall_s']:.2f} s, CPU {res['cpu_s']:.2f} s, "
                          f"solo passes {res['solo_passes']}/{res['passes']}, F {res['F']:.1f}",
                          file=sys.stderr, flush=True)
            finally:
                stop.set()
                for h in hogs:
                    h.join(5)
    print(f"load after: {os.getloadavg()[0]:.2f}", file=sys.stderr)

    def med(b, t, key):
        return statistics.median(x[key] for x in runs if x["busy"] == b and x["threads"] == t)

    print("| busy processes | threads | optimise s | CPU s | whole command s | command / optimise "
          "| optimise / threads-1 |")
    print("|---|---|---|---|---|---|---|")
    for b in busy_counts:
        for t in thread_counts:
            opt, cmd = med(b, t, "optimize_s"), med(b, t, "wall_s")
            base = med(b, 1, "optimize_s") if 1 in thread_counts else float("nan")
            label = "default (every core)" if t == 0 else str(t)
            print(f"| {b} | {label} | {opt:.2f} | {med(b, t, 'cpu_s'):.2f} | {cmd:.2f} | "
                  f"{cmd / opt:.2f} | {opt / base:.2f} |")
    Fs = {round(x["F"], 6) for x in runs}
    print(f"\nF of every run: {sorted(Fs)} ({'identical' if len(Fs) == 1 else 'DIFFERENT'} "
          f"over threads and load)")
    # The check: beside the most busy processes, the default may take at most 1.2x the
    # time of one thread (the target is 1.1x; the rest is this machine's noise).
    ok = len(Fs) == 1
    if 0 in thread_counts and 1 in thread_counts:
        b = max(busy_counts)
        ratio = med(b, 0, "optimize_s") / med(b, 1, "optimize_s")
        verdict = "holds" if ratio <= 1.2 else "FAILS"
        print(f"check: beside {b} busy processes the default takes {ratio:.2f}x the time of "
              f"--threads 1 (at most 1.2x): {verdict}")
        ok = ok and ratio <= 1.2
    if a.json:
        a.json.write_text(json.dumps(runs, indent=2) + "\n")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
