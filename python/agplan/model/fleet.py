"""A fleet: vehicles as data (name, kind, start, goal, limits, the UGV a UAV escorts),
extra link constraints between any two of them and the separation they keep.

The paper's pair is the fleet of one UAV and one UGV (`Fleet.from_scenario`); a fleet
goes back to one `Scenario` per escort pair (`Fleet.pairs`), which is what today's
planner and pair verifier take. Points are absolute, as in `Scenario`: a UGV's (x, y), a
UAV's (x, y, z).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from .constants import SCENARIO
from .fields import checked, one_of
from .scenario import Limits, Scenario, Weights

__all__ = ["Vehicle", "Fleet", "Separation", "EscortPair", "KINDS", "UAV_LIMIT_FIELDS",
           "UGV_LIMIT_FIELDS", "UAV_KEYS", "UGV_KEYS", "strip_kind", "vehicle_positions",
           "closest_approach", "delayed_states"]

KINDS = ("uav", "ugv")

# Which fields of Limits belong to which kind. The band and the 3-D link are measured from
# a UAV to the ground under the UGV it escorts, so they are the UAV's.
UAV_LIMIT_FIELDS = ("uav_v_max", "uav_a_max", "h_min_m", "h_max_m", "uav_clearance_m",
                    "link_max_m", "uav_pitch_rate_max", "uav_yaw_rate_max", "uav_pitch_max",
                    "uav_bank_max")
UGV_LIMIT_FIELDS = ("ugv_v_max", "ugv_a_max", "ugv_clearance_m", "ugv_steer_max",
                    "ugv_steer_rate_max", "wheelbase_m", "ugv_lat_acc_max")
assert set(UAV_LIMIT_FIELDS) | set(UGV_LIMIT_FIELDS) == {f.name for f in fields(Limits)}


def _fmt(p) -> str:
    return "(" + ", ".join(f"{float(v):g}" for v in p) + ")"


def _finite_point(where: str, p, dim: int) -> tuple:
    try:
        vals = tuple(float(v) for v in p)
    except (TypeError, ValueError):
        raise ValueError(f"{where} must be {dim} numbers, got {p!r}") from None
    if len(vals) != dim or not all(math.isfinite(v) for v in vals):
        raise ValueError(f"{where} must be {dim} finite numbers, got {p!r}")
    return vals


@dataclass(frozen=True)
class Vehicle:
    """One vehicle. `start`/`goal`: (x, y) for a UGV, (x, y, z) with z absolute for a UAV.
    `limits` holds every field of Limits; a UAV reads its uav_* fields, the band and the
    link, a UGV its ugv_* fields and the wheelbase (UAV_LIMIT_FIELDS, UGV_LIMIT_FIELDS).
    `escorts`: the name of the UGV a UAV escorts (None for a UGV). `heading`: rad, None
    along the road."""
    name: str
    kind: str
    start: tuple
    goal: tuple
    limits: Limits = field(default_factory=Limits)
    escorts: Optional[str] = None
    heading: Optional[float] = None

    @property
    def dim(self) -> int:
        return 3 if self.kind == "uav" else 2

    def validate(self) -> None:
        """ValueError naming the vehicle and the field."""
        who = f"vehicle {self.name!r}"
        if not isinstance(self.name, str) or not self.name or "/" in self.name:
            raise ValueError(f"vehicle name must be a non-empty string without '/', "
                             f"got {self.name!r}")
        one_of(f"{who}: kind", self.kind, KINDS)
        _finite_point(f"{who}: start", self.start, self.dim)
        _finite_point(f"{who}: goal", self.goal, self.dim)
        if self.kind == "uav" and not (isinstance(self.escorts, str) and self.escorts):
            raise ValueError(f"{who}: escorts must name the UGV this UAV escorts, "
                             f"got {self.escorts!r}")
        if self.kind == "ugv" and self.escorts is not None:
            raise ValueError(f"{who}: escorts is for a UAV; a UGV escorts nothing "
                             f"(got {self.escorts!r})")
        checked(f"{who}: heading", self.heading, "number", finite=True, optional=True,
                note="or None")
        checked(f"{who}: limits", self.limits, Limits)
        try:
            self.limits.validate()
        except ValueError as e:
            raise ValueError(f"{who}: {e}") from None


@dataclass(frozen=True)
class Separation:
    """Least distance between two vehicles of a kind: UAV-UAV in 3-D, UGV-UGV in 2-D (m)."""
    uav_m: float = 10.0
    ugv_m: float = 10.0

    @staticmethod
    def metres(key: str, value) -> float:
        """`value` as separation.`key` (m), or ValueError naming the key and the value."""
        return checked(f"separation.{key}", value, "number", finite=True, minimum=0)

    def validate(self) -> None:
        for f in fields(self):
            self.metres(f.name, getattr(self, f.name))

    def of(self, kind: str) -> float:
        return self.uav_m if kind == "uav" else self.ugv_m


@dataclass(frozen=True)
class EscortPair:
    """One UAV and the UGV it escorts, as the Scenario today's planner takes."""
    uav: str
    ugv: str
    scenario: Scenario


