"""Plan across real terrain: the Jacksboro fault DEM that matplotlib ships.

The DEM is geographic (3 arc-seconds: about 74.5 m east-west, 92.6 m north-south), so a
4 km x 4 km window of its western mountains is resampled bilinearly onto a 10 m grid in
UTM zone 16N (agplan.io.terrain.to_utm). Drivable is where the slope is below 15 degrees:
the valley floors. Start and goal are snapped to cells of one connected valley network,
about 1.2 km apart along the valley floor, and planned with agplan.plan (the default swarm
planner with the tracker encoding, a reduced budget).

Run:  python examples/jacksboro.py [--out DIR] [--particles N] [--iterations N] [--seed S]
The run directory holds result.json, trajectory.csv, world.npz and the figures;
`agplan verify DIR` checks it again.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from matplotlib import cbook
from scipy import ndimage

import agplan
from agplan.io.terrain import DEFAULT_MAX_SLOPE_DEG, terrain_world, to_utm
from agplan.world import road_path

EPSG = 32616                                  # UTM zone 16N holds the whole DEM
WINDOW = (736000.0, 4044000.0, 4000.0)        # south-west corner (easting, northing), side, m
CELL = 10.0                                   # m; the source cells are 75-93 m
# Wanted start and goal (UTM) on the floor of the main valley, about 1.2 km apart along it;
# each is snapped to the nearest cell with room for the UGV, in one connected network.
WANT_START, WANT_GOAL = (737300.0, 4047400.0), (738020.0, 4046670.0)
HEIGHT_OVER_GROUND = 15.0                     # UAV above the ground under the UGV, m


def jacksboro_lonlat():
    """The sample DEM as (elevation, lon of the columns, lat of the rows, north first)."""
    d = cbook.get_sample_data("jacksboro_fault_dem.npz")
    elev = np.asarray(d["elevation"], dtype=float)
    # xmin..xmax and ymin..ymax are the outer cell edges; this file's ymin is its north edge.
    lon = float(d["xmin"]) + (np.arange(elev.shape[1]) + 0.5) * float(d["dx"])
    lat = float(d["ymin"]) - (np.arange(elev.shape[0]) + 0.5) * float(d["dy"])
    return elev, lon, lat


def window_world(max_slope_deg: float = DEFAULT_MAX_SLOPE_DEG):
    """The metric world on WINDOW: the source cells around it resampled to CELL metres."""
    from pyproj import Transformer
    elev, lon, lat = jacksboro_lonlat()
    x0, y0, size = WINDOW
    inv = Transformer.from_crs(f"EPSG:{EPSG}", "EPSG:4326", always_xy=True)
    lo, la = inv.transform([x0, x0 + size, x0, x0 + size], [y0, y0, y0 + size, y0 + size])
    # A margin of source cells so that the whole window lies inside the interpolant.
    pad_x, pad_y = 3 * abs(lon[1] - lon[0]), 3 * abs(lat[1] - lat[0])
    cols = np.where((lon >= min(lo) - pad_x) & (lon <= max(lo) + pad_x))[0]
    rows = np.where((lat >= min(la) - pad_y) & (lat <= max(la) + pad_y))[0]
    terrain = to_utm(elev[np.ix_(rows, cols)], lon[cols], lat[rows], CELL, epsg=EPSG)
    return terrain_world(terrain, max_slope_deg=max_slope_deg)


def snap(world, want, clearance: float, network=None):
    """The cell centre nearest to `want` among the cells whose EDT is at least `clearance`
    (where the route planner can start), and the label grid of their connected networks;
    with `network` (a label and the grid) only cells of that network count."""
    ok = world.edt_grid >= clearance
    if network is None:
        lab, _ = ndimage.label(ok, structure=np.ones((3, 3), bool))
        keep = ok
    else:
        keep = network[1] == network[0]
        lab = network[1]
    X, Y = world.cell_centres()
    d2 = np.where(keep, (X - want[0]) ** 2 + (Y - want[1]) ** 2, np.inf)
    if not np.isfinite(d2).any():
        raise SystemExit("no drivable cell has the clearance the route needs")
    r, c = np.unravel_index(np.argmin(d2), d2.shape)
    return (float(X[r, c]), float(Y[r, c])), (int(lab[r, c]), lab)


def overview(world, res, route, out: Path) -> Path:
    """The whole window: elevation, drivable valleys, the route and both trajectories."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LightSource
    xmin, xmax, ymin, ymax = world.bounds
    ext = [xmin - CELL / 2, xmax + CELL / 2, ymin - CELL / 2, ymax + CELL / 2]
    fig, ax = plt.subplots(1, 2, figsize=(14, 6.5))
    shade = LightSource(azdeg=315, altdeg=45).shade(
        world.elevation[::-1], cmap=plt.get_cmap("terrain"), vert_exag=2, dx=CELL, dy=CELL,
        blend_mode="soft")
    ax[0].imshow(shade, extent=ext)
    ax[0].contour(*world.cell_centres(), world.drivable, levels=[0.5], colors="k",
                  linewidths=0.4)
    ax[0].plot(route[:, 0], route[:, 1], "w--", lw=1, label="road-graph route")
    ax[0].plot(res.ugv[:, 0], res.ugv[:, 1], "r-", lw=1.5, label="UGV")
    ax[0].plot(res.uav[:, 0], res.uav[:, 1], "b-", lw=1, label="UAV")
    ax[0].set_title(f"Jacksboro DEM, UTM 16N, {CELL:g} m cells; black: slope {DEFAULT_MAX_SLOPE_DEG:g}° edge")
    ax[0].legend(loc="lower left")
    ax[0].set_xlabel("easting (m)")
    ax[0].set_ylabel("northing (m)")
    t = res.t
    ground = world.height(res.ugv[:, 0], res.ugv[:, 1])
    ax[1].plot(t, res.uav[:, 2], "b-", label="UAV z")
    ax[1].plot(t, ground, "r-", label="ground under the UGV")
    ax[1].plot(t, world.height(res.uav[:, 0], res.uav[:, 1]), "k:", label="ground under the UAV")
    ax[1].fill_between(t, ground + res.scenario.limits.h_min_m, ground + res.scenario.limits.h_max_m,
                       color="b", alpha=0.1, label="UAV band")
    ax[1].set_xlabel("t (s)")
    ax[1].set_ylabel("elevation (m)")
    ax[1].legend()
    fig.tight_layout()
    path = out / "jacksboro_overview.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("out/jacksboro"))
    p.add_argument("--particles", type=int, default=100)
    p.add_argument("--iterations", type=int, default=100)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--no-figures", action="store_true")
    args = p.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    world = window_world()
    # The result names the world file saved beside it (after the result: a result goes
    # into a new, empty or earlier-result folder), so `agplan verify` and the figures
    # read it back.
    world_file = args.out / "world.npz"
    world.source = {"kind": "npz", "path": str(world_file.resolve())}

    limits = agplan.Limits()
    # The route planner starts on cells with EDT >= clearance + 1.5 m; asking for a cell
    # whose four side neighbours are drivable too (EDT >= sqrt(2) cells) keeps start and
    # goal off the valley edge.
    room = max(limits.ugv_clearance_m + 1.5, 1.4 * CELL)
    start, network = snap(world, WANT_START, room)
    goal, _ = snap(world, WANT_GOAL, room, network)
    route = road_path(world, start, goal, clearance=limits.ugv_clearance_m)
    length = float(np.sum(np.hypot(*np.diff(route, axis=0).T)))
    z = [float(world.height(*q)) + HEIGHT_OVER_GROUND for q in (start, goal)]
    sc = agplan.Scenario.from_points((*start, z[0]), (*goal, z[1]), name="jacksboro")
    res = agplan.plan(sc, world, particles=args.particles, iterations=args.iterations,
                      seed=args.seed, progress=False)
    res.save(args.out, force=True)   # this example's folder: a re-run replaces it
    world.save(world_file)
    violations = agplan.verify(world, res.scenario, res.uav, res.ugv)

    figures = []
    if not args.no_figures:
        from agplan.report.plots import plot_run
        figures = [overview(world, res, route, args.out)] + plot_run(args.out, html=False)
    m, o = res.metrics, res.objective
    summary = {
        "world": {"shape": list(world.shape), "cell_size_m": CELL, "epsg": EPSG,
                  "drivable_fraction": float(world.drivable.mean()),
                  "elevation_m": [float(world.elevation.min()), float(world.elevation.max())]},
        "start": list(sc.start_uav), "goal": list(sc.goal_uav), "route_length_m": length,
        "feasible": res.feasible, "verify_violations": len(violations), "status": res.status,
        "F": o["F"], "F_plain_sum": o["F_plain_sum"],
        "goal_deviation_ugv_m": m["goal_deviation_ugv_m"],
        "goal_deviation_uav_m": m["goal_deviation_uav_m"],
        "arrival_time_ugv_s": m.get("arrival_time_ugv_s"), "max_link_m": m["max_link_m"],
        "min_ugv_clearance_m": m["min_ugv_clearance_m"],
        "min_uav_clearance_m": m["min_uav_clearance_m"],
        "runtime_s": res.runtime_s["total"], "figures": [str(f) for f in figures],
    }
    (args.out / "jacksboro.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(json.dumps(summary, indent=2))
    return 0 if res.feasible and not violations else 3


if __name__ == "__main__":
    raise SystemExit(main())
