"""What the whole `agplan plan` command costs beside its optimisation, phase by phase.

Runs `agplan plan --experiment 1 --seed 1 --out DIR` (with its figures and view page, as a
user runs it) in a fresh process per round, and prints the median over rounds of each
phase that result.json's `runtime_s` records, the command's wall time seen from outside,
and the ratio of the whole command to its optimisation (the issue's target: at most 1.3x on
a quiet machine), also without the smoothing (issue 22 makes it cheap). Then `agplan --help`
and `agplan verify DIR` (target: under 1 s each).

    python benchmarks/whole_command.py [--rounds 3] [--iterations N] [--variant "--no-figures"]
                                       [--tree NAME=PYTHONPATH ...]

Each variant is a set of extra flags, each tree a copy of agplan's Python package to run
(default: the one this interpreter imports), e.g. `--tree before=/tmp/old/python --tree
after=python`; every round runs each tree and variant once in turn, so that they compare
runs made within seconds of each other. Other work on the machine moves every number: the
load (os.getloadavg) is printed before and after, and the CPU time of the command (with
the processes it forks) beside its wall time.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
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


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run_plan(extra: list, seed: int, iterations, env=None) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        cmd = _agplan("plan", "--experiment", "1", "--seed", str(seed), "--out", str(out),
                      "--quiet", *(["--iterations", str(iterations)] if iterations else []),
                      *extra)
        cpu0, t0 = _children_cpu(), time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
        wall, cpu = time.perf_counter() - t0, _children_cpu() - cpu0
        if proc.returncode not in (0, 3):
            raise RuntimeError(f"{shlex.join(cmd)} exited {proc.returncode}: {proc.stderr[-2000:]}")
        doc = json.loads((out / "result.json").read_text())
        rt = doc["runtime_s"]
        t0 = time.perf_counter()
        proc = subprocess.run(_agplan("verify", str(out)), capture_output=True, text=True,
                              env=env)
        verify_s = time.perf_counter() - t0
        if proc.returncode not in (0, 3):
            raise RuntimeError(f"agplan verify exited {proc.returncode}: {proc.stderr[-2000:]}")
    row = {k: float(rt.get(k, 0.0)) for k in PHASES if k != "plan_rest"}
    row["plan_rest"] = float(rt["plan"]) - row["optimize"] - row["smooth"]
    row.update(wall=wall, cpu=cpu, verify_cmd=verify_s, F=doc["objective"]["F"])
    return row


def time_help(env=None) -> float:
    t0 = time.perf_counter()
    subprocess.run(_agplan("--help"), capture_output=True, check=True, env=env)
    return time.perf_counter() - t0


def _tree_env(path):
    if path is None:
        return None
    return dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(Path(path).resolve())] + [p for p in [os.environ.get("PYTHONPATH")] if p]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--iterations", type=int, default=None, help="default: the paper's")
    ap.add_argument("--variant", action="append", default=None, metavar="FLAGS",
                    help='extra plan flags, repeatable (default: "" and "--no-figures --no-view")')
    ap.add_argument("--tree", action="append", default=None, metavar="NAME=PYTHONPATH",
                    help="run agplan from this folder (repeatable; default: as imported)")
    ap.add_argument("--json", type=Path, help="also write every run here")
    a = ap.parse_args(argv)
    if a.rounds < 1:
        ap.error(f"--rounds must be >= 1, got {a.rounds}")
    trees = {"": None}
    if a.tree:
        trees = {}
        for item in a.tree:
            name, sep, path = item.partition("=")
            if not sep or not name or not Path(path, "agplan").is_dir():
                ap.error(f"--tree must be NAME=PYTHONPATH of a folder holding agplan/, got {item!r}")
            trees[name] = path
    flags = a.variant if a.variant is not None else ["", "--no-figures --no-view"]
    variants = [(t, v) for t in trees for v in flags]
    load_before = os.getloadavg()
    print(f"load before: {load_before[0]:.2f} {load_before[1]:.2f} {load_before[2]:.2f}; "
          f"cores: {os.cpu_count()}", file=sys.stderr)
    runs = {tv: [] for tv in variants}
    helps = {t: [] for t in trees}

    def label(tv):
        return " ".join(filter(None, [tv[0] and f"[{tv[0]}]", tv[1] or "(default flags)"]))
    for r in range(a.rounds):
        for tv in variants:
            row = run_plan(shlex.split(tv[1]), a.seed, a.iterations, _tree_env(trees[tv[0]]))
            runs[tv].append(row)
            print(f"round {r} {label(tv)}: " +
                  ", ".join(f"{k} {row[k]:.2f}" for k in PHASES + ("wall", "cpu")) +
                  f", load {os.getloadavg()[0]:.1f}", file=sys.stderr, flush=True)
        for t in trees:
            helps[t].append(time_help(_tree_env(trees[t])))
    load_after = os.getloadavg()
    print(f"load after: {load_after[0]:.2f} {load_after[1]:.2f} {load_after[2]:.2f}",
          file=sys.stderr)

    print(f"Median over {a.rounds} rounds, seconds (load {load_before[0]:.1f} before, "
          f"{load_after[0]:.1f} after):\n")
    print("| run | " + " | ".join(PHASES) + " | wall | CPU | total / optimise | "
          "(total - smooth) / optimise |")
    print("|---" * (len(PHASES) + 5) + "|")
    for tv in variants:
        med = {k: statistics.median(x[k] for x in runs[tv]) for k in PHASES + ("wall", "cpu")}
        ratio = statistics.median(x["total"] / x["optimize"] for x in runs[tv])
        cheap = statistics.median((x["total"] - x["smooth"]) / x["optimize"] for x in runs[tv])
        print(f"| {label(tv)} | " + " | ".join(f"{med[k]:.2f}" for k in PHASES) +
              f" | {med['wall']:.2f} | {med['cpu']:.2f} | {ratio:.2f} | {cheap:.2f} |")
    print()
    for t in trees:
        verify_s = statistics.median(x["verify_cmd"] for tv in variants if tv[0] == t
                                     for x in runs[tv])
        print(f"{t and f'[{t}] '}`agplan --help` {statistics.median(helps[t]):.2f} s, "
              f"`agplan verify DIR` {verify_s:.2f} s (medians)")
    Fs = sorted({round(x["F"], 6) for rows in runs.values() for x in rows})
    print(f"F of every run: {Fs}")
    if a.json:
        a.json.write_text(json.dumps({"runs": {label(tv): rows for tv, rows in runs.items()},
                                      "help_s": helps, "load": [load_before, load_after]},
                                     indent=2) + "\n")
    return 0 if len(Fs) == 1 else 1


if __name__ == "__main__":
    sys.exit(main())
