"""Vehicle-ready trajectories out: CSV per vehicle, GeoJSON, a QGroundControl plan, a ROS 2
bag and an OMPL benchmark log, each written inside the run's directory.

Coordinates are the world's (x east, y north, z up: ENU); z is absolute (the UGV's is the
ground under it). Geographic outputs (GeoJSON in WGS84, the QGC plan) need the world's CRS,
or for a local world an `origin` (lat, lon) that world (0, 0) is placed at (azimuthal
equidistant projection around it).
"""
from __future__ import annotations

import json
import math
import os
import re
import secrets
import shutil
import socket
from datetime import datetime, timezone
from pathlib import Path
from typing import List, Optional, Sequence

import numpy as np

from ..model.fields import checked, one_of, reads_file

__all__ = ["FORMATS", "export", "Run", "load_run", "to_wgs84"]

FORMATS = ("csv", "geojson", "qgc", "rosbag", "ompl-log")
# What each format writes inside the run's folder (glob patterns). One rule for all of them, --out's: an
# export that finds one of its files there already is refused, naming it, unless `force`.
OUTPUTS = {"csv": ("uav.csv", "ugv.csv"),
           "geojson": ("trajectory.geojson", "trajectory.wgs84.geojson"),
           "qgc": ("uav.plan",), "rosbag": ("rosbag",),
           "ompl-log": ("agplan.ompl.log", "agplan.ompl-*.log")}


class Run:
    """One saved run: result.json, the states, and the world it was planned on."""

    def __init__(self, out_dir):
        from ..model.fields import naming_file
        from .results import load_result, load_world_for, scenario_from_dict
        self.dir = Path(out_dir)
        if not (self.dir / "result.json").exists():
            raise ValueError(f"{self.dir} holds no result.json (write one with agplan plan --out)")
        with naming_file(self.dir):
            self.doc, self.uav, self.ugv = load_result(self.dir)
            dt = scenario_from_dict(self.doc.get("scenario")).dt
            self.world = load_world_for(self.doc)
        self.t = np.arange(self.uav.shape[0]) * dt
        self.ugv_z = np.asarray(self.world.height(self.ugv[:, 0], self.ugv[:, 1]), dtype=float)


def load_run(out_dir) -> Run:
    return Run(out_dir)


def to_wgs84(world, origin: Optional[Sequence[float]] = None):
    """A function (x, y) -> (lon, lat) for the world, or None when it is a local grid
    without `origin`."""
    if world.crs is None and origin is None:
        return None
    try:
        from pyproj import Transformer
    except ImportError:
        raise ValueError("geographic exports need the extra 'geo': pip install 'agplan[geo]'") from None
    if world.crs is not None:
        src = world.crs
    else:
        lat, lon = float(origin[0]), float(origin[1])
        if not (-90 <= lat <= 90 and -180 <= lon <= 180):
            raise ValueError(f"origin must be LAT,LON in degrees, got {lat!r},{lon!r}")
        src = f"+proj=aeqd +lat_0={lat!r} +lon_0={lon!r} +x_0=0 +y_0=0 +datum=WGS84 +units=m"
    from pyproj.exceptions import ProjError
    try:
        tr = Transformer.from_crs(src, "EPSG:4326", always_xy=True)
    except ProjError as e:
        raise ValueError(f"the world's crs cannot be turned into WGS84 ({e})") from None
    return lambda x, y: tr.transform(np.asarray(x, float), np.asarray(y, float))


# ---------------------------------------------------------------------------- CSV
def _csv(run: Run) -> List[Path]:
    cols = {"uav": ("t,x,y,z,v,roll,pitch,yaw",
                    np.column_stack([run.t, run.uav])),
            "ugv": ("t,x,y,z,v,heading,steer",
                    np.column_stack([run.t, run.ugv[:, :2], run.ugv_z, run.ugv[:, 2:]]))}
    out = []
    for name, (header, table) in cols.items():
        path = run.dir / f"{name}.csv"
        np.savetxt(path, table, delimiter=",", fmt="%.17g", header=header, comments="")
        out.append(path)
    return out


