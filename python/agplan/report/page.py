"""`agplan view`: one self-contained interactive page (view.html) per result folder.

The page is agplan's own: view_page/view.js beside this file draws what `view_data` gathers
with WebGL (the 3-D scene) and a 2-D canvas (the time series), no library, all inlined, so
it opens from file:// with no network (README: why not plotly.js):

* ``vehicles``  a list, one entry per vehicle: name, kind (``uav``/``ugv``), escorts (the
  UGV a UAV escorts), colour, its limits and its arrays over the steps (x, y, z, v; a UAV's
  height over the ground under its UGV, ``hog``; a UGV's road clearance); the page knows no
  vehicle by name, so a fleet's ``vehicles/NAME.csv`` files slot in as more entries;
* ``links``     each link constraint: its two vehicles, its length per step, its limit;
* ``verdict``   the verifier's, with each violation named by constraint, vehicle and step;
* ``world``     the terrain downsampled to about GRID_TARGET cells a side (roads grey on
  it), the no-fly zones as columns up to the UAV's ceiling;
* ``events``    what became known during the mission (a ``simulate`` run): each at its t;
* ``replans``   a ``simulate`` run's replans: each with its t, what it reported and the
  paths of its plan (DIR/plans/K), drawn from its t on.
"""
from __future__ import annotations

import json
import math
import re
import os
import tempfile
from pathlib import Path
from typing import Optional

import numpy as np

from ..model.fields import reads_file
from ..io.fleet_results import is_fleet_result
from ..io.results import (VIEW_FILE, load_document, load_result, load_world_for,
                          scenario_from_dict, write_result_files)

__all__ = ["view", "view_data", "VIEW_FILE", "GRID_TARGET"]

DRAW_LIFT_M = 1.0            # UGVs are drawn this far above the (downsampled) ground
GRID_TARGET = 120            # terrain cells along the longer side of the drawn surface
_UAV_COLORS = ["#d62728", "#9467bd", "#e377c2", "#ff7f0e", "#8c564b"]
_UGV_COLORS = ["#1f4fd6", "#17becf", "#2ca02c", "#7f7f7f", "#bcbd22"]
_PAIR_UAV_COLS = ("uav_x", "uav_y", "uav_z", "uav_v")
_PAIR_UGV_COLS = ("ugv_x", "ugv_y", "ugv_v")


# --------------------------------------------------------------------------- reading
def _read_table(path: Path) -> dict:
    """A CSV of numbers with a header row -> {column: array}; ValueError naming the file."""
    try:
        with open(path) as fh:
            header = fh.readline().strip().split(",")
        table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise ValueError(f"{path}: not a table of numbers ({type(e).__name__}: "
                         f"{str(e)[:120]})") from None
    if table.size == 0 or table.shape[1] != len(header):
        raise ValueError(f"{path}: {table.shape[0]} rows under a header of {len(header)} columns")
    if not np.isfinite(table).all():
        bad = int(np.argmax(~np.isfinite(table).all(axis=1)))
        raise ValueError(f"{path}: non-finite values, the first in row {bad + 1}")
    return {name: table[:, i] for i, name in enumerate(header)}


def _columns(table: dict, names, path: Path) -> list:
    missing = [c for c in names if c not in table]
    if missing:
        raise ValueError(f"{path} lacks the columns {missing}")
    return [table[c] for c in names]


def _pair_vehicles(run_dir: Path, world) -> tuple:
    """(t, vehicles) of a single pair's trajectory.csv."""
    path = run_dir / "trajectory.csv"
    table = _read_table(path)
    ux, uy, uz, uv = _columns(table, _PAIR_UAV_COLS, path)
    gx, gy, gv = _columns(table, _PAIR_UGV_COLS, path)
    t = table["t"] if "t" in table else None
    ugv = {"name": "ugv", "kind": "ugv", "escorts": None,
           "x": gx, "y": gy, "z": world.height(gx, gy), "v": gv}
    uav = {"name": "uav", "kind": "uav", "escorts": "ugv", "x": ux, "y": uy, "z": uz, "v": uv}
    return t, [uav, ugv]