@dataclass(frozen=True)
class Fleet:
    """Vehicles (in file order), extra `links` [(A, B), ...] (3-D distance at most the
    smaller link_max_m of the two), the separation, and what every vehicle shares: the
    horizon N, dt, the paper's weights and the objective's penalty weights."""
    vehicles: Tuple[Vehicle, ...]
    links: Tuple[Tuple[str, str], ...] = ()
    separation: Separation = field(default_factory=Separation)
    N: int = SCENARIO["N"]
    dt: float = SCENARIO["dt"]
    weights: Weights = field(default_factory=Weights)
    penalty_weight: float = SCENARIO["penalty_weight"]
    terminal_weight: float = SCENARIO["terminal_weight"]
    name: str = ""

    # ----------------------------------------------------------------- look-ups
    @property
    def names(self) -> List[str]:
        return [v.name for v in self.vehicles]

    def vehicle(self, name: str) -> Vehicle:
        for v in self.vehicles:
            if v.name == name:
                return v
        raise KeyError(name)

    def of_kind(self, kind: str) -> List[Vehicle]:
        return [v for v in self.vehicles if v.kind == kind]

    def escorts_of(self, ugv: str) -> List[Vehicle]:
        """The UAVs that escort the UGV `ugv`, in file order."""
        return [v for v in self.vehicles if v.kind == "uav" and v.escorts == ugv]

    def link_limit(self, a: str, b: str) -> float:
        return min(self.vehicle(a).limits.link_max_m, self.vehicle(b).limits.link_max_m)

    # ----------------------------------------------------------------- validation
    def validate(self, world=None) -> None:
        """ValueError naming the vehicle and the field: each vehicle's own fields, unique
        names, every UAV escorting a UGV of the fleet and every UGV escorted, the links,
        the separation, starts closer than the separation. With `world`, each escort
        pair's points against the world too (model.validation.validate_problem)."""
        if not isinstance(self.vehicles, (tuple, list)) or not self.vehicles:
            raise ValueError(f"vehicles must be a non-empty list, got {self.vehicles!r}")
        seen: Dict[str, Vehicle] = {}
        for v in self.vehicles:
            if not isinstance(v, Vehicle):
                raise ValueError(f"vehicles holds {v!r}, not an agplan Vehicle")
            v.validate()
            if v.name in seen:
                raise ValueError(f"vehicle {v.name!r}: two vehicles have this name")
            seen[v.name] = v
        for v in self.vehicles:
            if v.kind != "uav":
                continue
            target = seen.get(v.escorts)
            if target is None:
                raise ValueError(f"vehicle {v.name!r}: escorts {v.escorts!r}, which is no "
                                 f"vehicle of the fleet ({', '.join(seen)})")
            if target.kind != "ugv":
                raise ValueError(f"vehicle {v.name!r}: escorts {v.escorts!r}, a {target.kind}; "
                                 f"a UAV escorts a UGV")
        for v in self.of_kind("ugv"):
            if not self.escorts_of(v.name):
                raise ValueError(f"vehicle {v.name!r}: no UAV escorts this UGV (every UGV "
                                 f"needs one: the planner plans UAV-UGV pairs)")
        for i, link in enumerate(self.links):
            if not (isinstance(link, (tuple, list)) and len(link) == 2):
                raise ValueError(f"links[{i}] must be [A, B], got {link!r}")
            for end in link:
                if end not in seen:
                    raise ValueError(f"links[{i}]: {end!r} is no vehicle of the fleet "
                                     f"({', '.join(seen)})")
            if link[0] == link[1]:
                raise ValueError(f"links[{i}]: vehicle {link[0]!r} linked to itself")
        checked("separation", self.separation, Separation).validate()
        for sc in (p.scenario for p in self.pairs()):
            try:
                sc.validate()
            except ValueError as e:   # N, dt, weights: shared, named as they are written
                raise ValueError(str(e)) from None
        self._check_start_separation()
        if world is not None:
            from .validation import validate_problem
            for p in self.pairs():
                try:
                    validate_problem(world, p.scenario)
                except ValueError as e:
                    raise ValueError(f"vehicles {p.uav!r}/{p.ugv!r}: {e}") from None

    def _check_start_separation(self) -> None:
        # Goals too: the vehicles stand still on them, so goals closer than the separation
        # can never be feasible, and would only be found so after every pair is planned.
        for kind in KINDS:
            sep = self.separation.of(kind)
            vs = self.of_kind(kind)
            for i, a in enumerate(vs):
                for b in vs[i + 1:]:
                    for end in ("start", "goal"):
                        pa, pb = getattr(a, end), getattr(b, end)
                        d = math.dist(pa, pb)
                        if d < sep:
                            raise ValueError(
                                f"vehicle {b.name!r}: its {end} {_fmt(pb)} is {d:.2f} m from "
                                f"the {end} of {a.name!r} {_fmt(pa)}, closer than the "
                                f"separation separation.{kind}_m = {sep:g} m")

    # ----------------------------------------------------------------- pairs
    def pair_limits(self, uav: Vehicle, ugv: Vehicle) -> Limits:
        """One Limits for an escort pair: the UAV's fields from the UAV, the UGV's from the UGV."""
        kw = {f: getattr(uav.limits, f) for f in UAV_LIMIT_FIELDS}
        kw.update({f: getattr(ugv.limits, f) for f in UGV_LIMIT_FIELDS})
        return Limits(**kw)

    def pairs(self) -> List[EscortPair]:
        """One EscortPair per UAV, in file order: the Scenario of that UAV and its UGV."""
        out = []
        for a in self.of_kind("uav"):
            g = self.vehicle(a.escorts)
            sc = Scenario(start_uav=tuple(a.start), goal_uav=tuple(a.goal),
                          start_ugv=tuple(g.start), goal_ugv=tuple(g.goal), N=self.N, dt=self.dt,
                          heading_uav=a.heading, heading_ugv=g.heading,
                          limits=self.pair_limits(a, g), weights=self.weights,
                          penalty_weight=self.penalty_weight,
                          terminal_weight=self.terminal_weight,
                          name=self.name if len(self.of_kind("uav")) == 1
                          else f"{self.name} {a.name}/{g.name}".strip())
            out.append(EscortPair(a.name, g.name, sc))
        return out

    @classmethod
    def from_scenario(cls, sc: Scenario, **kw) -> "Fleet":
        """The 1 + 1 fleet of a Scenario: vehicles `uav` and `ugv`, both with its limits.
        Its one pair's scenario is `sc`. A fleet starts at rest: a scenario that does not
        (APSO's segments) raises ValueError."""
        for f in ("speed_uav", "pitch_uav", "speed_ugv", "steer_ugv"):
            if getattr(sc, f) != 0.0:
                raise ValueError(f"Fleet.from_scenario: {f} must be 0 (a fleet starts at "
                                 f"rest), got {getattr(sc, f)!r}")
        uav = Vehicle("uav", "uav", tuple(float(v) for v in sc.start_uav),
                      tuple(float(v) for v in sc.goal_uav), sc.limits, escorts="ugv",
                      heading=sc.heading_uav)
        ugv = Vehicle("ugv", "ugv", tuple(float(v) for v in sc.start_ugv[:2]),
                      tuple(float(v) for v in sc.goal_ugv[:2]), sc.limits, heading=sc.heading_ugv)
        return cls(vehicles=(uav, ugv), N=sc.N, dt=sc.dt, weights=sc.weights,
                   penalty_weight=sc.penalty_weight, terminal_weight=sc.terminal_weight,
                   name=sc.name, **kw)

    def with_(self, **kw) -> "Fleet":
        return replace(self, **kw)


