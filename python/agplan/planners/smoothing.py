"""Smoothing of a finished plan: the paper's PCHIP (docs/model.md §6, Sec. 4.4) and, for
the tracker encoding's plans, a path smoothing that keeps the raw plan's timing.

PCHIP ("pchip"): control points are states of the raw plan picked by time index; a PCHIP
per coordinate (UAV x, y, z and UGV x, y) through them, over time, is resampled at the N+1
step times. The other states follow from the positions by forward differences, so that
the smoothed states are an exact explicit-Euler integration of docs/discretisation.md
(speed, pitch and yaw of state i describe segment i, the UGV's steering is the one that
turns its heading from segment i to segment i+1). The verifier judges the result; on a
violation the positions are projected (UGV pulled back toward the raw path for its
clearance, UAV pulled back toward the raw path out of no-fly zones, toward the UGV for the
link, raised or lowered into its band and clearance), and if that is not enough N_point
more control points, at the violations first, pin the curve closer to the raw plan, up to
T_max times. A plan that never verifies is returned raw.

Path ("path", the tracker encoding's): the tracker's plans ride the lateral-acceleration,
bank and acceleration limits, and a curve through sparse control points in time breaks
one of them. This method smooths each vehicle's horizontal path in arc length (a moving
average over path_window_m, twice) and puts every state back at the same fraction of the
path's length as in the raw plan, so that speeds and accelerations stay the raw plan's
(scaled by the small change of length) and only the path's wiggles go. The UAV keeps its
raw altitude. The change fades in over the first and out over the last path_window_m of
each path (where the vehicles are slow, a small sideways move is a large turn). Where the
verifier objects, the change is pulled back toward the raw plan around the violating steps
(the raw plan passes), up to T_max times; a vehicle whose heading change would rise keeps
its raw path. The same states_from_positions turns the positions into states.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from .._core import GRAVITY as G
from ..check.verify import Violation, verify
from ..model import bridge
from ..model.fields import checked, one_of
from ..model.scenario import Margins, Scenario
from .. import interrupts

__all__ = ["SmoothParams", "SmoothResult", "smooth", "states_from_positions",
           "leave_along_start", "resolve_method", "OUTCOMES", "METHODS"]

# What smooth() did; PlanResult.smoothing["outcome"] is one of these.
OUTCOMES = ("smoothed", "smoothed_after_projection", "fallback_raw", "off", "interrupted")
# SmoothParams.method: "auto" is "path" for the tracker encoding's plans, "pchip" otherwise.
METHODS = ("auto", "pchip", "path")

_STILL_M = 1e-9   # a segment shorter than this is "not moving": heading and pitch are held


@dataclass(frozen=True)
class SmoothParams:
    """Settings of the smoothing (README "Smoothing").

    method: "pchip" (the paper's), "path" (the tracker encoding's: the path smoothed in
      arc length, the raw timing kept) or "auto" (default: "path" for plans of the tracker
      encoding, "pchip" for every other, the paper's per-step encoding included).
    path_window_m: "path": length (m) of the moving average along the path.
    m_point: control points of the first fit, evenly spaced in time (the start, the last
      still step before departure, the arrival and the end are always added).
    n_point: control points added on each retry, at the violating steps first.
    t_max: retries after the first fit; 0 means one fit and no retry.
    margin_m: how far inside a geometric bound a projection aims.
    window: half-width (steps) over which a projection is spread so that it stays smooth
      ("path": over which the change is pulled back around a violation).
    """
    m_point: int = 51
    n_point: int = 25
    t_max: int = 8
    margin_m: float = 0.3
    window: int = 8
    method: str = "auto"
    path_window_m: float = 20.0

    def validate(self) -> None:
        one_of("smooth_params.method", self.method, METHODS)
        for name in ("margin_m", "path_window_m"):
            checked(f"smooth_params.{name}", getattr(self, name), "number", minimum=0, finite=True)
        least = {"m_point": 2, "n_point": 1, "t_max": 0, "window": 0}
        for name, minimum in least.items():
            checked(f"smooth_params.{name}", getattr(self, name), "integer", minimum=minimum,
                    note="(the two ends)" if name == "m_point" else "")


@dataclass(frozen=True)
class SmoothResult:
    """uav (N+1, 7), ugv (N+1, 5), controls (N, 5) reconstructed and clipped, objective
    (model.bridge.OBJECTIVE_KEYS) of the returned states; outcome one of OUTCOMES; tries = fits
    made; control_points of the returned fit (0 when raw or "path"); reason in words;
    method the one that ran ("pchip" or "path")."""
    uav: np.ndarray
    ugv: np.ndarray
    controls: np.ndarray
    objective: dict
    outcome: str
    tries: int
    control_points: int
    reason: str
    method: str = "pchip"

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


# --------------------------------------------------------------------------- path

def _arc_lengths(X: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(X, axis=0).T))])


def _moving_average(F: np.ndarray, h: int) -> np.ndarray:
    """Centred moving average of F (m, d) over 2h+1 samples, the window shrinking to the
    ends so that both end points stay where they are."""
    m = len(F)
    i = np.arange(m)
    hw = np.minimum(h, np.minimum(i, m - 1 - i))
    c = np.vstack([np.zeros((1, F.shape[1])), np.cumsum(F, axis=0)])
    return (c[i + hw + 1] - c[i - hw]) / (2 * hw + 1)[:, None]


def path_smooth(xy, window_m: float, spacing_m: float = 0.5):
    """The horizontal path xy (n+1, 2) smoothed in arc length (a moving average over
    window_m, twice), each point put at the same fraction of the path's length as in xy:
    the timing (how far along its path a vehicle is at each step) is the raw one. Also
    returns the fade (n+1,) in [0, 1] that takes the change in over the first and out
    over the last window_m of the path."""
    xy = np.asarray(xy, dtype=float)
    s = _arc_lengths(xy)
    length = float(s[-1])
    if window_m <= 0 or length < 4 * spacing_m:
        return xy.copy(), np.zeros(len(xy))
    m = int(np.ceil(length / spacing_m)) + 1
    grid = np.linspace(0.0, length, m)
    moved = np.concatenate([[True], np.diff(s) > 0])   # np.interp needs rising lengths
    F = np.column_stack([np.interp(grid, s[moved], xy[moved, k]) for k in range(2)])
    h = max(1, int(round(0.5 * window_m / (length / (m - 1)))))
    for _ in range(2):
        F = _moving_average(F, h)
    sigma = _arc_lengths(F)
    at = s / length * sigma[-1]
    out = np.column_stack([np.interp(at, sigma, F[:, k]) for k in range(2)])
    t = np.clip(np.minimum(s, length - s) / window_m, 0.0, 1.0)
    return out, t * t * (3.0 - 2.0 * t)


def _heading_change(angles: np.ndarray) -> float:
    """The metric heading_change_*_rad (check.verify.metrics): sum of |wrapped steps|."""
    d = np.diff(angles)
    return float(np.abs(d - 2 * np.pi * np.round(d / (2 * np.pi))).sum())


class _WithoutZones:
    """The world with its no-fly polygons hidden: verify() on it checks every other bound
    (the polygons' exact distances are most of its cost). Between tries the zones are
    screened on the world's signed-distance grid; a plan is returned only after a verify()
    on the world itself."""
    nofly = ()

    def __init__(self, world):
        self._world = world

    def __getattr__(self, name):
        return getattr(self._world, name)


def _steps_of(violations, n: int, vehicle: str) -> np.ndarray:
    """States near the steps that `violations` name for vehicle "uav" or "ugv" (codes of
    the other vehicle left out; shared bounds such as the link count for both)."""
    other = "ugv_" if vehicle == "uav" else "uav_"
    bad = np.zeros(n + 1, dtype=bool)
    for v in violations:
        if v.constraint.startswith(other):
            continue
        if v.step < 0:
            bad[:] = True
        else:
            bad[max(0, v.step - 1):min(n, v.step + 2) + 1] = True
    return bad


def _turn_at_rest_as_raw(su: np.ndarray, raw_u: np.ndarray, dt: float) -> np.ndarray:
    """The UAV states su with the raw plan's yaw and pitch wherever both stand still (a
    UAV at rest may turn, as the tracker's does before it leaves for its goal; positions
    alone would hold the heading and then jump), and roll recomputed as the coordinated
    turn of every segment."""
    def still(P):
        return np.linalg.norm(np.diff(P[:, :3], axis=0), axis=1) <= _STILL_M
    rest = np.flatnonzero(still(su) & still(raw_u))
    if not len(rest):
        return su
    su = su.copy()
    for c in (5, 6):
        turns = np.round((su[rest, c] - raw_u[rest, c]) / (2 * np.pi)) if c == 6 else 0.0
        su[rest, c] = raw_u[rest, c] + 2 * np.pi * turns
    yaw_rate = np.append(np.diff(su[:, 6]), 0.0) / dt
    su[:, 4] = np.arctan(su[:, 3] * yaw_rate * np.cos(su[:, 5]) / G)
    su[-1, 4] = su[-2, 4]
    return su


def _nofly_screen(world, raw_u, su) -> list:
    """UAV states nearer a no-fly zone, on the world's signed-distance grid, than the
    optimiser's margin (or than the raw plan's state, where that is nearer)."""
    need = np.minimum(Margins().nofly, world.nofly_sdf(raw_u[:, 0], raw_u[:, 1]))
    near = np.flatnonzero(world.nofly_sdf(su[:, 0], su[:, 1]) < need)
    return [Violation("nofly", int(k), float("nan"), 0.0, "near a no-fly zone") for k in near]


def _smooth_path(world, raw_u, raw_g, params: SmoothParams, judge, keep_ugv=False):
    """The "path" method; returns (uav, ugv, outcome, tries, reason), uav None when
    nothing smoothed verified. judge(xyz, xy, world) -> (uav, ugv, violations), xyz or xy
    None for that vehicle's raw states. keep_ugv: the UGV's states stay as they are."""
    n = len(raw_u) - 1
    sm_u, fade_u = path_smooth(raw_u[:, :2], params.path_window_m)
    sm_g, fade_g = path_smooth(raw_g[:, :2], params.path_window_m)
    if keep_ugv:
        fade_g = np.zeros_like(fade_g)
    change = {"uav": np.zeros((n + 1, 3)), "ugv": sm_g - raw_g[:, :2]}
    change["uav"][:, :2] = sm_u - raw_u[:, :2]
    alpha = {"uav": fade_u, "ugv": fade_g}
    heading_raw = {"uav": _heading_change(raw_u[:, 6]), "ugv": _heading_change(raw_g[:, 3])}
    screen = _WithoutZones(world) if world.nofly else world
    kept_raw, last, tries = [], [], 0
    for attempt in range(params.t_max + 1):
        interrupts.check()
        if not (alpha["uav"].any() or alpha["ugv"].any()):
            break   # nothing left to smooth
        tries += 1
        xyz = raw_u[:, :3] + alpha["uav"][:, None] * change["uav"] if alpha["uav"].any() else None
        xy = raw_g[:, :2] + alpha["ugv"][:, None] * change["ugv"] if alpha["ugv"].any() else None
        su, sg, viol = judge(xyz, xy, screen)
        if not viol:
            # A vehicle whose heading change would rise keeps its raw path.
            rises = [w for w, a in (("uav", su[:, 6]), ("ugv", sg[:, 3]))
                     if alpha[w].any() and _heading_change(a) > heading_raw[w]]
            for w in rises:
                alpha[w] = np.zeros(n + 1)
                kept_raw.append(w.upper())
            if rises:
                last = []
                continue
            if world.nofly:
                viol = _nofly_screen(world, raw_u, su) or judge(xyz, xy, world)[2]
        if not viol:
            moved = max(float(np.max(np.abs(alpha[w][:, None] * change[w]))) for w in alpha)
            reason = (f"path smoothed over {params.path_window_m:g} m (moved up to {moved:.2f} m), "
                      f"verified" + (f" after {attempt} pull-backs" if attempt else ""))
            if kept_raw:
                reason += f"; the {' and the '.join(kept_raw)} kept its raw path (its heading change would rise)"
            outcome = "smoothed" if attempt == 0 and not kept_raw else "smoothed_after_projection"
            return su, sg, outcome, attempt + 1, reason
        last = viol
        # Pull the change back toward the raw plan (which passes) around the violations.
        for w in alpha:
            bad = _steps_of(viol, n, w)
            alpha[w] = np.minimum(alpha[w], _spread_at_most(np.where(bad, 0.0, alpha[w]),
                                                            params.window))
    why = (", ".join(sorted({v.constraint for v in last})) if last else
           "the heading change would rise")
    return None, None, "fallback_raw", tries, (
        f"no smoothed path verified in {tries} tries (last: {why}); the raw plan is returned")


def resolve_method(method: str, encoding: Optional[str]) -> str:
    """The method "auto" stands for: "path" for the tracker encoding's plans, else "pchip"."""
    if method != "auto":
        return method
    return "path" if encoding == "tracker" else "pchip"


