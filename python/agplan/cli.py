"""The `agplan` command line. Exit codes: 0 feasible, 2 bad input, 3 planned but
infeasible (or no plan), 130 interrupted."""
from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import time
from pathlib import Path

EXIT_FEASIBLE, EXIT_BAD_INPUT, EXIT_INFEASIBLE, EXIT_INTERRUPTED = 0, 2, 3, 130
EXIT_JOBS_FAILED = 1   # reproduce: some jobs raised; the report has the rest

# How many violations the plan summary prints (`agplan verify DIR` prints them all).
SUMMARY_VIOLATIONS = 10

Z_HELP = ("Z of --start and --goal is the UAV's height over the ground under the UGV, "
          "10-35 m (and 2 m over the terrain below the UAV); result files and Python's "
          "Scenario hold absolute z; `agplan world --nearest X,Y` prints a valid road point")


class _Parser(argparse.ArgumentParser):
    def parse_known_args(self, args=None, namespace=None):
        self._argv = list(sys.argv[1:] if args is None else args)
        return super().parse_known_args(args, namespace)

    def error(self, message):  # argparse exits 2 already; keep the message short
        self.print_usage(sys.stderr)
        print(f"agplan: error: {message}{self._did_you_mean(message)}", file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)

    def _did_you_mean(self, message: str) -> str:
        """'; did you mean --particles?' for an unknown flag close to one the command has."""
        import difflib
        prefix = "unrecognized arguments: "
        if not message.startswith(prefix):
            return ""
        parser = self
        for action in self._actions:   # the subcommand's parser, when one was named
            if isinstance(action, argparse._SubParsersAction):
                named = [a for a in getattr(self, "_argv", []) if a in action.choices]
                if named:
                    parser = action.choices[named[0]]
        known = [o for a in parser._actions for o in a.option_strings if o.startswith("--")]
        hints = []
        for word in message[len(prefix):].split():
            flag = word.split("=", 1)[0]
            close = difflib.get_close_matches(flag, known, n=1, cutoff=0.75) if flag.startswith("-") else []
            if close:
                hints.append(f"{flag}: did you mean {close[0]}?")
        return "; " + "; ".join(hints) if hints else ""


def _numbers(text: str, n: int, what: str):
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
    if n and len(vals) != n:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
    names = what.split(",")
    for i, v in enumerate(vals):
        if not math.isfinite(v):
            field = names[i] if len(names) == len(vals) else f"value {i + 1}"
            raise argparse.ArgumentTypeError(f"{field} must be a finite number, got {text!r}")
    return tuple(vals)


def _triple(text: str):
    return _numbers(text, 3, "X,Y,Z")


def _xy(text: str):
    return _numbers(text, 2, "X,Y")


def _pair(text: str):
    parts = text.split(",")
    if len(parts) == 2:
        try:
            return (float(parts[0]), float(parts[1]))
        except ValueError:
            pass
    raise argparse.ArgumentTypeError(f"expected LAT,LON, got {text!r}")


def _weights(text: str):
    return list(_numbers(text, 0, "b1,b2,b3,b4,b5"))


# plan flags that only some planners read, and the run setting behind each
# (planners.RUN_SETTINGS); their defaults apply when the flag is not given.
_PLANNER_FLAGS = {"particles": ("--particles", None), "iterations": ("--iterations", None),
                  "init": ("--init", "guided"), "threads": ("--threads", 0),
                  "time_limit": ("--time-limit", None)}
_SETTING_OF_FLAG = {"particles": "particles", "iterations": "iterations", "init": "init",
                    "threads": "threads", "time_limit": "time_limit_s"}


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
        world = _load_world(args.world)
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


def _process_age_s() -> float:
    """Seconds since this process started (Linux: /proc), 0.0 where that is not known:
    the start-up phase of runtime_s, the interpreter and the imports."""
    try:
        with open("/proc/self/stat") as f:
            started = int(f.read().rsplit(")", 1)[1].split()[19]) / os.sysconf("SC_CLK_TCK")
        with open("/proc/uptime") as f:
            return max(0.0, float(f.read().split()[0]) - started)
    except (OSError, ValueError, IndexError):
        return 0.0


def _builtin_world():
    from .world import paper_world
    world = paper_world()
    world.source = {"kind": "builtin", "name": "paper", "cell_size": float(world.cell_size)}
    return world


def _over_ground(world, point, flag: str):
    """(x, y, Z over the ground at (x, y)) -> (x, y, absolute z); a point off the map is
    refused before the ground under it is looked up (outside, it would be extrapolated)."""
    from .model.validation import check_on_map, fmt_m
    x, y, z = point
    check_on_map(world, (x, y), f"{flag} {','.join(fmt_m(v) for v in point)}:")
    return (x, y, float(world.height(x, y)) + z)


