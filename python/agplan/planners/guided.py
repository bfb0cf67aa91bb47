"""Guided controls: a feasible, dynamically consistent plan built by closed-loop tracking.

The UGV follows `road_path` with pure pursuit under a speed profile limited by the
curvature ahead (lateral acceleration), by the UAV's path and by braking to the goal. The
UAV follows its own path: the UGV's road path pushed sideways round the no-fly zones by a
smooth lateral offset, flown at the UGV's progress so the pair stays together. Both are
simulated with agplan.model.reference.step (the one implementation of docs/discretisation.md in
the package), so the returned controls reproduce the simulated states exactly.

On a winding road a uniformly random swarm stalls at the first bend; seeding part of it
with tracked plans like these is what makes the paper's optimiser reach the goal
(docs/model.md §5).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..model.angles import wrap
from ..model.reference import G, step
from ..model.scenario import Scenario
from ..world.grid import points_in_polygon
from ..world.roads import path_heading, road_path
from .. import interrupts

__all__ = ["guided_controls", "guided_plan", "resolve_headings", "GuidedPlan",
           "uav_reference_path", "path_curvature", "brake_profile", "blend_ends"]


@dataclass(frozen=True)
class GuidedPlan:
    """The guided plan and what it was built from: controls (N, 5) effective, the states
    they produce (uav (N+1, 7), ugv (N+1, 5)), the UGV's road path and the UAV's path,
    the cruise speed used and the arrival steps (None if not arrived)."""
    controls: np.ndarray
    uav: np.ndarray
    ugv: np.ndarray
    road: np.ndarray
    uav_path: np.ndarray
    cruise: float
    arrival_ugv: Optional[int]
    arrival_uav: Optional[int]


# Tracking constants: fractions of the limits the controller plans with, so that its
# transients stay inside the verifier's bounds.
_UGV_LAT_PLAN = 4.0          # m/s^2 planned lateral acceleration (limit 6)
_UGV_LAT_HARD = 5.5          # m/s^2 steering is clipped to this (limit 6)
_UGV_ACC, _UGV_BRAKE = 3.0, 8.0      # m/s^2 commanded (limit 10); profile brakes at 2.5
_UGV_PROFILE_BRAKE = 2.5
_UAV_ACC, _UAV_BRAKE = 6.0, 15.0     # m/s^2 commanded (limit 20)
_UAV_PROFILE_BRAKE = 3.0
_UAV_BANK_PLAN = 0.65        # fraction of g tan(bank_max) the UAV's path speed plans with
_UAV_BANK_HARD = math.radians(33.0)
_ZONE_MARGIN = 6.0           # m between the UAV's path and a no-fly polygon
_OFFSET_HALF = 22            # m, half-width of the boxes that smooth the lateral offset
_FINAL_M = 3.0               # m from the goal: deadbeat final approach


def resolve_headings(world, scenario: Scenario) -> Scenario:
    """The scenario with heading_uav / heading_ugv filled in where None: the direction of
    the road path at the UGV's start (0.0 if start and goal share a cell). Where no road
    path joins them (a narrow or cut road), the straight direction to the goal: the
    problem is still well-formed, and the planner reports it infeasible."""
    if scenario.heading_uav is not None and scenario.heading_ugv is not None:
        return scenario
    try:
        P = road_path(world, scenario.start_ugv[:2], scenario.goal_ugv[:2],
                      clearance=scenario.limits.ugv_clearance_m)
    except ValueError:
        P = np.array([scenario.start_ugv[:2], scenario.goal_ugv[:2]], dtype=float)
    d = np.asarray(P[-1], float) - np.asarray(P[0], float)
    h = path_heading(P) if len(P) >= 3 else (float(np.arctan2(d[1], d[0])) if np.any(d) else 0.0)
    return scenario.with_(
        heading_uav=h if scenario.heading_uav is None else float(scenario.heading_uav),
        heading_ugv=h if scenario.heading_ugv is None else float(scenario.heading_ugv))


# ----------------------------------------------------------------------------- geometry
class _Track:
    """A polyline with arc length, for projection and lookup by arc length."""

    def __init__(self, P):
        self.P = np.asarray(P, dtype=float)
        d = np.diff(self.P, axis=0)
        self.seg = np.hypot(d[:, 0], d[:, 1])
        self.seg = np.where(self.seg > 1e-12, self.seg, 1e-12)
        self.u = d / self.seg[:, None]
        self.s = np.concatenate([[0.0], np.cumsum(self.seg)])
        self.length = float(self.s[-1])
        self.idx = np.arange(len(self.P), dtype=float)

    def project(self, x, y, hint, back=6, ahead=60):
        """Arc length and fractional index of the nearest point, searched near `hint`."""
        lo = max(0, int(hint) - back)
        hi = min(len(self.seg), int(hint) + ahead)
        A = self.P[lo:hi]
        rel_x, rel_y = x - A[:, 0], y - A[:, 1]
        t = np.clip(rel_x * self.u[lo:hi, 0] + rel_y * self.u[lo:hi, 1], 0.0, self.seg[lo:hi])
        dx = rel_x - t * self.u[lo:hi, 0]
        dy = rel_y - t * self.u[lo:hi, 1]
        j = int(np.argmin(dx * dx + dy * dy))
        k = lo + j
        return float(self.s[k] + t[j]), float(k + t[j] / self.seg[k])

    def point_at(self, s):
        s = min(max(s, 0.0), self.length)
        return (float(np.interp(s, self.s, self.P[:, 0])), float(np.interp(s, self.s, self.P[:, 1])))


def path_curvature(P, smooth_pts=3):
    """Signed curvature (1/m) at each point of a ~uniformly sampled polyline."""
    from scipy import ndimage  # lazily: start-up time
    d = np.diff(P, axis=0)
    ang = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    ds = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)
    k = np.zeros(len(P))
    k[1:-1] = np.diff(ang) / (0.5 * (ds[1:] + ds[:-1]))
    if smooth_pts > 0:
        k = ndimage.uniform_filter1d(k, 2 * smooth_pts + 1, mode="nearest")
    return k


def _normals(P):
    """Unit left normals of a polyline (central differences)."""
    t = np.gradient(P, axis=0)
    t /= np.maximum(np.hypot(t[:, 0], t[:, 1]), 1e-12)[:, None]
    return np.column_stack([-t[:, 1], t[:, 0]])


def _polygon_sdf(pts, poly):
    """Exact signed distance (m, negative inside) of points (M, 2) to a polygon (k, 2)."""
    A = np.asarray(poly, dtype=float)
    B = np.roll(A, -1, axis=0)
    d = B - A
    L2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-18)
    rel = pts[:, None, :] - A[None]
    t = np.clip(np.einsum("mkj,kj->mk", rel, d) / L2, 0.0, 1.0)
    diff = rel - t[..., None] * d[None]
    dist = np.sqrt(np.einsum("mkj,mkj->mk", diff, diff)).min(axis=1)
    return np.where(points_in_polygon(pts[:, 0], pts[:, 1], A), -dist, dist)


def _envelope(req, half):
    """A smooth function >= req (>= 0) along the path: a max filter of half-width
    `half`, three box filters of half-width `half` (a C1 piecewise-quadratic shape with
    bounded curvature), then scaled up just enough to cover the requirement again."""
    from scipy import ndimage  # lazily: start-up time
    out = ndimage.maximum_filter1d(req, 2 * half + 1, mode="nearest")
    for _ in range(3):
        out = ndimage.uniform_filter1d(out, 2 * half + 1, mode="nearest")
    need = req > 0
    if need.any():
        out = out * max(1.0, float(np.max(req[need] / np.maximum(out[need], 1e-12))))
    return out


def _runs(mask):
    """(start, stop) index pairs of the True runs of a boolean array."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    e = np.flatnonzero(np.diff(m))
    return list(zip(e[::2], e[1::2]))