# ---------------------------------------------------------------------------- GeoJSON
def _features(run: Run, fx=None):
    """LineStrings of both vehicles and Polygons of the no-fly zones; fx maps (x, y)."""
    def xy(x, y):
        return fx(x, y) if fx is not None else (np.asarray(x), np.asarray(y))

    feats = []
    for name, x, y, z in (("uav", run.uav[:, 0], run.uav[:, 1], run.uav[:, 2]),
                          ("ugv", run.ugv[:, 0], run.ugv[:, 1], run.ugv_z)):
        X, Y = xy(x, y)
        feats.append({"type": "Feature",
                      "properties": {"vehicle": name, "dt": float(run.doc["scenario"]["dt"]),
                                     "feasible": bool(run.doc.get("feasible"))},
                      "geometry": {"type": "LineString",
                                   "coordinates": np.column_stack([X, Y, z]).tolist()}})
    for i, p in enumerate(run.world.nofly):
        X, Y = xy(p[:, 0], p[:, 1])
        ring = np.column_stack([X, Y]).tolist()
        feats.append({"type": "Feature", "properties": {"nofly": i},
                      "geometry": {"type": "Polygon", "coordinates": [ring + ring[:1]]}})
    return feats


def _geojson(run: Run, origin=None) -> List[Path]:
    doc = {"type": "FeatureCollection", "features": _features(run)}
    if run.world.crs is not None:
        from .terrain import parse_crs
        crs = parse_crs(run.world.crs, "the world's crs")
        code = crs.to_authority()
        # The 2008 form, which agplan.io.nofly reads back (RFC 7946 itself knows only WGS84).
        name = f"urn:ogc:def:crs:{code[0]}::{code[1]}" if code else crs.to_wkt()
        doc["crs"] = {"type": "name", "properties": {"name": name}}
    path = run.dir / "trajectory.geojson"
    path.write_text(json.dumps(doc) + "\n")
    out = [path]
    fx = to_wgs84(run.world, origin)
    if fx is not None:
        path = run.dir / "trajectory.wgs84.geojson"
        path.write_text(json.dumps({"type": "FeatureCollection", "features": _features(run, fx)}) + "\n")
        out.append(path)
    return out


# ---------------------------------------------------------------------------- QGroundControl
MAV_CMD_NAV_WAYPOINT = 16
MAV_FRAME_GLOBAL = 0          # altitude above mean sea level
MAV_AUTOPILOT_PX4 = 12
MAV_TYPE_QUADROTOR = 2        # the model's UAV is a multirotor


def _waypoint_steps(n: int, dt: float, every_s: float) -> np.ndarray:
    step = max(1, int(round(every_s / dt)))
    idx = np.arange(0, n, step)
    return idx if idx[-1] == n - 1 else np.append(idx, n - 1)


def _qgc(run: Run, origin=None, every_s: float = 1.0) -> List[Path]:
    fx = to_wgs84(run.world, origin)
    if fx is None:
        raise ValueError("--to qgc needs latitude and longitude: the world has no CRS, so give "
                         "--origin LAT,LON (where world x=0, y=0 lies)")
    idx = _waypoint_steps(len(run.t), float(run.doc["scenario"]["dt"]), every_s)
    lon, lat = fx(run.uav[idx, 0], run.uav[idx, 1])
    alt = run.uav[idx, 2]
    items = [{"autoContinue": True, "command": MAV_CMD_NAV_WAYPOINT, "doJumpId": k + 1,
              "frame": MAV_FRAME_GLOBAL,
              # hold time, acceptance radius, pass radius, yaw (none: the autopilot's)
              "params": [0, 0, 0, None, float(la), float(lo), float(a)],
              "type": "SimpleItem"} for k, (la, lo, a) in enumerate(zip(lat, lon, alt))]
    fences = []
    for p in run.world.nofly:
        plon, plat = fx(p[:, 0], p[:, 1])
        fences.append({"inclusion": False, "version": 1,
                       "polygon": [[float(a), float(b)] for a, b in zip(plat, plon)]})
    plan = {
        "fileType": "Plan", "version": 1, "groundStation": "agplan",
        "mission": {"version": 2, "firmwareType": MAV_AUTOPILOT_PX4,
                    "vehicleType": MAV_TYPE_QUADROTOR,
                    "cruiseSpeed": float(np.mean(run.uav[:, 3])), "hoverSpeed": 5,
                    "plannedHomePosition": [float(lat[0]), float(lon[0]), float(alt[0])],
                    "items": items},
        "geoFence": {"version": 2, "circles": [], "polygons": fences},
        "rallyPoints": {"version": 2, "points": []},
    }
    path = run.dir / "uav.plan"
    path.write_text(json.dumps(plan, indent=2) + "\n")
    return [path]


