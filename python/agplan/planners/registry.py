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

from ..model.bridge import core_value
from ..model.fields import unknown_keys
from ..model.scenario import Margins, Scenario
from ..model.status import Status

__all__ = ["PlanContext", "RawPlan", "register", "unregister", "get", "names", "apply_options",
           "settings_of", "unavailable", "RUN_SETTINGS"]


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
    # A replan's warm start (agplan.simulate): particles to start the swarm with (knots
    # (K, 5) in the tracker encoding, controls (N, 5) in the per-step one), and the route
    # from the current state (planners.route.Route) in place of the scenario's own.
    initial: list = field(default_factory=list)
    route: object = None

    @property
    def time_limit(self) -> float:
        return math.inf if self.time_limit_s is None else float(self.time_limit_s)


@dataclass
class RawPlan:
    status: Status                            # how the run ended (a name is accepted too)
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
# Which of plan()'s run settings each planner reads (the others do not apply to it).
RUN_SETTINGS = ("particles", "iterations", "init", "threads", "time_limit_s")
_SETTINGS: Dict[str, tuple] = {}
# Planners this build cannot run, with the reason (e.g. the core was built without OMPL).
_UNAVAILABLE: Dict[str, str] = {}


def register(name: str, fn: Callable[[PlanContext], RawPlan],
             settings: tuple = RUN_SETTINGS) -> None:
    unknown = set(settings) - set(RUN_SETTINGS)
    if unknown:
        raise ValueError(f"planner {name}: unknown run settings {sorted(unknown)}")
    _REGISTRY[name] = fn
    _SETTINGS[name] = tuple(settings)
    _UNAVAILABLE.pop(name, None)


def unavailable(name: str, reason: str) -> None:
    """Record that planner `name` is not in this build, and why (get() says so)."""
    if name not in _REGISTRY:
        _UNAVAILABLE[name] = reason


def unregister(name: str) -> None:
    _REGISTRY.pop(name, None)
    _SETTINGS.pop(name, None)


# Planners that need an optional extra, and the extra that brings them.
OPTIONAL_EXTRAS = {"ipopt": "nlp"}


def get(name: str) -> Callable[[PlanContext], RawPlan]:
    if name not in _REGISTRY and name in OPTIONAL_EXTRAS:
        raise ValueError(f"planner {name!r} needs the extra {OPTIONAL_EXTRAS[name]!r}: "
                         f"pip install 'agplan[{OPTIONAL_EXTRAS[name]}]'")
    if name not in _REGISTRY:
        if name in _UNAVAILABLE:
            raise ValueError(f"planner {name!r} is not available in this build: "
                             f"{_UNAVAILABLE[name]}")
        raise ValueError(f"planner must be one of {', '.join(names())}, got {name!r}")
    return _REGISTRY[name]


def settings_of(name: str) -> tuple:
    """The run settings (RUN_SETTINGS) planner `name` reads."""
    get(name)
    return _SETTINGS[name]


def names() -> list:
    return sorted(_REGISTRY)



def apply_options(planner: str, options: dict, target, known):
    """Set a run's planner options (plan(options=...), the CLI's --option KEY=VALUE) on
    `target`, the planner's option struct (a core config or a dataclass), and return it.

    The one scheme every planner uses: a key not in `known` is refused, each value must
    be of the kind of the target's current value (number, integer), then
    target.validate() checks the bounds; every message names the planner and the key."""
    unknown_keys(options, known, f"{planner} option ")
    for key, value in options.items():
        setattr(target, key, core_value(f"{planner} option {key}", value, getattr(target, key)))
    try:
        target.validate()
    except ValueError as e:
        raise ValueError(f"{planner} option {e}") from None
    return target