def build_parser() -> argparse.ArgumentParser:
    from . import planners
    p = _Parser(prog="agplan", description="Cooperative UAV-UGV trajectory planning in mountains.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    pl = sub.add_parser("plan", help="plan one scenario and write DIR/result.json, trajectory.csv",
                        epilog=Z_HELP + ".")
    where = pl.add_mutually_exclusive_group()
    where.add_argument("--experiment", type=int, choices=[1, 2, 3, 4], help="the paper's Experiment N")
    where.add_argument("--start", type=_triple,
                       help="shared start X,Y,Z of both vehicles (with --goal); Z is the UAV's "
                            "height over the ground under the UGV (10-35 m), result files hold "
                            "absolute z")
    pl.add_argument("--goal", type=_triple, help="shared goal X,Y,Z (with --start), Z as for --start")
    where.add_argument("--scenario", type=Path, default=None, metavar="FILE.yaml",
                       help="a scenario file (agplan scenario --save writes examples); flags "
                            "set to other than their defaults override its solver settings")
    pl.add_argument("--planner", default="aiwpso", metavar="NAME",
                    help=f"one of {', '.join(planners.names())}: aiwpso (the paper's, default), "
                         f"pso (Experiment 5) or a baseline")
    pl.add_argument("--particles", type=int, default=None,
                    help=f"swarm size (default {planners.PSO_DEFAULTS.particles}; swarm planners)")
    pl.add_argument("--iterations", type=int, default=None,
                    help=f"iterations (default {planners.PSO_DEFAULTS.iterations}; swarm planners)")
    pl.add_argument("--seed", type=int, default=None, help="default: a fresh one, recorded")
    pl.add_argument("--weights", type=_weights, default=None, help="b1,b2,b3,b4,b5 (sum 1)")
    pl.add_argument("--init", default=None, choices=["guided", "random"],
                    help="guided (default): part of the swarm seeded from the road; random: the paper's")
    pl.add_argument("--encoding", choices=["tracker", "controls"], default=None,
                    help="what a swarm particle is (aiwpso, pso, and each of apso's segments): knots along the route turned "
                         "into controls by a tracker (default), or the paper's per-step controls")
    pl.add_argument("--threads", type=int, default=None, help="0 = all cores (default; swarm planners)")
    pl.add_argument("--time-limit", type=float, default=None, help="seconds; best so far after it")
    pl.add_argument("--world", type=Path, default=None, help="a world .npz (default: built-in)")
    _terrain_arguments(pl)
    pl.add_argument("--no-lateral-limits", action="store_true",
                    help="drop agplan's lateral-acceleration and bank limits (the paper's exact model)")
    pl.add_argument("--no-smooth", action="store_true",
                    help="return the raw plan, unsmoothed (the paper's Experiment 6 ablation; "
                         "smoothing is PCHIP, or the path smoothing for the tracker encoding)")
    pl.add_argument("--polish", action="store_true",
                    help="polish the plan with IPOPT (needs agplan[nlp]); kept only if verified and cheaper")
    pl.add_argument("--polish-time-limit", type=float, default=None, metavar="SECONDS",
                    help="time budget of --polish (default 8 s)")
    pl.add_argument("--no-classes", action="store_true",
                    help="plan the scenario's one route, not its route classes (aiwpso, pso: "
                         "each road path and each side of every no-fly zone within reach)")
    pl.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="plan the route classes on this Dask scheduler (tcp://host:8786; "
                         "needs agplan[dask])")
    pl.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                    help="a planner option, repeatable (e.g. velocity_clamp=0.001 for the "
                         "swarms, iterations=8000 for rrtstar)")
    pl.add_argument("--no-plots", "--no-figures", dest="no_plots", action="store_true",
                    help="do not draw the figures")
    pl.add_argument("--no-view", action="store_true",
                    help="do not write the interactive page DIR/view.html (agplan view)")
    pl.add_argument("--out", type=Path, required=True,
                    help="result folder: new, empty, or (with --force) an earlier result")
    pl.add_argument("--force", action="store_true", help="replace an earlier result in --out")
    pl.add_argument("--quiet", action="store_true")
    pl.add_argument("--verbose", action="store_true",
                    help="print each phase (world, seeding, optimising, smoothing, ...) as it starts")

    si = sub.add_parser("simulate", help="plan, then execute the plan step by step and replan "
                        "at each event of an events file; write DIR/result.json (the executed "
                        "trajectory), trajectory.csv and plans/K",
                        epilog="Exit codes: 0 the executed trajectory is feasible, 3 it is not or "
                               "a replan had to stop the vehicles safely (status no_solution), "
                               "2 bad input, 130 interrupted.")
    swhere = si.add_mutually_exclusive_group()
    swhere.add_argument("--scenario", type=Path, default=None, metavar="FILE.yaml",
                        help="a scenario file (a pair's)")
    swhere.add_argument("--experiment", type=int, choices=[1, 2, 3, 4],
                        help="the paper's Experiment N (default 1)")
    si.add_argument("--events", type=Path, required=True, metavar="EVENTS.yaml",
                    help="what becomes known when: nofly, block and delay events")
    si.add_argument("--out", type=Path, required=True, metavar="DIR")
    si.add_argument("--replan-budget", type=float, default=None, metavar="S",
                    help="wall seconds for each replan (default 0.2)")
    si.add_argument("--replan-particles", type=int, default=None, metavar="N",
                    help="the swarm of a replan (default 40)")
    si.add_argument("--particles", type=int, default=None, help="the first plan's swarm")
    si.add_argument("--iterations", type=int, default=None, help="the first plan's iterations")
    si.add_argument("--seed", type=int, default=None, help="default: a fresh one, recorded")
    si.add_argument("--no-plots", "--no-figures", dest="no_plots", action="store_true",
                    help="write no figures")
    si.add_argument("--no-view", action="store_true",
                    help="do not write DIR/view.html (agplan view DIR writes it later)")
    si.add_argument("--force", action="store_true", help="replace an earlier result in --out")
    si.add_argument("--quiet", action="store_true")

    ve = sub.add_parser("verify", help="re-verify DIR/trajectory.csv from its states")
    ve.add_argument("dir", type=Path)
    ve.add_argument("--world", type=Path, default=None,
                    help="the world .npz the run was planned on (default: the one result.json names)")

    po = sub.add_parser("plot", help="redraw the figures of DIR from its saved files")
    po.add_argument("dir", type=Path)
    po.add_argument("--world", type=Path, default=None,
                    help="the world .npz the run was planned on (default: the one result.json names)")

    vw = sub.add_parser("view", help="write DIR/view.html: one self-contained interactive page "
                        "(3-D scene, time control, time series, the verifier's verdict)")
    vw.add_argument("dir", type=Path)
    vw.add_argument("--out", type=Path, default=None, metavar="FILE",
                    help="write the page here instead of DIR/view.html")
    vw.add_argument("--world", type=Path, default=None,
                    help="the world .npz the run was planned on (default: the one result.json names)")

    wo = sub.add_parser("world", help="describe the built-in world, a world .npz or a DEM's, "
                        "or save it", epilog=Z_HELP + ".")
    wo.add_argument("--world", type=Path, default=None, help="describe this world .npz instead")
    wo.add_argument("--save", type=Path, default=None, metavar="FILE.npz")
    wo.add_argument("--cell-size", type=float, default=2.0, help="of the built-in world")
    _terrain_arguments(wo)
    wo.add_argument("--info", action="store_true",
                    help="print the map's bounds, heights and the experiments' points in words")
    wo.add_argument("--nearest", type=_xy, default=None, metavar="X,Y",
                    help="print the valid road point nearest to X,Y and the Z range over it")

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
    ex.add_argument("--force", action="store_true",
                    help="replace the format's files of an earlier export in DIR")

    rp = sub.add_parser("reproduce", help="run every experiment of the paper's Section 5 and "
                        "write DIR/report.md with its tables (CSV) and figures (PNG)")
    rp.add_argument("--out", type=Path, required=True,
                    help="report folder: new, empty, or an earlier reproduce's (resumed)")
    rp.add_argument("--seeds", default=None, metavar="K",
                    help="seeds 1..K per configuration (default 5; 2 with --quick)")
    rp.add_argument("--quick", action="store_true",
                    help="small swarms and iteration caps: the whole report in minutes")
    rp.add_argument("--only", default=None, metavar="NAMES",
                    help="comma list of parts: exp1..exp7, rrtstar, ipopt, sensitivity, pareto "
                         "(default: all)")
    rp.add_argument("--workers", default="1", metavar="W",
                    help="local worker processes (default 1); each job gets cores/W threads")
    rp.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="run the jobs on this Dask scheduler (tcp://host:8786; needs agplan[dask])")
    rp.add_argument("--no-figures", action="store_true", help="tables only")
    return p


