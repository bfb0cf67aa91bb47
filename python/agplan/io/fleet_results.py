"""Fleet result files: DIR/result.json with `vehicles` and DIR/vehicles/NAME.csv.

One CSV per vehicle, one row per step (names are a contract):
  UAV  t,x,y,z,v,roll,pitch,yaw,a,pitch_rate,yaw_rate
  UGV  t,x,y,z,v,heading,steer,a,steer_rate      (z: the ground under it)
the controls being those applied from that row to the next, empty on the last row.
A 1 + 1 run (today's result folder) writes vehicles/uav.csv and vehicles/ugv.csv too.
A format beside result.json's own (io.results); agplan.report.fleet_results names it too.
"""
from __future__ import annotations

import json
import math
from dataclasses import asdict, fields
from pathlib import Path
from typing import Dict

import numpy as np

from ..model.fields import reads_file
from ..model.fleet import UAV_KEYS, UGV_KEYS, Fleet, Separation, Vehicle, strip_kind
from ..model.scenario import Limits, Weights
from .results import RESULT_FILE, VEHICLES_DIR, json_ready, result_dir

__all__ = ["VEHICLE_COLUMNS", "write_vehicle_csv", "read_vehicle_csv", "write_fleet_files",
           "save_fleet_result", "pair_vehicle_entries", "fleet_to_dict", "fleet_from_dict",
           "load_fleet_result", "is_fleet_result", "VEHICLES_DIR"]

VEHICLE_COLUMNS = {
    "uav": ["t", "x", "y", "z", "v", "roll", "pitch", "yaw", "a", "pitch_rate", "yaw_rate"],
    "ugv": ["t", "x", "y", "z", "v", "heading", "steer", "a", "steer_rate"],
}
_N_CONTROLS = {"uav": 3, "ugv": 2}


def _g(x: float) -> str:
    return "%.17g" % x       # round-trips doubles: verify sees exactly the planned states


def write_vehicle_csv(path, kind: str, states, controls, dt: float, world) -> None:
    """One vehicle's CSV: states (N+1, 7 or 5), controls (N, 3 or 2)."""
    s = np.asarray(states, dtype=float)
    c = np.asarray(controls, dtype=float)
    n = len(s)
    t = np.arange(n) * dt
    if kind == "uav":
        body = np.column_stack([t, s])
    else:
        z = np.asarray(world.height(s[:, 0], s[:, 1]), dtype=float).reshape(-1)
        body = np.column_stack([t, s[:, 0], s[:, 1], z, s[:, 2:]])
    lines = [",".join(VEHICLE_COLUMNS[kind])]
    empty = "," * (_N_CONTROLS[kind] - 1)
    for i in range(n):
        row = ",".join(_g(v) for v in body[i])
        ctl = ",".join(_g(v) for v in c[i]) if i < n - 1 else empty
        lines.append(row + "," + ctl)
    Path(path).write_text("\n".join(lines) + "\n")


