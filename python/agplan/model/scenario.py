"""Scenario, limits and weights: the plain data every planner takes.

Field names follow docs/discretisation.md; defaults are MODEL.md's (Table 1 of the paper
plus the documented additions for the limits the paper leaves out).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Optional, Sequence

import numpy as np

__all__ = [
    "Limits", "Weights", "Margins", "Scenario", "EXPERIMENTS", "WEIGHT_GROUPS",
    "experiment",
]


def _finite(name: str, value) -> None:
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {value!r}")


@dataclass(frozen=True)
class Limits:
    """Bounds of Table 1 (paper) and the ones MODEL.md adds (marked)."""
    uav_v_max: float = 45.0          # m/s
    ugv_v_max: float = 45.0          # m/s
    uav_a_max: float = 20.0          # m/s^2, symmetric
    ugv_a_max: float = 10.0          # m/s^2, symmetric
    h_min_m: float = 10.0            # UAV band over the ground under the UGV
    h_max_m: float = 35.0
    uav_clearance_m: float = 2.0     # vertical, z - H(x, y)
    ugv_clearance_m: float = 5.0     # EDT to the nearest non-drivable cell
    link_max_m: float = 70.0         # 3-D UAV-UGV distance
    uav_pitch_rate_max: float = 0.5  # rad/s (MODEL.md default, not in the paper)
    uav_yaw_rate_max: float = 1.0    # rad/s (MODEL.md default)
    uav_pitch_max: float = 0.5       # rad (MODEL.md default)
    ugv_steer_max: float = 0.6       # rad (MODEL.md default)
    ugv_steer_rate_max: float = 0.8  # rad/s (MODEL.md default)
    wheelbase_m: float = 2.5         # L_W (MODEL.md default)
    ugv_lat_acc_max: float = 6.0     # m/s^2, agplan addition; inf switches it off
    uav_bank_max: float = math.radians(35.0)  # rad, agplan addition; inf switches it off

    def validate(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v):
                raise ValueError(f"limits.{f.name} must be a number, got {v!r}")
            if f.name in ("ugv_lat_acc_max", "uav_bank_max"):
                if not v > 0:
                    raise ValueError(f"limits.{f.name} must be > 0 (inf disables it), got {v!r}")
            elif not (math.isfinite(v) and v > 0):
                raise ValueError(f"limits.{f.name} must be finite and > 0, got {v!r}")
        # The model takes tan and sec of these angles.
        for name in ("uav_pitch_max", "ugv_steer_max"):
            if getattr(self, name) >= math.pi / 2:
                raise ValueError(f"limits.{name} must be below pi/2 rad, got {getattr(self, name)!r}")
        if self.h_min_m >= self.h_max_m:
            raise ValueError(f"limits.h_min_m ({self.h_min_m}) must be below limits.h_max_m ({self.h_max_m})")


@dataclass(frozen=True)
class Weights:
    """beta_1..beta_5 of Eq. (4), (10): UAV height, UAV energy, UAV distance, UGV energy,
    UGV distance. They must be >= 0 and sum to 1 (Eq. 18). Default: the paper's Group 4."""
    b1: float = 0.1
    b2: float = 0.1
    b3: float = 0.3
    b4: float = 0.2
    b5: float = 0.3

    def as_tuple(self) -> tuple:
        return (self.b1, self.b2, self.b3, self.b4, self.b5)

    @classmethod
    def from_sequence(cls, seq: Sequence[float]) -> "Weights":
        seq = list(seq)
        if len(seq) != 5:
            raise ValueError(f"weights must have 5 values b1..b5, got {len(seq)}: {seq!r}")
        return cls(*[float(v) for v in seq])

    def validate(self) -> None:
        vals = self.as_tuple()
        for i, v in enumerate(vals, 1):
            if not math.isfinite(v):
                raise ValueError(f"weights.b{i} must be finite, got {v!r}")
            if v < 0:
                raise ValueError(f"weights.b{i} must be >= 0, got {v!r}")
        if abs(sum(vals) - 1.0) > 1e-6:
            raise ValueError(f"weights must sum to 1 (Eq. 18), got {vals!r} summing to {sum(vals):.6g}")