# --------------------------------------------------------------------------- driver

def smooth(world, scenario: Scenario, uav, ugv, params: Optional[SmoothParams] = None, *,
           lateral_limits: bool = True, encoding: Optional[str] = None,
           keep_ugv: bool = False) -> SmoothResult:
    """Smooth the finished plan (uav (N+1, 7), ugv (N+1, 5)) and return the smoothed
    states if the verifier accepts them, else the raw ones (outcome "fallback_raw").
    `encoding` is the plan's (the settings' "encoding": "tracker" or "controls", None
    for planners without one); params.method "auto" picks the method from it.
    `keep_ugv` smooths the UAV alone, against the UGV's states as given (a further UAV of
    a UGV smoothed with its first: the "path" method only).
    Within a cancelled plan() run it raises interrupts.Interrupted between its steps."""
    params = params or SmoothParams()
    params.validate()
    method = resolve_method(params.method, encoding)
    if keep_ugv and method != "path":
        raise ValueError(f"keep_ugv: only the path method keeps the UGV, got method {method!r}")
    raw_u = np.asarray(uav, dtype=float)
    raw_g = np.asarray(ugv, dtype=float)
    n = len(raw_u) - 1
    dt, lim = float(scenario.dt), scenario.limits

    # The start state is the scenario's (the raw plan's where the scenario leaves it open).
    yaw0 = raw_u[0, 6] if scenario.heading_uav is None else float(scenario.heading_uav)
    heading0 = raw_g[0, 3] if scenario.heading_ugv is None else float(scenario.heading_ugv)
    pitch0, steer0 = float(scenario.pitch_uav), float(scenario.steer_ugv)

    def judge(xyz, xy, on=world):
        # None: that vehicle's raw states, as they are.
        pu = raw_u[:, :3] if xyz is None else xyz
        pg = raw_g[:, :2] if xy is None else xy
        pu, pg = leave_along_start(pu, pg, yaw0, pitch0, heading0)
        su, sg = states_from_positions(pu, pg, dt, lim.wheelbase_m, yaw0=yaw0,
                                       heading0=heading0, steer0=steer0, pitch0=pitch0)
        if method == "path":
            su = raw_u.copy() if xyz is None else _turn_at_rest_as_raw(su, raw_u, dt)
            sg = raw_g.copy() if xy is None else sg
        return su, sg, verify(on, scenario, su, sg, lateral_limits=lateral_limits,
                              max_listed=n + 1)

    def done(su, sg, outcome, tries, count, reason):
        controls, objective = bridge.evaluate_states(world, scenario, su, sg,
                                                   lateral_limits=lateral_limits)
        return SmoothResult(su, sg, controls, objective, outcome, tries, count, reason, method)

    if method == "path":
        su, sg, outcome, tries, reason = _smooth_path(world, raw_u, raw_g, params, judge,
                                                      keep_ugv=keep_ugv)
        if su is None:
            return done(raw_u, raw_g, outcome, tries, 0, reason)
        return done(su, sg, outcome, tries, 0, reason)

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
