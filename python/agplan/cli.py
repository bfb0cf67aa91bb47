"""The `agplan` command line. Exit codes: 0 feasible, 2 bad input, 3 planned but
infeasible (or no plan), 130 interrupted."""
from __future__ import annotations

import argparse
import json
import sys

from . import planners
from pathlib import Path

EXIT_FEASIBLE, EXIT_BAD_INPUT, EXIT_INFEASIBLE, EXIT_INTERRUPTED = 0, 2, 3, 130


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse exits 2 already; keep the message short
        self.print_usage(sys.stderr)
        print(f"agplan: error: {message}", file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)


def _triple(text: str):
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y,Z, got {text!r}") from None
    if len(vals) != 3:
        raise argparse.ArgumentTypeError(f"expected X,Y,Z, got {text!r}")
    return tuple(vals)


def _pair(text: str):
    parts = text.split(",")
    if len(parts) == 2:
        try:
            return (float(parts[0]), float(parts[1]))
        except ValueError:
            pass
    raise argparse.ArgumentTypeError(f"expected LAT,LON, got {text!r}")


def _weights(text: str):
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected b1,b2,b3,b4,b5, got {text!r}") from None
    return vals


def _terrain_arguments(p) -> None:
    p.add_argument("--dem", type=Path, default=None, metavar="FILE",
                   help="plan on real terrain: an ESRI ASCII grid (.asc), a GeoTIFF (needs "
                        "agplan[geo]) or a world .npz, in a projected CRS in metres")
    p.add_argument("--nofly", type=Path, default=None, metavar="FILE.geojson",
                   help="no-fly polygons, in the DEM's CRS, or in the CRS the file names")
    p.add_argument("--max-slope", type=float, default=15.0, metavar="DEG",
                   help="--dem: drivable where the slope is below this (default 15)")
    p.add_argument("--road-mask", type=Path, default=None, metavar="FILE",
                   help="--dem: drivable only on roads: a raster on the DEM's grid (nonzero = "
                        "road) or GeoJSON lines (.geojson) buffered to --road-width")
    p.add_argument("--road-width", type=float, default=8.0, metavar="M",
                   help="--road-mask lines: road width in metres (default 8)")
    p.add_argument("--utm", type=float, default=None, metavar="CELL_M",
                   help="--dem in WGS84 degrees: resample it to CELL_M metres in its UTM zone")
    p.add_argument("--nodata", choices=["obstacle", "error"], default="obstacle",
                   help="--dem: nodata cells become obstacles (default) or are an error")


def _terrain_world(args):
    """The world --world, --dem and --nofly ask for; None for the built-in one as it is."""
    world = None
    if getattr(args, "world", None) is not None:
        if args.dem is not None:
            raise ValueError("--dem and --world exclude each other")
        from .world import World
        world = World.load(args.world)
        world.source = {"kind": "npz", "path": str(args.world.resolve())}
    if args.dem is not None:
        from .io import read_dem
        return read_dem(args.dem, max_slope_deg=args.max_slope, nodata=args.nodata,
                        road_mask=args.road_mask, nofly=args.nofly,
                        road_width_m=args.road_width, utm_cell=args.utm)
    if args.road_mask is not None:
        raise ValueError("--road-mask goes with --dem")
    if args.nofly is not None:
        from .io.nofly import read_nofly, with_nofly
        if world is None:
            world = _builtin_world()
        world = with_nofly(world, read_nofly(args.nofly, world.crs))
        # Only the file records these zones: a result must point to a saved world.
        world.source = {"kind": "user"}
    return world


def _builtin_world():
    from .world import paper_world
    world = paper_world()
    world.source = {"kind": "builtin", "name": "paper", "cell_size": float(world.cell_size)}
    return world