@dataclass(frozen=True)
class Margins:
    """How much the optimiser tightens each bound so that its (float) plan passes the
    exact verifier. Reported objectives use zero margins."""
    band: float = 0.1
    clearance: float = 0.1
    nofly: float = 2.0
    link: float = 0.2
    lat: float = 0.05
    bank: float = 0.005

    @classmethod
    def zero(cls) -> "Margins":
        return cls(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    def validate(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if (isinstance(v, bool) or not isinstance(v, (int, float))
                    or not (math.isfinite(v) and v >= 0)):
                raise ValueError(f"margins.{f.name} must be finite and >= 0, got {v!r}")


@dataclass(frozen=True)
class Scenario:
    """One planning problem on a world: starts, goals, horizon and limits.

    `start_uav`/`goal_uav` are (x, y, z) with z absolute; `start_ugv`/`goal_ugv` are (x, y).
    Headings in radians (x axis = 0, counter-clockwise); None means "along the road".
    The rest of the initial state (speeds m/s, UAV pitch, UGV steering, rad) is 0 in the
    paper; a plan that continues another one (APSO's segments) starts from non-zero values.
    """
    start_uav: tuple
    goal_uav: tuple
    start_ugv: tuple
    goal_ugv: tuple
    N: int = 500
    dt: float = 0.2
    heading_uav: Optional[float] = None
    heading_ugv: Optional[float] = None
    speed_uav: float = 0.0
    pitch_uav: float = 0.0
    speed_ugv: float = 0.0
    steer_ugv: float = 0.0
    limits: Limits = field(default_factory=Limits)
    weights: Weights = field(default_factory=Weights)
    penalty_weight: float = 1e6
    terminal_weight: float = 1e7
    name: str = ""

    @classmethod
    def from_points(cls, start, goal, **kw) -> "Scenario":
        """Both vehicles start at `start` (x, y, z) and share `goal` (x, y, z)."""
        start = tuple(float(v) for v in start)
        goal = tuple(float(v) for v in goal)
        return cls(start_uav=start, goal_uav=goal, start_ugv=start[:2], goal_ugv=goal[:2], **kw)

    def with_(self, **kw) -> "Scenario":
        return replace(self, **kw)


# MODEL.md section 9: start/goal (x, y, z) shared by both vehicles.
EXPERIMENTS = {
    1: ((515.0, 75.0, 15.0), (875.0, 1092.0, 18.0)),
    2: ((742.0, 60.0, 18.0), (803.0, 1079.0, 15.0)),
    3: ((505.0, 65.0, 15.0), (880.0, 1099.0, 18.0)),
    4: ((457.0, 63.0, 15.0), (630.0, 946.0, 18.0)),
}

# Table 3 of the paper: the weight groups of the sensitivity study.
WEIGHT_GROUPS = {
    1: (0.04, 0.04, 0.42, 0.08, 0.42),
    2: (0.06, 0.06, 0.38, 0.12, 0.38),
    3: (0.08, 0.08, 0.34, 0.16, 0.34),
    4: (0.10, 0.10, 0.30, 0.20, 0.30),
    5: (0.12, 0.12, 0.26, 0.24, 0.26),
    6: (0.14, 0.14, 0.22, 0.28, 0.22),
    7: (0.16, 0.16, 0.18, 0.32, 0.18),
}


def experiment(n: int, **kw) -> Scenario:
    """The scenario of the paper's Experiment n (1-4) at the paper's settings."""
    if n not in EXPERIMENTS:
        raise ValueError(f"experiment must be one of 1..4, got {n!r}")
    start, goal = EXPERIMENTS[n]
    return Scenario.from_points(start, goal, name=f"experiment {n}", **kw)
