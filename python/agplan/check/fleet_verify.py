"""The fleet verifier: judges every vehicle's trajectory from the states alone.

Each escort pair (a UAV and the UGV it escorts) is checked by the pair verifier
(check.verify: every constraint of today's model); a UGV escorted by several UAVs has its
own constraints reported once. Between vehicles: the extra `links` (3-D distance at most
the smaller link limit of the two; a UGV's z is the ground under it) at every state and
along every segment, and the separation, UAV-UAV in 3-D and UGV-UGV in 2-D, at every
state and at the exact closest approach of the two linearly moving points within each
step. Every violation names its vehicle or its pair.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, List, Tuple

import numpy as np

from ..model.constants import TOLERANCES as _TOL
from ..model.fleet import (UAV_KEYS, UGV_KEYS, Fleet, closest_approach, strip_kind,
                           vehicle_positions)
from .verify import MAX_PER_CODE, Violation, metrics, verify

# closest_approach and vehicle_positions are the fleet model's (model.fleet), named here too.
__all__ = ["FleetViolation", "verify_fleet", "verify_between", "closest_approach", "fleet_metrics",
           "vehicle_positions", "FLEET_CONSTRAINTS"]

# Codes the fleet adds to verify.CONSTRAINTS.
FLEET_CONSTRAINTS = ("missing", "uav_separation", "ugv_separation", "fleet_link")


@dataclass(frozen=True)
class FleetViolation(Violation):
    """A Violation with the names of the vehicle(s) it concerns (one, or a pair)."""
    vehicles: Tuple[str, ...] = ()


def _owner(code: str, uav: str, ugv: str) -> Tuple[str, ...]:
    """Whose constraint a pair verifier's code is."""
    if code.startswith("ugv_"):
        return (ugv,)
    if code.startswith("uav_"):
        return (uav,)
    return (uav, ugv)


