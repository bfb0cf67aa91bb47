"""An independent check of a fleet result folder: every constraint recomputed from
`vehicles/*.csv`, `result.json`'s fleet (limits, links, separation) and the world `.npz`
alone, with NumPy and SciPy and none of agplan's code.

`check(run_dir, world_npz)` returns a list of strings, one per broken constraint (empty:
the fleet holds every one). Samples lie every `step_m` metres along each segment, so the
checks between steps are as dense as asked; the tolerances are the verifier's order
(millimetres, 1e-6 on rates), so that two honest implementations agree.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from scipy import ndimage

TOL_M = 1e-3      # geometric bounds
TOL_RATE = 1e-6   # kinematic bounds (relative to the limit)
GOAL_M = 1.0


def _world(npz):
    with np.load(npz, allow_pickle=False) as z:
        elev = np.asarray(z["elevation"], float)
        drv = np.asarray(z["drivable"], bool)
        cs = float(z["cell_size"])
        ox, oy = (float(v) for v in z["origin"])
        zones = [np.asarray(p, float) for p in json.loads(str(z["nofly_json"]))]
    pad = np.pad(drv, 1, constant_values=False)
    edt = ndimage.distance_transform_edt(pad)[1:-1, 1:-1] * cs
    return elev, edt, cs, ox, oy, zones


def _bilinear(grid, cs, ox, oy, x, y):
    rows, cols = grid.shape
    fx = np.clip((np.asarray(x) - ox) / cs, 0, cols - 1)
    fy = np.clip((np.asarray(y) - oy) / cs, 0, rows - 1)
    c0 = np.minimum(np.floor(fx).astype(int), cols - 2)
    r0 = np.minimum(np.floor(fy).astype(int), rows - 2)
    tx, ty = fx - c0, fy - r0
    return ((1 - tx) * (1 - ty) * grid[r0, c0] + tx * (1 - ty) * grid[r0, c0 + 1]
            + (1 - tx) * ty * grid[r0 + 1, c0] + tx * ty * grid[r0 + 1, c0 + 1])


def _inside(x, y, poly):
    """Even-odd rule, points (x, y) against one closed polygon (k, 2)."""
    inside = np.zeros(np.shape(x), bool)
    px, py = poly[:, 0], poly[:, 1]
    for i in range(len(poly)):
        ax, ay, bx, by = px[i - 1], py[i - 1], px[i], py[i]
        straddle = (ay > y) != (by > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = ax + (y - ay) * (bx - ax) / (by - ay)
        inside ^= straddle & (x < xc)
    return inside


def _read(path):
    with open(path) as f:
        lines = f.read().splitlines()
    head = lines[0].strip().split(",")
    rows = [line.split(",") for line in lines[1:] if line]
    table = np.array([[float(c) if c != "" else np.nan for c in r] for r in rows])
    return {h: table[:, i] for i, h in enumerate(head)}


def _dense(P, n):
    """(M+1, d) states -> points at n samples per segment (fractions 0..1), (M*n+1, d)."""
    f = np.linspace(0.0, 1.0, n + 1)[:-1]
    seg = P[:-1, None, :] + f[None, :, None] * (P[1:] - P[:-1])[:, None, :]
    return np.vstack([seg.reshape(-1, P.shape[1]), P[-1:]])


def check(run_dir, world_npz, step_m: float = 0.5):
    run_dir = Path(run_dir)
    doc = json.loads((run_dir / "result.json").read_text())
    fleet = doc["fleet"]
    dt = float(fleet["dt"])
    elev, edt, cs, ox, oy, zones = _world(world_npz)
    out = []
    V = {v["name"]: v for v in fleet["vehicles"]}
    S = {name: _read(run_dir / "vehicles" / f"{name}.csv") for name in V}
    # Samples per segment: dense enough for the fastest vehicle of the fleet.
    vmax = max(np.nanmax(np.abs(s["v"])) for s in S.values())
    n = max(1, int(np.ceil(vmax * dt / step_m)))

    def bound(name, what, values, lo=None, hi=None, tol=TOL_RATE):
        if lo is not None and np.nanmin(values) < lo - tol * max(1.0, abs(lo)):
            out.append(f"{name}: {what} {np.nanmin(values):.6g} below {lo:.6g}")
        if hi is not None and np.nanmax(values) > hi + tol * max(1.0, abs(hi)):
            out.append(f"{name}: {what} {np.nanmax(values):.6g} above {hi:.6g}")

    pos = {}
    for name, v in V.items():
        s, L = S[name], v["limits"]
        goal = np.asarray(v["goal"], float)
        if v["kind"] == "ugv":
            P = np.column_stack([s["x"], s["y"]])
            bound(name, "speed", s["v"], 0.0, L["ugv_v_max"])
            bound(name, "acceleration", s["a"][:-1], -L["ugv_a_max"], L["ugv_a_max"])
            bound(name, "steering", s["steer"], -L["ugv_steer_max"], L["ugv_steer_max"])
            bound(name, "steering rate", s["steer_rate"][:-1], -L["ugv_steer_rate_max"], L["ugv_steer_rate_max"])
            # Kinematics: each displacement is v dt along the heading.
            dx = np.diff(s["x"]) - s["v"][:-1] * np.cos(s["heading"][:-1]) * dt
            dy = np.diff(s["y"]) - s["v"][:-1] * np.sin(s["heading"][:-1]) * dt
            if np.max(np.hypot(dx, dy)) > 1e-6:
                out.append(f"{name}: states not an Euler step of the model ({np.max(np.hypot(dx, dy)):.3g} m)")
            D = _dense(P, n)
            clr = _bilinear(edt, cs, ox, oy, D[:, 0], D[:, 1])
            bound(name, "road clearance", clr, lo=L["ugv_clearance_m"], tol=TOL_M)
            ground = _bilinear(elev, cs, ox, oy, s["x"], s["y"])
            if np.max(np.abs(ground - s["z"])) > 1e-6:
                out.append(f"{name}: z is not the ground under the UGV")
            pos[name] = np.column_stack([P, s["z"]])
        else:
            P = np.column_stack([s["x"], s["y"], s["z"]])
            bound(name, "speed", s["v"], 0.0, L["uav_v_max"])
            bound(name, "acceleration", s["a"][:-1], -L["uav_a_max"], L["uav_a_max"])
            bound(name, "pitch", s["pitch"], -L["uav_pitch_max"], L["uav_pitch_max"])
            bound(name, "pitch rate", s["pitch_rate"][:-1], -L["uav_pitch_rate_max"], L["uav_pitch_rate_max"])
            bound(name, "yaw rate", s["yaw_rate"][:-1], -L["uav_yaw_rate_max"], L["uav_yaw_rate_max"])
            bound(name, "bank", s["roll"], -L["uav_bank_max"], L["uav_bank_max"])
            D = _dense(P, n)
            above = D[:, 2] - _bilinear(elev, cs, ox, oy, D[:, 0], D[:, 1])
            bound(name, "terrain clearance", above, lo=L["uav_clearance_m"], tol=TOL_M)
            for k, poly in enumerate(zones):
                if _inside(D[:, 0], D[:, 1], poly).any():
                    out.append(f"{name}: inside no-fly zone {k}")
            pos[name] = P
        miss = np.linalg.norm(P[-1, :len(goal)] - goal)
        if miss > GOAL_M:
            out.append(f"{name}: ends {miss:.3f} m from its goal")

    def pair_distance(a, b, dims):
        A, B = _dense(pos[a][:, :dims], n), _dense(pos[b][:, :dims], n)
        return np.linalg.norm(A - B, axis=1)

    for name, v in V.items():       # each UAV against the UGV it escorts
        if v["kind"] != "uav":
            continue
        g, L = v["escorts"], v["limits"]
        band = _dense(pos[name], n)[:, 2] - _dense(pos[g], n)[:, 2]
        bound(name, f"height over the ground under {g}", band, L["h_min_m"], L["h_max_m"], tol=TOL_M)
        bound(f"{name}/{g}", "link", pair_distance(name, g, 3), hi=L["link_max_m"], tol=TOL_M)
    for a, b in fleet.get("links", []):
        hi = min(V[a]["limits"]["link_max_m"], V[b]["limits"]["link_max_m"])
        bound(f"{a}/{b}", "link", pair_distance(a, b, 3), hi=hi, tol=TOL_M)
    sep = fleet.get("separation", {"uav_m": 10.0, "ugv_m": 10.0})
    names = list(V)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            if V[a]["kind"] != V[b]["kind"]:
                continue
            uav = V[a]["kind"] == "uav"
            d = pair_distance(a, b, 3 if uav else 2)
            bound(f"{a}/{b}", "separation", d, lo=sep["uav_m" if uav else "ugv_m"], tol=TOL_M)
    return out
