"""The route of a scenario, computed once and shared by every planner that needs one.

A route is the UGV's road path from start to goal sampled every ~1 m of arc length, with
its tangent, the speed limit its curvature implies (lateral acceleration, and the UAV's
bank limit on its corridor at the same moment) braked ahead of every slow stretch, the
free width either side of the centreline, the ground under it, and the UAV's corridor
round the no-fly zones at the same samples (docs/tracker.md). The swarm's tracker
encoding and the baselines read it; the C++ core receives it as `_core.Route`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from .. import _core
from ..world.roads import road_path

__all__ = ["Route", "build_route", "build_route_from_path", "core_route", "stored_file",
           "ROUTE_ARRAYS"]

G = 9.81


@dataclass(frozen=True)
class Route:
    """Route arrays (M,) sampled at s = k * ds; see the module docstring."""
    ds: float
    x: np.ndarray
    y: np.ndarray
    tx: np.ndarray
    ty: np.ndarray
    curvature: np.ndarray
    v_limit: np.ndarray
    width_left: np.ndarray
    width_right: np.ndarray
    ground: np.ndarray
    uav_x: np.ndarray
    uav_y: np.ndarray
    uav_tx: np.ndarray
    uav_ty: np.ndarray
    uav_ratio: np.ndarray
    uav_width_left: np.ndarray
    uav_width_right: np.ndarray

    @property
    def length(self) -> float:
        return float((len(self.x) - 1) * self.ds)

    @property
    def s(self) -> np.ndarray:
        return np.arange(len(self.x)) * self.ds

    @property
    def xy(self) -> np.ndarray:
        return np.column_stack([self.x, self.y])

    @property
    def uav_xy(self) -> np.ndarray:
        return np.column_stack([self.uav_x, self.uav_y])


def _tangents(P):
    t = np.gradient(P, axis=0)
    return t / np.maximum(np.hypot(t[:, 0], t[:, 1]), 1e-12)[:, None]


def _curvature(P, ds, smooth_pts):
    from scipy import ndimage  # lazily: start-up time
    t = _tangents(P)
    ang = np.unwrap(np.arctan2(t[:, 1], t[:, 0]))
    k = np.gradient(ang, ds)
    return ndimage.uniform_filter1d(k, 2 * smooth_pts + 1, mode="nearest")


def _free_width(ok_fn, P, n, max_w, step=0.25, chunk=8):
    """How far (m) each point of P may move along n before ok_fn fails (0 if at once).
    The offsets are tried `chunk` at a time, outward, and only for the points that have
    not failed yet (a replan builds its route within its budget)."""
    d = np.arange(step, max_w + step / 2, step)
    first_bad = np.full(len(P), len(d))
    live = np.arange(len(P))
    for lo in range(0, len(d), chunk):
        if not len(live):
            break
        dd = d[lo:lo + chunk]
        pts = P[live, None, :] + dd[None, :, None] * n[live, None, :]
        ok = ok_fn(pts[..., 0].ravel(), pts[..., 1].ravel()).reshape(len(live), len(dd))
        failed = ~ok.all(axis=1)
        first_bad[live[failed]] = lo + np.argmin(ok[failed], axis=1)
        live = live[~failed]
    return np.where(first_bad > 0, d[np.maximum(first_bad - 1, 0)], 0.0)


def build_route(world, scenario, *, ds: float = 1.0, lat_fraction: float = 0.97,
                bank_fraction: float = 1.0, brake: float = 7.5, width_margin: float = 0.6,
                max_width: float = 12.0, uav_max_width: float = 25.0) -> Route:
    """The route of `scenario` on `world` along its road path (world/roads.py). Raises
    ValueError (naming the point) when no road joins the UGV's start and goal, or the UAV
    cannot pass a no-fly zone."""
    road = road_path(world, scenario.start_ugv[:2], scenario.goal_ugv[:2],
                     clearance=scenario.limits.ugv_clearance_m)
    return build_route_from_path(world, scenario, road, ds=ds, lat_fraction=lat_fraction,
                                 bank_fraction=bank_fraction, brake=brake,
                                 width_margin=width_margin, max_width=max_width,
                                 uav_max_width=uav_max_width)


def build_route_from_path(world, scenario, road_xy, *, ds: float = 1.0,
                          lat_fraction: float = 0.97, bank_fraction: float = 1.0,
                          brake: float = 7.5, width_margin: float = 0.6,
                          max_width: float = 12.0, uav_max_width: float = 25.0,
                          uav_path=None) -> Route:
    """The route along the UGV polyline `road_xy` (k, 2) from the scenario's UGV start to
    its goal (any planner's geometric path: the road graph's, A*'s, RRT*'s). The UAV's
    corridor is `uav_path` (k, 2; the same index is the same moment: a replan's current
    UAV path, APSO's segment path) or, by default, the road's detour round the no-fly
    zones (guided.uav_reference_path); either way its ends are blended onto the UAV's
    start and goal (a no-op where they are there already). Raises ValueError when the path
    is shorter than 2 m or the UAV cannot pass a no-fly zone."""
    from scipy import ndimage  # lazily: start-up time
    from .guided import blend_ends, brake_profile, uav_reference_path  # the corridor
    lim = scenario.limits
    road = np.asarray(road_xy, dtype=float)
    if road.ndim != 2 or road.shape[1] != 2 or not np.all(np.isfinite(road)):
        raise ValueError(f"route: road_xy must be a finite (k, 2) array, got shape {road.shape}")
    if len(road) < 3 or float(np.sum(np.hypot(*np.diff(road, axis=0).T))) < 2.0:
        raise ValueError(f"route: UGV start {tuple(scenario.start_ugv[:2])} and goal "
                         f"{tuple(scenario.goal_ugv[:2])} are less than 2 m apart along the road")
    z_mid = 0.5 * (lim.h_min_m + lim.h_max_m)
    if uav_path is None:
        Q = uav_reference_path(world, road, z_mid)[0]
    else:
        Q = np.asarray(uav_path, dtype=float)
        if Q.shape != road.shape or not np.all(np.isfinite(Q)):
            raise ValueError(f"route: uav_path must be a finite {road.shape} array like road_xy, "
                             f"got shape {Q.shape}")
    Q = blend_ends(Q, scenario.start_uav[:2], scenario.goal_uav[:2])
    # Resample both at the road's arc length: sample k of either is the same moment.
    s_road = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(road, axis=0).T))])
    length = float(s_road[-1])
    if not length > 2.0 * ds:
        raise ValueError(f"route: the road from the UGV's start to its goal is {length:.2f} m "
                         f"long, too short for a route")
    M = max(3, int(round(length / ds)) + 1)
    ds = length / (M - 1)
    s = np.arange(M) * ds
    s[-1] = length
    P = np.column_stack([np.interp(s, s_road, road[:, 0]), np.interp(s, s_road, road[:, 1])])
    Qs = np.column_stack([np.interp(s, s_road, Q[:, 0]), np.interp(s, s_road, Q[:, 1])])
    T = _tangents(P)
    TQ = _tangents(Qs)
    ratio = np.hypot(*np.gradient(Qs, ds, axis=0).T)

    # Speed limit: lateral acceleration on the road's curvature (its largest over +-8 m,
    # so that the pursuit's anticipation is covered), the UAV's bank on its corridor at
    # the same moment, braked ahead.
    kap = np.abs(_curvature(P, ds, 3))
    kap = ndimage.maximum_filter1d(kap, int(round(16 / ds)) + 1, mode="nearest")
    a_lat = lat_fraction * min(lim.ugv_lat_acc_max, 1e6)
    v = np.minimum(lim.ugv_v_max, np.sqrt(a_lat / np.maximum(kap, 1e-9)))
    kq = np.abs(_curvature(Qs, ds, 3))
    kq = ndimage.maximum_filter1d(kq, int(round(40 / ds)) + 1, mode="nearest")
    bank = min(lim.uav_bank_max, math.radians(80.0))
    a_bank = bank_fraction * G * math.tan(bank)
    # The UAV may cut its corridor's bends within the link, so only its bank counts.
    vq = np.sqrt(a_bank / np.maximum(kq, 1e-9))
    v = np.minimum(v, np.minimum(vq, lim.uav_v_max) / np.maximum(ratio, 1e-6))
    v = brake_profile(s, v, brake)

    # Free widths: where the UGV keeps its clearance (with a margin for tracking), and
    # where the UAV flies over low ground and outside the no-fly zones.
    N = np.column_stack([-T[:, 1], T[:, 0]])
    need = lim.ugv_clearance_m + width_margin

    def ugv_ok(x, y):
        return world.clearance(x, y) >= need

    wl = _free_width(ugv_ok, P, N, max_width)
    wr = _free_width(ugv_ok, P, -N, max_width)
    NQ = np.column_stack([-TQ[:, 1], TQ[:, 0]])
    z_low = z_mid - lim.uav_clearance_m - 4.0

    def uav_ok(x, y):
        return (world.height(x, y) <= z_low) & (world.nofly_sdf(x, y) >= 6.0) & world.contains(x, y)

    qwl = _free_width(uav_ok, Qs, NQ, uav_max_width, step=0.5)
    qwr = _free_width(uav_ok, Qs, -NQ, uav_max_width, step=0.5)
    ground = world.height(P[:, 0], P[:, 1])
    return Route(ds=float(ds), x=P[:, 0], y=P[:, 1], tx=T[:, 0], ty=T[:, 1],
                 curvature=_curvature(P, ds, 3), v_limit=v, width_left=wl, width_right=wr,
                 ground=np.asarray(ground, float), uav_x=Qs[:, 0], uav_y=Qs[:, 1],
                 uav_tx=TQ[:, 0], uav_ty=TQ[:, 1], uav_ratio=ratio,
                 uav_width_left=qwl, uav_width_right=qwr)


def stored_build_route(world, scenario) -> Route:
    """build_route(world, scenario), kept in the cache folder of the built-in worlds
    (worldgen.cache_dir()) for a built-in world: an experiment's route is the same for
    every run of it, and building it (SciPy's ndimage, the UAV's detours round the no-fly
    zones) is most of a plan's preparation. The file is named by a hash of everything the
    route is built from: the world's grids and zones, the whole scenario, and the source of
    agplan's planners, world and model (a changed builder never meets an old route)."""
    stored = _stored_route_path(world, scenario)
    if stored is not None and stored.is_file():
        try:
            with np.load(stored, allow_pickle=False) as z:
                route = Route(ds=float(z["ds"]), **{k: np.array(z[k]) for k in ROUTE_ARRAYS})
            if all(np.isfinite(getattr(route, k)).all() for k in ROUTE_ARRAYS):
                return route
        except (OSError, ValueError, KeyError, TypeError):
            pass   # damaged: built again, and stored anew
    route = build_route(world, scenario)
    if stored is not None:
        _store_route(route, stored)
    return route


ROUTE_ARRAYS = tuple(f.name for f in fields(Route) if f.name != "ds")


def _stored_route_path(world, scenario):
    return stored_file(world, scenario, "routes", ".npz")


def stored_file(world, scenario, folder: str, suffix: str, extra: str = ""):
    """The file in `folder` of the built-in worlds' cache folder (worldgen.cache_dir())
    that holds what is built from `world` and `scenario` (and `extra`, a description of
    anything else it depends on), or None: no cache folder, or not a built-in world. Its
    name is a hash of the world's grids and zones, the whole scenario, `extra` and the
    source of agplan's planners, world and model."""
    import hashlib
    from pathlib import Path
    from ..world.worldgen import cache_dir
    source = getattr(world, "source", None)
    base = cache_dir()
    if base is None or not (isinstance(source, dict) and source.get("kind") == "builtin"):
        return None
    h = hashlib.sha256()
    package = Path(__file__).resolve().parent.parent
    for part in ("planners", "world", "model"):
        for f in sorted((package / part).glob("*.py")):
            h.update(f.name.encode())
            h.update(f.read_bytes())
    h.update(repr((scenario, np.__version__, world.shape, float(world.cell_size),
                   tuple(float(v) for v in world.origin))).encode())
    h.update(extra.encode())
    for a in (world.elevation, world.drivable, *world.nofly):
        h.update(np.ascontiguousarray(a).tobytes())
    return Path(base) / folder / f"{h.hexdigest()[:24]}{suffix}"


def _store_route(route: Route, path) -> None:
    from ..world.worldgen import store_in_cache
    store_in_cache(path, lambda f: np.savez(
        f, ds=np.float64(route.ds),
        **{k: np.asarray(getattr(route, k), dtype=float) for k in ROUTE_ARRAYS}))


def core_route(route: Route) -> "_core.Route":
    """The core's copy of a route."""
    c = _core.Route()
    c.ds = float(route.ds)
    for name in ("x", "y", "tx", "ty", "v_limit", "width_left", "width_right", "ground",
                 "uav_x", "uav_y", "uav_tx", "uav_ty", "uav_ratio", "uav_width_left",
                 "uav_width_right"):
        setattr(c, name, np.ascontiguousarray(getattr(route, name), dtype=float).tolist())
    c.validate()
    return c