def uav_reference_path(world, road, z_mid: float, margin: float = _ZONE_MARGIN,
                       half: int = _OFFSET_HALF, max_offset: float = 100.0):
    """The UAV's path: the road path (k, 2) pushed sideways, by a smooth offset along its
    left normal, at least `margin` m outside every no-fly polygon. Each passage near a
    zone goes round on the side with the smaller detour among those where the offset path
    keeps a gentle curvature and low terrain (the UAV flies at about z_mid).

    Returns (path (k, 2), offset (k,)); the same index k on the road and on this path is
    the same moment of the journey. Raises ValueError when a zone cannot be avoided
    within max_offset on either side.
    """
    P = np.asarray(road, dtype=float)
    n = _normals(P)
    grid = np.arange(0.0, max_offset + 0.25, 0.5)
    side_req = {+1: np.zeros(len(P)), -1: np.zeros(len(P))}
    for zi, poly in enumerate(world.nofly):
        near = _polygon_sdf(P, poly) < margin
        for a, b in _runs(near):
            cands = {}
            for side in (+1, -1):
                interrupts.check()
                pts = P[a:b, None, :] + side * n[a:b, None, :] * grid[None, :, None]
                sd = _polygon_sdf(pts.reshape(-1, 2), poly).reshape(b - a, len(grid))
                bad = sd < margin
                if bad[:, -1].any():
                    continue
                # Smallest offset beyond which every tried offset is clear.
                last_bad = np.where(bad.any(axis=1),
                                    len(grid) - 1 - np.argmax(bad[:, ::-1], axis=1), -1)
                req = np.zeros(len(P))
                req[a:b] = np.where(last_bad >= 0, grid[np.minimum(last_bad + 1, len(grid) - 1)], 0.0)
                off = _envelope(req, half)
                Q = P + side * off[:, None] * n
                on = off > 1e-6
                kap = np.abs(path_curvature(Q))[on].max() if on.any() else 0.0
                hmax = world.height(Q[on, 0], Q[on, 1]).max() if on.any() else 0.0
                # Prefer a side whose offset path can be flown (curvature, terrain), then
                # the smaller detour; 1/m of curvature weighs like 1000 m of offset.
                ok = kap < 1.0 / 30.0 and hmax < z_mid - 8.0
                cands[side] = (0 if ok else 1, float(req.max()) + 1000.0 * kap, req)
            if not cands:
                raise ValueError(f"no-fly zone {zi} cannot be passed within {max_offset:g} m "
                                 f"of the road near {P[(a + b) // 2].round(1).tolist()}")
            side = min(cands, key=lambda s: cands[s][:2])
            side_req[side] = np.maximum(side_req[side], cands[side][2])
    off = _envelope(side_req[+1], half) - _envelope(side_req[-1], half)
    Q = P + off[:, None] * n
    # A detour round one zone may lead into another: say so rather than fly into it.
    for zi, poly in enumerate(world.nofly):
        sd = _polygon_sdf(Q, poly)
        if sd.min() < 0.5 * margin:
            k = int(np.argmin(sd))
            raise ValueError(f"the UAV's detour passes {sd[k]:.1f} m from no-fly zone {zi} "
                             f"near {Q[k].round(1).tolist()}")
    return Q, off