def _fleet_vehicles(run_dir: Path, doc: dict, world) -> tuple:
    """(dt, vehicles) of a fleet's folder: result.json's `vehicles` entries in file order,
    each with its vehicles/NAME.csv (io.fleet_results) and its limits from `fleet`."""
    from ..io.fleet_results import VEHICLES_DIR, read_vehicle_csv
    fleet = doc["fleet"]
    limits = {v.get("name"): v.get("limits") for v in fleet.get("vehicles") or []
              if isinstance(v, dict)}
    vehicles, n = [], None
    for k, e in enumerate(doc.get("vehicles") or []):
        if not isinstance(e, dict) or not isinstance(e.get("name"), str) \
                or e.get("kind") not in ("uav", "ugv"):
            raise ValueError(f"result.json: vehicles[{k}] must have a name and a kind uav or "
                             f"ugv, got {e!r}")
        path = run_dir / str(e.get("csv") or f"{VEHICLES_DIR}/{e['name']}.csv")
        s = read_vehicle_csv(path, e["kind"])
        if n is not None and len(s) != n:
            raise ValueError(f"{path}: {len(s)} rows, the other vehicles have {n}")
        n = len(s)
        if e["kind"] == "uav":
            x, y, z, v = s[:, 0], s[:, 1], s[:, 2], s[:, 3]
        else:
            x, y, v = s[:, 0], s[:, 1], s[:, 2]
            z = world.height(x, y)
        vehicles.append({"name": e["name"], "kind": e["kind"], "escorts": e.get("escorts"),
                         "x": x, "y": y, "z": z, "v": v, "limits": limits.get(e["name"])})
    if not vehicles:
        raise ValueError("result.json: the fleet's `vehicles` list is empty")
    dt = fleet.get("dt")
    return (dt if isinstance(dt, (int, float)) and not isinstance(dt, bool) and dt > 0
            else None), vehicles


def _scenario_limits(doc: dict) -> dict:
    sc = doc.get("scenario")
    lim = sc.get("limits") if isinstance(sc, dict) else None
    return lim if isinstance(lim, dict) else {}


def _limit(lim: dict, key: str) -> Optional[float]:
    v = lim.get(key)
    if v is None or isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        return None   # switched off (null in result.json)
    return float(v)


def _vehicle_limits(kind: str, lim: dict) -> dict:
    if kind == "uav":
        return {"v_max": _limit(lim, "uav_v_max"), "h_min": _limit(lim, "h_min_m"),
                "h_max": _limit(lim, "h_max_m"), "link_max": _limit(lim, "link_max_m")}
    return {"v_max": _limit(lim, "ugv_v_max"), "clearance_min": _limit(lim, "ugv_clearance_m")}


def _derive(vehicles: list, world, lim: dict) -> list:
    """Add each vehicle's limits and per-step quantities; return the links."""
    by_name = {v["name"]: v for v in vehicles}
    if len(by_name) != len(vehicles):
        raise ValueError("result.json: two vehicles of one name")
    links, seen = [], {"uav": 0, "ugv": 0}
    for v in vehicles:
        v["limits"] = _vehicle_limits(v["kind"], {**lim, **(v.get("limits") or {})})
        palette = _UAV_COLORS if v["kind"] == "uav" else _UGV_COLORS
        v["color"] = palette[seen[v["kind"]] % len(palette)]   # the n-th of its kind
        seen[v["kind"]] += 1
        if v["kind"] == "ugv":
            v["clearance"] = world.clearance(v["x"], v["y"])
            continue
        g = by_name.get(v["escorts"])
        if g is None or g["kind"] != "ugv":
            raise ValueError(f"result.json: vehicle {v['name']} escorts {v['escorts']!r}, "
                             f"which is no UGV of the run")
        # The band and the link take the ground under the UGV as the UGV's height.
        hog = v["z"] - world.height(g["x"], g["y"])
        v["hog"] = hog
        d = np.sqrt((v["x"] - g["x"]) ** 2 + (v["y"] - g["y"]) ** 2 + hog ** 2)
        links.append({"a": v["name"], "b": g["name"], "d": d, "limit": v["limits"]["link_max"]})
    return links