def _positive_int(flag: str, text: str) -> int:
    from .model.fields import checked
    try:
        value = int(text)
    except (TypeError, ValueError):
        value = text     # refused as not an integer, in the scheme's words
    return checked(flag, value, "integer", minimum=1)


def _cmd_reproduce(args) -> int:
    import logging
    from . import reproduce as rp
    k = args.seeds if args.seeds is not None else ("2" if args.quick else "5")
    seeds = list(range(1, _positive_int("--seeds", k) + 1))
    workers = _positive_int("--workers", args.workers)
    only = None
    if args.only is not None:
        only = rp.check_parts([s.strip() for s in args.only.split(",") if s.strip()])
    rp.check_out(args.out)

    class _Handler(logging.Handler):
        def emit(self, record):
            from tqdm import tqdm
            tqdm.write(self.format(record), file=sys.stderr)

    log = logging.getLogger("agplan.reproduce")
    handler = _Handler()
    handler.setFormatter(logging.Formatter("%(asctime)s %(message)s", "%H:%M:%S"))
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    log.propagate = False
    stop = {"signal": None}

    def on_signal(signum, frame):
        stop["signal"] = signum

    old = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        report = rp.reproduce(args.out, seeds=seeds, quick=args.quick, only=only, workers=workers,
                              scheduler=args.scheduler, figures=not args.no_figures,
                              stop_requested=lambda: stop["signal"] is not None)
    except rp.Interrupted:
        report = None
    except rp.JobsFailed as e:
        report = e
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)
        log.removeHandler(handler)
    # A Ctrl-C that came after the last poll (while the report was built or the pool shut
    # down) only set the flag: it is still an interruption.
    if report is None or stop["signal"] is not None:
        print(f"agplan: interrupted; the finished jobs are in {args.out}/runs, and the same "
              f"command resumes", file=sys.stderr)
        return EXIT_INTERRUPTED
    if isinstance(report, rp.JobsFailed):
        print(report.report)
        print(f"agplan: {report}; {report.report} lists them, and the same command plans "
              f"them again", file=sys.stderr)
        return EXIT_JOBS_FAILED
    print(report)
    return EXIT_FEASIBLE


def _load_world(path: Path, flag: str = "--world"):
    from .world import World
    try:
        return World.load(path)
    except (OSError, ValueError) as e:
        # World.load's messages start with the path; say which flag gave it.
        text = str(e)
        text = text[len(str(path)):].lstrip(": ") if text.startswith(str(path)) else text
        raise ValueError(f"{flag} {path}: {text}") from None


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
    alts = res.extra.get("alternatives") or []
    if len(alts) > 1:
        chosen = next((a for a in alts if a["chosen"]), alts[0])
        rows.append(("route classes", f"{len(alts)}, chose {chosen['class']}"))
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
    for v in res.violations[:SUMMARY_VIOLATIONS]:
        print(f"  violation: {v.message}")
    more = len(res.violations) - SUMMARY_VIOLATIONS
    if more > 0:
        print(f"  ... and {more} more violation(s); `agplan verify DIR` lists them all")


def _check_planner_flags(args) -> dict:
    """The run settings for plan(): the flags given, refused where the planner does not
    read them, defaults for the rest."""
    from . import planners
    try:
        used = planners.settings_of(args.planner)
    except ValueError as e:
        raise ValueError(f"--planner {args.planner}: {e}") from None
    given = [flag for flag in _PLANNER_FLAGS if getattr(args, flag) is not None]
    wrong = [f for f in given if _SETTING_OF_FLAG[f] not in used]
    if wrong:
        flags = ", ".join(_PLANNER_FLAGS[f][0] for f in wrong)
        takes = ", ".join(_PLANNER_FLAGS[f][0] for f in _PLANNER_FLAGS if _SETTING_OF_FLAG[f] in used)
        raise ValueError(f"{flags} do(es) not apply to --planner {args.planner} (it reads "
                         f"{takes or 'none of the swarm flags'}, --seed and --option KEY=VALUE)")
    run = {_SETTING_OF_FLAG[f]: (default if getattr(args, f) is None else getattr(args, f))
           for f, (_, default) in _PLANNER_FLAGS.items()}
    return run   # particles and iterations not given: plan()'s defaults


def _classes_flags(args, options):
    """plan()'s `classes` from --no-classes and --scheduler (refused together, and where
    the planner or its encoding plans no classes)."""
    from .planners.classes import CLASS_PLANNERS, ClassSearch
    if args.scheduler is None:
        return False if args.no_classes else None
    if args.no_classes:
        raise ValueError("--scheduler plans the route classes: drop --no-classes")
    if args.planner not in CLASS_PLANNERS or options.get("encoding", "tracker") != "tracker":
        raise ValueError(f"--scheduler {args.scheduler}: --planner {args.planner} with the "
                         f"{options.get('encoding', 'tracker')} encoding plans no route classes "
                         f"(only {', '.join(CLASS_PLANNERS)} with the tracker encoding)")
    return ClassSearch(scheduler=args.scheduler)


def _parse_options(items) -> dict:
    options = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--option must be KEY=VALUE, got {item!r}")
        try:
            options[key] = int(text) if text.strip().lstrip("+-").isdigit() else float(text)
        except ValueError:
            raise ValueError(f"--option {key}: value must be a number, got {text!r}") from None
    return options


def _cmd_plan(args, token, scenario=None, world=None, t_origin=None, world_s=0.0,
              startup_s=None) -> int:
    # t_origin: when the process started (as perf_counter() reads), or when main() was
    # called from Python; start-up is everything before this point (the interpreter, the
    # imports, the parser), and runtime_s.total counts from t_origin.
    t_origin = time.perf_counter() if t_origin is None else t_origin
    if startup_s is None:   # once: a scenario file comes back here after loading its world
        startup_s = time.perf_counter() - t_origin
    if args.scenario is not None and scenario is None:
        return _plan_scenario(args, token, t_origin, startup_s)
    from .report.results import write_result_files
    return _plan_into_out(args, token,
                          lambda: _plan_request(args, token, scenario, world, world_s),
                          write_result_files, _print_summary, t_origin=t_origin,
                          startup_s=startup_s)


