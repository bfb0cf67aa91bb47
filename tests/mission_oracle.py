"""An independent check of a simulated mission's folder (agplan simulate): every constraint
recomputed from `trajectory.csv`, `result.json` (the scenario's limits, the events) and the
world `.npz` alone, with NumPy and SciPy and none of agplan's code (the grid helpers are
tests/fleet_oracle.py's, which uses none either).

`check(run_dir, world_npz)` returns a list of strings, one per broken constraint (empty:
the run holds every one): speeds, accelerations, pitch and steering bounds, the controls
replaying the states by explicit Euler from the first row, the UGV's road clearance, the
UAV's terrain clearance, its band over the ground under the UGV, the link, the world's
no-fly zones, and each event's zone from the event's time on (a new no-fly zone for the
UAV, a road block for the UGV with its clearance). A run that ends in a safe stop (status
no_solution) must end standing still; any other must reach its goals.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

import fleet_oracle as fo

G = 9.81


def _segment_distance(P, poly):
    """Distance of points P (M, 2) to the boundary of the polygon (k, 2)."""
    A = np.asarray(poly, float)
    B = np.roll(A, -1, axis=0)
    d = B - A
    rel = P[:, None, :] - A[None]
    t = np.clip(np.sum(rel * d[None], axis=2) / np.sum(d * d, axis=1)[None], 0.0, 1.0)
    return np.min(np.linalg.norm(rel - t[..., None] * d[None], axis=2), axis=1)


def replay(table, dt, wheelbase):
    """The states re-integrated from the first row by the controls of each row: (UAV
    (N+1, 7), UGV (N+1, 5)), explicit Euler of docs/discretisation.md, roll the
    coordinated turn of each segment."""
    n = len(table["t"])
    u = np.zeros((n, 7))
    g = np.zeros((n, 5))
    u[0] = [table[c][0] for c in ("uav_x", "uav_y", "uav_z", "uav_v", "uav_roll", "uav_pitch", "uav_yaw")]
    g[0] = [table[c][0] for c in ("ugv_x", "ugv_y", "ugv_v", "ugv_heading", "ugv_steer")]
    for i in range(n - 1):
        x, y, z, v, _, p, yaw = u[i]
        a, q, r = table["uav_a"][i], table["uav_pitch_rate"][i], table["uav_yaw_rate"][i]
        u[i, 4] = np.arctan(v * r * np.cos(p) / G)
        u[i + 1] = [x + v * np.cos(p) * np.cos(yaw) * dt, y + v * np.cos(p) * np.sin(yaw) * dt,
                    z + v * np.sin(p) * dt, v + a * dt, 0.0, p + q * dt, yaw + r * dt]
        gx, gy, gv, h, st = g[i]
        g[i + 1] = [gx + gv * np.cos(h) * dt, gy + gv * np.sin(h) * dt, gv + table["ugv_a"][i] * dt,
                    h + gv * np.tan(st) / wheelbase * dt, st + table["ugv_steer_rate"][i] * dt]
    u[-1, 4] = u[-2, 4]
    return u, g


def check(run_dir, world_npz, step_m: float = 0.5):
    run_dir = Path(run_dir)
    doc = json.loads((run_dir / "result.json").read_text())
    sc = doc["scenario"]
    L, dt = sc["limits"], float(sc["dt"])
    s = fo._read(run_dir / "trajectory.csv")
    elev, edt, cs, ox, oy, zones = fo._world(world_npz)
    out = []

    def bound(what, values, lo=None, hi=None, tol=fo.TOL_RATE):
        if lo is not None and np.nanmin(values) < lo - tol * max(1.0, abs(lo)):
            out.append(f"{what} {np.nanmin(values):.6g} below {lo:.6g}")
        if hi is not None and np.nanmax(values) > hi + tol * max(1.0, abs(hi)):
            out.append(f"{what} {np.nanmax(values):.6g} above {hi:.6g}")

    U = np.column_stack([s[c] for c in ("uav_x", "uav_y", "uav_z", "uav_v", "uav_roll",
                                        "uav_pitch", "uav_yaw")])
    Gv = np.column_stack([s[c] for c in ("ugv_x", "ugv_y", "ugv_v", "ugv_heading", "ugv_steer")])
    bound("UAV speed", U[:, 3], 0.0, L["uav_v_max"])
    bound("UGV speed", Gv[:, 2], 0.0, L["ugv_v_max"])
    bound("UAV acceleration", np.diff(U[:, 3]) / dt, -L["uav_a_max"], L["uav_a_max"])
    bound("UGV acceleration", np.diff(Gv[:, 2]) / dt, -L["ugv_a_max"], L["ugv_a_max"])
    bound("UAV pitch", U[:, 5], -L["uav_pitch_max"], L["uav_pitch_max"])
    bound("UGV steering", Gv[:, 4], -L["ugv_steer_max"], L["ugv_steer_max"])
    bound("UGV steering rate", s["ugv_steer_rate"][:-1], -L["ugv_steer_rate_max"], L["ugv_steer_rate_max"])
    bound("UAV yaw rate", s["uav_yaw_rate"][:-1], -L["uav_yaw_rate_max"], L["uav_yaw_rate_max"])

    # The controls replay the states from the first row.
    ru, rg = replay(s, dt, float(L["wheelbase_m"]))
    err = max(float(np.max(np.abs(ru - U))), float(np.max(np.abs(rg - Gv))))
    if err > 1e-6:
        out.append(f"the controls do not replay the states (largest difference {err:.3g})")

    # Geometry at samples along every segment.
    vmax = max(np.max(U[:, 3]), np.max(Gv[:, 2]), 1e-9)
    n = max(1, int(np.ceil(vmax * dt / step_m)))
    Du, Dg = fo._dense(U[:, :3], n), fo._dense(Gv[:, :2], n)
    when = fo._dense(np.asarray(s["t"], float)[:, None], n)[:, 0]
    bound("UGV road clearance", fo._bilinear(edt, cs, ox, oy, Dg[:, 0], Dg[:, 1]),
          lo=L["ugv_clearance_m"], tol=fo.TOL_M)
    bound("UAV terrain clearance", Du[:, 2] - fo._bilinear(elev, cs, ox, oy, Du[:, 0], Du[:, 1]),
          lo=L["uav_clearance_m"], tol=fo.TOL_M)
    h = Du[:, 2] - fo._bilinear(elev, cs, ox, oy, Dg[:, 0], Dg[:, 1])
    bound("UAV height over the ground under the UGV", h, L["h_min_m"], L["h_max_m"], tol=fo.TOL_M)
    link = np.sqrt(np.sum((Du[:, :2] - Dg) ** 2, axis=1) + h ** 2)
    bound("link", link, hi=L["link_max_m"], tol=fo.TOL_M)
    for k, poly in enumerate(zones):
        if fo._inside(Du[:, 0], Du[:, 1], poly).any():
            out.append(f"UAV inside the world's no-fly zone {k}")
    for j, ev in enumerate(doc.get("events", [])):
        late = when >= float(ev["t"]) - 1e-9
        if ev["kind"] == "nofly":
            inside = fo._inside(Du[late, 0], Du[late, 1], np.asarray(ev["polygon"], float))
            if inside.any():
                out.append(f"UAV inside event {j}'s no-fly zone after t = {ev['t']} s "
                           f"(first at t = {when[late][inside][0]:.2f} s)")
        elif ev["kind"] == "block":
            poly = np.asarray(ev["polygon"], float)
            d = _segment_distance(Dg[late], poly)
            d = np.where(fo._inside(Dg[late, 0], Dg[late, 1], poly), -d, d)
            bound(f"UGV distance to event {j}'s block", d, lo=L["ugv_clearance_m"], tol=fo.TOL_M)

    if doc["status"] == "no_solution":
        if U[-1, 3] != 0.0 or Gv[-1, 2] != 0.0:
            out.append(f"a safe stop that does not stand still at the end "
                       f"(UAV {U[-1, 3]:.3g} m/s, UGV {Gv[-1, 2]:.3g} m/s)")
    else:
        for who, P, goal in (("UAV", U[-1, :3], sc["goal_uav"]), ("UGV", Gv[-1, :2], sc["goal_ugv"])):
            miss = float(np.linalg.norm(P - np.asarray(goal, float)))
            if miss > fo.GOAL_M:
                out.append(f"{who} ends {miss:.3f} m from its goal")
    return out