def _extra_links(pairs, vehicles: list) -> list:
    """A fleet's `links: [[A, B], ...]` beyond the escorts: the 3-D distance between the
    two (a UGV at the ground under it), against A's link limit (B's if A has none)."""
    by_name = {v["name"]: v for v in vehicles}
    out = []
    for pair in pairs or []:
        if not isinstance(pair, (list, tuple)) or len(pair) != 2 \
                or not all(p in by_name for p in pair):
            raise ValueError(f"result.json: fleet.links entry {pair!r} must name two vehicles")
        a, b = by_name[pair[0]], by_name[pair[1]]
        d = np.sqrt((a["x"] - b["x"]) ** 2 + (a["y"] - b["y"]) ** 2 + (a["z"] - b["z"]) ** 2)
        limit = a["limits"].get("link_max", b["limits"].get("link_max"))
        out.append({"a": a["name"], "b": b["name"], "d": d, "limit": limit})
    return out


def _verdict(run_dir: Path, doc: dict, world, vehicles: list, pair: bool, verifier) -> dict:
    """The verdict result.json records, or, given `verifier` (agplan.verify, as `agplan
    view` passes it) and a pair's plan, the verifier's on the states in the folder, as
    `agplan verify DIR` checks them. A fleet's or a simulate run's is result.json's."""
    recorded = doc.get("violations") if isinstance(doc.get("violations"), list) else []
    source = "result.json"
    violations = [v for v in recorded if isinstance(v, dict)]
    feasible = doc.get("feasible")
    if verifier is not None and pair and "replans" not in doc:
        _, uav, ugv = load_result(run_dir)
        settings = doc.get("settings") if isinstance(doc.get("settings"), dict) else {}
        found = verifier(world, scenario_from_dict(doc.get("scenario")), uav, ugv,
                         lateral_limits=settings.get("lateral_limits", True) is not False)
        violations = [{"constraint": v.constraint, "step": v.step, "value": v.value,
                       "limit": v.limit, "message": v.message, "count": v.count} for v in found]
        feasible, source = not found, "verifier"
    names = [v["name"] for v in vehicles]
    out = []
    for v in violations:
        step = v.get("step")
        step = int(step) if isinstance(step, (int, float)) and not isinstance(step, bool) else -1
        who = v.get("vehicles") or v.get("vehicle") or _vehicle_of(str(v.get("constraint")), vehicles)
        who = [w for w in ([who] if isinstance(who, str) else list(who or [])) if w in names]
        out.append({"constraint": str(v.get("constraint", "?")), "step": step,
                    "vehicles": who, "message": str(v.get("message", "")),
                    "value": v.get("value"), "limit": v.get("limit"), "count": v.get("count", 1)})
    return {"feasible": None if feasible is None else bool(feasible), "source": source,
            "recorded_feasible": doc.get("feasible"), "violations": out}


def _vehicle_of(constraint: str, vehicles: list) -> list:
    """The vehicle a pair's constraint code is about (uav_*, ugv_*; band, link and no-fly
    zones bind the UAV); none for the whole-plan checks (shape, horizon, ...)."""
    kind = constraint.split("_")[0]
    if constraint in ("band", "link", "nofly"):
        kind = "uav"
    return [v["name"] for v in vehicles if v["kind"] == kind][:1]


# --------------------------------------------------------------------------- the world
def _ear_triangles(poly: np.ndarray) -> list:
    """Triangles (index triples) covering a simple polygon, by ear clipping."""
    idx = list(range(len(poly)))
    area = 0.5 * sum(poly[i - 1, 0] * poly[i, 1] - poly[i, 0] * poly[i - 1, 1] for i in idx)
    if area < 0:
        idx.reverse()
    tris = []

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    guard = 0
    while len(idx) > 3 and guard < 10 * len(poly) ** 2:
        guard += 1
        for k in range(len(idx)):
            a, b, c = idx[k - 1], idx[k], idx[(k + 1) % len(idx)]
            if cross(poly[a], poly[b], poly[c]) <= 0:
                continue
            inside = any(cross(poly[a], poly[b], poly[p]) >= 0 and cross(poly[b], poly[c], poly[p]) >= 0
                         and cross(poly[c], poly[a], poly[p]) >= 0
                         for p in idx if p not in (a, b, c))
            if not inside:
                tris.append((a, b, c))
                del idx[k]
                break
        else:
            break   # degenerate rest (collinear points): leave it open
    if len(idx) == 3:
        tris.append(tuple(idx))
    return tris


