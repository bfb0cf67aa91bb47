"""PCHIP smoothing of a finished plan (docs/model.md §6, the paper's Sec. 4.4).

Control points are states of the raw plan picked by time index; a PCHIP per coordinate
(UAV x, y, z and UGV x, y) through them, over time, is resampled at the N+1 step times.
The other states follow from the positions by forward differences, so that the smoothed
states are an exact explicit-Euler integration of docs/discretisation.md (speed, pitch
and yaw of state i describe segment i, the UGV's steering is the one that turns its
heading from segment i to segment i+1). The verifier judges the result; on a violation
the positions are projected (UGV pulled back toward the raw path for its clearance, UAV
pulled back toward the raw path out of no-fly zones, toward the UGV for the link, raised
or lowered into its band and clearance), and if that is not enough N_point more control
points, at the violations first, pin the curve closer to the raw plan, up to T_max times.
A plan that never verifies is returned raw.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Optional

import numpy as np

from .._core import GRAVITY as G
from ..check.verify import verify
from ..model import bridge
from ..model.scenario import Margins, Scenario
from .. import interrupts

__all__ = ["SmoothParams", "SmoothResult", "smooth", "states_from_positions",
           "leave_along_start", "OUTCOMES"]

# What smooth() did; PlanResult.smoothing["outcome"] is one of these.
OUTCOMES = ("smoothed", "smoothed_after_projection", "fallback_raw", "off", "interrupted")

_STILL_M = 1e-9   # a segment shorter than this is "not moving": heading and pitch are held


@dataclass(frozen=True)
class SmoothParams:
    """Settings of the smoothing. Defaults are the ones that smooth every experiment's
    plan on the built-in world on the first fit (see README "Smoothing").

    m_point: control points of the first fit, evenly spaced in time (the start, the last
      still step before departure, the arrival and the end are always added).
    n_point: control points added on each retry, at the violating steps first.
    t_max: retries after the first fit; 0 means one fit and no retry.
    margin_m: how far inside a geometric bound a projection aims.
    window: half-width (steps) over which a projection is spread so that it stays smooth.
    """
    m_point: int = 51
    n_point: int = 25
    t_max: int = 8
    margin_m: float = 0.3
    window: int = 8

    def validate(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "margin_m":
                if not (isinstance(v, (int, float)) and np.isfinite(v) and v >= 0):
                    raise ValueError(f"smooth_params.margin_m must be finite and >= 0, got {v!r}")
                continue
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                raise ValueError(f"smooth_params.{f.name} must be an integer, got {v!r}")
        if self.m_point < 2:
            raise ValueError(f"smooth_params.m_point must be >= 2 (the two ends), got {self.m_point!r}")
        if self.n_point < 1:
            raise ValueError(f"smooth_params.n_point must be >= 1, got {self.n_point!r}")
        if self.t_max < 0:
            raise ValueError(f"smooth_params.t_max must be >= 0, got {self.t_max!r}")
        if self.window < 0:
            raise ValueError(f"smooth_params.window must be >= 0, got {self.window!r}")


@dataclass(frozen=True)
class SmoothResult:
    """uav (N+1, 7), ugv (N+1, 5), controls (N, 5) reconstructed and clipped, objective
    (model.bridge.OBJECTIVE_KEYS) of the returned states; outcome one of OUTCOMES; tries = fits
    made; control_points of the returned fit (0 when raw); reason in words."""
    uav: np.ndarray
    ugv: np.ndarray
    controls: np.ndarray
    objective: dict
    outcome: str
    tries: int
    control_points: int
    reason: str

    @property
    def smoothed(self) -> bool:
        return self.outcome in ("smoothed", "smoothed_after_projection")


# --------------------------------------------------------------------------- states

def _fill_index(moving: np.ndarray) -> Optional[np.ndarray]:
    """For each segment, the index of the moving segment whose direction it takes: its
    own if moving, else the last moving one before it, else the first one after it.
    None when nothing moves."""
    n = len(moving)
    if not moving.any():
        return None
    idx = np.where(moving, np.arange(n), -1)
    idx = np.maximum.accumulate(idx)
    idx[idx < 0] = int(np.argmax(moving))
    return idx


def _align(angles: np.ndarray, i: int, ref: float) -> np.ndarray:
    """Unwrapped `angles` shifted by a whole number of turns so that angles[i] is within
    pi of `ref`."""
    return angles - 2 * np.pi * np.round((angles[i] - ref) / (2 * np.pi))


def leave_along_start(xyz, xy, yaw0: float, pitch0: float, heading0: float):
    """The positions with each vehicle's first move along its start direction, lengths
    kept: the UGV's first move (its heading cannot change before it moves) along heading0,
    the UAV's first segment along (yaw0, pitch0) when it moves from the start (a UAV at
    rest may turn before it leaves). A fit through the raw plan's points leaves a few
    1e-4 rad off otherwise, which the start state would inherit."""
    xyz = np.array(xyz, dtype=float)
    xy = np.array(xy, dtype=float)
    e = np.diff(xy, axis=0)
    dg = np.hypot(e[:, 0], e[:, 1])
    if (dg > _STILL_M).any():
        j = int(np.argmax(dg > _STILL_M))
        xy[j + 1] = xy[j] + dg[j] * np.array([np.cos(heading0), np.sin(heading0)])
    d0 = float(np.linalg.norm(xyz[1] - xyz[0]))
    if d0 > _STILL_M:
        xyz[1] = xyz[0] + d0 * np.array([np.cos(pitch0) * np.cos(yaw0),
                                     np.cos(pitch0) * np.sin(yaw0), np.sin(pitch0)])
    return xyz, xy


def states_from_positions(xyz, xy, dt: float, wheelbase: float, *, yaw0: float = 0.0,
                          heading0: float = 0.0, steer0: float = 0.0, pitch0: float = 0.0):
    """UAV states (N+1, 7) and UGV states (N+1, 5) whose explicit-Euler integration
    (docs/discretisation.md) gives the UAV positions xyz (N+1, 3) and the UGV positions
    xy (N+1, 2) exactly.

    State i's speed, pitch and yaw (heading) are those of segment i; a vehicle standing
    still keeps its last direction (before it first moves: the start's yaw0, pitch0 and
    heading0; never moving: the same). Roll is the coordinated turn of segment i. The UGV's
    steering turns the heading of segment i into that of segment i+1; on the last
    segment it is held, and while standing still it keeps its last value (steer0 before
    the first move).
    """
    xyz = np.asarray(xyz, dtype=float)
    xy = np.asarray(xy, dtype=float)
    n = len(xyz) - 1
    uav = np.empty((n + 1, 7))
    ugv = np.empty((n + 1, 5))
    uav[:, :3], ugv[:, :2] = xyz, xy

    d = np.diff(xyz, axis=0)
    horiz = np.hypot(d[:, 0], d[:, 1])
    dist = np.hypot(horiz, d[:, 2])
    fill = _fill_index(dist > _STILL_M)
    if fill is None:
        yaw = np.full(n, yaw0)
        pitch = np.full(n, pitch0)
    else:
        yaw = np.unwrap(np.arctan2(d[:, 1], d[:, 0])[fill])
        pitch = np.arctan2(d[:, 2], horiz)[fill]
        # Standing before the first move, the UAV keeps the start's pitch and yaw (the
        # start state is the scenario's, whatever direction it leaves in) and turns in
        # the last still segment.
        still = int(np.argmax(dist > _STILL_M))
        yaw = _align(yaw, still, yaw0)
        pitch[:still] = pitch0
        yaw[:still] = yaw0
    v = dist / dt
    uav[:n, 3], uav[n, 3] = v, v[-1]
    uav[:n, 5], uav[n, 5] = pitch, pitch[-1]
    uav[:n, 6], uav[n, 6] = yaw, yaw[-1]
    yaw_rate = np.append(np.diff(yaw), 0.0) / dt
    roll = np.arctan(v * yaw_rate * np.cos(pitch) / G)
    uav[:n, 4], uav[n, 4] = roll, roll[-1]

    e = np.diff(xy, axis=0)
    dg = np.hypot(e[:, 0], e[:, 1])
    moving = dg > _STILL_M
    fill = _fill_index(moving)
    if fill is None:
        heading = np.full(n, heading0)
    else:
        # A car cannot turn on the spot: until it first moves it keeps heading0, and it
        # leaves along it (smooth() puts the first move there).
        still = int(np.argmax(moving))
        heading = _align(np.unwrap(np.arctan2(e[:, 1], e[:, 0])[fill]), still, heading0)
        heading[:still] = heading0
    vg = dg / dt
    steer = np.full(n, np.nan)
    turn = moving[:-1]
    steer[:-1][turn] = np.arctan(wheelbase * np.diff(heading)[turn] / (vg[:-1][turn] * dt))
    # Standing still (and the last segment): the steering is held.
    known = np.isfinite(steer)
    if known.any():
        k = np.where(known, np.arange(n), -1)
        k = np.maximum.accumulate(k)
        first = int(np.argmax(known))
        k[k < 0] = first
        steer = steer[k]
        steer[:first] = steer0    # the start's steering until the wheels first turn
    else:
        steer[:] = steer0
    ugv[:n, 2], ugv[n, 2] = vg, vg[-1]
    ugv[:n, 3] = heading
    ugv[n, 3] = heading[-1] + vg[-1] * np.tan(steer[-1]) / wheelbase * dt
    ugv[:n, 4], ugv[n, 4] = steer, steer[-1]
    return uav, ugv


# --------------------------------------------------------------------------- fitting

def _still_runs(pos: np.ndarray):
    """(last step still at the start, first step of the final stand-still): anchors that
    keep the departure and the arrival where the raw plan has them."""
    n = len(pos) - 1
    at_start = np.all(pos == pos[0], axis=1)
    depart = int(np.argmin(at_start)) - 1 if not at_start.all() else n
    at_end = np.all(pos == pos[-1], axis=1)
    stays = np.logical_and.accumulate(at_end[::-1])[::-1]
    arrive = int(np.argmax(stays))
    return max(depart, 0), arrive


def _initial_points(raw_u: np.ndarray, raw_g: np.ndarray, m_point: int) -> np.ndarray:
    n = len(raw_u) - 1
    pts = set(np.round(np.linspace(0, n, m_point)).astype(int).tolist())
    pts.update((0, 1, n - 1, n))
    pts.update(_still_runs(raw_u[:, :3]))
    pts.update(_still_runs(raw_g[:, :2]))
    return np.array(sorted(p for p in pts if 0 <= p <= n))


def _add_points(pts: np.ndarray, violations, n_point: int, n: int) -> np.ndarray:
    """n_point more control points: at the violating steps first (spread evenly over
    them when there are more), then in the middles of the widest gaps."""
    have = set(pts.tolist())
    cand = sorted({s for v in violations for s in (v.step, v.step + 1)
                   if 0 <= s <= n and s not in have})
    if len(cand) > n_point:
        cand = [cand[i] for i in np.round(np.linspace(0, len(cand) - 1, n_point)).astype(int)]
    new = list(dict.fromkeys(cand))
    cur = np.array(sorted(have.union(new)))
    while len(new) < n_point:
        gaps = np.diff(cur)
        j = int(np.argmax(gaps))
        if gaps[j] < 2:
            break
        mid = int(cur[j] + gaps[j] // 2)
        new.append(mid)
        cur = np.insert(cur, j + 1, mid)
    return np.array(sorted(have.union(new)))


def _fit(raw: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """PCHIP through raw[pts] over the step index, resampled at every step; the control
    points themselves are kept exactly."""
    steps = np.arange(len(raw))
    from scipy.interpolate import PchipInterpolator  # lazily: start-up time
    out = PchipInterpolator(pts, raw[pts], axis=0)(steps)
    out[pts] = raw[pts]
    return out


# --------------------------------------------------------------------------- projection

def _spread_at_least(x: np.ndarray, w: int) -> np.ndarray:
    """A smooth profile >= x everywhere (a max filter, then a moving average no wider)."""
    if w == 0:
        return x
    from scipy.ndimage import maximum_filter1d, uniform_filter1d
    return uniform_filter1d(maximum_filter1d(x, 2 * w + 1, mode="nearest"), 2 * w + 1,
                            mode="nearest")


def _spread_at_most(x: np.ndarray, w: int) -> np.ndarray:
    """A smooth profile <= x everywhere."""
    if w == 0:
        return x
    from scipy.ndimage import minimum_filter1d, uniform_filter1d
    return uniform_filter1d(minimum_filter1d(x, 2 * w + 1, mode="nearest"), 2 * w + 1,
                            mode="nearest")


def _keep_fraction(ok, raw: np.ndarray, new: np.ndarray, bad: np.ndarray) -> np.ndarray:
    """Per step, how much of the move raw -> new may be kept: 1 where the smoothed point
    passes, else the largest fraction (bisection, 20 halvings) that passes; the raw point
    (fraction 0) passes by assumption."""
    keep = np.ones(len(raw))
    if not bad.any():
        return keep
    lo = np.zeros(int(bad.sum()))
    hi = np.ones_like(lo)
    r, s = raw[bad], new[bad]
    for _ in range(20):
        mid = 0.5 * (lo + hi)
        good = ok(r + mid[:, None] * (s - r))
        lo = np.where(good, mid, lo)
        hi = np.where(good, hi, mid)
    keep[bad] = lo
    return keep


def _project(world, lim, xyz, xy, raw_u, raw_g, margin: float, w: int):
    """Move the smoothed positions back inside the geometric bounds, smoothly."""
    xyz, xy = xyz.copy(), xy.copy()
    raw_xyz, raw_xy = raw_u[:, :3], raw_g[:, :2]

    # UGV clearance: back toward the raw path (which is on the road).
    need_g = np.minimum(lim.ugv_clearance_m + margin, world.clearance(raw_xy[:, 0], raw_xy[:, 1]))
    bad = world.clearance(xy[:, 0], xy[:, 1]) < need_g
    keep = _keep_fraction(lambda X: world.clearance(X[:, 0], X[:, 1]) >= need_g[bad],
                          raw_xy, xy, bad)
    xy = raw_xy + _spread_at_most(keep, w)[:, None] * (xy - raw_xy)

    # UAV no-fly zones: back toward the raw path.
    if world.nofly:
        sdf_raw = world.nofly_sdf(raw_xyz[:, 0], raw_xyz[:, 1])
        # The optimiser's own no-fly margin covers the SDF grid's error here too.
        need_u = np.minimum(Margins().nofly + margin, sdf_raw)
        bad = world.nofly_sdf(xyz[:, 0], xyz[:, 1]) < need_u
        keep = _keep_fraction(lambda X: world.nofly_sdf(X[:, 0], X[:, 1]) >= need_u[bad],
                              raw_xyz, xyz, bad)
        xyz = raw_xyz + _spread_at_most(keep, w)[:, None] * (xyz - raw_xyz)

    for _ in range(2):
        # Link: the UAV toward the UGV horizontally.
        ground_g = world.height(xy[:, 0], xy[:, 1])
        h = xyz[:, 2] - ground_g
        dh = np.hypot(xyz[:, 0] - xy[:, 0], xyz[:, 1] - xy[:, 1])
        allowed = np.sqrt(np.maximum(0.0, (lim.link_max_m - margin) ** 2 - h ** 2))
        with np.errstate(divide="ignore", invalid="ignore"):
            pull = np.where(dh > allowed, 1.0 - allowed / np.where(dh > 0, dh, 1.0), 0.0)
        pull = np.clip(_spread_at_least(pull, w), 0.0, 1.0)
        xyz[:, :2] += pull[:, None] * (xy - xyz[:, :2])
        # Band and terrain clearance: the UAV up (or down into its band).
        lo = np.maximum(world.height(xyz[:, 0], xyz[:, 1]) + lim.uav_clearance_m,
                        ground_g + lim.h_min_m) + margin
        xyz[:, 2] += _spread_at_least(np.maximum(0.0, lo - xyz[:, 2]), w)
        hi = ground_g + lim.h_max_m - margin
        xyz[:, 2] -= _spread_at_least(np.maximum(0.0, xyz[:, 2] - hi), w)
    # The ends stay exactly where the raw plan has them.
    for A, R in ((xyz, raw_xyz), (xy, raw_xy)):
        A[0], A[-1] = R[0], R[-1]
    return xyz, xy


# --------------------------------------------------------------------------- driver

def smooth(world, scenario: Scenario, uav, ugv, params: Optional[SmoothParams] = None, *,
           lateral_limits: bool = True) -> SmoothResult:
    """Smooth the finished plan (uav (N+1, 7), ugv (N+1, 5)) and return the smoothed
    states if the verifier accepts them, else the raw ones (outcome "fallback_raw").
    Within a cancelled plan() run it raises interrupts.Interrupted between its steps."""
    params = params or SmoothParams()
    params.validate()
    raw_u = np.asarray(uav, dtype=float)
    raw_g = np.asarray(ugv, dtype=float)
    n = len(raw_u) - 1
    dt, lim = float(scenario.dt), scenario.limits

    # The start state is the scenario's (the raw plan's where the scenario leaves it open).
    yaw0 = raw_u[0, 6] if scenario.heading_uav is None else float(scenario.heading_uav)
    heading0 = raw_g[0, 3] if scenario.heading_ugv is None else float(scenario.heading_ugv)
    pitch0, steer0 = float(scenario.pitch_uav), float(scenario.steer_ugv)

    def judge(xyz, xy):
        xyz, xy = leave_along_start(xyz, xy, yaw0, pitch0, heading0)
        su, sg = states_from_positions(xyz, xy, dt, lim.wheelbase_m, yaw0=yaw0,
                                       heading0=heading0, steer0=steer0, pitch0=pitch0)
        return su, sg, verify(world, scenario, su, sg, lateral_limits=lateral_limits,
                              max_listed=n + 1)

    def done(su, sg, outcome, tries, count, reason):
        controls, objective = bridge.evaluate_states(world, scenario, su, sg,
                                                   lateral_limits=lateral_limits)
        return SmoothResult(su, sg, controls, objective, outcome, tries, count, reason)

    pts = _initial_points(raw_u, raw_g, params.m_point)
    last = []
    for attempt in range(params.t_max + 1):
        interrupts.check()
        xyz, xy = _fit(raw_u[:, :3], pts), _fit(raw_g[:, :2], pts)
        su, sg, viol = judge(xyz, xy)
        if not viol:
            outcome = "smoothed" if attempt == 0 else "smoothed_after_projection"
            return done(su, sg, outcome, attempt + 1, len(pts),
                        f"verified with {len(pts)} control points")
        interrupts.check()
        xyz, xy = _project(world, lim, xyz, xy, raw_u, raw_g, params.margin_m, params.window)
        interrupts.check()
        su, sg, viol = judge(xyz, xy)
        if not viol:
            return done(su, sg, "smoothed_after_projection", attempt + 1, len(pts),
                        f"verified after projection with {len(pts)} control points")
        last = viol
        if len(pts) == n + 1:
            break
        pts = _add_points(pts, viol, params.n_point, n)
    codes = sorted({v.constraint for v in last})
    return done(raw_u, raw_g, "fallback_raw", attempt + 1, 0,
                f"no smoothed fit verified in {attempt + 1} tries (last: {', '.join(codes)}); "
                f"the raw plan is returned")
