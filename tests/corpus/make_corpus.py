"""Rebuild the fuzzing seed corpus in this folder (python tests/corpus/make_corpus.py).

The files are small on purpose: a fuzzer mutates them byte by byte."""
from pathlib import Path

import numpy as np

import agplan
from agplan.world import World, circle

HERE = Path(__file__).resolve().parent


def small_world() -> World:
    """24 x 40 cells of 2 m: a 16 m road along x, hills beside it, one no-fly circle."""
    rows, cols = 24, 40
    y = np.arange(rows)[:, None] * 2.0
    x = np.arange(cols)[None, :] * 2.0
    off = np.abs(y - 22.0)
    road = (off <= 8.0) & np.ones_like(x, dtype=bool)
    elev = np.where(road, 0.0, 0.05 * (off - 8.0) ** 2) + 0.0 * x
    return World(elev, road, 2.0, (0.0, 0.0), [circle(60.0, 40.0, 4.0, n=8)])


def main() -> None:
    (HERE / "worlds").mkdir(exist_ok=True)
    w = small_world()
    w.save(HERE / "worlds" / "small.npz")
    World(w.elevation, w.drivable, w.cell_size, w.origin, []).save(HERE / "worlds" / "no_zones.npz")
    sc = agplan.Scenario.from_points((6.0, 22.0, 15.0), (30.0, 22.0, 15.0), N=20, name="corpus")
    res = agplan.plan(sc, w, particles=8, iterations=2, seed=1, progress=False)
    res.save(HERE / "results" / "short", force=True)


if __name__ == "__main__":
    main()