EAR_CLIP_MAX = 200   # vertices; a larger concave zone's column is drawn without its top


def _cap(p: np.ndarray) -> list:
    """The triangles of a column's top: a fan for a convex zone, ear clipping (cubic in
    the vertices) for a concave one of up to EAR_CLIP_MAX vertices, none above that."""
    e = np.roll(p, -1, axis=0) - p
    turn = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
    if np.all(turn >= 0) or np.all(turn <= 0):
        return [(0, a, a + 1) for a in range(1, len(p) - 1)]
    return _ear_triangles(p) if len(p) <= EAR_CLIP_MAX else []


def _column(poly, world, top: float) -> dict:
    """A no-fly zone as a Mesh3d column from the lowest ground in it up to `top`."""
    p = np.asarray(poly, dtype=float)
    if len(p) > 3 and np.allclose(p[0], p[-1]):
        p = p[:-1]
    k = len(p)
    bottom = float(np.min(world.height(p[:, 0], p[:, 1])))
    i, j, kk = [], [], []
    for a in range(k):
        b = (a + 1) % k
        i += [a, b]
        j += [b, k + b]
        kk += [k + a, k + a]
    for a, b, c in _cap(p):
        i.append(k + a)
        j.append(k + b)
        kk.append(k + c)
    return {"x": np.concatenate([p[:, 0], p[:, 0]]), "y": np.concatenate([p[:, 1], p[:, 1]]),
            "z": np.concatenate([np.full(k, bottom), np.full(k, top)]), "i": i, "j": j, "k": kk}


def _ceiling(vehicles: list, world) -> float:
    """The UAVs' ceiling: the band's top over the highest ground under a UGV they escort
    (above the highest UAV point where the band is switched off)."""
    by_name = {v["name"]: v for v in vehicles}
    tops = []
    for v in vehicles:
        if v["kind"] != "uav":
            continue
        g = by_name[v["escorts"]]
        h_max = v["limits"]["h_max"]
        ground = float(np.max(world.height(g["x"], g["y"])))
        tops.append(ground + h_max if h_max is not None else float(np.max(v["z"])) + 10.0)
    return max(tops) if tops else float(np.max(world.elevation)) + 10.0


def _world_data(world, vehicles: list) -> dict:
    from .terrain import TERRAIN_RGB, downsample
    Xs, Ys, Zs, road_share = downsample(world, target=GRID_TARGET)
    zlo, zhi = float(np.min(Zs)), float(np.max(Zs))
    # Surface colour: elevation on [0.1, 1]; road faces pinned to 0, grey in the scale.
    colour = np.where(road_share > 0.35, 0.0, 0.1 + 0.9 * (Zs - zlo) / max(zhi - zlo, 1e-9))
    scale = [[0.0, "rgb(96,96,102)"], [0.09, "rgb(96,96,102)"]]
    for k, (r, g, b) in enumerate(TERRAIN_RGB):
        scale.append([0.1 + 0.09 * k, f"rgb({r},{g},{b})"])
    top = _ceiling(vehicles, world)
    xmin, xmax, ymin, ymax = world.bounds
    return {"x": Xs[0], "y": Ys[:, 0], "z": Zs, "colour": colour, "colourscale": scale,
            "bounds": [xmin, xmax, ymin, ymax], "z_range": [zlo, zhi], "ceiling": top,
            "nofly": [_column(p, world, top) for p in world.nofly]}


EVENT_KINDS = ("nofly", "block", "delay")


def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _event_fields(e) -> Optional[tuple]:
    """(t, kind, polygon, vehicle, s) of an event as result.json records it
    ({"t", "kind", "polygon" | "vehicle", "s"}) or as the events file writes it
    ({"t", "nofly": [...]}, {"t", "delay": {"vehicle", "s"}}); None if it is neither."""
    if not isinstance(e, dict) or not _number(e.get("t")):
        return None
    kind = e.get("kind") if e.get("kind") in EVENT_KINDS else \
        next((k for k in EVENT_KINDS if k in e), None)
    if kind is None:
        return None
    delay = e.get("delay") if isinstance(e.get("delay"), dict) else e
    poly = e.get("polygon", e.get(kind)) if kind != "delay" else None
    return float(e["t"]), kind, poly, delay.get("vehicle"), delay.get("s")