# ----------------------------------------------------------------------------- profiles
def brake_profile(s, v, brake):
    """Backward pass: v[k] <= sqrt(v[k+1]^2 + 2 brake (s[k+1] - s[k])), so that every
    slow stretch is braked for in time. The stop at the goal is not in it: _stop_speed
    does that exactly (a linear interpolation of this profile would not)."""
    v = v.copy()
    ds = np.diff(s)
    for k in range(len(v) - 2, -1, -1):
        v[k] = min(v[k], math.sqrt(v[k + 1] ** 2 + 2.0 * brake * ds[k]))
    return v


def _stop_speed(d, brake, dt):
    """Speed for the next step with d m left: brake at `brake`, and never more than what
    covers d in one step (so the last step lands on the goal)."""
    if d <= 0.0:
        return 0.0
    return min(math.sqrt(2.0 * brake * d), d / dt)


# ----------------------------------------------------------------------------- main
def guided_plan(world, scenario: Scenario, speed_scale: float = 1.0,
                cruise: float = 20.0, max_cruise: float = 40.0, road=None,
                uav_path=None, blend_m: float = 60.0) -> GuidedPlan:
    """Closed-loop guided plan; see guided_controls. If the pair does not arrive within
    the horizon, the cruise speed is raised by 25 % and the plan rebuilt, up to
    max_cruise m/s; the last attempt is returned even if it does not arrive.

    `road` (k, 2) and `uav_path` (k, 2, the same moment at the same index) replace the
    road-graph path and its no-fly detour, e.g. for a piece of a longer journey; the UAV
    path's ends are moved onto the UAV's start and goal over `blend_m` m either way."""
    if not (math.isfinite(speed_scale) and speed_scale > 0):
        raise ValueError(f"speed_scale must be finite and > 0, got {speed_scale!r}")
    sc = resolve_headings(world, scenario)
    lim = sc.limits
    if road is None:
        road = road_path(world, sc.start_ugv[:2], sc.goal_ugv[:2], clearance=lim.ugv_clearance_m)
    road = np.asarray(road, dtype=float)
    if len(road) < 3:
        raise ValueError(f"guided: UGV start {tuple(sc.start_ugv[:2])} and goal "
                         f"{tuple(sc.goal_ugv[:2])} are less than 2 m apart along the road")
    z_mid = 0.5 * (lim.h_min_m + lim.h_max_m)
    qpath = uav_reference_path(world, road, z_mid)[0] if uav_path is None else uav_path
    qpath = blend_ends(qpath, sc.start_uav[:2], sc.goal_uav[:2], ramp=blend_m)
    c = cruise * speed_scale
    top = max(max_cruise, c)
    while True:
        plan = _track(world, sc, road, qpath, c)
        arrived = plan.arrival_ugv is not None and plan.arrival_uav is not None
        if arrived or c >= top - 1e-9:
            return plan
        c = min(c * 1.25, top)


