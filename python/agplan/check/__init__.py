"""Judging a finished trajectory from its states alone: the independent verifier and the
summary metrics (energies, clearances, arrival times)."""
from .verify import CONSTRAINTS, EnergyModel, Violation, metrics, verify

__all__ = ["CONSTRAINTS", "EnergyModel", "Violation", "metrics", "verify"]
