"""Scenario, limits and weights: the plain data every planner takes.

Field names follow docs/discretisation.md; defaults are Table 1 of the paper plus the
limits it leaves out (docs/model.md §4), the core's (agplan.model.constants writes them
as plain data, so that this module loads without the core).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Optional, Sequence

from .constants import LIMITS, MARGINS, SCENARIO, WEIGHTS

__all__ = [
    "Limits", "Weights", "Margins", "Scenario", "EXPERIMENTS", "WEIGHT_GROUPS",
    "experiment",
]




def _to_core(obj, prefix: str = ""):
    # The bounds are the core's to check: validate() hands the values over at call time
    # (the import is here so that the scenario types, and the judges, load without it).
    from .bridge import to_core
    return to_core(obj, prefix)


@dataclass(frozen=True)
class Limits:
    """Bounds of Table 1 of the paper and the ones docs/model.md adds where the paper is
    silent. Defaults are the core's (cpp/include/agplan/problem.hpp)."""
    uav_v_max: float = LIMITS["uav_v_max"]                    # m/s
    ugv_v_max: float = LIMITS["ugv_v_max"]                    # m/s
    uav_a_max: float = LIMITS["uav_a_max"]                    # m/s^2, symmetric
    ugv_a_max: float = LIMITS["ugv_a_max"]                    # m/s^2, symmetric
    h_min_m: float = LIMITS["h_min_m"]                        # UAV band over the ground under the UGV
    h_max_m: float = LIMITS["h_max_m"]
    uav_clearance_m: float = LIMITS["uav_clearance_m"]        # vertical, z - H(x, y)
    ugv_clearance_m: float = LIMITS["ugv_clearance_m"]        # EDT to the nearest non-drivable cell
    link_max_m: float = LIMITS["link_max_m"]                  # 3-D UAV-UGV distance
    uav_pitch_rate_max: float = LIMITS["uav_pitch_rate_max"]  # rad/s (paper silent)
    uav_yaw_rate_max: float = LIMITS["uav_yaw_rate_max"]      # rad/s (paper silent)
    uav_pitch_max: float = LIMITS["uav_pitch_max"]            # rad (paper silent)
    ugv_steer_max: float = LIMITS["ugv_steer_max"]            # rad (paper silent)
    ugv_steer_rate_max: float = LIMITS["ugv_steer_rate_max"]  # rad/s (paper silent)
    wheelbase_m: float = LIMITS["wheelbase_m"]                # L_W (paper silent)
    ugv_lat_acc_max: float = LIMITS["ugv_lat_acc_max"]        # m/s^2, agplan addition; inf switches it off
    uav_bank_max: float = LIMITS["uav_bank_max"]              # rad, agplan addition; inf switches it off

    def validate(self) -> None:
        """ValueError naming the field (limits.<name>) when a bound is out of range."""
        _to_core(self, "limits.").validate()


@dataclass(frozen=True)
class Weights:
    """beta_1..beta_5 of Eq. (4), (10): UAV height, UAV energy, UAV distance, UGV energy,
    UGV distance. They must be >= 0 and sum to 1 (Eq. 18). Default: the paper's Group 4."""
    b1: float = WEIGHTS["b1"]
    b2: float = WEIGHTS["b2"]
    b3: float = WEIGHTS["b3"]
    b4: float = WEIGHTS["b4"]
    b5: float = WEIGHTS["b5"]

    def as_tuple(self) -> tuple:
        return (self.b1, self.b2, self.b3, self.b4, self.b5)

    @classmethod
    def from_sequence(cls, seq: Sequence[float]) -> "Weights":
        seq = list(seq)
        if len(seq) != 5:
            raise ValueError(f"weights must have 5 values b1..b5, got {len(seq)}: {seq!r}")
        return cls(*[float(v) for v in seq])

    def validate(self) -> None:
        """ValueError naming the weight when one is negative or they do not sum to 1."""
        _to_core(self, "weights.").validate()


@dataclass(frozen=True)
class Margins:
    """How much the optimiser tightens each bound so that its (float) plan passes the
    exact verifier. Reported objectives use zero margins."""
    band: float = MARGINS["band"]
    clearance: float = MARGINS["clearance"]
    nofly: float = MARGINS["nofly"]
    link: float = MARGINS["link"]
    lat: float = MARGINS["lat"]
    bank: float = MARGINS["bank"]

    @classmethod
    def zero(cls) -> "Margins":
        return cls(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    def validate(self) -> None:
        _to_core(self, "margins.").validate()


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
    N: int = SCENARIO["N"]
    dt: float = SCENARIO["dt"]
    heading_uav: Optional[float] = None
    heading_ugv: Optional[float] = None
    speed_uav: float = 0.0
    pitch_uav: float = 0.0
    speed_ugv: float = 0.0
    steer_ugv: float = 0.0
    limits: Limits = field(default_factory=Limits)
    weights: Weights = field(default_factory=Weights)
    penalty_weight: float = SCENARIO["penalty_weight"]
    terminal_weight: float = SCENARIO["terminal_weight"]
    name: str = ""

    @classmethod
    def from_points(cls, start, goal, **kw) -> "Scenario":
        """Both vehicles start at `start` (x, y, z) and share `goal` (x, y, z)."""
        start = tuple(float(v) for v in start)
        goal = tuple(float(v) for v in goal)
        return cls(start_uav=start, goal_uav=goal, start_ugv=start[:2], goal_ugv=goal[:2], **kw)

    def with_(self, **kw) -> "Scenario":
        return replace(self, **kw)

    def validate(self) -> None:
        """ValueError naming the field when a value is out of its bounds (the world is
        not consulted; model.validation.validate_problem does that too)."""
        _to_core(self).validate()


# Start and goal (x, y, z) shared by both vehicles (Sec. 5.2 and Table 5; docs/model.md §9).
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
