"""What becomes known while a mission runs (issue 20): a new no-fly zone, a road block, a
vehicle held up. Plain data: the events file reader (io/events_file.py) makes them, the
simulation loop (agplan.mission) acts on them, the verifier (check/verify.py) holds each
constraint from its time on.

- `nofly`: a polygon closed to the UAV from `t` on;
- `block`: a polygon of road no UGV may enter (nor come nearer than its clearance to the
  road's edge, `Limits.ugv_clearance_m`) from `t` on;
- `delay`: `vehicle` stands still for `s` seconds from `t` (it brakes at once and holds);
  a fact of execution, not a constraint.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

__all__ = ["Event", "KINDS", "ZONE_KINDS"]

KINDS = ("nofly", "block", "delay")
ZONE_KINDS = ("nofly", "block")


@dataclass(frozen=True)
class Event:
    """One event: `t` (s, mission time), `kind` (one of KINDS), `polygon` ((x, y) vertices,
    implicitly closed) for nofly and block, `vehicle` and `s` (seconds) for delay."""
    t: float
    kind: str
    polygon: Optional[Tuple[Tuple[float, float], ...]] = None
    vehicle: Optional[str] = None
    s: Optional[float] = None

    @classmethod
    def nofly(cls, t: float, polygon) -> "Event":
        return cls(float(t), "nofly", tuple((float(x), float(y)) for x, y in polygon))

    @classmethod
    def block(cls, t: float, polygon) -> "Event":
        return cls(float(t), "block", tuple((float(x), float(y)) for x, y in polygon))

    @classmethod
    def delay(cls, t: float, vehicle: str, s: float) -> "Event":
        return cls(float(t), "delay", vehicle=str(vehicle), s=float(s))

    @classmethod
    def from_dict(cls, d: dict) -> "Event":
        """The event to_dict() wrote (result.json's `events`)."""
        if d["kind"] == "delay":
            return cls.delay(d["t"], d["vehicle"], d["s"])
        return cls(float(d["t"]), str(d["kind"]), tuple((float(x), float(y)) for x, y in d["polygon"]))

    @property
    def end(self) -> float:
        """When a delay's hold ends (t for the other kinds)."""
        return self.t + (self.s or 0.0) if self.kind == "delay" else self.t

    def to_dict(self) -> dict:
        """As result.json's `events` and `replans[k].event` hold it."""
        if self.kind == "delay":
            return {"t": self.t, "kind": self.kind, "vehicle": self.vehicle, "s": self.s}
        return {"t": self.t, "kind": self.kind, "polygon": [list(p) for p in self.polygon]}

    def describe(self) -> str:
        if self.kind == "delay":
            return f"{self.vehicle} delayed {self.s:g} s at t = {self.t:g} s"
        what = "no-fly zone" if self.kind == "nofly" else "road block"
        return f"{what} of {len(self.polygon)} vertices at t = {self.t:g} s"