def _plan_into_out(args, token, make, write, summary, *, t_origin, startup_s,
                   fleet: bool = False) -> int:
    """Plan (make() -> the result, its world, the seconds spent on the world) and write the
    run into --out atomically (write(res, folder)), then draw its figures (a fleet's with
    `fleet`), print its summary; the exit code of its verdict. runtime_s gains the
    command's own phases: startup, world, write, figures, view, total."""
    import contextlib
    import shutil
    from .model.status import Status
    from .report.results import (figure_folder, folder_id, kept_entries, result_dir,
                                 update_runtime)
    # A pair's figures are drawn by a process forked when the optimisation ends: it
    # imports matplotlib meanwhile, while this one verifies, smooths and writes the plan.
    worker = None
    if not (fleet or args.no_plots):
        worker = _FigureWorker.hooked(token)
    with contextlib.ExitStack() as cleanup:
        # Everything the run needs is checked before it starts: a bad --out found after
        # minutes of planning would lose them. The hidden folder the result is written
        # into is made now, so a place that cannot be written to is found now too.
        with result_dir(args.out, args.force, "--out") as tmp, _ended(worker):
            res, world, world_s = make()
            interrupted = res.status is Status.interrupted or token.requested
            token.enter("writing")
            kept = kept_entries(args.out)
            # The command's own phases beside the plan's: runtime_s.total is the whole command.
            runtime = dict(res.runtime_s, plan=res.runtime_s["total"], startup=startup_s,
                           world=world_s)
            t_write = time.perf_counter()
            res.runtime_s = dict(runtime, write=0.0, figures=0.0, view=0.0,
                                 total=time.perf_counter() - t_origin)
            try:
                write(res, tmp)
                # The figures are drawn beside it, not in --out: another run (--force) may
                # put its result there meanwhile, and they are this run's.
                drawing = figure_folder(tmp)
            except OSError as e:   # a full disk, a read-only or failing file system
                raise ValueError(f"--out {args.out}: writing the result failed "
                                 f"({e.strerror or e}: {e.filename or tmp}); "
                                 f"{'the earlier result is kept' if kept or Path(args.out).exists() else 'nothing was written'}"
                                 ) from None
            cleanup.callback(shutil.rmtree, drawing.parent, ignore_errors=True)
            written = folder_id(tmp)   # kept by the rename into --out
        runtime["write"] = time.perf_counter() - t_write
        # Figures come once the result is safely on disk: a figure that fails or a kill while
        # drawing costs no result.
        figures_note = ""
        if interrupted and not args.no_plots:
            figures_note = "figures not drawn (interrupted); `agplan plot DIR` draws them"
        notes, runtime["figures"], runtime["view"] = _figures_and_view(
            drawing, world, figures=not (args.no_plots or interrupted),
            view=not (args.no_view or interrupted), fleet=fleet,
            worker=None if interrupted else worker)
        if worker is not None:
            worker.stop()   # one that was not asked to draw
        if token.requested and not interrupted:
            # Ctrl-C while the figures were drawn: the result is whole, the run was cut short.
            interrupted = True
            notes = "figures not drawn (interrupted); `agplan plot DIR` draws them"
        figures_note = "; ".join(filter(None, [figures_note, notes]))
        runtime["total"] = time.perf_counter() - t_origin
        res.runtime_s = runtime
        if not update_runtime(args.out, runtime, written, figures=drawing):
            print(f"agplan: another run (with --force) replaced this result in {args.out} "
                  f"meanwhile; {args.out} holds that run's result (with its figures)",
                  file=sys.stderr)
    if figures_note:
        print(f"agplan: {figures_note}", file=sys.stderr)
    if kept and not args.quiet:
        print(f"agplan: kept what is not agplan's own in {args.out}: {', '.join(kept)} "
              f"(exports among them are of the earlier plan: export again with --force)",
              file=sys.stderr)
    if not args.quiet:
        print(f"agplan plan -> {args.out}")
        summary(res)
    if interrupted:
        return EXIT_INTERRUPTED
    return EXIT_FEASIBLE if res.feasible else EXIT_INFEASIBLE


def _plan_request(args, token, scenario, world, world_s: float):
    """(the result, the world it was planned on, seconds spent on the world and scenario)
    of the plan the flags ask for."""
    from .api import plan
    from .model.validation import fmt_m
    from .model.scenario import EXPERIMENTS, Scenario, Weights, experiment
    if args.experiment is None and args.start is None and scenario is None:
        # Chosen over refusing: `agplan plan --out DIR` stays the shortest first run.
        args.experiment = 1
        if not args.quiet:
            start, goal = EXPERIMENTS[1]
            print(f"agplan: no --experiment, --start or --scenario given: planning the paper's "
                  f"Experiment 1 ({','.join(map(fmt_m, start))} -> {','.join(map(fmt_m, goal))})",
                  file=sys.stderr)
    if (args.start is None) != (args.goal is None):
        raise ValueError("--start and --goal go together")
    run = _check_planner_flags(args)
    kw = {}
    if args.weights is not None:
        kw["weights"] = Weights.from_sequence(args.weights)
    t_world = time.perf_counter()   # building or loading the world (and the scenario)
    if scenario is not None:
        sc = scenario.with_(**kw)
    elif args.start is not None:
        world = _terrain_world(args)
        if world is None:
            world = _builtin_world()
        sc = Scenario.from_points(_over_ground(world, args.start, "--start"),
                                  _over_ground(world, args.goal, "--goal"), name="custom", **kw)
    else:
        world = _terrain_world(args)
        sc = experiment(args.experiment, **kw)
    options = _parse_options(args.option)
    if args.encoding is not None:
        options["encoding"] = args.encoding
    if world is None:
        world = _builtin_world()
    world_s += time.perf_counter() - t_world
    token.plan_world = world   # what a _FigureWorker forked during plan() draws on
    res = plan(sc, world, planner=args.planner, seed=args.seed,
               lateral_limits=not args.no_lateral_limits,
               progress=None if not args.quiet else False, smooth=not args.no_smooth,
               options=options, polish=args.polish, polish_time_limit_s=args.polish_time_limit,
               classes=_classes_flags(args, options), cancel=token, **run)
    return res, world, world_s


# The figures a second process draws while the first draws the others (about half of the
# work each: the 3-D terrain and the top view are the dearest by far).
_FORKED_FIGURES = ("terrain3d", "topview")


