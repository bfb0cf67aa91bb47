"""Independent verifier: checks a finished trajectory from its states alone.

It never re-simulates controls (and does not import agplan.model.reference): rates, curvature,
bank angle and accelerations are re-derived from the states by finite differences, so a
trajectory that no bounded control could produce is caught, whoever produced it. The
geometric constraints (band, clearances, link, no-fly zones) are checked at every state
and on every segment between states, and no-fly zones are checked against the exact
polygons, not the optimiser's signed-distance grid.

The reported objective's constraint penalty (agplan._core.evaluate_states) measures the
same checks with the same tolerances (agplan.model.constants, held equal to the core's);
excess() sums them here, as the tests' oracle of that penalty. This module does not load
the core.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, List, Optional, Sequence

import numpy as np

from ..model.angles import wrap
from ..model.constants import GRAVITY, TOLERANCES
from ..model.scenario import Margins, Scenario
from ..world.polygons import chord_points, segment_min_distance, signed_distance

__all__ = ["Violation", "verify", "excess", "metrics", "CONSTRAINTS", "G", "EnergyModel",
           "uav_power_w", "uav_energy_j", "ugv_energy_j"]

G = GRAVITY  # m/s^2, the g of the coordinated turn
# The tolerances are the core's (agplan::Tolerances), whose reported penalty applies the
# same ones: a plan verify() accepts is charged no penalty, one it rejects always is.
_TOL = TOLERANCES
MAX_PER_CODE = 3          # violations listed per constraint code; the rest are counted
_MAX_SAMPLES = _TOL.max_samples  # samples along a whole trajectory, at most

# Every code verify() can report, in the order it checks them.
CONSTRAINTS = (
    "shape", "horizon", "finite", "start", "start_state", "uav_map", "ugv_map",
    "uav_speed", "ugv_speed", "uav_travel_speed", "ugv_travel_speed",
    "uav_acceleration", "ugv_acceleration",
    "uav_pitch", "uav_pitch_rate", "uav_yaw_rate", "uav_bank",
    "ugv_steer", "ugv_steer_rate", "ugv_curvature", "ugv_lateral_acceleration",
    "uav_consistency", "ugv_consistency", "ugv_heading_consistency", "uav_roll_consistency",
    "band", "uav_clearance", "ugv_clearance", "nofly", "road_block", "link",
    "uav_goal", "ugv_goal",
)


@dataclass(frozen=True)
class Violation:
    """One violated bound. `step` is the state index (or the first state of the segment
    for a quantity of segment i -> i+1), -1 when no step applies; `count` is how many
    steps violate this constraint in all (only the first few are listed)."""
    constraint: str
    step: int
    value: float
    limit: float
    message: str
    count: int = 1

    def __str__(self) -> str:
        return self.message


def _lookup(fn, x, y, dtype=float):
    """Call a world lookup on flat arrays; fall back to one call per point if it is
    scalar-only (the verifier must not depend on how World vectorises)."""
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    try:
        out = np.asarray(fn(x, y), dtype=dtype)
        if out.shape == x.shape:
            return out
    except (TypeError, ValueError):
        pass
    return np.array([fn(float(a), float(b)) for a, b in zip(x, y)], dtype=dtype)


# ---------------------------------------------------------------------------------------
# The no-fly zones as exact polygons (agplan.world.polygons).

def _zones(world):
    z = getattr(world, "nofly", None)
    return [] if z is None else [np.asarray(p, dtype=float).reshape(-1, 2) for p in z]


# ---------------------------------------------------------------------------------------
# Samples along the segments.

def _nofly_distances(world, uav, su, polys):
    """Signed distance (m, negative inside) of the UAV to the zones at the samples `su`,
    then at the points where its segments cross a zone's edges; and those crossings'
    segment indices and fractions along the segment."""
    in_w = _lookup(world.in_nofly, su[:, 0], su[:, 1], dtype=bool)
    sd = signed_distance(su[:, :2], polys, in_w)
    cseg, cpts, cfrac = chord_points(uav[:-1, :2], uav[1:, :2], polys)
    if len(cseg):
        sd = np.concatenate([sd, signed_distance(cpts, polys)])
    return sd, cseg, cfrac


def _samples(uav, ugv, substep_m):
    """Both vehicles at every state and inside every segment, interpolated linearly with
    the same fraction, consecutive samples at most substep_m apart for each vehicle.
    Returns (segment index (state index for t = 0), fraction, uav (M, 7), ugv (M, 5))."""
    N = len(uav) - 1
    du = np.linalg.norm(np.diff(uav[:, :3], axis=0), axis=1)
    dg = np.linalg.norm(np.diff(ugv[:, :2], axis=0), axis=1)
    need = np.ceil(np.maximum(du, dg) / substep_m)
    need = np.where(np.isfinite(need), need, 1)
    # A segment longer than the cap allows is already a speed violation.
    cap = max(1, _MAX_SAMPLES // max(N, 1))
    m = np.clip(need, 1, cap).astype(np.int64)
    m = np.append(m, 1)                              # the last state, alone
    seg = np.repeat(np.arange(N + 1), m)
    first = np.repeat(np.cumsum(m) - m, m)
    frac = (np.arange(len(seg)) - first) / np.repeat(m, m)
    nxt = np.minimum(seg + 1, N)
    su = uav[seg] + frac[:, None] * (uav[nxt] - uav[seg])
    sg = ugv[seg] + frac[:, None] * (ugv[nxt] - ugv[seg])
    return seg, frac, su, sg


# ---------------------------------------------------------------------------------------
# Collecting violations.

def _where(step, frac=0.0):
    if frac == 0.0:
        return f"at step {step}"
    return f"between steps {step} and {step + 1} (fraction {frac:.3f})"


def _tally(code, count, listed, extra=""):
    """How many steps violate a code, when more than the one reported."""
    if count <= 1:
        return ""
    parts = [f"{count} steps violate {code}"]
    if count > listed:
        parts.append(f"the first {listed} are listed")
    if extra:
        parts.append(extra)
    return " (" + "; ".join(parts) + ")"


class _Report:
    def __init__(self, tol, listed=MAX_PER_CODE):
        self.tol = tol
        self.listed = listed
        self.items: List[Violation] = []

    def add(self, code, what, unit, steps, values, lo=-np.inf, hi=np.inf, fracs=None):
        """Report the steps whose value leaves [lo - tol, hi + tol]. Several entries of one
        step (samples of a segment) count once, by their worst entry."""
        steps = np.asarray(steps, dtype=np.int64).ravel()
        values = np.asarray(values, dtype=float).ravel()
        fracs = np.zeros(len(steps)) if fracs is None else np.asarray(fracs, dtype=float).ravel()
        excess = np.maximum(lo - values, values - hi)
        bad = np.nonzero(excess > self.tol)[0]
        if len(bad) == 0:
            return
        # Worst entry per step, steps in increasing order.
        order = bad[np.lexsort((-excess[bad], steps[bad]))]
        _, first = np.unique(steps[order], return_index=True)
        rows = order[first]
        count = len(rows)
        worst = rows[np.argmax(excess[rows])]
        for k in rows[:self.listed]:
            v = float(values[k])
            below = lo - v > v - hi
            limit = float(lo if below else hi)
            side = "below its minimum" if below else "above its maximum"
            msg = (f"{code}: {what} = {v:.6g}{unit} {_where(int(steps[k]), float(fracs[k]))} "
                   f"is {side} {limit:.6g}{unit}")
            msg += _tally(code, count, self.listed, f"worst {values[worst]:.6g}{unit} "
                                       f"{_where(int(steps[worst]), float(fracs[worst]))}")
            self.items.append(Violation(code, int(steps[k]), v, limit, msg, count))

    def flags(self, code, steps, flagged, describe: Callable[[int], str], amount=None):
        """Report the steps where a yes/no condition fails (value 1, limit 0). `amount`
        (per step) is how far it fails, for _Excess."""
        idx = np.asarray(steps, dtype=np.int64)[np.asarray(flagged, dtype=bool)]
        count = len(idx)
        for s in idx[:self.listed]:
            msg = f"{code}: {describe(int(s))} at step {int(s)}" + _tally(code, count, self.listed)
            self.items.append(Violation(code, int(s), 1.0, 0.0, msg, count))

    def single(self, code, step, value, limit, message, amount=None):
        self.items.append(Violation(code, int(step), float(value), float(limit),
                                    f"{code}: {message}", 1))


class _Excess:
    """Takes the checks _Report takes and sums, per code, how far each step breaks its bound
    beyond tol (by the step's worst entry, as _Report counts it), with the bounds tightened
    by `margins`: what the core's reported penalty measures, from the same checks."""

    # Which margin tightens the lower and the upper bound of a code.
    _TIGHTEN = {"band": ("band", "band"), "uav_clearance": ("clearance", None),
                "ugv_clearance": ("clearance", None), "road_block": ("clearance", None),
                "nofly": ("nofly", None),
                "link": (None, "link"), "ugv_lateral_acceleration": (None, "lat"),
                "uav_bank": ("bank", "bank")}
    # A goal miss is charged by the terminal terms (Eq. 9, 14), not the penalty.
    _UNCHARGED = ("uav_goal", "ugv_goal")

    def __init__(self, tol, margins: Margins):
        self.tol = tol
        self.margins = margins
        self.total: dict = {}

    def _charge(self, code, amount):
        self.total[code] = self.total.get(code, 0.0) + float(amount)

    def add(self, code, what, unit, steps, values, lo=-np.inf, hi=np.inf, fracs=None):
        m_lo, m_hi = self._TIGHTEN.get(code, (None, None))
        lo = lo + (getattr(self.margins, m_lo) if m_lo else 0.0)
        hi = hi - (getattr(self.margins, m_hi) if m_hi else 0.0)
        steps = np.asarray(steps, dtype=np.int64).ravel()
        values = np.asarray(values, dtype=float).ravel()
        worst = np.zeros(int(steps.max()) + 1 if len(steps) else 0)
        np.maximum.at(worst, steps, np.maximum(lo - values, values - hi) - self.tol)
        self._charge(code, worst.sum())

    def flags(self, code, steps, flagged, describe, amount=None):
        flagged = np.asarray(flagged, dtype=bool)
        self._charge(code, np.sum(np.asarray(amount, dtype=float)[flagged]))

    def single(self, code, step, value, limit, message, amount=None):
        if code not in self._UNCHARGED:
            self._charge(code, max(0.0, amount))


# ---------------------------------------------------------------------------------------

def verify(world, scenario: Scenario, uav, ugv, *, tol: float = _TOL.bound,
           goal_tolerance_m: float = _TOL.goal, substep_m: float = _TOL.substep,
           consistency_tol_m: Optional[float] = _TOL.consistency, lateral_limits: bool = True,
           start_tolerance_m: float = _TOL.start, max_listed: int = MAX_PER_CODE,
           events: Sequence = (), t0: float = 0.0) -> List[Violation]:
    """Check the state sequences uav (N+1, 7) = x, y, z, v, roll, pitch, yaw and
    ugv (N+1, 5) = x, y, v, heading, steer against every constraint of the scenario.

    Returns the violations (empty if the trajectory is feasible), at most `max_listed`
    per constraint code, each carrying the total count of violating steps. Every bound
    is relaxed by `tol`. `consistency_tol_m=None` skips the dynamic-consistency check
    (diagnostics only: plan() and `agplan verify` always run it); `lateral_limits=False` skips bank angle and lateral
    acceleration (the paper's exact setting).

    `events` (agplan.model.events.Event) are zones that become known during the mission,
    each checked from its time on, the states' times being t0 + k dt: a `nofly` zone as
    the world's (code nofly), a `block` against the UGV (code road_block: its exact
    distance to the polygon at least the UGV clearance, ugv_clearance_m). Delays are not
    constraints and are passed over.
    """
    rep = _Report(tol, max_listed)
    _check(rep, world, scenario, uav, ugv, goal_tolerance_m=goal_tolerance_m,
           substep_m=substep_m, consistency_tol_m=consistency_tol_m,
           lateral_limits=lateral_limits, start_tolerance_m=start_tolerance_m,
           events=events, t0=t0)
    return rep.items


def excess(world, scenario: Scenario, uav, ugv, *, margins: Optional[Margins] = None,
           lateral_limits: bool = True) -> dict:
    """How far the states uav (N+1, 7), ugv (N+1, 5) break each bound verify() checks, per
    constraint code: the sum over steps of each step's worst excess beyond verify()'s
    default tolerances, with the bounds tightened by `margins` (default none). The goal
    checks are not included (the terminal terms charge a miss). Zero everywhere exactly
    when verify() finds nothing but goal misses; the core's evaluate_states() reports the
    same sums (its penalty is their total times the penalty weight). Raises ValueError on
    a shape that does not fit the scenario."""
    uav = np.asarray(uav, dtype=float)
    ugv = np.asarray(ugv, dtype=float)
    n1 = scenario.N + 1
    if uav.shape != (n1, 7) or ugv.shape != (n1, 5):
        raise ValueError(f"uav must be (N+1, 7) and ugv (N+1, 5) with N = scenario.N = "
                         f"{scenario.N}, got {uav.shape} and {ugv.shape}")
    sink = _Excess(_TOL.bound, margins or Margins.zero())
    _check(sink, world, scenario, uav, ugv, goal_tolerance_m=_TOL.goal, substep_m=_TOL.substep,
           consistency_tol_m=_TOL.consistency, lateral_limits=lateral_limits,
           start_tolerance_m=_TOL.start)
    return sink.total


def _check(rep, world, scenario: Scenario, uav, ugv, *, goal_tolerance_m, substep_m,
           consistency_tol_m, lateral_limits, start_tolerance_m, events=(), t0=0.0):
    """Every check of verify(), handed to `rep` (a _Report or an _Excess)."""
    tol = rep.tol
    lim, dt = scenario.limits, float(scenario.dt)
    uav = np.asarray(uav, dtype=float)
    ugv = np.asarray(ugv, dtype=float)

    if (uav.ndim != 2 or uav.shape[1] != 7 or ugv.ndim != 2 or ugv.shape[1] != 5
            or len(uav) != len(ugv) or len(uav) < 2):
        rep.single("shape", -1, np.nan, np.nan,
                   f"uav must be (N+1, 7) and ugv (N+1, 5) with N >= 1, got "
                   f"{uav.shape} and {ugv.shape}", amount=np.inf)
        return
    N = len(uav) - 1
    if N != scenario.N:
        rep.single("horizon", -1, N, scenario.N,
                   f"the trajectory has {N} steps, the scenario {scenario.N}", amount=np.inf)

    bad = ~(np.isfinite(uav).all(axis=1) & np.isfinite(ugv).all(axis=1))
    if bad.any():
        rep.flags("finite", np.arange(N + 1), bad, lambda k: (
            f"non-finite state values (NaN or inf): uav {uav[k].tolist()}, ugv {ugv[k].tolist()}"),
            amount=np.full(N + 1, np.inf))
        return                # every other check would be meaningless

    # Start and map.
    d0u = float(np.linalg.norm(uav[0, :3] - np.asarray(scenario.start_uav, float)[:3]))
    d0g = float(np.linalg.norm(ugv[0, :2] - np.asarray(scenario.start_ugv, float)[:2]))
    for who, d in (("UAV", d0u), ("UGV", d0g)):
        if d > start_tolerance_m + tol:
            rep.single("start", 0, d, start_tolerance_m,
                       f"{who} starts {d:.6g} m from the scenario's start (tolerance "
                       f"{start_tolerance_m:.6g} m)", amount=d - start_tolerance_m - tol)
    # The rest of the start state: a plan that starts moving when the scenario starts at
    # rest has jumped its speed at t = 0, which no bounded acceleration allows.
    start_state = (("UAV speed", uav[0, 3], scenario.speed_uav, "m/s"),
                   ("UAV pitch", uav[0, 5], scenario.pitch_uav, "rad"),
                   ("UGV speed", ugv[0, 2], scenario.speed_ugv, "m/s"),
                   ("UGV steering angle", ugv[0, 4], scenario.steer_ugv, "rad"))
    # Headings too (wrapped), where the scenario fixes them (None: along the road, free).
    angles = (("UAV heading (yaw)", uav[0, 6], scenario.heading_uav),
              ("UGV heading", ugv[0, 3], scenario.heading_ugv))
    start_state += tuple((what, want + float(wrap(have - want)), want, "rad")
                         for what, have, want in angles if want is not None)
    for what, have, want, unit in start_state:
        off = abs(float(have) - float(want))
        if off > _TOL.start_state + tol:
            rep.single("start_state", 0, float(have), float(want),
                       f"{what} at the start is {float(have):.6g} {unit}, the scenario's is "
                       f"{float(want):.6g} {unit}", amount=off - _TOL.start_state - tol)
    steps = np.arange(N + 1)
    xmin, xmax, ymin, ymax = world.bounds
    for code, who, P in (("uav_map", "UAV", uav), ("ugv_map", "UGV", ugv)):
        inside = _lookup(world.contains, P[:, 0], P[:, 1], dtype=bool)
        off = np.max([xmin - P[:, 0], P[:, 0] - xmax, ymin - P[:, 1], P[:, 1] - ymax], axis=0)
        rep.flags(code, steps, ~inside, lambda k, who=who, P=P: (
            f"{who} position ({P[k, 0]:.6g}, {P[k, 1]:.6g}) is outside the map {world.bounds}"),
            amount=np.maximum(off, 0.0))

    seg = np.arange(N)
    v_u, v_g = uav[:, 3], ugv[:, 2]

    # Speeds: the state's v, and the speed the displacement implies.
    rep.add("uav_speed", "UAV speed v", " m/s", steps, v_u, lo=0.0, hi=lim.uav_v_max)
    rep.add("ugv_speed", "UGV speed v", " m/s", steps, v_g, lo=0.0, hi=lim.ugv_v_max)
    rep.add("uav_travel_speed", "UAV displacement / dt", " m/s", seg,
            np.linalg.norm(np.diff(uav[:, :3], axis=0), axis=1) / dt, hi=lim.uav_v_max)
    rep.add("ugv_travel_speed", "UGV displacement / dt", " m/s", seg,
            np.linalg.norm(np.diff(ugv[:, :2], axis=0), axis=1) / dt, hi=lim.ugv_v_max)

    # Accelerations by finite differences of v.
    rep.add("uav_acceleration", "UAV acceleration dv/dt", " m/s^2", seg, np.diff(v_u) / dt,
            lo=-lim.uav_a_max, hi=lim.uav_a_max)
    rep.add("ugv_acceleration", "UGV acceleration dv/dt", " m/s^2", seg, np.diff(v_g) / dt,
            lo=-lim.ugv_a_max, hi=lim.ugv_a_max)

    # UAV attitude: pitch, its rate, the wrapped yaw rate and the coordinated-turn bank.
    pitch, yaw = uav[:, 5], uav[:, 6]
    yaw_rate = wrap(np.diff(yaw)) / dt
    rep.add("uav_pitch", "UAV pitch", " rad", steps, pitch,
            lo=-lim.uav_pitch_max, hi=lim.uav_pitch_max)
    rep.add("uav_pitch_rate", "UAV pitch rate", " rad/s", seg, np.diff(pitch) / dt,
            lo=-lim.uav_pitch_rate_max, hi=lim.uav_pitch_rate_max)
    rep.add("uav_yaw_rate", "UAV yaw rate", " rad/s", seg, yaw_rate,
            lo=-lim.uav_yaw_rate_max, hi=lim.uav_yaw_rate_max)
    if lateral_limits:
        bank = np.arctan(v_u[:-1] * yaw_rate * np.cos(pitch[:-1]) / G)
        rep.add("uav_bank", "UAV bank angle atan(v yaw_rate cos(pitch) / g)", " rad", seg, bank,
                lo=-lim.uav_bank_max, hi=lim.uav_bank_max)

    # UGV steering, its rate, the curvature and lateral acceleration of the heading change.
    steer = ugv[:, 4]
    dhead = np.abs(wrap(np.diff(ugv[:, 3])))
    rep.add("ugv_steer", "UGV steering angle", " rad", steps, steer,
            lo=-lim.ugv_steer_max, hi=lim.ugv_steer_max)
    rep.add("ugv_steer_rate", "UGV steering rate", " rad/s", seg, np.diff(steer) / dt,
            lo=-lim.ugv_steer_rate_max, hi=lim.ugv_steer_rate_max)
    # A parked UGV's heading change is no curvature: rounding noise over a speed of
    # 1e-15 m/s would be a tight turn. Heading consistency still holds it to Eq. 2.
    moving = v_g[:-1] > _TOL.parked_speed
    with np.errstate(divide="ignore", invalid="ignore"):
        curv = np.where(moving, dhead / (v_g[:-1] * dt), 0.0)
    rep.add("ugv_curvature", "UGV curvature |heading change| / (v dt)", " 1/m", seg, curv,
            hi=math.tan(lim.ugv_steer_max) / lim.wheelbase_m)
    if lateral_limits:
        rep.add("ugv_lateral_acceleration", "UGV lateral acceleration v |heading change| / dt",
                " m/s^2", seg, v_g[:-1] * dhead / dt, hi=lim.ugv_lat_acc_max)

    # Dynamic consistency: the displacement is v_i dt along the state's direction.
    if consistency_tol_m is not None:
        c = np.cos(pitch[:-1])
        dirn = np.stack([c * np.cos(yaw[:-1]), c * np.sin(yaw[:-1]), np.sin(pitch[:-1])], axis=1)
        err_u = np.linalg.norm(np.diff(uav[:, :3], axis=0) - v_u[:-1, None] * dt * dirn, axis=1)
        hd = ugv[:-1, 3]
        dirg = np.stack([np.cos(hd), np.sin(hd)], axis=1)
        err_g = np.linalg.norm(np.diff(ugv[:, :2], axis=0) - v_g[:-1, None] * dt * dirg, axis=1)
        rep.add("uav_consistency", "UAV |displacement - v dt (direction of pitch, yaw)|", " m",
                seg, err_u, hi=consistency_tol_m)
        rep.add("ugv_consistency", "UGV |displacement - v dt (direction of heading)|", " m",
                seg, err_g, hi=consistency_tol_m)
        # The heading turns by v tan(steer) / L dt (Eq. 2): a steering column that does
        # not produce the heading change is not the vehicle's.
        turn = wrap(np.diff(ugv[:, 3]) - v_g[:-1] * np.tan(ugv[:-1, 4]) / lim.wheelbase_m * dt)
        rep.add("ugv_heading_consistency", "UGV |heading change - v tan(steer) / L dt|",
                " rad", seg, np.abs(turn), hi=_TOL.angle_consistency)
        # Roll is the coordinated turn of the segment: atan(v yaw rate cos(pitch) / g).
        yaw_rate = wrap(np.diff(uav[:, 6])) / dt
        roll = np.arctan(v_u[:-1] * yaw_rate * np.cos(pitch[:-1]) / G)
        rep.add("uav_roll_consistency", "UAV |roll - atan(v yaw rate cos(pitch) / g)|",
                " rad", seg, np.abs(roll - uav[:-1, 4]), hi=_TOL.angle_consistency)

    # Geometry at every state and along every segment.
    sseg, sfrac, su, sg = _samples(uav, ugv, substep_m)
    ground_ugv = _lookup(world.height, sg[:, 0], sg[:, 1])
    h = su[:, 2] - ground_ugv
    rep.add("band", "UAV height over the ground under the UGV", " m", sseg, h,
            lo=lim.h_min_m, hi=lim.h_max_m, fracs=sfrac)
    rep.add("uav_clearance", "UAV clearance z - H(x, y)", " m", sseg,
            su[:, 2] - _lookup(world.height, su[:, 0], su[:, 1]),
            lo=lim.uav_clearance_m, fracs=sfrac)
    rep.add("ugv_clearance", "UGV clearance EDT(x, y)", " m", sseg,
            _lookup(world.clearance, sg[:, 0], sg[:, 1]), lo=lim.ugv_clearance_m, fracs=sfrac)
    link = np.sqrt((su[:, 0] - sg[:, 0]) ** 2 + (su[:, 1] - sg[:, 1]) ** 2 + h ** 2)
    rep.add("link", "UAV-UGV distance", " m", sseg, link, hi=lim.link_max_m, fracs=sfrac)

    polys = _zones(world)
    if polys:
        sd, cseg, cfrac = _nofly_distances(world, uav, su, polys)
        if len(cseg):
            sseg_nf = np.concatenate([sseg, cseg])
            sfrac_nf = np.concatenate([sfrac, cfrac])
        else:
            sseg_nf, sfrac_nf = sseg, sfrac
        rep.add("nofly", "UAV signed distance to the no-fly zones (negative inside)", " m",
                sseg_nf, sd, lo=0.0, fracs=sfrac_nf)

    _check_events(rep, scenario, uav, events, t0, sseg, sfrac, su, sg)

    # Goals at the last state.
    dgu = float(np.linalg.norm(uav[-1, :3] - np.asarray(scenario.goal_uav, float)[:3]))
    dgg = float(np.linalg.norm(ugv[-1, :2] - np.asarray(scenario.goal_ugv, float)[:2]))
    for code, who, d in (("uav_goal", "UAV", dgu), ("ugv_goal", "UGV", dgg)):
        if d > goal_tolerance_m + tol:
            rep.single(code, N, d, goal_tolerance_m,
                       f"{who} ends {d:.6g} m from its goal at step {N}, more than the "
                       f"tolerance {goal_tolerance_m:.6g} m")


def _check_events(rep, scenario: Scenario, uav, events, t0, sseg, sfrac, su, sg):
    """The zones of `events` from their times on (see verify()), at the samples of the
    geometric checks (segment sseg, fraction sfrac: time t0 + (sseg + sfrac) dt) and, for a
    no-fly zone, where the UAV's segments cross its edges."""
    dt = float(scenario.dt)
    when = t0 + (sseg + sfrac) * dt
    for j, ev in enumerate(events):
        if ev.kind not in ("nofly", "block"):
            continue
        poly = [np.asarray(ev.polygon, dtype=float)]
        bound = when >= ev.t - 1e-9
        if not bound.any():
            continue
        where = f"the {ev.describe()} (event {j})"
        if ev.kind == "block":
            rep.add("road_block", f"UGV distance to {where}", " m", sseg[bound],
                    signed_distance(sg[bound, :2], poly), lo=scenario.limits.ugv_clearance_m,
                    fracs=sfrac[bound])
            continue
        steps, fracs, sd = sseg[bound], sfrac[bound], signed_distance(su[bound, :2], poly)
        cseg, cpts, cfrac = chord_points(uav[:-1, :2], uav[1:, :2], poly)
        if len(cseg):
            late = t0 + (cseg + cfrac) * dt >= ev.t - 1e-9
            steps = np.concatenate([steps, cseg[late]])
            fracs = np.concatenate([fracs, cfrac[late]])
            sd = np.concatenate([sd, signed_distance(cpts[late], poly)])
        rep.add("nofly", f"UAV signed distance to {where} (negative inside)", " m", steps, sd,
                lo=0.0, fracs=fracs)


def _json_float(x):
    x = float(x)
    return x if math.isfinite(x) else None


def _arrival(dist, dt, radius=1.0):
    """First time within `radius` of the goal and staying there; None if never."""
    ok = dist <= radius
    stays = np.logical_and.accumulate(ok[::-1])[::-1]
    idx = np.nonzero(stays)[0]
    return float(idx[0] * dt) if len(idx) else None


@dataclass(frozen=True)
class EnergyModel:
    """Constants of the physical energy models, reported only (never optimised).

    UAV, Eq. 7 (rotary-wing power): the paper gives the model without values; these are
    the usual ones of that model in the UAV literature (docs/model.md §3): blade
    profile power in hover P0, induced power in hover P_i, rotor tip speed U_tip, mean
    induced velocity in hover v0, fuselage drag ratio d0, air density rho, rotor solidity
    s, rotor disc area A. UGV, Eq. 12: mass m and yaw moment of inertia I, agplan's
    defaults for a small cargo vehicle (the paper gives none)."""
    p0_w: float = 79.86
    pi_w: float = 88.63
    u_tip: float = 120.0
    v0: float = 4.03
    d0: float = 0.6
    rho: float = 1.225
    solidity: float = 0.05
    disc_area_m2: float = 0.503
    ugv_mass_kg: float = 500.0
    ugv_inertia_kgm2: float = 400.0


def uav_power_w(v, em: EnergyModel = EnergyModel()):
    """Eq. 7: P(V) = P0 (1 + 3V^2/U_tip^2) + P_i (sqrt(1 + V^4/(4 v0^4)) - V^2/(2 v0^2))^(1/2)
    + 1/2 d0 rho s A V^3, in watts, for horizontal speed(s) V (m/s)."""
    v = np.asarray(v, dtype=float)
    induced = np.sqrt(np.maximum(0.0, np.sqrt(1.0 + v ** 4 / (4.0 * em.v0 ** 4))
                                 - v ** 2 / (2.0 * em.v0 ** 2)))
    return (em.p0_w * (1.0 + 3.0 * v ** 2 / em.u_tip ** 2) + em.pi_w * induced
            + 0.5 * em.d0 * em.rho * em.solidity * em.disc_area_m2 * v ** 3)


def uav_energy_j(uav, dt: float, until: Optional[int] = None, em: EnergyModel = EnergyModel()):
    """Eq. 7 integrated over segments 0..until-1 (default: all): segment i is flown at
    the state's speed v_i for dt (explicit Euler), so the sum is exact for the model."""
    v = np.asarray(uav, dtype=float)[:-1, 3]
    n = len(v) if until is None else int(until)
    return float(np.sum(uav_power_w(v[:n], em)) * dt)


def ugv_energy_j(ugv, dt: float, em: EnergyModel = EnergyModel()):
    """Eq. 12 as the paper writes it, E_K = integral of (1/2 m v^2 + 1/2 I w^2) dt over the
    horizon, with v the state's speed and w the yaw rate (wrapped heading change / dt) of
    each segment. (Strictly an integral of kinetic energy over time, J s.)"""
    g = np.asarray(ugv, dtype=float)
    v = g[:-1, 2]
    w = wrap(np.diff(g[:, 3])) / dt
    return float(np.sum(0.5 * em.ugv_mass_kg * v ** 2 + 0.5 * em.ugv_inertia_kgm2 * w ** 2) * dt)


def metrics(world, scenario: Scenario, uav, ugv, *, substep_m: float = _TOL.substep,
            energy: EnergyModel = EnergyModel()) -> dict:
    """Summary numbers of a trajectory (docs/model.md §8), as plain Python floats
    (None where undefined: no no-fly zones, never arrived, non-finite values).

    Clearances, heights, link distance and the no-fly distance are taken over the same
    samples as verify() (every state and along every segment); the no-fly distance is the
    exact distance of the UAV's path to the polygons, negative (the depth) inside.
    """
    uav = np.asarray(uav, dtype=float)
    ugv = np.asarray(ugv, dtype=float)
    dt = float(scenario.dt)
    goal_u = np.asarray(scenario.goal_uav, float)[:3]
    goal_g = np.asarray(scenario.goal_ugv, float)[:2]
    du = np.linalg.norm(uav[:, :3] - goal_u, axis=1)
    dg = np.linalg.norm(ugv[:, :2] - goal_g, axis=1)

    _, _, su, sg = _samples(uav, ugv, substep_m)
    h = su[:, 2] - _lookup(world.height, sg[:, 0], sg[:, 1])
    link = np.sqrt((su[:, 0] - sg[:, 0]) ** 2 + (su[:, 1] - sg[:, 1]) ** 2 + h ** 2)

    polys = _zones(world)
    nofly = None
    if polys:
        sd = _nofly_distances(world, uav, su, polys)[0]
        if sd.min() < 0:
            nofly = float(sd.min())
        else:   # never inside: the exact distance of the polyline to the boundaries
            nofly = min(float(sd.min()),
                        segment_min_distance(uav[:-1, :2], uav[1:, :2], polys))

    acc_u, acc_g = np.diff(uav[:, 3]) / dt, np.diff(ugv[:, 2]) / dt
    t_uav = _arrival(du, dt)
    return {
        "goal_deviation_uav_m": _json_float(du[-1]),
        "goal_deviation_ugv_m": _json_float(dg[-1]),
        "max_link_m": _json_float(link.max()),
        "min_uav_clearance_m": _json_float(
            (su[:, 2] - _lookup(world.height, su[:, 0], su[:, 1])).min()),
        "min_ugv_clearance_m": _json_float(_lookup(world.clearance, sg[:, 0], sg[:, 1]).min()),
        "min_uav_height_m": _json_float(h.min()),
        "max_uav_height_m": _json_float(h.max()),
        "min_nofly_distance_m": None if nofly is None else _json_float(nofly),
        "heading_change_ugv_rad": _json_float(np.abs(wrap(np.diff(ugv[:, 3]))).sum()),
        "heading_change_uav_rad": _json_float(np.abs(wrap(np.diff(uav[:, 6]))).sum()),
        "max_speed_uav": _json_float(uav[:, 3].max()),
        "max_speed_ugv": _json_float(ugv[:, 2].max()),
        "max_abs_acc_uav": _json_float(np.abs(acc_u).max()),
        "max_abs_acc_ugv": _json_float(np.abs(acc_g).max()),
        "min_speed_uav": _json_float(uav[:, 3].min()),
        "min_speed_ugv": _json_float(ugv[:, 2].min()),
        "max_acc_uav": _json_float(acc_u.max()),
        "min_acc_uav": _json_float(acc_u.min()),
        "max_acc_ugv": _json_float(acc_g.max()),
        "min_acc_ugv": _json_float(acc_g.min()),
        "arrival_time_uav_s": t_uav,
        "arrival_time_ugv_s": _arrival(dg, dt),
        # Eq. 7 over the flight (until the UAV arrives, or the whole horizon), Eq. 12.
        "uav_energy_J": _json_float(uav_energy_j(
            uav, dt, None if t_uav is None else int(round(t_uav / dt)), energy)),
        "ugv_energy_J": _json_float(ugv_energy_j(ugv, dt, energy)),
    }