def _events(doc: dict, world, top: float) -> list:
    """A simulate run's events (result.json's `events`), each at its t: a new no-fly zone
    as a column up to the ceiling, a road block as a low red column, a delay as a mark on
    the time axis."""
    out = []
    for k, e in enumerate(doc.get("events") or []):
        fields = _event_fields(e)
        if fields is None:
            raise ValueError(f"result.json: events[{k}] must have a number t and a kind "
                             f"nofly, block or delay, got {e!r}")
        t, kind, poly, vehicle, s = fields
        if kind == "delay":
            out.append({"t": t, "kind": kind, "vehicle": str(vehicle),
                        "s": float(s) if _number(s) else None})
            continue
        if not isinstance(poly, list) or len(poly) < 3:
            raise ValueError(f"result.json: events[{k}].polygon must list at least 3 points, "
                             f"got {poly!r}")
        p = np.asarray(poly, dtype=float)
        height = top if kind == "nofly" else float(np.max(world.height(p[:, 0], p[:, 1]))) + 4.0
        out.append({"t": t, "kind": kind, "column": _column(p, world, height)})
    return out


def _replans(run_dir: Path, doc: dict, world, dt: float) -> list:
    """A simulate run's `replans`, each with the paths of its plan folder (DIR/plans/K,
    an ordinary result folder: a pair's trajectory.csv or a fleet's vehicles/*.csv) and
    their times: the plan's own t where it starts at the replan's t, else counted from it."""
    out = []
    for k, r in enumerate(doc.get("replans") or []):
        if not isinstance(r, dict) or not _number(r.get("t")) or not isinstance(r.get("plan"), str):
            raise ValueError(f"result.json: replans[{k}] must have a number t and a plan "
                             f"folder, got {r!r}")
        folder = run_dir / r["plan"]
        if not (folder / "result.json").is_file():
            raise ValueError(f"result.json: replans[{k}].plan {r['plan']!r}: no result "
                             f"folder at {folder}")
        sub = load_document(folder)
        if is_fleet_result(sub):
            _, vehicles = _fleet_vehicles(folder, sub, world)
            t = None
        else:
            t, vehicles = _pair_vehicles(folder, world)
        t0 = float(r["t"])
        n = len(vehicles[0]["x"])
        if t is None or len(t) != n or abs(float(t[0]) - t0) > dt / 2:
            t = t0 + (np.arange(n) * dt if t is None or len(t) != n else t - t[0])
        fields = _event_fields(r.get("event"))
        out.append({"t": t0, "event": fields[1] if fields else "?", "t_plan": t,
                    "status": r.get("status"), "feasible": r.get("feasible"),
                    "F_before": r.get("F_before") if _number(r.get("F_before")) else None,
                    "F_after": r.get("F_after") if _number(r.get("F_after")) else None,
                    "wall_s": r.get("wall_s") if _number(r.get("wall_s")) else None,
                    "budget_s": r.get("budget_s") if _number(r.get("budget_s")) else None,
                    "paths": [{"name": v["name"], "x": v["x"], "y": v["y"],
                               "z": v["z"] + (DRAW_LIFT_M if v["kind"] == "ugv" else 0.0)}
                              for v in vehicles]})
    return out