def _figures_and_view(run_dir, world, *, figures: bool, view: bool, fleet: bool,
                      worker=None):
    """Draw the figures of run_dir and write its page: (what went wrong, '' when nothing,
    seconds on the figures, seconds on the page). A pair's figures are drawn by `worker`
    (a started _FigureWorker) or shared with a process forked now, where there can be one
    (Linux) and the machine has a core for it, while this one writes the page; the figure
    seconds are then those beyond the page, so that the phases still add up to the
    command's time."""
    t0 = time.perf_counter()
    notes, wait = [], None
    if figures and worker is not None and worker.started:
        wait = worker.draw(run_dir)
        figures = False
    elif figures and not fleet and _cores_free() > 1:
        try:
            from .report import plots  # before the fork: imported once, for both processes
        except ImportError as e:
            notes.append(f"figures not drawn ({e})")
            figures = False
        else:
            wait = _in_child(lambda: _draw_figures(run_dir, world, names=_FORKED_FIGURES))
    if figures:
        own = None if wait is None else [n for n in plots.FIGURES if n not in _FORKED_FIGURES]
        notes.append(_draw_figures(run_dir, world, fleet=fleet, names=own))
    view_s = 0.0
    if view:
        t_view = time.perf_counter()
        notes.append(_write_view(run_dir, world))
        view_s = time.perf_counter() - t_view
    if wait is not None:
        notes.append(wait())
    figures_s = time.perf_counter() - t0 - view_s
    return "; ".join(dict.fromkeys(filter(None, notes))), figures_s, view_s


class _FigureWorker:
    """A forked process that draws a pair's figures once the result is on disk. Forked as
    the optimisation ends (the plan's phase "verifying"), never during it, it imports
    matplotlib and prepares the world's layers while this process verifies, smooths and
    writes the plan; told the folder (draw()), it shares the figures with one more
    process forked then from it, while this one writes the page."""

    def __init__(self):
        self.pid = None
        self._go = self._result = None

    @classmethod
    def hooked(cls, token):
        """A worker started by `token`'s phase "verifying" (None where none can be)."""
        if not sys.platform.startswith("linux") or _cores_free() < 2:
            return None
        worker = cls()
        earlier = token.on_phase

        def on_phase(name: str) -> None:
            if earlier is not None:
                earlier(name)
            if name == "verifying" and worker.pid is None and not token.requested:
                worker.start(getattr(token, "plan_world", None))
        token.on_phase = on_phase
        return worker

    @property
    def started(self) -> bool:
        return self.pid is not None

    def start(self, world) -> None:
        if world is None:
            return
        go_r, go_w = os.pipe()
        forked = _fork(lambda: self._serve(go_r, world), close_in_child=(go_w,))
        os.close(go_r)
        if forked is None:
            os.close(go_w)
            return
        (self.pid, self._result), self._go = forked, go_w

    @staticmethod
    def _serve(go_r, world) -> str:
        """The worker's life: matplotlib and the world's layers, then the figures of the
        folder it is told (nothing told: the run ended without a result)."""
        try:
            from .report import plots
            plots.prepare(world)
        except ImportError as e:
            return f"figures not drawn ({e})"
        with os.fdopen(go_r, "rb") as f:
            folder = f.read().decode("utf-8", "surrogateescape")
        return _draw_shared(Path(folder), world) if folder else ""

    def draw(self, run_dir):
        """Draw the figures of run_dir; returns a function that waits for them and returns
        what went wrong ('' when nothing)."""
        try:
            os.write(self._go, os.fsencode(str(run_dir)))
        finally:
            os.close(self._go)
            self._go = None
        return self.wait

    def wait(self) -> str:
        message = _reap(self.pid, self._result)
        self.pid = None
        return message

    def stop(self) -> None:
        """End a worker that will not draw (the run failed or was interrupted) at once:
        what it was preparing costs no more CPU time."""
        if self.pid is None:
            return
        if self._go is not None:
            try:
                os.kill(self.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            os.close(self._go)
            self._go = None
        self.wait()


class _ended:
    """with _ended(worker): the worker stops when the block raises."""

    def __init__(self, worker):
        self.worker = worker

    def __enter__(self):
        return self.worker

    def __exit__(self, kind, value, tb):
        if kind is not None and self.worker is not None:
            self.worker.stop()
        return False


def _draw_shared(run_dir, world) -> str:
    """Draw run_dir's figures, _FORKED_FIGURES in a process forked for them, the rest here."""
    wait = _in_child(lambda: _draw_figures(run_dir, world, names=_FORKED_FIGURES))
    from .report.plots import FIGURES
    own = None if wait is None else [n for n in FIGURES if n not in _FORKED_FIGURES]
    notes = [_draw_figures(run_dir, world, names=own)]
    if wait is not None:
        notes.append(wait())
    return "; ".join(dict.fromkeys(filter(None, notes)))


def _cores_free() -> int:
    """The CPUs this process may use (its affinity), where the system says."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _in_child(work):
    """Run work() in a forked process (see _fork); a function that waits for it and
    returns its message, or None where no process can be forked (then the caller does the
    work itself)."""
    forked = _fork(work)
    return None if forked is None else (lambda: _reap(*forked))


def _fork(work, close_in_child=()):
    """Fork a process that runs work() (-> a message, '' for success), hands the message
    back through a pipe and leaves by os._exit: nothing of this process's (buffers, exit
    handlers, the result folder's clean-up) runs twice. (its pid, the pipe's end to read
    the message from), or None where no process can be forked: fork is trusted on Linux
    only, with this process's threads and matplotlib."""
    if not sys.platform.startswith("linux"):
        return None
    sys.stdout.flush()
    sys.stderr.flush()
    r, w = os.pipe()
    try:
        pid = os.fork()
    except OSError:
        os.close(r)
        os.close(w)
        return None
    if pid == 0:   # the child
        message = ""
        try:
            os.close(r)
            for fd in close_in_child:
                os.close(fd)
            _CHILDREN.clear()   # the parent's, not this one's
            for sig in (signal.SIGINT, signal.SIGTERM):   # a Ctrl-C ends it at once
                signal.signal(sig, _end_child)
            message = work() or ""
        except BaseException as e:  # noqa: BLE001 - handed to the parent, which reports it
            message = f"warning: figures not drawn ({type(e).__name__}: {e})"
        try:
            os.write(w, message.encode("utf-8", "replace")[:8000])
        finally:
            os._exit(0)
    os.close(w)
    _CHILDREN.append(pid)
    return pid, r