def _over_ground(world, point):
    """(x, y, Z over the ground at (x, y)) -> (x, y, absolute z)."""
    x, y, z = point
    return (x, y, float(world.height(x, y)) + z)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="agplan", description="Cooperative UAV-UGV trajectory planning in mountains.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    pl = sub.add_parser("plan", help="plan one scenario and write DIR/result.json, trajectory.csv")
    where = pl.add_mutually_exclusive_group()
    where.add_argument("--experiment", type=int, choices=[1, 2, 3, 4], help="the paper's Experiment N")
    where.add_argument("--start", type=_triple,
                       help="shared start X,Y,Z (with --goal); Z is the UAV's height over the "
                            "ground under the UGV, result files hold absolute z")
    pl.add_argument("--goal", type=_triple, help="shared goal X,Y,Z (with --start), Z as for --start")
    where.add_argument("--scenario", type=Path, default=None, metavar="FILE.yaml",
                       help="a scenario file (agplan scenario --save writes examples); flags "
                            "set to other than their defaults override its solver settings")
    from . import planners
    pl.add_argument("--planner", default="aiwpso", choices=planners.names(),
                    help="aiwpso (the paper's), pso (Experiment 5) or a baseline such as apso")
    pl.add_argument("--particles", type=int, default=planners.PSO_DEFAULTS.particles)
    pl.add_argument("--iterations", type=int, default=planners.PSO_DEFAULTS.iterations)
    pl.add_argument("--seed", type=int, default=None, help="default: a fresh one, recorded")
    pl.add_argument("--weights", type=_weights, default=None, help="b1,b2,b3,b4,b5 (sum 1)")
    pl.add_argument("--init", default="guided", choices=["guided", "random"],
                    help="guided (default): part of the swarm seeded from the road; random: the paper's")
    pl.add_argument("--encoding", choices=["tracker", "controls"], default=None,
                    help="what a swarm particle is (aiwpso, pso, and each of apso's segments): knots along the route turned "
                         "into controls by a tracker (default), or the paper's per-step controls")
    pl.add_argument("--threads", type=int, default=0, help="0 = all cores")
    pl.add_argument("--time-limit", type=float, default=None, help="seconds; best so far after it")
    pl.add_argument("--world", type=Path, default=None, help="a world .npz (default: built-in)")
    _terrain_arguments(pl)
    pl.add_argument("--no-lateral-limits", action="store_true",
                    help="drop agplan's lateral-acceleration and bank limits (the paper's exact model)")
    pl.add_argument("--no-smooth", action="store_true",
                    help="return the raw plan, without PCHIP smoothing (the paper's Experiment 6 ablation)")
    pl.add_argument("--polish", action="store_true",
                    help="polish the plan with IPOPT (needs agplan[nlp]); kept only if verified and cheaper")
    pl.add_argument("--polish-time-limit", type=float, default=None, metavar="SECONDS",
                    help="time budget of --polish (default 15 s)")
    pl.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                    help="a planner option, repeatable (e.g. velocity_clamp=0.001 for the "
                         "swarms, iterations=8000 for rrtstar)")
    pl.add_argument("--no-plots", action="store_true", help="do not draw the figures")
    pl.add_argument("--out", type=Path, required=True)
    pl.add_argument("--quiet", action="store_true")

    ve = sub.add_parser("verify", help="re-verify DIR/trajectory.csv from its states")
    ve.add_argument("dir", type=Path)
    ve.add_argument("--world", type=Path, default=None)

    po = sub.add_parser("plot", help="redraw the figures of DIR from its saved files")
    po.add_argument("dir", type=Path)

    wo = sub.add_parser("world", help="describe the built-in world or a DEM's, or save it")
    wo.add_argument("--save", type=Path, default=None, metavar="FILE.npz")
    wo.add_argument("--cell-size", type=float, default=2.0, help="of the built-in world")
    _terrain_arguments(wo)

    sc = sub.add_parser("scenario", help="write the paper's Experiment N as a scenario file")
    sc.add_argument("--experiment", type=int, choices=[1, 2, 3, 4], required=True)
    sc.add_argument("--save", type=Path, required=True, metavar="FILE.yaml")

    ex = sub.add_parser("export", help="write DIR's trajectories for other tools, inside DIR")
    ex.add_argument("dir", type=Path)
    ex.add_argument("--to", required=True, choices=["csv", "geojson", "qgc", "rosbag", "ompl-log"],
                    help="csv: uav.csv, ugv.csv; geojson: trajectory.geojson (+ .wgs84 when "
                         "georeferenced); qgc: uav.plan (QGroundControl); rosbag: rosbag/ (ROS 2, "
                         "nav_msgs/Path per vehicle, frame map); ompl-log: agplan.ompl.log of the "
                         "runs in DIR and its subdirectories (ompl_benchmark_statistics)")
    ex.add_argument("--origin", type=_pair, default=None, metavar="LAT,LON",
                    help="where x=0, y=0 of a world without a CRS lies (qgc, geojson)")
    ex.add_argument("--every", type=float, default=1.0, metavar="SECONDS",
                    help="qgc: one waypoint per this many seconds (and the last step)")
    return p