def read_vehicle_csv(path, kind: str) -> np.ndarray:
    """The states of a vehicle's CSV: a UAV's (N+1, 7), a UGV's (N+1, 5) (z left out).
    ValueError naming the file when it is not such a table."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such file")
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: cannot be read ({type(e).__name__})") from None
    want = VEHICLE_COLUMNS[kind]
    if not lines or lines[0].strip().split(",") != want:
        raise ValueError(f"{path}: the header must be {','.join(want)} for a {kind}")
    rows = []
    for k, line in enumerate(lines[1:], start=2):
        if not line.strip():
            if any(rest.strip() for rest in lines[k:]):
                raise ValueError(f"{path}:{k}: an empty line between the rows")
            break   # blank lines at the end (another tool's writer): the table has ended
        cells = line.split(",")
        if len(cells) != len(want):
            raise ValueError(f"{path}:{k}: {len(cells)} values, the header has {len(want)}")
        try:
            rows.append([float(c) for c in cells[:len(want) - _N_CONTROLS[kind]]])
        except ValueError:
            raise ValueError(f"{path}:{k}: not a row of numbers") from None
    if len(rows) < 2:
        raise ValueError(f"{path}: needs at least 2 rows, has {len(rows)}")
    table = np.array(rows)
    return table[:, 1:] if kind == "uav" else np.column_stack([table[:, 1:3], table[:, 4:]])


def fleet_to_dict(fleet: Fleet) -> dict:
    return {
        "name": fleet.name, "N": fleet.N, "dt": fleet.dt,
        "vehicles": [{"name": v.name, "kind": v.kind, "start": list(v.start), "goal": list(v.goal),
                      "escorts": v.escorts, "heading": v.heading, "limits": asdict(v.limits)}
                     for v in fleet.vehicles],
        "links": [list(link) for link in fleet.links],
        "separation": asdict(fleet.separation),
        "weights": list(fleet.weights.as_tuple()),
        "penalty_weight": fleet.penalty_weight, "terminal_weight": fleet.terminal_weight,
    }


def fleet_from_dict(d: dict) -> Fleet:
    """The Fleet a result.json records; ValueError naming what is wrong."""
    try:
        vs = []
        for v in d["vehicles"]:
            lim = {f.name: math.inf if v["limits"].get(f.name, 0) is None else float(v["limits"][f.name])
                   for f in fields(Limits) if f.name in v["limits"]}
            vs.append(Vehicle(str(v["name"]), v["kind"], tuple(float(c) for c in v["start"]),
                              tuple(float(c) for c in v["goal"]), Limits(**lim),
                              escorts=v.get("escorts"), heading=v.get("heading")))
        links = d.get("links", [])
        if not isinstance(links, list) or not all(
                isinstance(x, list) and len(x) == 2 and all(isinstance(n, str) for n in x)
                for x in links):
            raise ValueError(f"fleet.links must be a list of [NAME, NAME] pairs, got {links!r}")
        fleet = Fleet(vehicles=tuple(vs), links=tuple(tuple(x) for x in links),
                      separation=Separation(**d.get("separation", {})), N=int(d["N"]),
                      dt=float(d["dt"]), weights=Weights.from_sequence(d["weights"]),
                      penalty_weight=float(d.get("penalty_weight", 1e6)),
                      terminal_weight=float(d.get("terminal_weight", 1e7)),
                      name=str(d.get("name", "")))
    except (KeyError, TypeError, ValueError, AttributeError) as e:
        what = f"missing key {e}" if isinstance(e, KeyError) else f"{type(e).__name__}: {e}"
        raise ValueError(f"result.json: the fleet cannot be read ({what})") from None
    fleet.validate()
    return fleet


def _violation_dicts(violations) -> list:
    return [{"constraint": v.constraint, "vehicles": list(getattr(v, "vehicles", ())),
             "step": v.step, "value": v.value, "limit": v.limit, "message": v.message}
            for v in violations]


def _entries(fleet: Fleet, metrics: Dict[str, dict], objective: dict, delays: dict) -> list:
    out = []
    for v in fleet.vehicles:
        m = metrics[v.name]
        out.append({"name": v.name, "kind": v.kind, "escorts": v.escorts,
                    "csv": f"{VEHICLES_DIR}/{v.name}.csv", "metrics": m,
                    "arrival_time_s": m.get("arrival_time_s"),
                    "delay_s": delays.get(v.name, 0.0),
                    "objective": objective.get(v.name, {})})
    return out


def write_fleet_files(res, out: Path) -> None:
    """result.json and vehicles/NAME.csv of a FleetResult into the existing folder `out`."""
    out = Path(out)
    fleet = res.fleet
    (out / VEHICLES_DIR).mkdir(exist_ok=True)
    world = res.world
    for v in fleet.vehicles:
        write_vehicle_csv(out / VEHICLES_DIR / f"{v.name}.csv", v.kind, res.states[v.name],
                          res.controls[v.name], fleet.dt, world)
    delays = {}
    for c in res.coordination:
        delays[c["uav"]] = delays[c["ugv"]] = c["delay_s"]
    doc = {
        "planner": res.planner, "seed": res.seed, "status": res.status,
        "feasible": bool(res.feasible), "violations": _violation_dicts(res.violations),
        "fleet": fleet_to_dict(fleet), "settings": res.settings,
        "objective": {k: v for k, v in res.objective.items() if k != "vehicles"},
        "metrics": res.fleet_metrics,
        "vehicles": _entries(fleet, res.metrics, res.objective.get("vehicles", {}), delays),
        "coordination": res.coordination,
        "pairs": [{"uav": p.uav, "ugv": p.ugv, "feasible": bool(r.feasible), "status": r.status,
                   "objective": r.objective, "smoothing": r.smoothing.get("outcome"),
                   "runtime_s": r.runtime_s}
                  for p, r in zip([p for p in fleet.pairs()
                                   if p.uav == fleet.escorts_of(p.ugv)[0].name], res.pairs)],
        "runtime_s": res.runtime_s, "world": res.world_source, "message": res.message,
    }
    (out / RESULT_FILE).write_text(json.dumps(json_ready(doc), indent=2) + "\n")


def save_fleet_result(res, out_dir, *, force: bool = False) -> None:
    with result_dir(out_dir, force) as tmp:
        write_fleet_files(res, tmp)


def pair_vehicle_entries(res, out: Path, world) -> list:
    """A pair's result (PlanResult) as a 1 + 1 fleet's files: vehicles/uav.csv and
    vehicles/ugv.csv, and the `vehicles` entries of its result.json."""
    out = Path(out)
    (out / VEHICLES_DIR).mkdir(exist_ok=True)
    c = np.asarray(res.controls, dtype=float)
    m = res.metrics
    entries = []
    for name, cols, keys, escorts in (("uav", c[:, :3], UAV_KEYS, "ugv"),
                                      ("ugv", c[:, 3:], UGV_KEYS, None)):
        write_vehicle_csv(out / VEHICLES_DIR / f"{name}.csv", name,
                          res.uav if name == "uav" else res.ugv, cols, res.scenario.dt, world)
        per = {strip_kind(k): m.get(k) for k in keys}
        entries.append({"name": name, "kind": name, "escorts": escorts,
                        "csv": f"{VEHICLES_DIR}/{name}.csv", "metrics": per,
                        "arrival_time_s": per.get("arrival_time_s")})
    return entries


def is_fleet_result(doc: dict) -> bool:
    return isinstance(doc, dict) and isinstance(doc.get("fleet"), dict)


@reads_file
def load_fleet_result(out_dir):
    """(result.json as a dict, Fleet, states by name) of a fleet result folder, from
    vehicles/*.csv; ValueError naming the file and what is wrong with it."""
    out = Path(out_dir)
    path = out / RESULT_FILE
    if not path.is_file():
        raise ValueError(f"{out_dir}: no {RESULT_FILE}; not an agplan result folder")
    try:
        doc = json.loads(path.read_text())
    except (UnicodeDecodeError, ValueError, RecursionError) as e:
        raise ValueError(f"{path}: not valid JSON ({type(e).__name__})") from None
    if not is_fleet_result(doc):
        raise ValueError(f"{path}: holds no fleet")
    fleet = fleet_from_dict(doc["fleet"])
    states = {}
    for v in fleet.vehicles:
        csv = out / VEHICLES_DIR / f"{v.name}.csv"
        states[v.name] = read_vehicle_csv(csv, v.kind)
        if len(states[v.name]) != fleet.N + 1:
            # A cut file is bad input (exit 2), not a plan that misses its goal (exit 3).
            raise ValueError(f"{csv}: has {len(states[v.name])} rows, the fleet's N = "
                             f"{fleet.N} needs {fleet.N + 1}")
    return doc, fleet, states