# The processes this one forked and has not reaped yet: a forked process that is stopped
# (Ctrl-C) takes its own with it, or they would be left to an init that may never reap.
_CHILDREN: list = []


def _end_child(signum, frame):
    for pid in _CHILDREN:
        try:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
        except OSError:
            pass
    os._exit(128 + signum)


def _reap(pid: int, fd: int) -> str:
    """The message of a process _fork started, once it has ended."""
    with os.fdopen(fd, "rb") as f:
        message = f.read().decode("utf-8", "replace")
    _, status = os.waitpid(pid, 0)
    if pid in _CHILDREN:
        _CHILDREN.remove(pid)
    if status and not message:
        message = (f"warning: figures not drawn (their process ended with status {status}); "
                   f"`agplan plot DIR` retries")
    return message


def _draw_figures(run_dir, world, fleet: bool = False, names=None) -> str:
    """Draw the figures into run_dir (a fleet's with `fleet`; only `names` of a pair's,
    when given); a figure that fails must not cost the result."""
    try:
        from .report.plots import plot_fleet, plot_run
    except ImportError as e:
        return f"figures not drawn ({e})"
    try:
        if fleet:
            plot_fleet(run_dir, world=world)
        else:
            plot_run(run_dir, world=world, names=names)
    except Exception as e:  # noqa: BLE001 - reported, the result is written regardless
        return f"warning: figures not drawn ({type(e).__name__}: {e}); `agplan plot DIR` retries"
    return ""


def _write_view(run_dir, world) -> str:
    """Write run_dir/view.html; like a figure, a page that fails must not cost the result."""
    try:
        from .check.verify import verify
        from .report.page import view
        view(run_dir, world=world, verifier=verify)
    except Exception as e:  # noqa: BLE001 - reported, the result is written regardless
        return f"warning: view.html not written ({type(e).__name__}: {e}); `agplan view DIR` retries"
    return ""


def _cmd_view(args) -> int:
    from .check.verify import verify
    from .report.page import view
    world = _load_world(args.world) if args.world else None
    print(view(args.dir, args.out, world=world, verifier=verify))
    return 0


def _cmd_verify(args) -> int:
    from .model.fields import naming_file
    if _is_fleet_dir(args.dir):
        return _verify_fleet_dir(args.dir, _load_world(args.world) if args.world else None)
    with naming_file(args.dir):
        return _verify_pair_dir(args)


def _verify_pair_dir(args) -> int:
    from .report.results import load_result, load_world_for, scenario_from_dict
    from .check.verify import verify
    from .model.fields import checked
    doc, uav, ugv = load_result(args.dir)
    world = _load_world(args.world) if args.world else load_world_for(doc)
    sc = scenario_from_dict(doc.get("scenario"))
    settings = doc.get("settings", {})
    if not isinstance(settings, dict):
        raise ValueError(f"{args.dir}/result.json: settings must be an object, got {settings!r}")
    lateral = checked(f"{args.dir}/result.json: settings.lateral_limits",
                      settings.get("lateral_limits", True), "bool")
    events, t0 = _saved_events(args.dir, doc)
    violations = verify(world, sc, uav, ugv, lateral_limits=lateral, events=events, t0=t0)
    if violations:
        print(f"{args.dir}: INFEASIBLE, {len(violations)} violation(s)")
        for v in violations:
            print(f"  {v.message}")
        return EXIT_INFEASIBLE
    print(f"{args.dir}: feasible ({uav.shape[0] - 1} steps checked, with the segments between them)")
    return EXIT_FEASIBLE


def _saved_events(run_dir, doc: dict):
    """(events, t0) a simulate run's result.json records (none, 0 for any other run)."""
    from .model.events import Event
    items, t0 = doc.get("events", []), doc.get("t0_s", 0.0)
    try:
        if isinstance(t0, bool) or not isinstance(t0, (int, float)):
            raise TypeError(f"t0_s must be a number, got {t0!r}")
        return [Event.from_dict(d) for d in items], float(t0)
    except (KeyError, TypeError, ValueError, AttributeError) as e:
        what = f"missing key {e}" if isinstance(e, KeyError) else str(e)
        raise ValueError(f"{run_dir}/result.json: the events cannot be read ({what})") from None


def _cmd_simulate(args, token) -> int:
    """`agplan simulate`: plan, execute step by step, replan at each event; the exit code
    of the executed trajectory's verdict (3 also for a safe stop)."""
    from .io.events_file import load_events
    from .io.fleet_file import is_fleet_file
    import shutil
    from .io.results import (figure_folder, folder_id, result_dir, update_runtime,
                             write_simulation_files)
    from .model.fields import checked
    from .model.scenario import experiment
    from .model.status import Status
    from .mission import DEFAULT_BUDGET_S, REPLAN_PARTICLES, simulate
    budget = checked("--replan-budget", DEFAULT_BUDGET_S if args.replan_budget is None
                     else args.replan_budget, "number", minimum=1e-3, finite=True)
    swarm = checked("--replan-particles", REPLAN_PARTICLES if args.replan_particles is None
                    else args.replan_particles, "integer", minimum=2)
    solver, seed = {}, args.seed
    if args.scenario is not None:
        from .io.scenario_file import load_scenario
        if is_fleet_file(args.scenario):
            raise ValueError(f"--scenario {args.scenario}: a fleet; agplan simulate runs a "
                             f"single pair so far")
        sc, world, solver, file_seed = load_scenario(args.scenario)
        seed = file_seed if seed is None else seed
    else:
        sc, world = experiment(args.experiment or 1), None
    if world is None:
        world = _builtin_world()
    events = load_events(args.events, world, sc.N * sc.dt)
    from . import planners
    run = {"particles": args.particles or solver.get("particles", planners.PSO_DEFAULTS.particles),
           "iterations": args.iterations or solver.get("iterations", planners.PSO_DEFAULTS.iterations)}
    for key in ("init", "threads", "time_limit_s"):
        if key in solver:
            run[key] = solver[key]
    options = dict(solver.get("options") or {})
    if "encoding" in solver:
        options["encoding"] = solver["encoding"]
    with result_dir(args.out, args.force, "--out") as tmp:
        sim = simulate(sc, world, events, budget_s=budget, replan_particles=swarm, cancel=token,
                       planner=solver.get("planner", "aiwpso"), seed=seed, options=options,
                       smooth=solver.get("smooth", True),
                       lateral_limits=solver.get("lateral_limits", True),
                       progress=None if not args.quiet else False, **run)
        write_simulation_files(sim, tmp)
        # Figures and page drawn beside it and moved in while --out is still this run's, as
        # agplan plan's (another run with --force may publish there meanwhile).
        drawing = figure_folder(tmp)
        written = folder_id(tmp)
    try:
        note = "" if args.no_plots else _draw_simulation(drawing, world)
        if not args.no_view:
            note = "; ".join(filter(None, [note, _write_view(drawing, world)]))
        if not update_runtime(args.out, None, written, figures=drawing):
            note = "; ".join(filter(None, [note, f"another run (with --force) replaced this "
                                                 f"result in {args.out} meanwhile"]))
    finally:
        shutil.rmtree(drawing.parent, ignore_errors=True)
    if note:
        print(f"agplan: {note}", file=sys.stderr)
    if not args.quiet:
        ex = sim.executed
        print(f"agplan simulate -> {args.out}")
        print(f"  status / feasible  {ex.status} / {ex.feasible}: {ex.message}")
        for k, e in enumerate(sim.replans):
            ev = e["event"]
            print(f"  replan {k + 1} at t = {e['t_replan']:g} s ({ev['kind']}): {e['status']}, "
                  f"feasible {e['feasible']}, wall {e['wall_s']:.3f} s of {e['budget_s']:g} s, "
                  f"F {e['F_before']:.6g} -> {e['F_after']:.6g}")
        for v in ex.violations[:SUMMARY_VIOLATIONS]:
            print(f"  violation: {v.message}")
    if sim.status is Status.interrupted or token.requested:
        return EXIT_INTERRUPTED
    return EXIT_FEASIBLE if sim.feasible and sim.status is not Status.no_solution else EXIT_INFEASIBLE


