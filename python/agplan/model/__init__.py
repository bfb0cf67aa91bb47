"""The problem agplan solves: the scenario data (starts, goals, limits, weights, margins),
its validation, the NumPy reference model (the tests' oracle) and the bridge that hands
all of it to the C++ core."""
from .checks import validate_problem, validate_settings
from .core import (OBJECTIVE_KEYS, core_limits, core_margins, core_scenario, core_world,
                   evaluate_states, exact_rollout, without_lateral)
from .scenario import (EXPERIMENTS, WEIGHT_GROUPS, Limits, Margins, Scenario, Weights,
                       experiment)

__all__ = ["EXPERIMENTS", "WEIGHT_GROUPS", "Limits", "Margins", "Scenario", "Weights",
           "experiment", "validate_problem", "validate_settings", "core_world",
           "core_scenario", "core_limits", "core_margins", "exact_rollout", "evaluate_states",
           "without_lateral", "OBJECTIVE_KEYS"]