# ------------------------------------------------------------------- geometry, metric names
def vehicle_positions(world, kind: str, states) -> np.ndarray:
    """(N+1, 3) positions; a UGV's z is the ground under it."""
    s = np.asarray(states, dtype=float)
    if kind == "uav":
        return s[:, :3].copy()
    z = np.asarray(world.height(s[:, 0], s[:, 1]), dtype=float).reshape(-1)
    return np.column_stack([s[:, 0], s[:, 1], z])


def delayed_states(states, k: int):
    """The states shifted k steps later (the start held for k steps), or None when the
    vehicle does not stand still over its last k steps (the shift would cut its motion)."""
    if k == 0:
        return states
    tail = states[-(k + 1):]
    if not np.array_equal(tail, np.broadcast_to(tail[-1], tail.shape)):
        return None
    return np.concatenate([np.repeat(states[:1], k, axis=0), states[:-k]])


def closest_approach(A, B):
    """Least distance within each step of two points moving linearly from A[k] to A[k+1]
    and from B[k] to B[k+1] (arrays (N+1, d)): (distance (N,), fraction in [0, 1] where
    it is reached). Exact: the relative position r(s) = r0 + s dr is closest at
    s = -r0.dr / dr.dr, clipped to the step."""
    A, B = np.asarray(A, dtype=float), np.asarray(B, dtype=float)
    r0 = A[:-1] - B[:-1]
    dr = (A[1:] - B[1:]) - r0
    dd = np.einsum("ij,ij->i", dr, dr)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(dd > 0, -np.einsum("ij,ij->i", r0, dr) / np.where(dd > 0, dd, 1.0), 0.0)
    s = np.clip(s, 0.0, 1.0)
    return np.linalg.norm(r0 + s[:, None] * dr, axis=1), s


# Metric keys of the pair's metrics() that belong to each kind (the rest are the pair's
# and go with its UAV: link, band).
UGV_KEYS = ("goal_deviation_ugv_m", "min_ugv_clearance_m", "heading_change_ugv_rad",
            "max_speed_ugv", "max_abs_acc_ugv", "min_speed_ugv", "max_acc_ugv", "min_acc_ugv",
            "arrival_time_ugv_s", "ugv_energy_J")
UAV_KEYS = ("goal_deviation_uav_m", "max_link_m", "min_uav_clearance_m", "min_uav_height_m",
            "max_uav_height_m", "min_nofly_distance_m", "heading_change_uav_rad",
            "max_speed_uav", "max_abs_acc_uav", "min_speed_uav", "max_acc_uav", "min_acc_uav",
            "arrival_time_uav_s", "uav_energy_J")


def strip_kind(key: str) -> str:
    """A pair metric's name for one vehicle: goal_deviation_uav_m -> goal_deviation_m."""
    for part in ("_uav", "_ugv", "uav_", "ugv_"):
        key = key.replace(part, "", 1) if part in key else key
    return key