def _draw_simulation(run_dir, world) -> str:
    """The figures of a simulated run (the plans before and after each event); like every
    figure, one that fails must not cost the result."""
    try:
        from .report.plots import plot_simulation
        plot_simulation(run_dir, world=world)
    except Exception as e:  # noqa: BLE001 - reported, the result is written regardless
        return f"warning: figures not drawn ({type(e).__name__}: {e})"
    return ""


def _is_fleet_dir(path) -> bool:
    """A result folder of a fleet (its result.json names the fleet; no trajectory.csv)."""
    from .io.fleet_results import is_fleet_result
    try:
        return is_fleet_result(json.loads((Path(path) / "result.json").read_text()))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError):
        return False


# --------------------------------------------------------------------------- fleets
def _plan_fleet_command(args, token, fleet, world, *, t_origin, startup_s, world_s=0.0) -> int:
    """`agplan plan --scenario FLEET.yaml`: plan `fleet` with the run settings of `args`
    (already merged with the file's). t_origin: when the command started (perf_counter());
    world_s: loading the file; startup_s: the command's start-up, measured once."""
    from .io.fleet_results import write_fleet_files

    def make():
        from .fleet_plan import plan_fleet
        nonlocal fleet
        run = _check_planner_flags(args)
        if args.scheduler is not None:
            raise ValueError(f"--scheduler {args.scheduler}: a fleet's pairs are planned on "
                             f"their one route each (no route classes)")
        options = _parse_options(args.option)
        if args.encoding is not None:
            options["encoding"] = args.encoding
        if args.weights is not None:
            from .model.scenario import Weights
            fleet = fleet.with_(weights=Weights.from_sequence(args.weights))
        res = plan_fleet(fleet, world, planner=args.planner, seed=args.seed,
                         lateral_limits=not args.no_lateral_limits, smooth=not args.no_smooth,
                         progress=None if not args.quiet else False, options=options,
                         polish=args.polish, polish_time_limit_s=args.polish_time_limit,
                         cancel=token, **run)
        return res, res.world, world_s

    return _plan_into_out(args, token, make, write_fleet_files, _print_fleet_summary,
                          t_origin=t_origin, startup_s=startup_s, fleet=True)


def _print_fleet_summary(res, limit: int = 10) -> None:
    print(f"  planner / seed      {res.planner} / {res.seed}")
    print(f"  status / feasible   {res.status} / {res.feasible}")
    print(f"  F (fleet)           {res.objective['F']:.1f}")
    fm = res.fleet_metrics
    for key in ("min_uav_separation_m", "min_ugv_separation_m", "max_fleet_link_m"):
        if fm.get(key) is not None:
            print(f"  {key:<19} {fm[key]:.2f} m")
    for c in res.coordination:
        m = res.metrics[c["uav"]]
        arr = m.get("arrival_time_s")
        print(f"  {c['uav']}/{c['ugv']}: {c['how']}; UAV arrives "
              f"{'never' if arr is None else f'at {arr:.1f} s'}")
    print(f"  runtime total       {res.runtime_s['total']:.2f} s")
    for v in res.violations[:limit]:
        print(f"  violation: {v.message}")
    if len(res.violations) > limit:
        print(f"  ... and {len(res.violations) - limit} more violation(s); `agplan verify DIR` "
              f"lists them all")


def _verify_fleet_dir(run_dir, world=None) -> int:
    """`agplan verify DIR` on a fleet folder: every vehicle from vehicles/*.csv."""
    from .check.fleet_verify import verify_fleet
    from .io.fleet_results import load_fleet_result
    from .io.results import load_world_for
    from .model.fields import checked, naming_file
    doc, fleet, states = load_fleet_result(run_dir)
    if world is None:
        with naming_file(run_dir):
            world = load_world_for(doc)
    settings = doc.get("settings") or {}
    lateral = checked(f"{run_dir}/result.json: settings.lateral_limits",
                      settings.get("lateral_limits", True) if isinstance(settings, dict) else True,
                      "bool")
    violations = verify_fleet(world, fleet, states, lateral_limits=lateral)
    if violations:
        print(f"{run_dir}: INFEASIBLE, {len(violations)} violation(s)")
        for v in violations:
            print(f"  {v.message}")
        return EXIT_INFEASIBLE
    print(f"{run_dir}: feasible ({len(fleet.vehicles)} vehicles, {fleet.N} steps checked, "
          f"with the segments between them)")
    return EXIT_FEASIBLE


