"""Files other tools read: DIR/result.json and DIR/trajectory.csv (names are a contract)."""
from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, fields
from pathlib import Path

import numpy as np

from ..model.scenario import Limits, Scenario, Weights

__all__ = ["save_result", "load_result", "TRAJECTORY_COLUMNS", "scenario_to_dict",
           "scenario_from_dict", "load_world_for"]

STATE_COLUMNS = ["t", "uav_x", "uav_y", "uav_z", "uav_v", "uav_roll", "uav_pitch", "uav_yaw",
                 "ugv_x", "ugv_y", "ugv_v", "ugv_heading", "ugv_steer"]
# The control applied from this row to the next (0 on the last row).
CONTROL_COLUMNS = ["uav_a", "uav_pitch_rate", "uav_yaw_rate", "ugv_a", "ugv_steer_rate"]
TRAJECTORY_COLUMNS = STATE_COLUMNS + CONTROL_COLUMNS


def _num(x):
    """JSON has no inf/NaN: a switched-off limit (inf) is written as null."""
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def _clean(obj):
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [_clean(v) for v in obj.tolist()]
    return _num(obj)


def scenario_to_dict(sc: Scenario) -> dict:
    return {
        "name": sc.name,
        "start_uav": [float(v) for v in sc.start_uav],
        "goal_uav": [float(v) for v in sc.goal_uav],
        "start_ugv": [float(v) for v in sc.start_ugv],
        "goal_ugv": [float(v) for v in sc.goal_ugv],
        "heading_uav": sc.heading_uav, "heading_ugv": sc.heading_ugv,
        "speed_uav": sc.speed_uav, "pitch_uav": sc.pitch_uav,
        "speed_ugv": sc.speed_ugv, "steer_ugv": sc.steer_ugv,
        "N": sc.N, "dt": sc.dt,
        "limits": asdict(sc.limits),
        "weights": list(sc.weights.as_tuple()),
        "penalty_weight": sc.penalty_weight, "terminal_weight": sc.terminal_weight,
    }


def scenario_from_dict(d: dict) -> Scenario:
    lim = {f.name: (math.inf if d["limits"].get(f.name, 0) is None else float(d["limits"][f.name]))
           for f in fields(Limits) if f.name in d["limits"]}
    return Scenario(start_uav=tuple(d["start_uav"]), goal_uav=tuple(d["goal_uav"]),
                    start_ugv=tuple(d["start_ugv"]), goal_ugv=tuple(d["goal_ugv"]),
                    N=int(d["N"]), dt=float(d["dt"]), heading_uav=d.get("heading_uav"),
                    heading_ugv=d.get("heading_ugv"), limits=Limits(**lim),
                    **{k: float(d.get(k, 0.0)) for k in ("speed_uav", "pitch_uav", "speed_ugv", "steer_ugv")},
                    weights=Weights.from_sequence(d["weights"]),
                    penalty_weight=float(d.get("penalty_weight", 1e6)),
                    terminal_weight=float(d.get("terminal_weight", 1e7)), name=d.get("name", ""))


def _violation_dicts(violations) -> list:
    return [{"constraint": v.constraint, "step": v.step, "value": v.value,
             "limit": v.limit, "message": v.message} for v in violations]


def _raw_summary(raw: dict) -> dict:
    """The plan before smoothing, without its arrays (trajectory.csv holds the returned one)."""
    if not raw:
        return {}
    return {"feasible": bool(raw["feasible"]), "violations": _violation_dicts(raw["violations"]),
            "objective": raw["objective"], "metrics": raw["metrics"]}


def save_result(res, out_dir) -> None:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    doc = {
        "planner": res.planner,
        "seed": res.seed,
        "status": res.status,
        "feasible": bool(res.feasible),
        "violations": _violation_dicts(res.violations),
        "settings": res.settings,
        "scenario": scenario_to_dict(res.scenario),
        "objective": res.objective,
        "metrics": res.metrics,
        "runtime_s": res.runtime_s,
        "world": res.world_source,
        "message": res.message,
        "history": res.history,
        "raw": _raw_summary(getattr(res, "raw", None) or {}),
        "smoothing": getattr(res, "smoothing", None) or {},
    }
    for key, value in getattr(res, "extra", {}).items():
        doc[key] = value
    tmp = out / "result.json.tmp"
    tmp.write_text(json.dumps(_clean(doc), indent=2) + "\n")
    os.replace(tmp, out / "result.json")
    n = res.uav.shape[0]
    ctl = np.zeros((n, 5))
    ctl[:-1] = res.controls
    table = np.column_stack([np.arange(n) * res.scenario.dt, res.uav, res.ugv, ctl])
    # %.17g round-trips doubles, so `agplan verify DIR` sees exactly the planned states.
    np.savetxt(out / "trajectory.csv", table, delimiter=",", fmt="%.17g",
               header=",".join(TRAJECTORY_COLUMNS), comments="")


def load_result(out_dir):
    """(result.json as a dict, UAV states (N+1, 7), UGV states (N+1, 5))."""
    out = Path(out_dir)
    doc = json.loads((out / "result.json").read_text())
    with open(out / "trajectory.csv") as fh:
        header = fh.readline().strip().split(",")
    table = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1, ndmin=2)
    col = {name: i for i, name in enumerate(header)}
    missing = [c for c in STATE_COLUMNS if c not in col]
    if missing:
        raise ValueError(f"{out / 'trajectory.csv'} lacks the columns {missing}")
    uav = table[:, [col[c] for c in STATE_COLUMNS[1:8]]]
    ugv = table[:, [col[c] for c in STATE_COLUMNS[8:]]]
    return doc, uav, ugv


def load_world_for(doc: dict):
    """The world a saved result was planned on."""
    from ..world import World
    from ..world import paper_world
    src = doc.get("world") or {}
    kind = src.get("kind", "builtin")
    if kind == "npz":
        return World.load(src["path"])
    if kind == "dem":
        from ..io.terrain import load_source
        return load_source(src)
    if kind == "builtin" and src.get("name", "paper") == "paper":
        return paper_world(**({"cell_size": src["cell_size"]} if "cell_size" in src else {}))
    raise ValueError(f"the result was planned on a world it does not record (world = {src!r}); "
                     f"save that world (World.save) and pass it with --world FILE.npz")
