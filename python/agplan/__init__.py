"""agplan: cooperative UAV-UGV trajectory planning in mountains without GNSS.

The reference implementation of Huang, Qi & Zheng (Symmetry 2026, 18, 672): the model,
the AIWPSO solver in a C++ core, baselines, and an independent verifier.

Layout by area: agplan.model (the problem and its bridge to the core), agplan.world
(grids, roads, the built-in world), agplan.planners (registry, runner, swarm planners,
baselines, smoothing), agplan.check (verifier, metrics), agplan.report (result files,
figures); agplan.api holds plan(), agplan.cli the command line.
"""
import sys as _sys

from ._core import kernel_isa
from .api import PlanResult, plan
from .check import Violation, metrics, verify
from .check.fleet_verify import FleetViolation, verify_fleet
from .fleet_plan import FleetResult, plan_fleet
from .model import EXPERIMENTS, WEIGHT_GROUPS, Limits, Margins, Scenario, Weights, experiment
from .model import scenario
from .model.fleet import Fleet, Separation, Vehicle
from .model.status import Status
from .planners.smoothing import SmoothParams, SmoothResult, smooth
from .world import World, paper_world

# `from agplan.scenario import ...` is public (the scenario types predate the layout by
# area); it names the same module, so the classes are the same objects.
_sys.modules[__name__ + ".scenario"] = scenario

__all__ = [
    "EXPERIMENTS", "WEIGHT_GROUPS", "Limits", "Margins", "PlanResult", "Scenario", "SmoothParams",
    "SmoothResult", "Status", "Violation", "Weights", "World", "experiment", "kernel_isa", "metrics", "paper_world",
    "plan", "smooth", "verify",
    "Fleet", "FleetResult", "FleetViolation", "Separation", "Vehicle", "plan_fleet", "verify_fleet",
]
__version__ = "0.1.0"