def _segment_samples(P, Q, substep_m: float):
    """Both paths at every state and inside every segment with the same fraction, at most
    substep_m apart for either: (segment index, fraction, P samples, Q samples)."""
    N = len(P) - 1
    need = np.ceil(np.maximum(np.linalg.norm(np.diff(P, axis=0), axis=1),
                              np.linalg.norm(np.diff(Q, axis=0), axis=1)) / substep_m)
    cap = max(1, _TOL.max_samples // max(N, 1))
    m = np.clip(np.where(np.isfinite(need), need, 1), 1, cap).astype(np.int64)
    m = np.append(m, 1)
    seg = np.repeat(np.arange(N + 1), m)
    frac = (np.arange(len(seg)) - np.repeat(np.cumsum(m) - m, m)) / np.repeat(m, m)
    nxt = np.minimum(seg + 1, N)
    return (seg, frac, P[seg] + frac[:, None] * (P[nxt] - P[seg]),
            Q[seg] + frac[:, None] * (Q[nxt] - Q[seg]))


def _link_distances(world, fleet, pos, a, b, substep_m):
    """(segment, fraction, 3-D distance) of vehicles a and b at every state and along every
    segment; a UGV's z is the ground under it there, not the chord's."""
    seg, frac, pa, pb = _segment_samples(pos[a], pos[b], substep_m)
    for name, p in ((a, pa), (b, pb)):
        if fleet.vehicle(name).kind == "ugv":
            p[:, 2] = np.asarray(world.height(p[:, 0], p[:, 1]), dtype=float).reshape(-1)
    return seg, frac, np.linalg.norm(pa - pb, axis=1)


def _where(step: int, frac: float) -> str:
    if frac <= 0.0:
        return f"at step {step}"
    if frac >= 1.0:
        return f"at step {step + 1}"
    return f"between steps {step} and {step + 1} (fraction {frac:.3f})"


def _report(out, code, who, what, steps, fracs, values, lo=-np.inf, hi=np.inf, *, tol, listed):
    """Add a FleetViolation per step (its worst entry) whose value leaves [lo, hi] by more
    than tol; the first `listed` steps are listed, each with the count."""
    values = np.asarray(values, dtype=float)
    excess = np.maximum(lo - values, values - hi)
    bad = np.nonzero(~(excess <= tol))[0]          # NaN counts as a violation
    if len(bad) == 0:
        return
    order = bad[np.lexsort((-np.nan_to_num(excess[bad], nan=np.inf), steps[bad]))]
    _, first = np.unique(steps[order], return_index=True)
    rows = order[first]
    limit = float(lo if np.isfinite(lo) else hi)
    side = "below its minimum" if np.isfinite(lo) else "above its maximum"
    label = "/".join(who)
    for k in rows[:listed]:
        v = float(values[k])
        msg = (f"{label}: {code}: {what} = {v:.6g} m {_where(int(steps[k]), float(fracs[k]))} "
               f"is {side} {limit:.6g} m")
        if len(rows) > 1:
            msg += f" ({len(rows)} steps violate it)"
        out.append(FleetViolation(code, int(steps[k]), v, limit, msg, len(rows), tuple(who)))


def verify_fleet(world, fleet: Fleet, states: Dict[str, np.ndarray], *,
                 lateral_limits: bool = True, tol: float = _TOL.bound,
                 substep_m: float = _TOL.substep,
                 max_listed: int = MAX_PER_CODE) -> List[FleetViolation]:
    """Check every vehicle of `fleet`: `states` maps each name to its states, a UAV's
    (N+1, 7) x, y, z, v, roll, pitch, yaw, a UGV's (N+1, 5) x, y, v, heading, steer.
    Returns the violations (empty: feasible), each naming its vehicle(s)."""
    out: List[FleetViolation] = []
    missing = [n for n in fleet.names if n not in states]
    for n in missing:
        out.append(FleetViolation("missing", -1, math.nan, math.nan,
                                  f"{n}: missing: no states for this vehicle", 1, (n,)))
    if missing:
        return out
    arrays = {n: np.asarray(states[n], dtype=float) for n in fleet.names}
    seen_ugv = set()
    for pair in fleet.pairs():
        for v in verify(world, pair.scenario, arrays[pair.uav], arrays[pair.ugv],
                        lateral_limits=lateral_limits, tol=tol, substep_m=substep_m,
                        max_listed=max_listed):
            who = _owner(v.constraint, pair.uav, pair.ugv)
            if who == (pair.ugv,):
                key = (pair.ugv, v.constraint, v.step, v.message)
                if key in seen_ugv:
                    continue
                seen_ugv.add(key)
            out.append(FleetViolation(v.constraint, v.step, v.value, v.limit,
                                      f"{'/'.join(who)}: {v.message}", v.count, who))
    cols = {"uav": 7, "ugv": 5}
    if not all(a.shape == (fleet.N + 1, cols[fleet.vehicle(n).kind]) and np.isfinite(a).all()
               for n, a in arrays.items()):
        return out          # the pair verifier has named what is wrong
    out.extend(verify_between(world, fleet, arrays, tol=tol, substep_m=substep_m,
                              max_listed=max_listed))
    return out


def verify_between(world, fleet: Fleet, states: Dict[str, np.ndarray], *,
                   tol: float = _TOL.bound, substep_m: float = _TOL.substep,
                   max_listed: int = MAX_PER_CODE, involving=None) -> List[FleetViolation]:
    """Only the checks between vehicles (separation, extra links), among the vehicles
    `states` holds (the others are left out); their states must be of the right shape.
    `involving` (names): only the pairs with at least one of them."""
    out: List[FleetViolation] = []
    if involving is not None:
        involving = set(involving)

    def wanted(a, b):
        return involving is None or a in involving or b in involving

    pos = {n: vehicle_positions(world, fleet.vehicle(n).kind, a) for n, a in states.items()}
    for kind in ("uav", "ugv"):
        sep = fleet.separation.of(kind)
        vs = [v.name for v in fleet.of_kind(kind) if v.name in pos]
        d = 3 if kind == "uav" else 2
        for i, a in enumerate(vs):
            for b in vs[i + 1:]:
                if not wanted(a, b):
                    continue
                dist, frac = closest_approach(pos[a][:, :d], pos[b][:, :d])
                _report(out, f"{kind}_separation", (a, b),
                        f"{'3-D' if d == 3 else '2-D'} distance", np.arange(len(dist)), frac,
                        dist, lo=sep, tol=tol, listed=max_listed)
    for a, b in fleet.links:
        if a in pos and b in pos and wanted(a, b):
            seg, frac, dist = _link_distances(world, fleet, pos, a, b, substep_m)
            _report(out, "fleet_link", (a, b), "3-D distance", seg, frac, dist,
                    hi=fleet.link_limit(a, b), tol=tol, listed=max_listed)
    return out


def fleet_metrics(world, fleet: Fleet, states: Dict[str, np.ndarray]) -> Tuple[dict, dict]:
    """(metrics per vehicle name, fleet-wide metrics: least separation per kind, largest
    extra-link distance). A vehicle's keys drop the _uav/_ugv of the pair's metrics."""
    per: Dict[str, dict] = {}
    for pair in fleet.pairs():
        m = metrics(world, pair.scenario, states[pair.uav], states[pair.ugv])
        per[pair.uav] = {strip_kind(k): m[k] for k in UAV_KEYS}
        per.setdefault(pair.ugv, {strip_kind(k): m[k] for k in UGV_KEYS})
    pos = {n: vehicle_positions(world, fleet.vehicle(n).kind, states[n]) for n in fleet.names}
    out = {}
    for kind in ("uav", "ugv"):
        vs = [v.name for v in fleet.of_kind(kind)]
        d = 3 if kind == "uav" else 2
        best = [float(closest_approach(pos[a][:, :d], pos[b][:, :d])[0].min())
                for i, a in enumerate(vs) for b in vs[i + 1:]]
        out[f"min_{kind}_separation_m"] = min(best) if best else None
    links = [float(_link_distances(world, fleet, pos, a, b, _TOL.substep)[2].max())
             for a, b in fleet.links]
    out["max_fleet_link_m"] = max(links) if links else None
    return {n: per[n] for n in fleet.names}, out