# ---------------------------------------------------------------------------- ROS 2 bag
def _quaternion(roll, pitch, yaw):
    """(x, y, z, w) of the ZYX (yaw, pitch, roll) rotation in ROS's body frame (x forward,
    y left, z up). The model's pitch is nose up and its roll positive in a left turn (left
    wing down); about ROS's +y and +x both are the other way round, hence their signs."""
    cr, sr = np.cos(-roll / 2), np.sin(-roll / 2)
    cp, sp = np.cos(-pitch / 2), np.sin(-pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def _rosbag(run: Run) -> List[Path]:
    try:
        from rosbags.rosbag2 import Writer
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise ValueError("--to rosbag needs the extra 'ros': pip install 'agplan[ros]'") from None
    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    final = run.dir / "rosbag"
    if final.exists() and not (final / "metadata.yaml").is_file():
        raise ValueError(f"{final} is not a ROS 2 bag (no metadata.yaml); it is not replaced")
    # The bag is written in a hidden folder and swapped in whole (the Writer wants a new
    # path, and names the bag's file after the folder: so rosbag/ inside the hidden one).
    tmp = run.dir / f".rosbag.tmp-{os.getpid()}-{secrets.token_hex(4)}"
    tmp.mkdir()
    path = tmp / "rosbag"

    def stamp(t):
        sec = int(math.floor(t))
        return T["builtin_interfaces/msg/Time"](sec=sec, nanosec=int(round((t - sec) * 1e9)))

    def header(t):
        return T["std_msgs/msg/Header"](stamp=stamp(t), frame_id="map")

    vehicles = {
        "uav": (run.uav[:, 0], run.uav[:, 1], run.uav[:, 2],
                _quaternion(run.uav[:, 4], run.uav[:, 5], run.uav[:, 6])),
        "ugv": (run.ugv[:, 0], run.ugv[:, 1], run.ugv_z,
                _quaternion(0.0 * run.t, 0.0 * run.t, run.ugv[:, 3])),
    }
    Path_, Pose, PoseStamped = T["nav_msgs/msg/Path"], T["geometry_msgs/msg/Pose"], T["geometry_msgs/msg/PoseStamped"]
    Point, Quaternion = T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Quaternion"]
    try:
        with Writer(path, version=8) as writer:
            for name, (x, y, z, q) in vehicles.items():
                poses = [PoseStamped(header=header(t), pose=Pose(
                    position=Point(x=float(x[i]), y=float(y[i]), z=float(z[i])),
                    orientation=Quaternion(x=float(q[0][i]), y=float(q[1][i]), z=float(q[2][i]),
                                           w=float(q[3][i]))))
                    for i, t in enumerate(run.t)]
                msg = Path_(header=header(0.0), poses=poses)
                conn = writer.add_connection(f"/agplan/{name}/path", Path_.__msgtype__, typestore=ts)
                writer.write(conn, 0, ts.serialize_cdr(msg, Path_.__msgtype__))
        _swap_in(path, final)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return [final]


def _swap_in(new: Path, final: Path) -> None:
    """Put the folder `new` at `final`, replacing a folder there."""
    if final.exists():
        old = final.parent / f".{final.name}.old-{os.getpid()}-{secrets.token_hex(4)}"
        os.rename(final, old)
        os.rename(new, final)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.rename(new, final)


# ---------------------------------------------------------------------------- OMPL log
STATUSES = ("solved", "timeout", "interrupted", "invalid_input", "no_solution")


def _runs_below(root: Path) -> List[Path]:
    dirs = [root] if (root / "result.json").exists() else []
    dirs += sorted(p.parent for p in root.glob("*/result.json"))
    if not dirs:
        raise ValueError(f"{root} holds no result.json, nor do its subdirectories")
    return dirs


# Settings that record what a run did rather than how it was configured: runs that differ
# only in these are one planner configuration (the thread count does not change a result).
_RUN_RECORDS = ("iterations_run", "evaluations", "guided_seeds", "threads", "kernel")


def _problem_key(doc: dict) -> str:
    """What makes two runs the same problem: the scenario but its name, and the world."""
    sc = {k: v for k, v in (doc.get("scenario") or {}).items() if k != "name"}
    return json.dumps([sc, doc.get("world") or {}], sort_keys=True)


def _configuration(doc: dict) -> dict:
    return {k: v for k, v in (doc.get("settings") or {}).items() if k not in _RUN_RECORDS}


def _planner_names(docs) -> dict:
    """One OMPL planner per configuration: the agplan planner's name, followed by the
    settings in which its configurations differ where it ran in several."""
    configs = {}
    for d in docs:
        configs.setdefault(d["planner"], {}).setdefault(
            json.dumps(_configuration(d), sort_keys=True), _configuration(d))
    names = {}
    for planner, variants in configs.items():
        differ = sorted({k for c in variants.values() for k in c
                         if any(c.get(k) != o.get(k) for o in variants.values())})
        for key, c in variants.items():
            label = ",".join(f"{k}={json.dumps(c.get(k))}" for k in differ)
            names[(planner, key)] = f"{planner}[{label}]" if label else planner
    return names


def _ompl_log(root: Path) -> List[Path]:
    """The log format of ompl::tools::Benchmark, which ompl_benchmark_statistics turns into
    the database Planner Arena reads: one experiment (log file) per problem, one planner per
    planner configuration."""
    docs = [_log_document(d) for d in _runs_below(root)]
    problems = {}
    for d in docs:
        problems.setdefault(_problem_key(d), []).append(d)
    groups = list(problems.values())
    if len(groups) == 1:
        paths = [root / "agplan.ompl.log"]
    else:
        paths = [root / f"agplan.ompl-{k + 1}.log" for k in range(len(groups))]
    for path, group in zip(paths, groups):
        path.write_text("\n".join(_ompl_experiment(group)) + "\n")
    return paths


# What the log reads of a result.json: key path -> (kind, may be missing or null).
_LOG_KEYS = {("planner",): ("text", False), ("seed",): ("integer", False),
             ("status",): ("text", False), ("feasible",): ("bool", False),
             ("runtime_s", "total"): ("number", False), ("objective", "F"): ("number", False),
             ("objective", "F_plain_sum"): ("number", True),
             ("metrics", "goal_deviation_ugv_m"): ("number", True),
             ("metrics", "goal_deviation_uav_m"): ("number", True),
             ("settings", "iterations_run"): ("integer", True),
             ("settings", "time_limit_s"): ("number", True),
             ("scenario", "name"): ("text", True)}


def _log_document(run_dir: Path) -> dict:
    """A run's result.json as the log reads it: ValueError naming the file and the key
    when one the log needs is missing or not of its kind."""
    from ..model.fields import checked
    from .results import load_document
    doc = load_document(run_dir)
    where = run_dir / "result.json"
    for keys, (kind, optional) in _LOG_KEYS.items():
        value, name = doc, ""
        for k in keys:
            if not isinstance(value, dict):
                raise ValueError(f"{where}: {name} must be an object, got {value!r:.60}")
            name = f"{name}.{k}" if name else k
            if k not in value and not optional:
                raise ValueError(f"{where}: {name}: missing (the OMPL log needs it)")
            value = value.get(k)
        checked(f"{where}: {name}", value, kind, optional=optional)
    try:   # and whatever else the log would trip over, alone first
        _problem_key(doc)
        "\n".join(_ompl_experiment([doc]))
    except (KeyError, TypeError, AttributeError, ValueError, OverflowError) as e:
        what = f"no key {e}" if isinstance(e, KeyError) else f"{type(e).__name__}: {e}"
        raise ValueError(f"{run_dir / 'result.json'}: cannot be logged ({what})") from None
    return doc


def _ompl_experiment(docs) -> List[str]:
    names = _planner_names(docs)
    by_planner = {}
    for d in docs:
        key = (d["planner"], json.dumps(_configuration(d), sort_keys=True))
        by_planner.setdefault(names[key], []).append(d)
    props = [("time", "REAL", lambda d: d["runtime_s"]["total"]),
             ("solved", "BOOLEAN", lambda d: int(bool(d["feasible"]))),
             ("status", "ENUM", lambda d: STATUSES.index(d["status"]) if d["status"] in STATUSES else -1),
             ("best cost", "REAL", lambda d: d["objective"]["F"]),
             ("cost without terminal", "REAL", lambda d: d["objective"].get("F_plain_sum")),
             ("goal deviation ugv", "REAL", lambda d: d["metrics"].get("goal_deviation_ugv_m")),
             ("goal deviation uav", "REAL", lambda d: d["metrics"].get("goal_deviation_uav_m")),
             ("iterations", "INTEGER", lambda d: d["settings"].get("iterations_run")),
             ("seed", "INTEGER", lambda d: d["seed"])]

    def cell(v):
        if v is None or (isinstance(v, float) and not math.isfinite(v)):
            return "nan"
        return repr(float(v)) if isinstance(v, float) else str(int(v))

    name = re.sub(r"\s+", "_", docs[0].get("scenario", {}).get("name") or "agplan") or "agplan"
    from .._version import __version__
    lines = [f"agplan version {__version__}", f"Experiment {name}",
             f"Running on {socket.gethostname() or 'localhost'}",
             f"Starting at {datetime.now(timezone.utc).strftime('%Y-%m-%d %H:%M:%S')}",
             "<<<|", json.dumps(docs[0].get("scenario", {})), "|>>>",
             f"{cell(docs[0]['seed'])} is the random seed",
             f"{cell(max((d['settings'].get('time_limit_s') or 0.0) for d in docs))} seconds per run",
             "0 MB per run",
             f"{max(len(v) for v in by_planner.values())} runs per planner",
             f"{cell(sum(d['runtime_s']['total'] for d in docs))} seconds spent to collect the data",
             "1 enum type", "status|" + "|".join(STATUSES),
             f"{len(by_planner)} planners"]
    for planner, runs in by_planner.items():
        s = runs[0]["settings"]
        common = [f"{k} = {s[k]}" for k in ("particles", "iterations", "init", "N", "dt") if k in s]
        lines += [planner, f"{len(common)} common properties", *common,
                  f"{len(props)} properties for each run", *[f"{p} {t}" for p, t, _ in props],
                  f"{len(runs)} runs"]
        lines += ["".join(f"{cell(f(d))}; " for _, _, f in props) for d in runs]
        lines.append(".")
    return lines


# ---------------------------------------------------------------------------- entry
@reads_file
def export(out_dir, to: str, *, origin: Optional[Sequence[float]] = None,
           every_s: float = 1.0, force: bool = False) -> List[Path]:
    """Write `to` (one of FORMATS) for the run in `out_dir`, inside it; the paths written.
    "ompl-log" takes every run in out_dir and its subdirectories. A file of the format
    (OUTPUTS) that is there already is replaced only with `force` (ValueError naming it
    otherwise), as `agplan plan --out` treats an earlier result."""
    one_of("to", to, FORMATS)
    every_s = checked("every_s", every_s, "number", above=0, finite=True)
    folder = Path(out_dir)
    there = sorted({p.name for pattern in OUTPUTS[to] for p in folder.glob(pattern)})
    if there and not force:
        raise ValueError(f"{folder}: {', '.join(there)} exist(s) already (an earlier export); "
                         f"pass --force (Python: force=True) to replace it")
    if to == "ompl-log":
        written = _ompl_log(folder)
    else:
        run = Run(out_dir)
        if to == "csv":
            written = _csv(run)
        elif to == "geojson":
            written = _geojson(run, origin)
        elif to == "qgc":
            written = _qgc(run, origin, every_s)
        else:
            written = _rosbag(run)
    # An earlier export's file this one did not write again (a WGS84 GeoJSON it has no CRS
    # for now, an OMPL log of a problem no longer there) would not match the rest.
    for name in there:
        if folder / name not in written and (folder / name).is_file():
            (folder / name).unlink()
    return written