def _cmd_plot(args) -> int:
    from .report.plots import plot_fleet, plot_run, plot_simulation
    world = _load_world(args.world) if args.world else None
    draw = plot_fleet if _is_fleet_dir(args.dir) else plot_run
    if (Path(args.dir) / "plans").is_dir():       # agplan simulate's: the plans round each event
        draw = plot_simulation
    for path in draw(args.dir, world=world):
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
    if args.nearest is not None:
        return _print_nearest(w, args.nearest)
    if args.info:
        _print_info(w, builtin=args.world is None and args.dem is None)
        return 0
    xmin, xmax, ymin, ymax = w.bounds
    print(json.dumps({"rows": int(w.elevation.shape[0]), "cols": int(w.elevation.shape[1]),
                      "cell_size": w.cell_size, "x": [xmin, xmax], "y": [ymin, ymax],
                      "elevation_max_m": float(w.elevation.max()),
                      "drivable_fraction": float(w.drivable.mean()),
                      "nofly_zones": len(w.nofly)}, indent=2))
    return 0


def _print_nearest(w, xy) -> int:
    from .model.validation import check_on_map, fmt_m, nearest_road_point, uav_z_range
    from .model.scenario import Limits
    lim = Limits()
    check_on_map(w, xy, f"--nearest {fmt_m(xy[0])},{fmt_m(xy[1])}:", lim)
    near = nearest_road_point(w, xy, lim)
    if near is None:
        print("no road cell in this world has room for the UGV")
        return EXIT_INFEASIBLE
    x, y, d = near
    lo, hi = uav_z_range(w, (x, y), (x, y), lim)
    print(f"nearest valid road point to ({fmt_m(xy[0])}, {fmt_m(xy[1])}): ({fmt_m(x)}, "
          f"{fmt_m(y)}), {d:.2f} m away")
    print(f"  ground {float(w.height(x, y)):.2f} m, road clearance {float(w.clearance(x, y)):.2f} m "
          f"(needs {lim.ugv_clearance_m:g} m)")
    ground = float(w.height(x, y))
    print(f"  UAV over it: Z in [{lo - ground:.2f}, {hi - ground:.2f}] m over the ground "
          f"(absolute z [{lo:.2f}, {hi:.2f}] m)")
    print(f"  e.g. --start {fmt_m(x)},{fmt_m(y)},{0.5 * (lo + hi) - ground:.1f}")
    return 0


def _print_info(w, builtin: bool) -> None:
    from .model.validation import fmt_m, uav_z_range
    from .model.scenario import EXPERIMENTS, Limits
    lim = Limits()
    xmin, xmax, ymin, ymax = w.bounds
    rows, cols = w.shape
    print(f"map: x [{fmt_m(xmin)}, {fmt_m(xmax)}] m, y [{fmt_m(ymin)}, {fmt_m(ymax)}] m "
          f"({rows} x {cols} cells of "
          f"{w.cell_size:g} m)")
    print(f"elevation: {float(w.elevation.min()):.2f} to {float(w.elevation.max()):.2f} m")
    print(f"roads: {float(w.drivable.mean()) * 100:.1f} % of the cells drivable; "
          f"{len(w.nofly)} no-fly zone(s)")
    print(Z_HELP + ".")
    if not builtin:
        return
    print("experiments (start -> goal, X,Y,Z with Z over the ground; the valid Z range):")
    for n, (start, goal) in EXPERIMENTS.items():
        parts = []
        for p in (start, goal):
            ground = float(w.height(p[0], p[1]))
            lo, hi = uav_z_range(w, p, p, lim)
            parts.append(f"{fmt_m(p[0])},{fmt_m(p[1])},{fmt_m(p[2] - ground)} (Z in [{lo - ground:.1f}, "
                         f"{hi - ground:.1f}])")
        print(f"  {n}: {parts[0]} -> {parts[1]}")


def _phase_printer():
    import time
    t0 = time.perf_counter()

    def show(name: str) -> None:
        print(f"agplan: [{time.perf_counter() - t0:6.2f} s] {name}", file=sys.stderr, flush=True)
    return show


def _plan_scenario(args, token, t_origin, startup_s) -> int:
    """`agplan plan --scenario FILE`: the file's settings, unless a flag says otherwise."""
    from .io.fleet_file import is_fleet_file, load_fleet
    from .io.scenario_file import load_scenario
    if args.world is not None or args.dem is not None or args.nofly is not None:
        raise ValueError("--scenario names its world: drop --world, --dem and --nofly")
    fleet = None
    t_world = time.perf_counter()
    if is_fleet_file(args.scenario):
        fleet, world, solver, seed = load_fleet(args.scenario)   # its world too
    else:
        sc, world, solver, seed = load_scenario(args.scenario)   # its world too
    world_s = time.perf_counter() - t_world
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
    if fleet is not None:
        return _plan_fleet_command(args, token, fleet, world, t_origin=t_origin,
                                   startup_s=startup_s, world_s=world_s)
    return _cmd_plan(args, token, scenario=sc, world=world, t_origin=t_origin, world_s=world_s,
                     startup_s=startup_s)


def _cmd_scenario(args) -> int:
    from .io.scenario_file import save_scenario, scenario_document
    save_scenario(scenario_document(args.experiment), args.save)
    print(f"saved {args.save}")
    return 0


def _cmd_export(args) -> int:
    from .io.export import export
    for path in export(args.dir, args.to, origin=args.origin, every_s=args.every,
                       force=args.force):
        print(path)
    return 0


def main(argv=None) -> int:
    # The process's age is the command's start-up (interpreter, imports) only when this is
    # the command itself, not a call from Python with its own argv.
    t_origin = time.perf_counter() - (_process_age_s() if argv is None else 0.0)
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as e:  # argparse: --help exits 0, a usage error 2
        return int(e.code or 0)
    try:
        if args.command == "plan":
            from . import interrupts
            # Ctrl-C and SIGTERM cancel the run instead of killing it: the best plan so far
            # is written, then the exit code is 130.
            token = interrupts.CancelToken(on_phase=_phase_printer() if args.verbose else None)
            with interrupts.on_signals(token, (signal.SIGINT, signal.SIGTERM)):
                return _cmd_plan(args, token, t_origin=t_origin)
        if args.command == "simulate":
            from . import interrupts
            token = interrupts.CancelToken()
            with interrupts.on_signals(token, (signal.SIGINT, signal.SIGTERM)):
                return _cmd_simulate(args, token)
        if args.command == "verify":
            return _cmd_verify(args)
        if args.command == "plot":
            return _cmd_plot(args)
        if args.command == "view":
            return _cmd_view(args)
        if args.command == "export":
            return _cmd_export(args)
        if args.command == "scenario":
            return _cmd_scenario(args)
        if args.command == "reproduce":
            return _cmd_reproduce(args)
        return _cmd_world(args)
    except ValueError as e:
        print(f"agplan: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except FileNotFoundError as e:
        print(f"agplan: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("agplan: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