def guided_controls(world, scenario: Scenario, speed_scale: float = 1.0) -> np.ndarray:
    """Controls u_i = (a_uav, pitch_rate, yaw_rate, a_ugv, steer_rate), shape (N, 5).

    Simulated from the scenario's start (None headings resolved to the road direction,
    see resolve_headings) they drive the UGV along the road to its goal and fly the UAV
    with it, round the no-fly zones, both stopping at their goals and holding there.
    `speed_scale` scales the cruise speed (20 m/s at 1.0).
    """
    return guided_plan(world, scenario, speed_scale).controls


def blend_ends(Q, start_xy, goal_xy, ramp=60.0):
    """Move the ends of the UAV's path onto its own start and goal (which may differ from
    the UGV's), fading the shift out over `ramp` m."""
    Q = np.array(Q, dtype=float)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(Q, axis=0).T))])
    d0 = np.asarray(start_xy, float)[:2] - Q[0]
    d1 = np.asarray(goal_xy, float)[:2] - Q[-1]
    w0 = 1.0 - np.clip(s / ramp, 0.0, 1.0)
    w1 = np.clip((s - (s[-1] - ramp)) / ramp, 0.0, 1.0)
    w0, w1 = w0 * w0 * (3 - 2 * w0), w1 * w1 * (3 - 2 * w1)
    return Q + w0[:, None] * d0 + w1[:, None] * d1


