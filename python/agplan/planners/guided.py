"""Guided controls: a feasible, dynamically consistent plan built by closed-loop tracking.

The tracker is the core's (cpp/src/tracker_impl.hpp, docs/tracker.md), the one the swarm's
tracker encoding runs: the UGV follows `road_path` by pure pursuit at a cruise speed held
under the route's limit (lateral acceleration, the UAV's bank on its path, braking), and
stops on its goal; the UAV follows its own path, the UGV's road path pushed sideways
round the no-fly zones by a smooth lateral offset, at the UGV's progress so the pair stays
together, and stops on its goal. The controls are re-simulated with
agplan.model.reference (the package's implementation of docs/discretisation.md), so the
returned states are exactly what the controls produce.

On a winding road a uniformly random swarm stalls at the first bend; seeding part of it
with tracked plans like these is what makes the paper's optimiser reach the goal
(docs/model.md §5).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from .. import _core
from ..model.fields import checked
from ..model.scenario import Scenario
from ..world.grid import points_in_polygon
from ..world.roads import path_heading, road_path
from .. import interrupts

__all__ = ["guided_controls", "guided_plan", "resolve_headings", "GuidedPlan",
           "uav_reference_path", "zone_passages", "detour_path", "Passage", "path_curvature", "brake_profile", "blend_ends"]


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


# The UAV's path round the no-fly zones.
_ZONE_MARGIN = 6.0           # m between the UAV's path and a no-fly polygon
_OFFSET_HALF = 22            # m, half-width of the boxes that smooth the lateral offset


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


@dataclass(frozen=True)
class Passage:
    """One stretch of the road within `margin` of a no-fly zone: road samples [a, b) near
    zone `zone`, and for each side the UAV may pass it on (+1: the road's left, -1: its
    right) the offset it needs at each road sample (`required`, (k,), 0 away from the
    stretch), whether the detour can be flown (`flyable`: gentle curvature, low terrain)
    and its `score` (the detour's largest offset plus 1000 m per 1/m of curvature)."""
    zone: int
    a: int
    b: int
    required: dict
    flyable: dict
    score: dict

    @property
    def sides(self) -> tuple:
        """The sides the UAV can pass on, in the order of the default rule's preference."""
        return tuple(sorted(self.required, key=lambda s: (not self.flyable[s], self.score[s])))

    def reach(self, side: int, half: int = _OFFSET_HALF) -> float:
        """The largest lateral offset (m) of the UAV from the road on `side`."""
        return float(_envelope(self.required[side], half).max())


def zone_passages(world, road, z_mid: float, margin: float = _ZONE_MARGIN,
                  half: int = _OFFSET_HALF, max_offset: float = 100.0) -> list:
    """The road's passages near the no-fly zones (Passage), in the order of the zones and
    along the road; a side appears where the UAV clears the zone by `margin` within
    `max_offset` of the road. Raises ValueError when a zone cannot be avoided on either
    side."""
    P = np.asarray(road, dtype=float)
    n = _normals(P)
    grid = np.arange(0.0, max_offset + 0.25, 0.5)
    out = []
    for zi, poly in enumerate(world.nofly):
        near = _polygon_sdf(P, poly) < margin
        for a, b in _runs(near):
            required, flyable, score = {}, {}, {}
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
                required[side] = req
                flyable[side] = bool(kap < 1.0 / 30.0 and hmax < z_mid - 8.0)
                score[side] = float(req.max()) + 1000.0 * kap
            if not required:
                raise ValueError(f"no-fly zone {zi} cannot be passed within {max_offset:g} m "
                                 f"of the road near {P[(a + b) // 2].round(1).tolist()}")
            out.append(Passage(zi, int(a), int(b), required, flyable, score))
    return out


def uav_reference_path(world, road, z_mid: float, margin: float = _ZONE_MARGIN,
                       half: int = _OFFSET_HALF, max_offset: float = 100.0, sides=None):
    """The UAV's path: the road path (k, 2) pushed sideways, by a smooth offset along its
    left normal, at least `margin` m outside every no-fly polygon. Each passage near a
    zone (zone_passages) goes round on the side `sides[i]` (+1 left of the road, -1 right;
    i the passage's index) where `sides` names one, else on the side with the smaller
    detour among those where the offset path keeps a gentle curvature and low terrain
    (the UAV flies at about z_mid).

    Returns (path (k, 2), offset (k,)); the same index k on the road and on this path is
    the same moment of the journey. Raises ValueError when a zone cannot be avoided
    within max_offset on either side (or on the side `sides` asks for), or when a detour
    leads into another zone.
    """
    P = np.asarray(road, dtype=float)
    return detour_path(world, P, zone_passages(world, P, z_mid, margin, half, max_offset),
                       sides, margin, half, max_offset)


def detour_path(world, road, passages, sides=None, margin: float = _ZONE_MARGIN,
                half: int = _OFFSET_HALF, max_offset: float = 100.0):
    """uav_reference_path from the road's passages (zone_passages(world, road, ...)), found
    once for every choice of `sides`."""
    P = np.asarray(road, dtype=float)
    n = _normals(P)
    side_req = {+1: np.zeros(len(P)), -1: np.zeros(len(P))}
    for i, p in enumerate(passages):
        side = p.sides[0] if sides is None or i not in sides else sides[i]
        if side not in p.required:
            raise ValueError(f"no-fly zone {p.zone} cannot be passed on the road's "
                             f"{'left' if side > 0 else 'right'} within {max_offset:g} m "
                             f"near {P[(p.a + p.b) // 2].round(1).tolist()}")
        side_req[side] = np.maximum(side_req[side], p.required[side])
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
    slow stretch is braked for in time. The stop at the goal is not in it: the tracker's
    final approach does that exactly."""
    v = v.copy()
    ds = np.diff(s)
    for k in range(len(v) - 2, -1, -1):
        v[k] = min(v[k], math.sqrt(v[k + 1] ** 2 + 2.0 * brake * ds[k]))
    return v


# ----------------------------------------------------------------------------- main
def guided_plan(world, scenario: Scenario, speed_scale: float = 1.0,
                cruise: float = 20.0, max_cruise: float = 40.0, road=None,
                uav_path=None, blend_m: float = 60.0) -> GuidedPlan:
    """Closed-loop guided plan by the core's tracker; see guided_controls. If the pair
    does not arrive within the horizon, the cruise speed is raised by 25 % and the plan
    rebuilt, up to max_cruise m/s (never above the route's speed limit); the last attempt
    is returned even if it does not arrive.

    `road` (k, 2) and `uav_path` (k, 2, the same moment at the same index) replace the
    road-graph path and its no-fly detour, e.g. for a piece of a longer journey; the UAV
    path's ends are moved onto the UAV's start and goal over `blend_m` m either way."""
    speed_scale = checked("speed_scale", speed_scale, "number", above=0, finite=True)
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
    from .route import build_route_from_path, core_route
    route = build_route_from_path(world, sc, road, uav_path=qpath, **_ROUTE)
    track = (route, core_route(route), road, qpath)
    c = cruise * speed_scale
    # Above the route's highest limit a faster cruise drives the same plan.
    top = min(max(max_cruise, c), max(c, float(np.max(route.v_limit))))
    while True:
        interrupts.check()   # a run cancelled while seeding stops here
        plan = _track(world, sc, track, c)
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


# The guided plan's tracker: the core's (docs/tracker.md) with more knots than the swarm's,
# so that the speed knots can follow the cruise speed along the route's limit, a speed
# knot bound low enough for the slow cruise of a short segment, and gentler fractions of
# the limits than the swarm's tracker: guided plans are seeds that leave the optimiser
# room, and a smoothing that keeps its curves (docs/model.md §6).
_TRACKER = {"knots": 64, "speed_min": 0.01,
            "accel_fraction": 0.3,          # of ugv_a_max / uav_a_max: 3 and 6 m/s^2
            "stop_brake": 2.5, "uav_stop_brake": 3.0,   # m/s^2, within those
            "lat_fraction": 0.92,           # of ugv_lat_acc_max, the steering clamp
            # a calmer UAV loop (the swarm's: 0.5 and 2 /s), which turns about as much as
            # the road's bends need: the swarm's wobble shows as heading change
            "uav_gain": 0.4, "yaw_gain": 0.7,
            # a seed drives on where its UGV grazes the road's edge (APSO's segments start
            # where the last one ended): the swarm repairs that, not a plan at rest
            "lost_clearance": 0.0}
# The route's speed limit: 2/3 of the lateral acceleration limit, 65 % of the UAV's bank,
# braking at 2.5 m/s^2 ahead of every slow stretch.
_ROUTE = {"lat_fraction": 2.0 / 3.0, "bank_fraction": 0.65, "brake": 2.5}
# The arrival the guided plan reports: at rest this near its goal (m).
_ARRIVED_M = 0.3


def _guided_knots(route, tracker, cruise: float, z_over_ground: float,
                 z_start: float, ramp_m: float = 60.0) -> np.ndarray:
    """Knots (K, 5) along `route` that ride at most `cruise` m/s and at most the route's
    limit, on the centreline, the UAV over the UGV (no lead, no offset) at `z_over_ground`,
    reached from its start's height over the ground `z_start` over the first `ramp_m` m
    (a smoothstep: the climb starts and ends gently). Each speed knot is the cruise over
    the highest limit within one knot spacing of it: between two knots the speed never
    passes the cruise."""
    K = int(tracker.knots)
    s = np.asarray(route.s, float)
    v = np.asarray(route.v_limit, float)
    at = np.linspace(0.0, route.length, K)
    h = route.length / (K - 1)
    top = np.array([v[(s >= a - h) & (s <= a + h)].max() for a in at])
    ramp = np.clip(at / ramp_m, 0.0, 1.0)
    ramp = ramp * ramp * (3.0 - 2.0 * ramp)
    kn = np.zeros((K, 5))
    kn[:, 0] = np.clip(cruise / np.maximum(top, 1e-6), tracker.speed_min, 1.0)
    kn[:, 4] = z_start + ramp * (z_over_ground - z_start)
    return kn


def _arrival(at_rest: np.ndarray, near: np.ndarray, after: int = 0) -> Optional[int]:
    """The first state index >= max(1, after) at rest near its goal, or None."""
    ok = at_rest & near
    ok[:max(1, after)] = False
    idx = np.flatnonzero(ok)
    return int(idx[0]) if len(idx) else None


def _track(world, sc: Scenario, track, cruise) -> GuidedPlan:
    """The core's tracker at `cruise` along track = (route, its core copy, the road, the
    UAV's path), re-simulated by the NumPy reference (whose states GuidedPlan holds)."""
    from ..model.bridge import core_scenario, core_world
    from ..model.reference import simulate
    route, croute, road, qpath = track
    lim = sc.limits
    tracker = _core.TrackerConfig()
    for key, value in _TRACKER.items():
        setattr(tracker, key, value)
    kn = _guided_knots(route, tracker, cruise, 0.5 * (lim.h_min_m + lim.h_max_m),
                      float(sc.start_uav[2]) - float(route.ground[0]))
    out = _core.simulate_tracker(core_world(world), core_scenario(sc), croute, tracker, kn,
                                 _core.Margins.zero())
    r = simulate(world, sc, np.asarray(out["controls"]))
    goal_g = np.asarray(sc.goal_ugv, float)[:2]
    goal_u = np.asarray(sc.goal_uav, float)[:3]
    arr_g = _arrival(r.ugv[:, 2] < 1e-9, np.hypot(*(r.ugv[:, :2] - goal_g).T) < _ARRIVED_M)
    arr_u = None if arr_g is None else _arrival(
        r.uav[:, 3] < 1e-9, np.linalg.norm(r.uav[:, :3] - goal_u, axis=1) < _ARRIVED_M, arr_g)
    return GuidedPlan(r.controls, r.uav, r.ugv, np.asarray(road, float), np.asarray(qpath, float),
                      float(cruise), arr_g, arr_u)
