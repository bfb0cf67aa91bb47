"""The numbers the model shares with the C++ core, as plain data: g, the objective's term
names, the judges' tolerances and the defaults of Limits, Weights, Margins and Scenario.

They are written here, not read from agplan._core, so that the two judges (agplan.check
and agplan.model.reference) and the scenario types load without the core. The core keeps
its own definitions (cpp/include/agplan/types.hpp, problem.hpp, model.hpp);
tests/test_constants.py holds every value here equal to the core's, field for field.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["GRAVITY", "TERM_KEYS", "Tolerances", "TOLERANCES", "LIMITS", "WEIGHTS", "MARGINS",
           "SCENARIO"]

GRAVITY = 9.81  # m/s^2, the g of the coordinated turn (kGravity)

# The objective's terms, in the order result.json's "objective" lists them.
TERM_KEYS = ("F", "F_plain_sum", "F_UAV_H", "F_UAV_E", "F_UAV_D", "F_UGV_E", "F_UGV_D",
             "punish_uav", "punish_ugv", "punish_constraints")


@dataclass(frozen=True)
class Tolerances:
    """What the verifier forgives, and the core's reported penalty with it (agplan::Tolerances):
    a plan verify() accepts is charged no penalty, one it rejects always is."""
    bound: float = 1e-6              # every bound, in its own unit
    goal: float = 1.0                # m, distance of the last state to the goal
    substep: float = 0.5             # m, spacing of the samples between states
    consistency: float = 1e-3        # m, a state against the step of its predecessor
    start: float = 1e-3              # m, the first state against the scenario's start
    start_state: float = 1e-6        # speeds and angles of the first state
    parked_speed: float = 1e-3       # m/s, below which the UGV's heading is not checked
    angle_consistency: float = 1e-6  # rad, heading and roll against the states around them
    max_samples: int = 2_000_000     # samples along a whole trajectory, at most


TOLERANCES = Tolerances()

# Table 1 of the paper plus the limits it leaves out (docs/model.md §4).
LIMITS = {
    "uav_v_max": 45.0, "ugv_v_max": 45.0, "uav_a_max": 20.0, "ugv_a_max": 10.0,
    "h_min_m": 10.0, "h_max_m": 35.0, "uav_clearance_m": 2.0, "ugv_clearance_m": 5.0,
    "link_max_m": 70.0, "uav_pitch_rate_max": 0.5, "uav_yaw_rate_max": 1.0,
    "uav_pitch_max": 0.5, "ugv_steer_max": 0.6, "ugv_steer_rate_max": 0.8,
    "wheelbase_m": 2.5, "ugv_lat_acc_max": 6.0, "uav_bank_max": math.radians(35.0),
}
# The paper's weight Group 4.
WEIGHTS = {"b1": 0.1, "b2": 0.1, "b3": 0.3, "b4": 0.2, "b5": 0.3}
# How far the optimiser tightens each bound so that its plan passes the exact verifier.
MARGINS = {"band": 0.1, "clearance": 0.4, "nofly": 2.0, "link": 0.2, "lat": 0.05,
           "bank": 0.005}
# The scenario's scalar defaults (the points and initial state have none worth sharing).
SCENARIO = {"N": 500, "dt": 0.2, "penalty_weight": 1e6, "terminal_weight": 1e7}