# --------------------------------------------------------------------------- the page
@reads_file
def view_data(run_dir, world=None, verifier=None) -> dict:
    """Everything the page draws, from a result folder (result.json with trajectory.csv,
    or a fleet's vehicles/*.csv). `world` (a World or a world .npz path) overrides the
    world result.json names; `verifier` (agplan.verify) re-checks a pair's saved states
    (see _verdict). Arrays are numpy; the page rounds them."""
    from ..world import World
    run_dir = Path(run_dir)
    doc = load_document(run_dir)
    if isinstance(world, (str, Path)):
        world = World.load(world)
    if world is None:
        world = load_world_for(doc)
    pair = not is_fleet_result(doc)
    sc = doc.get("scenario") if pair and isinstance(doc.get("scenario"), dict) else {}
    if pair:
        t, vehicles = _pair_vehicles(run_dir, world)
        dt = sc.get("dt")
    else:
        dt, vehicles = _fleet_vehicles(run_dir, doc, world)
        t = None
    dt = float(dt) if isinstance(dt, (int, float)) and not isinstance(dt, bool) and dt > 0 else 0.2
    n = len(vehicles[0]["x"])
    if t is None or len(t) != n:
        t = np.arange(n) * dt
    links = _derive(vehicles, world, _scenario_limits(doc))
    if not pair:
        links += _extra_links(doc["fleet"].get("links"), vehicles)
    scene = _world_data(world, vehicles)
    objective = doc.get("objective") if isinstance(doc.get("objective"), dict) else {}
    name = str((sc if pair else doc["fleet"]).get("name") or "custom scenario")
    return {
        "title": f"{name}: {doc.get('planner', '?')}, seed {doc.get('seed', '?')}",
        "folder": run_dir.resolve().name,
        "planner": doc.get("planner"), "seed": doc.get("seed"), "status": doc.get("status"),
        "F": objective.get("F"), "dt": float(dt), "t": t,
        "vehicles": vehicles, "links": links,
        "verdict": _verdict(run_dir, doc, world, vehicles, pair, verifier),
        "world": scene, "events": _events(doc, world, scene["ceiling"]),
        "replans": _replans(run_dir, doc, world, float(dt)),
        "draw_lift_m": DRAW_LIFT_M,   # UGVs are drawn this far above the (downsampled) ground
    }


def _jsonable(obj, digits: int = 2):
    """Plain JSON values; arrays rounded to `digits` decimals (cm, and 0.01 of a colour)."""
    if isinstance(obj, dict):
        return {k: _jsonable(v, digits) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v, digits) for v in obj]
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind in "iub":
            return obj.tolist()
        a = np.round(obj.astype(float), digits).astype(object)
        a[~np.isfinite(obj)] = None   # JSON has no NaN
        return a.tolist()
    if isinstance(obj, (float, np.floating)):
        return round(float(obj), 6) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def _page(data: dict) -> str:
    here = Path(__file__).with_name("view_page")
    text = json.dumps(_jsonable(data), separators=(",", ":"), allow_nan=False)
    # Inside <script>, "</" could end the element: JSON allows writing it "<\/".
    text = text.replace("</", "<\\/")
    title = data["title"].replace("&", "&amp;").replace("<", "&lt;")
    parts = {"TITLE": title, "STYLE": (here / "view.css").read_text(), "DATA": text,
             "SCRIPT": (here / "view.js").read_text()}
    # One pass over the template: a placeholder inside a filled part (a run named
    # "{{SCRIPT}}") stays text.
    return re.sub(r"\{\{(TITLE|STYLE|DATA|SCRIPT)\}\}", lambda m: parts[m.group(1)],
                  (here / "view.html").read_text())


def view(result_or_dir, path=None, world=None, verifier=None) -> Path:
    """Write the interactive page of a run: `result_or_dir` is a result folder (the page
    goes to DIR/view.html unless `path` says where) or a PlanResult (then `path` is
    required). With `verifier=agplan.verify` (what `agplan view` and `agplan plan` pass)
    the verdict shown is the verifier's on the saved states, else the one result.json
    records. Returns the path written."""
    if isinstance(result_or_dir, (str, Path)):
        run_dir = Path(result_or_dir)
        if not run_dir.is_dir():
            raise ValueError(f"{result_or_dir}: no such result folder")
        data = view_data(run_dir, world, verifier)
        out = Path(path) if path is not None else run_dir / VIEW_FILE
    else:
        if path is None:
            raise ValueError("path: required when viewing a PlanResult (it has no folder)")
        with tempfile.TemporaryDirectory(prefix="agplan-view-") as tmp:
            write_result_files(result_or_dir, Path(tmp))
            data = view_data(tmp, world, verifier)
        data["folder"] = Path(path).stem
        out = Path(path)
    if out.is_dir():
        raise ValueError(f"path {out}: is a folder; give the page's file name")
    out.parent.mkdir(parents=True, exist_ok=True)
    # Whole or not at all: a kill while writing leaves the earlier page (or none).
    tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}")
    try:
        tmp.write_text(_page(data), encoding="utf-8")
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    return out
