#!/usr/bin/env python3
"""How fast Ctrl-C and SIGTERM stop `agplan plan`, in every phase: wall seconds from the
signal to the exit (the README's "a fraction of a second"; 0.5 s on an idle machine is the
target) and the CPU seconds the process spent meanwhile (what tests/test_signals.py bounds,
because it does not grow when the machine is busy).

Runs the cases of tests/test_signals.py --repeats times each and prints, per phase, the
median and the largest wall and CPU time and the load average. Run it on a quiet machine:

    python benchmarks/signal_stop.py --repeats 3
"""
from __future__ import annotations

import argparse
import os
import signal
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_signals import PHASES, _Child  # noqa: E402

from agplan import paper_world, planners  # noqa: E402

TARGET_WALL_S = 0.5


def stop_once(phase: str, sig, terminal: bool, world_file: Path, folder: Path):
    args, delay = PHASES[phase]
    argv = [*args, "--seed", "1", "--world", str(world_file), "--verbose",
            "--out", str(folder / "run")]
    child = _Child(argv if terminal else argv + ["--quiet"], terminal)
    child.wait_for(rf"\] {phase}\b")
    time.sleep(delay)
    cpu, wall = child.interrupt(sig)
    if child.proc.returncode != 130:
        raise SystemExit(f"{phase}: exit {child.proc.returncode}, not 130:\n{child.text()}")
    return cpu, wall


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=2, help="runs per phase, signal and output")
    ap.add_argument("--phases", default=",".join(PHASES), help="comma list of phases")
    a = ap.parse_args()
    phases = [p for p in a.phases.split(",") if p]
    have = set(planners.names())
    with tempfile.TemporaryDirectory() as tmp:
        world_file = Path(tmp) / "paper.npz"
        paper_world().save(world_file)
        print(f"{'phase':<11} {'runs':>4} {'wall median':>11} {'wall max':>9} "
              f"{'cpu median':>10} {'cpu max':>8} {'load':>5}")
        worst = 0.0
        for phase in phases:
            if (phase == "rrtstar" and "rrtstar" not in have) or (phase == "nlp" and "ipopt" not in have):
                print(f"{phase:<11} skipped (planner not in this build)")
                continue
            cpus, walls = [], []
            for k in range(a.repeats):
                for sig in (signal.SIGINT, signal.SIGTERM):
                    for terminal in (False, True):
                        folder = Path(tmp) / f"{phase}-{k}-{int(sig)}-{int(terminal)}"
                        folder.mkdir()
                        cpu, wall = stop_once(phase, sig, terminal, world_file, folder)
                        cpus.append(cpu)
                        walls.append(wall)
            worst = max(worst, max(walls))
            print(f"{phase:<11} {len(walls):>4} {statistics.median(walls):>10.3f}s "
                  f"{max(walls):>8.3f}s {statistics.median(cpus):>9.3f}s {max(cpus):>7.3f}s "
                  f"{os.getloadavg()[0]:>5.2f}")
    print(f"slowest stop {worst:.3f} s against the {TARGET_WALL_S:g} s target "
          f"({'met' if worst <= TARGET_WALL_S else 'missed'}; a busy machine misses it)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
