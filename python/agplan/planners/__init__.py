"""The planners behind agplan.plan: the registry every planner joins, the runner that
drives the core off the main thread, the swarm planners (AIWPSO, PSO) with their guided
seeds, the baselines (APSO, RRT*), the gradient-based ceiling (IPOPT) and the smoothing
applied to every plan.

A planner is registered only when the part of the core it needs was built: RRT* needs
the OMPL part of _core, APSO the A* part; "ipopt" (and plan(polish=True)) needs CasADi,
the extra `nlp`."""
import importlib.util

from .. import _core
from ..model.bridge import core_margins, core_scenario, core_world
from .registry import (RUN_SETTINGS, PlanContext, RawPlan, apply_options, get, names,
                       register, settings_of, unavailable, unregister)
from .runner import run_interruptible
from .swarm import PSO_DEFAULTS, SWARM_OPTIONS, guided_seeds, jittered_seeds, swarm_config

from . import cmaes  # noqa: F401  (registers "cmaes")

if hasattr(_core, "astar_ugv"):
    from . import apso  # noqa: F401  (registers "apso")
else:
    unavailable("apso", "the core was built without its A* part")
if hasattr(_core, "RrtStarPlanner"):
    from . import rrtstar  # noqa: F401  (registers "rrtstar")
else:
    unavailable("rrtstar", "the core was built without OMPL (install libompl-dev, then "
                           "rebuild: make venv)")


def has_nlp() -> bool:
    """True when CasADi (the extra `nlp`) is installed."""
    return importlib.util.find_spec("casadi") is not None


if has_nlp():
    from . import ipopt  # noqa: F401  (registers "ipopt")
else:
    unavailable("ipopt", "CasADi is not installed (pip install 'agplan[nlp]')")

__all__ = ["PlanContext", "RawPlan", "register", "unregister", "get", "names", "has_nlp",
           "settings_of", "unavailable", "RUN_SETTINGS", "apply_options", "run_interruptible",
           "guided_seeds", "jittered_seeds", "swarm_config", "SWARM_OPTIONS", "PSO_DEFAULTS",
           "core_world", "core_scenario", "core_margins"]
