"""agplan: cooperative UAV-UGV trajectory planning in mountains without GNSS.

The reference implementation of Huang, Qi & Zheng (Symmetry 2026, 18, 672): the model,
the AIWPSO solver in a C++ core, baselines, and an independent verifier.
"""
from ._core import kernel_isa
from .api import PlanResult, plan
from .scenario import EXPERIMENTS, WEIGHT_GROUPS, Limits, Margins, Scenario, Weights, experiment
from .smoothing import SmoothParams, SmoothResult, smooth
from .status import Status
from .verify import Violation, metrics, verify
from .world import World
from .worldgen import paper_world

__all__ = [
    "EXPERIMENTS", "WEIGHT_GROUPS", "Limits", "Margins", "PlanResult", "Scenario", "SmoothParams",
    "SmoothResult", "Status", "Violation", "Weights", "World", "experiment", "kernel_isa", "metrics", "paper_world",
    "plan", "smooth", "verify",
]
__version__ = "0.1.0"