def _print_summary(res) -> None:
    o, m = res.objective, res.metrics
    rows = [
        ("planner / seed", f"{res.planner} / {res.seed}"),
        ("status / feasible", f"{res.status} / {res.feasible}"),
        ("F (Eq. 3)", f"{o['F']:.1f}"),
        ("F plain sum", f"{o['F_plain_sum']:.1f}"),
        ("F_UAV_H, F_UAV_E, F_UAV_D", f"{o['F_UAV_H']:.1f}, {o['F_UAV_E']:.1f}, {o['F_UAV_D']:.1f}"),
        ("F_UGV_E, F_UGV_D", f"{o['F_UGV_E']:.1f}, {o['F_UGV_D']:.1f}"),
        ("goal deviation UAV / UGV", f"{m['goal_deviation_uav_m']:.3f} m / {m['goal_deviation_ugv_m']:.3f} m"),
        ("max link", f"{m['max_link_m']:.2f} m"),
        ("min clearance UAV / UGV", f"{m['min_uav_clearance_m']:.2f} m / {m['min_ugv_clearance_m']:.2f} m"),
        ("smoothing", f"{res.smoothing.get('outcome')} ({res.smoothing.get('reason', '')})"),
    ]
    pol = res.extra.get("polish")
    if pol:
        rows.append(("polish", f"{'accepted' if pol['accepted'] else 'rejected'} ({pol['reason']}): "
                               f"F {pol.get('F_before', float('nan')):.1f} -> "
                               f"{pol.get('F_after', float('nan')):.1f}, "
                               f"{pol.get('iterations', 0)} IPOPT iterations, {pol['runtime_s']:.1f} s"))
    rows += [
        ("heading change UGV / UAV", f"{m['heading_change_ugv_rad']:.2f} rad / {m['heading_change_uav_rad']:.2f} rad"
         + (f" (raw {res.raw['metrics']['heading_change_ugv_rad']:.2f} / "
            f"{res.raw['metrics']['heading_change_uav_rad']:.2f})" if res.smoothing.get('returned') == 'smoothed' else "")),
        ("energy UAV (Eq. 7) / UGV (Eq. 12)", f"{m['uav_energy_J']:.4g} J / {m['ugv_energy_J']:.4g} J"),
        ("runtime optimize / total", f"{res.runtime_s['optimize']:.2f} s / {res.runtime_s['total']:.2f} s"),
    ]
    w = max(len(a) for a, _ in rows)
    for a, b in rows:
        print(f"  {a:<{w}}  {b}")
    for v in res.violations[:10]:
        print(f"  violation: {v.message}")


def _cmd_plan(args, scenario=None, world=None) -> int:
    if args.scenario is not None and scenario is None:
        return _plan_scenario(args)
    from .api import plan
    from .model.scenario import Scenario, Weights, experiment
    if args.experiment is None and args.start is None:
        args.experiment = 1
    if (args.start is None) != (args.goal is None):
        raise ValueError("--start and --goal go together")
    kw = {}
    if args.weights is not None:
        kw["weights"] = Weights.from_sequence(args.weights)
    if scenario is not None:
        sc = scenario.with_(**kw)
    elif args.start is not None:
        world = _terrain_world(args)
        if world is None:
            world = _builtin_world()
        sc = Scenario.from_points(_over_ground(world, args.start), _over_ground(world, args.goal),
                                  name="custom", **kw)
    else:
        world = _terrain_world(args)
        sc = experiment(args.experiment, **kw)
    options = {}
    for item in args.option:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--option must be KEY=VALUE, got {item!r}")
        try:
            options[key] = int(text) if text.strip().lstrip("+-").isdigit() else float(text)
        except ValueError:
            raise ValueError(f"--option {key}: value must be a number, got {text!r}") from None
    if args.encoding is not None:
        options["encoding"] = args.encoding
    res = plan(sc, world, planner=args.planner, particles=args.particles,
               iterations=args.iterations, seed=args.seed, init=args.init, threads=args.threads,
               time_limit_s=args.time_limit, lateral_limits=not args.no_lateral_limits,
               progress=None if not args.quiet else False, smooth=not args.no_smooth,
               options=options, polish=args.polish, polish_time_limit_s=args.polish_time_limit)
    res.save(args.out)
    if not args.no_plots:
        try:
            from .report.plots import plot_run
        except ImportError:
            plot_run = None
        if plot_run is not None:
            plot_run(args.out)
    if not args.quiet:
        print(f"agplan plan -> {args.out}")
        _print_summary(res)
    if res.status == "interrupted":
        return EXIT_INTERRUPTED
    return EXIT_FEASIBLE if res.feasible else EXIT_INFEASIBLE


