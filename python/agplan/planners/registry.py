"""The planner registry: every algorithm agplan runs sits behind one function signature,
so that plan() validates, verifies and reports all of them the same way.

A planner is `fn(ctx: PlanContext) -> RawPlan`. It returns either a control sequence (the
usual case: plan() re-simulates it exactly) or finished states (planners whose output is a
geometric path smoothed afterwards, such as RRT*), never both.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Dict, Optional

import numpy as np

from ..model.scenario import Margins, Scenario

__all__ = ["PlanContext", "RawPlan", "register", "get", "names"]


@dataclass
class PlanContext:
    """What a planner receives: the validated problem and the run's settings."""
    world: object
    scenario: Scenario            # headings resolved
    particles: int
    iterations: int
    seed: int
    init: str                     # "guided" | "random"
    guided_fraction: float
    threads: int
    time_limit_s: Optional[float]
    margins: Margins
    progress: Optional[bool]      # None: a bar when stderr is a terminal
    options: dict = field(default_factory=dict)  # planner-specific keyword options

    @property
    def time_limit(self) -> float:
        return math.inf if self.time_limit_s is None else float(self.time_limit_s)


@dataclass
class RawPlan:
    status: str                               # a Status name (types.hpp)
    controls: Optional[np.ndarray] = None     # (N, 5) commanded controls, or
    uav: Optional[np.ndarray] = None          # (N+1, 7) and
    ugv: Optional[np.ndarray] = None          # (N+1, 5) finished states
    history: np.ndarray = field(default_factory=lambda: np.zeros(0))
    iterations: int = 0
    evaluations: int = 0
    runtime_s: float = 0.0
    message: str = ""
    settings: dict = field(default_factory=dict)  # planner-specific settings to record
    extra: dict = field(default_factory=dict)     # planner-specific results to record


_REGISTRY: Dict[str, Callable[[PlanContext], RawPlan]] = {}


def register(name: str, fn: Callable[[PlanContext], RawPlan]) -> None:
    _REGISTRY[name] = fn


def get(name: str) -> Callable[[PlanContext], RawPlan]:
    if name not in _REGISTRY:
        raise ValueError(f"planner must be one of {', '.join(names())}, got {name!r}")
    return _REGISTRY[name]


def names() -> list:
    return sorted(_REGISTRY)

