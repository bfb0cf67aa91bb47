"""Time and peak memory against the size of the world, from 1000 x 1000 to 4000 x 4000 cells.

Each size is a synthetic DEM of 2 m cells (rolling hills, one winding road of the same
1.6 km from start to goal whatever the size, so that only the grid grows), written as a
world .npz and then, in a fresh process per size, run through what `agplan plan` does
with it: load the file, the distance transforms (road EDT, no-fly SDF), the tracker's
route along the road, and a short plan (the default planner, 60 particles x 20
iterations: the search does not depend on the grid size, only its lookups). Each phase's
wall time and the process's peak resident memory are printed, then the growth exponent
of each phase in the number of cells (least squares in log-log).

    python benchmarks/large_world.py [--sizes 1000,2000,4000] [--json FILE]
"""
from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bench_exp1 import fit_exponent   # benchmarks/ is this script's folder

CELL = 2.0


def make_world(n: int, path: Path) -> dict:
    """A world of n x n cells whose road and start/goal sit in its lower-left corner."""
    from agplan.world import World
    rng = np.random.default_rng(7)
    x = np.arange(n) * CELL
    hills = np.zeros((n, n))
    for _ in range(12):   # separable bumps: cheap at any size
        cx, cy = rng.uniform(0, n * CELL, 2)
        sx, sy = rng.uniform(200, 900, 2)
        hills += rng.uniform(20, 80) * np.outer(np.exp(-0.5 * ((x - cy) / sy) ** 2),
                                                np.exp(-0.5 * ((x - cx) / sx) ** 2))
    # The road: a gentle S from (100, 100) to (900, 1400) m, 24 m wide, at elevation 0.
    t = np.linspace(0.0, 1.0, 4000)
    rx = 100 + 800 * t + 120 * np.sin(2 * math.pi * t)
    ry = 100 + 1300 * t
    drivable = np.zeros((n, n), dtype=bool)
    half = 12.0
    for px, py in zip(rx[::4], ry[::4]):
        c0, c1 = int((px - half) / CELL), int((px + half) / CELL) + 1
        r0, r1 = int((py - half) / CELL), int((py + half) / CELL) + 1
        yy, xx = np.mgrid[r0:r1, c0:c1]
        near = (xx * CELL - px) ** 2 + (yy * CELL - py) ** 2 <= half ** 2
        drivable[yy[near], xx[near]] = True
    # Flat ground within 60 m of the road (the UAV flies beside it), hills beyond.
    from scipy import ndimage
    d = ndimage.distance_transform_edt(~drivable) * CELL
    elevation = np.where(drivable, 0.0, hills * np.clip((d - 60.0) / 200.0, 0.0, 1.0))
    World(elevation, drivable, CELL, (0.0, 0.0), []).save(path)
    return {"start": [rx[0], ry[0]], "goal": [rx[-1], ry[-1]]}


def measure(path: str, start, goal) -> dict:
    """In this (fresh) process: each phase's wall time, then the peak RSS."""
    import agplan
    from agplan.planners.swarm import route_for
    from agplan.world import World
    from scipy import ndimage  # noqa: F401  (its import is start-up, not the transforms)
    out = {}
    t = time.perf_counter()
    world = World.load(path)
    out["load_s"] = time.perf_counter() - t
    t = time.perf_counter()
    _ = world.edt_grid, world.sdf_grid
    out["distance_transforms_s"] = time.perf_counter() - t
    sc = agplan.Scenario.from_points((start[0], start[1], float(world.height(*start)) + 15.0),
                                     (goal[0], goal[1], float(world.height(*goal)) + 15.0))
    t = time.perf_counter()
    route_for(world, sc)
    out["route_s"] = time.perf_counter() - t
    t = time.perf_counter()
    res = agplan.plan(sc, world, particles=60, iterations=20, seed=1, smooth=False, threads=1)
    out["plan_s"] = time.perf_counter() - t
    out["optimize_s"] = res.runtime_s["optimize"]
    out["feasible"] = bool(res.feasible)
    out["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="1000,2000,4000")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--measure", nargs=3, metavar=("NPZ", "START", "GOAL"), help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.measure:
        npz, s, g = a.measure
        print(json.dumps(measure(npz, json.loads(s), json.loads(g))))
        return 0
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in (int(v) for v in a.sizes.split(",")):
            path = Path(tmp) / f"world-{n}.npz"
            try:
                pts = make_world(n, path)
            except ValueError as e:   # refused up front, as agplan refuses such a DEM
                rows.append({"n": n, "cells": n * n, "error": str(e)})
                print(f"{n} x {n}: refused: {e}", file=sys.stderr)
                continue
            proc = subprocess.run([sys.executable, __file__, "--measure", str(path),
                                   json.dumps(pts["start"]), json.dumps(pts["goal"])],
                                  capture_output=True, text=True)
            if proc.returncode != 0:
                print(f"{n} x {n}: {proc.stderr.strip()[-800:]}", file=sys.stderr)
                rows.append({"n": n, "cells": n * n, "error": proc.stderr.strip().splitlines()[-1]})
                continue
            row = dict(json.loads(proc.stdout.strip().splitlines()[-1]), n=n, cells=n * n,
                       file_mib=path.stat().st_size / 2 ** 20)
            rows.append(row)
            print(f"{n} x {n}: {row}", file=sys.stderr, flush=True)
            path.unlink()
    ok = [r for r in rows if "error" not in r]
    print("| cells | world .npz MiB | load s | distance transforms s | route s | plan s "
          "(60 x 20) | peak RSS MiB | feasible |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        if "error" in r:
            print(f"| {r['n']} x {r['n']} | refused: {r['error']} |||||||")
            continue
        print(f"| {r['n']} x {r['n']} | {r['file_mib']:.0f} | {r['load_s']:.2f} | "
              f"{r['distance_transforms_s']:.2f} | {r['route_s']:.2f} | {r['plan_s']:.2f} | "
              f"{r['peak_rss_mib']:.0f} | {r['feasible']} |")
    if len(ok) >= 2:
        cells = [r["cells"] for r in ok]
        print("\ngrowth exponent in cells: " + ", ".join(
            f"{k} {fit_exponent(cells, np.maximum([r[k] for r in ok], 1e-6)):.2f}"
            for k in ("load_s", "distance_transforms_s", "route_s", "plan_s", "peak_rss_mib")))
        big = ok[-1]
        print(f"peak memory per cell at {big['n']} x {big['n']}: "
              f"{big['peak_rss_mib'] * 2 ** 20 / big['cells']:.0f} bytes")
    if a.json:
        a.json.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
