"""What the whole `agplan plan` command costs beside its optimisation, phase by phase.

Runs `agplan plan --experiment 1 --seed 1 --out DIR` (with its figures and view page, as a
user runs it) in a fresh process per round, and prints the median over rounds of each
phase that result.json's `runtime_s` records, the command's wall time seen from outside,
and the ratio of the whole command to its optimisation (the issue's target: at most 1.3x on
a quiet machine), also without the smoothing (issue 22 makes it cheap). Then `agplan --help`
and `agplan verify DIR` (target: under 1 s each).

    python benchmarks/whole_command.py [--rounds 3] [--iterations N] [--variant "--no-figures"]

Each variant is a set of extra flags; every round runs each variant once in turn, so that
the variants compare runs made within seconds of each other. Other work on the machine
moves every number: the load (os.getloadavg) is printed before and after.
"""
from __future__ import annotations

import argparse
import json
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PHASES = ("startup", "world", "optimize", "smooth", "plan_rest", "write", "figures", "view",
          "total")


def _agplan(*args) -> list:
    return [sys.executable, "-m", "agplan.cli", *args]


def run_plan(extra: list, seed: int, iterations) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        cmd = _agplan("plan", "--experiment", "1", "--seed", str(seed), "--out", str(out),
                      "--quiet", *(["--iterations", str(iterations)] if iterations else []),
                      *extra)
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if proc.returncode not in (0, 3):
            raise RuntimeError(f"{shlex.join(cmd)} exited {proc.returncode}: {proc.stderr[-2000:]}")
        rt = json.loads((out / "result.json").read_text())["runtime_s"]
        t0 = time.perf_counter()
        proc = subprocess.run(_agplan("verify", str(out)), capture_output=True, text=True)
        verify_s = time.perf_counter() - t0
        if proc.returncode not in (0, 3):
            raise RuntimeError(f"agplan verify exited {proc.returncode}: {proc.stderr[-2000:]}")
    row = {k: float(rt.get(k, 0.0)) for k in PHASES if k != "plan_rest"}
    row["plan_rest"] = float(rt["plan"]) - row["optimize"] - row["smooth"]
    row.update(wall=wall, verify_cmd=verify_s)
    return row


def time_help() -> float:
    t0 = time.perf_counter()
    subprocess.run(_agplan("--help"), capture_output=True, check=True)
    return time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--iterations", type=int, default=None, help="default: the paper's")
    ap.add_argument("--variant", action="append", default=None, metavar="FLAGS",
                    help='extra plan flags, repeatable (default: "" and "--no-figures --no-view")')
    ap.add_argument("--json", type=Path, help="also write every run here")
    a = ap.parse_args(argv)
    if a.rounds < 1:
        ap.error(f"--rounds must be >= 1, got {a.rounds}")
    variants = a.variant if a.variant is not None else ["", "--no-figures --no-view"]
    load_before = os.getloadavg()
    print(f"load before: {load_before[0]:.2f} {load_before[1]:.2f} {load_before[2]:.2f}; "
          f"cores: {os.cpu_count()}", file=sys.stderr)
    runs = {v: [] for v in variants}
    helps = []
    for r in range(a.rounds):
        for v in variants:
            row = run_plan(shlex.split(v), a.seed, a.iterations)
            runs[v].append(row)
            print(f"round {r} [{v or 'default'}]: " +
                  ", ".join(f"{k} {row[k]:.2f}" for k in PHASES + ("wall",)),
                  file=sys.stderr, flush=True)
        helps.append(time_help())
    load_after = os.getloadavg()
    print(f"load after: {load_after[0]:.2f} {load_after[1]:.2f} {load_after[2]:.2f}",
          file=sys.stderr)

    print(f"Median over {a.rounds} rounds, seconds (load {load_before[0]:.1f} before, "
          f"{load_after[0]:.1f} after):\n")
    print("| flags | " + " | ".join(PHASES) + " | wall | total / optimise | "
          "(total - smooth) / optimise |")
    print("|---" * (len(PHASES) + 4) + "|")
    for v in variants:
        med = {k: statistics.median(x[k] for x in runs[v]) for k in PHASES + ("wall",)}
        ratio = statistics.median(x["total"] / x["optimize"] for x in runs[v])
        cheap = statistics.median((x["total"] - x["smooth"]) / x["optimize"] for x in runs[v])
        print(f"| {v or '(default)'} | " + " | ".join(f"{med[k]:.2f}" for k in PHASES) +
              f" | {med['wall']:.2f} | {ratio:.2f} | {cheap:.2f} |")
    verify_s = statistics.median(x["verify_cmd"] for v in variants for x in runs[v])
    print(f"\n`agplan --help` {statistics.median(helps):.2f} s, `agplan verify DIR` "
          f"{verify_s:.2f} s (medians)")
    if a.json:
        a.json.write_text(json.dumps({"runs": runs, "help_s": helps,
                                      "load": [load_before, load_after]}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
