"""The problem agplan solves: the scenario data (starts, goals, limits, weights, margins),
its validation, the NumPy reference model (the tests' oracle) and the bridge that hands
all of it to the C++ core. The bridge's names load the core on first use only."""
from .._lazy import lazy_attributes
from .validation import validate_problem, validate_settings
from .scenario import (EXPERIMENTS, WEIGHT_GROUPS, Limits, Margins, Scenario, Weights,
                       experiment)

_BRIDGE = ("core_world", "core_scenario", "core_limits", "core_margins", "exact_rollout",
           "evaluate_states", "without_lateral", "OBJECTIVE_KEYS")
__getattr__ = lazy_attributes(__name__, {".bridge": _BRIDGE})

__all__ = ["EXPERIMENTS", "WEIGHT_GROUPS", "Limits", "Margins", "Scenario", "Weights",
           "experiment", "validate_problem", "validate_settings", *_BRIDGE]
