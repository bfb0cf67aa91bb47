"""agplan: cooperative UAV-UGV trajectory planning in mountains without GNSS.

The reference implementation of Huang, Qi & Zheng (Symmetry 2026, 18, 672): the model,
the AIWPSO solver in a C++ core, baselines, and an independent verifier.

Layout by area: agplan.model (the problem and its bridge to the core), agplan.world
(grids, roads, the built-in world), agplan.planners (registry, runner, swarm planners,
baselines, smoothing), agplan.check (verifier, metrics), agplan.report (result files,
figures); agplan.api holds plan(), agplan.cli the command line.

The names below load their module on first use (PEP 562), so that `import agplan.check`
loads neither the planners nor the C++ core.
"""
import sys as _sys

from ._lazy import lazy_attributes as _lazy_attributes
from ._version import __version__
from .model import scenario

# `from agplan.scenario import ...` is public (the scenario types predate the layout by
# area); it names the same module, so the classes are the same objects.
_sys.modules[__name__ + ".scenario"] = scenario

__getattr__ = _lazy_attributes(__name__, {
    "._core": ("kernel_isa",),
    ".api": ("PlanResult", "plan"),
    ".check": ("Violation", "metrics", "verify"),
    ".check.fleet_verify": ("FleetViolation", "verify_fleet"),
    ".fleet_plan": ("FleetResult", "plan_fleet"),
    ".mission": ("SimulationResult", "replan", "simulate"),
    ".model.events": ("Event",),
    ".model": ("EXPERIMENTS", "WEIGHT_GROUPS", "Limits", "Margins", "Scenario", "Weights",
               "experiment"),
    ".model.fleet": ("Fleet", "Separation", "Vehicle"),
    ".model.status": ("Status",),
    ".planners.smoothing": ("SmoothParams", "SmoothResult", "smooth"),
    ".planners.classes": ("ClassSearch",),
    ".world": ("World", "paper_world"),
}, submodules=("_core", "api", "check", "cli", "fleet_plan", "interrupts", "io", "mission", "model", "planners",
               "report", "reproduce", "world"))

__all__ = [
    "EXPERIMENTS", "WEIGHT_GROUPS", "Limits", "Margins", "PlanResult", "Scenario", "SmoothParams",
    "SmoothResult", "Status", "Violation", "Weights", "World", "experiment", "kernel_isa", "metrics", "paper_world",
    "plan", "smooth", "verify",
    "Fleet", "FleetResult", "FleetViolation", "Separation", "Vehicle", "plan_fleet", "verify_fleet",
    "Event", "SimulationResult", "replan", "simulate", "ClassSearch",
]


def __dir__():
    return sorted(set(globals()) | set(__all__))