def _track(world, sc: Scenario, road, qpath, cruise) -> GuidedPlan:
    from scipy import ndimage  # lazily: start-up time
    lim, dt, N = sc.limits, float(sc.dt), int(sc.N)
    wheelbase = lim.wheelbase_m
    P, Q = _Track(road), _Track(qpath)
    goal_g = np.asarray(sc.goal_ugv, float)[:2]
    goal_u = np.asarray(sc.goal_uav, float)[:3]
    z_mid = 0.5 * (lim.h_min_m + lim.h_max_m)

    # UAV path speed limit from its curvature (bank and yaw-rate bounds) and braking.
    kq = np.abs(path_curvature(Q.P))
    kq = ndimage.maximum_filter1d(kq, 21, mode="nearest")
    a_bank = _UAV_BANK_PLAN * G * math.tan(min(lim.uav_bank_max, math.radians(35.0)))
    vq = np.minimum(np.sqrt(a_bank / np.maximum(kq, 1e-9)),
                    0.8 * lim.uav_yaw_rate_max / np.maximum(kq, 1e-9))
    vq = np.minimum(vq, 0.95 * lim.uav_v_max)
    vq = brake_profile(Q.s, vq, _UAV_PROFILE_BRAKE)
    # Progress ratio: metres of UAV path per metre of road at the same index.
    ratio = Q.seg / P.seg
    ratio = np.concatenate([ratio, ratio[-1:]])

    # UGV speed profile: cruise, lateral acceleration on the road's curvature (its max
    # over +-15 m, for the pursuit's anticipation), the UAV's path speed at the same
    # index, and braking ahead of every slow stretch.
    kp = np.abs(path_curvature(P.P))
    kp = ndimage.maximum_filter1d(kp, 31, mode="nearest")
    a_lat = min(_UGV_LAT_PLAN, 0.7 * lim.ugv_lat_acc_max)
    vp = np.minimum(cruise, np.sqrt(a_lat / np.maximum(kp, 1e-9)))
    vp = np.minimum(vp, 0.95 * lim.ugv_v_max)
    vp = np.minimum(vp, vq / np.maximum(ratio, 1e-6))
    vp = brake_profile(P.s, vp, _UGV_PROFILE_BRAKE)

    # UAV altitude: the band's middle over the ground under the UGV, from the start's z
    # and to the goal's z over the first and last stretches.
    ground = world.height(P.P[:, 0], P.P[:, 1])
    zq = ground + z_mid
    zq = np.maximum(zq, world.height(Q.P[:, 0], Q.P[:, 1]) + lim.uav_clearance_m + 3.0)
    ramp_up = np.clip(Q.s / 60.0, 0.0, 1.0)
    ramp_up = ramp_up * ramp_up * (3 - 2 * ramp_up)
    zq = float(sc.start_uav[2]) + ramp_up * (zq - float(sc.start_uav[2]))
    ramp_dn = np.clip((Q.s - (Q.length - 100.0)) / 70.0, 0.0, 1.0)
    ramp_dn = ramp_dn * ramp_dn * (3 - 2 * ramp_dn)
    zq = zq + ramp_dn * (goal_u[2] - zq)

    uav = np.array([*map(float, sc.start_uav[:3]), float(sc.speed_uav), 0.0, float(sc.pitch_uav),
                    float(sc.heading_uav)])
    ugv = np.array([*map(float, sc.start_ugv[:2]), float(sc.speed_ugv), float(sc.heading_ugv),
                    float(sc.steer_ugv)])
    uav_states = np.empty((N + 1, 7))
    ugv_states = np.empty((N + 1, 5))
    controls = np.empty((N, 5))
    rolls = np.empty(N)
    uav_states[0], ugv_states[0] = uav, ugv
    hint_p = hint_q = 0.0
    done_g = done_u = False
    arr_g = arr_u = None
    tan_hard = math.tan(min(0.98 * lim.ugv_steer_max, 1.5))
    lat_hard = min(_UGV_LAT_HARD, 0.92 * lim.ugv_lat_acc_max)
    yaw_hard = 0.98 * lim.uav_yaw_rate_max
    pitch_hard = 0.96 * lim.uav_pitch_max
    for i in range(N):
        interrupts.check()   # a run cancelled while seeding stops here
        # ---------------- UGV: speed from the profile, steering by pure pursuit, both
        # computed for the state i+1 that this step's kinematics already fix.
        gx, gy, gv, gh, gs = ugv
        a_g = w_g = 0.0
        v1 = gv
        if not done_g:
            x1 = gx + gv * math.cos(gh) * dt
            y1 = gy + gv * math.sin(gh) * dt
            h1 = gh + gv * math.tan(gs) / wheelbase * dt
            s1, hint_p = P.project(x1, y1, hint_p)
            ex, ey = goal_g[0] - x1, goal_g[1] - y1
            dist = math.hypot(ex, ey)
            if dist < _FINAL_M:
                rem = ex * math.cos(h1) + ey * math.sin(h1)
            else:
                rem = P.length - s1
            vt = min(float(np.interp(s1, P.s, vp)), _stop_speed(rem, _UGV_PROFILE_BRAKE, dt))
            a_g = min(max((vt - gv) / dt, -_UGV_BRAKE), _UGV_ACC)
            v1 = max(gv + a_g * dt, 0.0)
            Ld = min(max(4.0 + 0.45 * v1, 4.0), 16.0)
            if dist < Ld or s1 + Ld >= P.length:
                tx, ty = goal_g
            else:
                tx, ty = P.point_at(s1 + Ld)
            dx, dy = tx - x1, ty - y1
            ld = math.hypot(dx, dy)
            if ld > 0.2:
                alpha = wrap(math.atan2(dy, dx) - h1)
                tan_des = wheelbase * 2.0 * math.sin(alpha) / ld
            else:
                tan_des = 0.0          # on the goal: keep the wheels straight
            tmax = tan_hard
            if v1 > 1e-6:
                tmax = min(tmax, lat_hard * wheelbase / (v1 * v1))
            steer_des = math.atan(min(max(tan_des, -tmax), tmax))
            w_g = min(max((steer_des - gs) / dt, -lim.ugv_steer_rate_max),
                      lim.ugv_steer_rate_max)

        # ---------------- UAV: fly the UAV path at the UGV's progress.
        x, y, z, v, _, pitch, yaw = uav
        a_u = q_u = r_u = 0.0
        if not done_u:
            cp = math.cos(pitch)
            x1 = x + v * cp * math.cos(yaw) * dt
            y1 = y + v * cp * math.sin(yaw) * dt
            z1 = z + v * math.sin(pitch) * dt
            sig1, hint_q = Q.project(x1, y1, hint_q)
            ex, ey, ez = goal_u[0] - x1, goal_u[1] - y1, goal_u[2] - z1
            dist3 = math.sqrt(ex * ex + ey * ey + ez * ez)
            final = dist3 < _FINAL_M and Q.length - sig1 < _FINAL_M + 2.0
            # Target progress: the UAV-path point with the UGV's (next) road index.
            if done_g:
                sig_t = Q.length
                v_ff = 0.0
            else:
                kf = min(hint_p, len(Q.s) - 1.0)
                sig_t = float(np.interp(kf, Q.idx, Q.s))
                v_ff = v1 * float(np.interp(kf, Q.idx, ratio))
            # Once the UGV is parked (or the goal is near) the UAV just brakes onto its goal.
            vh = float(np.interp(sig1, Q.s, vq)) if (done_g or final) else v_ff + 0.5 * (sig_t - sig1)
            vh = min(max(vh, 0.0), float(np.interp(sig1, Q.s, vq)))
            rem = dist3 if final else max(Q.length - sig1, math.hypot(ex, ey))
            vh = min(vh, _stop_speed(rem, _UAV_PROFILE_BRAKE, dt))
            if final:
                # Deadbeat: point the next state's direction straight at the goal.
                yaw_des = math.atan2(ey, ex) if math.hypot(ex, ey) > 1e-9 else yaw
                pitch_des = math.atan2(ez, math.hypot(ex, ey)) if dist3 > 1e-9 else 0.0
                r_u = wrap(yaw_des - yaw) / dt
            else:
                Ld = min(max(6.0 + 0.8 * v, 6.0), 30.0)
                if Q.length - sig1 <= Ld:
                    tx, ty = goal_u[0], goal_u[1]
                else:
                    tx, ty = Q.point_at(sig1 + Ld)
                dx, dy = tx - x1, ty - y1
                ld = max(math.hypot(dx, dy), 1e-6)
                alpha = wrap(math.atan2(dy, dx) - yaw)
                r_u = 2.0 * max(vh, v * cp) * math.sin(alpha) / ld
                zt = float(np.interp(sig1 + 0.5 * Ld, Q.s, zq))
                w_des = min(max(0.8 * (zt - z1), -4.0), 4.0)
                pitch_des = math.asin(min(max(w_des / max(vh, v, 1.0), -math.sin(pitch_hard)),
                                          math.sin(pitch_hard)))
            pitch_des = min(max(pitch_des, -pitch_hard), pitch_hard)
            q_u = min(max((pitch_des - pitch) / dt, -lim.uav_pitch_rate_max),
                      lim.uav_pitch_rate_max)
            pitch1 = min(max(pitch + q_u * dt, -lim.uav_pitch_max), lim.uav_pitch_max)
            # Yaw rate within its bound and the bank bound of this segment (v_i, pitch_i).
            rmax = yaw_hard
            if v * cp > 1e-9:
                rmax = min(rmax, G * math.tan(min(_UAV_BANK_HARD, 0.95 * lim.uav_bank_max))
                           / (v * cp))
            r_u = min(max(r_u, -rmax), rmax)
            if final:
                v_cmd = min(vh, dist3 / dt)
            else:
                v_cmd = vh / max(math.cos(pitch1), 0.5)
            v_cmd = min(v_cmd, 0.98 * lim.uav_v_max)
            a_u = min(max((v_cmd - v) / dt, -_UAV_BRAKE), _UAV_ACC)

        u = np.array([a_u, q_u, r_u, a_g, w_g])
        uav, ugv, eff, roll = step(uav, ugv, u, dt, lim)
        uav, ugv = np.asarray(uav, float), np.asarray(ugv, float)
        controls[i], rolls[i] = eff, float(roll)
        uav_states[i + 1], ugv_states[i + 1] = uav, ugv
        if not done_g and ugv[2] < 1e-9 and math.hypot(*(ugv[:2] - goal_g)) < 0.3:
            done_g, arr_g = True, i + 1
        if not done_u and uav[3] < 1e-9 and done_g and \
                float(np.linalg.norm(uav[:3] - goal_u)) < 0.3:
            done_u, arr_u = True, i + 1
    uav_states[:N, 4] = rolls
    uav_states[N, 4] = rolls[N - 1]
    return GuidedPlan(controls, uav_states, ugv_states, P.P, Q.P, float(cruise), arr_g, arr_u)