def _cmd_verify(args) -> int:
    from .report.results import load_result, load_world_for, scenario_from_dict
    from .check.verify import verify
    from .world import World
    doc, uav, ugv = load_result(args.dir)
    world = World.load(args.world) if args.world else load_world_for(doc)
    sc = scenario_from_dict(doc["scenario"])
    lateral = doc.get("settings", {}).get("lateral_limits", True)
    violations = verify(world, sc, uav, ugv, lateral_limits=lateral)
    if violations:
        print(f"{args.dir}: INFEASIBLE, {len(violations)} violation(s)")
        for v in violations:
            print(f"  {v.message}")
        return EXIT_INFEASIBLE
    print(f"{args.dir}: feasible ({uav.shape[0] - 1} steps checked, with the segments between them)")
    return EXIT_FEASIBLE


def _cmd_plot(args) -> int:
    from .report.plots import plot_run
    for path in plot_run(args.dir):
        print(path)
    return 0


def _cmd_world(args) -> int:
    w = _terrain_world(args)
    if w is None:
        from .world import paper_world
        w = paper_world(cell_size=args.cell_size)
    if args.save is not None:
        w.save(args.save)
        print(f"saved {args.save}")
    xmin, xmax, ymin, ymax = w.bounds
    print(json.dumps({"rows": int(w.elevation.shape[0]), "cols": int(w.elevation.shape[1]),
                      "cell_size": w.cell_size, "x": [xmin, xmax], "y": [ymin, ymax],
                      "elevation_max_m": float(w.elevation.max()),
                      "drivable_fraction": float(w.drivable.mean()),
                      "nofly_zones": len(w.nofly)}, indent=2))
    return 0


def _plan_scenario(args) -> int:
    """`agplan plan --scenario FILE`: the file's settings, unless a flag says otherwise."""
    from .io.scenario_file import load_scenario
    if args.world is not None or args.dem is not None or args.nofly is not None:
        raise ValueError("--scenario names its world: drop --world, --dem and --nofly")
    sc, world, solver, seed = load_scenario(args.scenario)
    defaults = build_parser().parse_args(["plan", "--out", "-"])
    flags = {"planner": "planner", "particles": "particles", "iterations": "iterations",
             "init": "init", "encoding": "encoding", "threads": "threads",
             "time_limit_s": "time_limit"}
    for key, flag in flags.items():
        if key in solver and getattr(args, flag) == getattr(defaults, flag):
            setattr(args, flag, solver[key])
    if args.seed is None:
        args.seed = seed
    if solver.get("lateral_limits") is False:
        args.no_lateral_limits = True
    if solver.get("smooth") is False:
        args.no_smooth = True
    for key, value in (solver.get("options") or {}).items():
        if not any(o.partition("=")[0] == key for o in args.option):
            args.option.append(f"{key}={value}")
    return _cmd_plan(args, scenario=sc, world=world)


def _cmd_scenario(args) -> int:
    from .io.scenario_file import save_scenario, scenario_document
    save_scenario(scenario_document(args.experiment), args.save)
    print(f"saved {args.save}")
    return 0


def _cmd_export(args) -> int:
    from .io.export import export
    for path in export(args.dir, args.to, origin=args.origin, every_s=args.every):
        print(path)
    return 0


def main(argv=None) -> int:
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as e:  # argparse: --help exits 0, a usage error 2
        return int(e.code or 0)
    try:
        if args.command == "plan":
            return _cmd_plan(args)
        if args.command == "verify":
            return _cmd_verify(args)
        if args.command == "plot":
            return _cmd_plot(args)
        if args.command == "export":
            return _cmd_export(args)
        if args.command == "scenario":
            return _cmd_scenario(args)
        return _cmd_world(args)
    except ValueError as e:
        print(f"agplan: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (FileNotFoundError, KeyError) as e:
        print(f"agplan: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("agplan: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
