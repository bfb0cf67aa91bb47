"""Type stubs of the private C++ extension (cpp/bindings)."""
from typing import Optional, Sequence

import numpy as np
import numpy.typing as npt

class Status:
    solved: "Status"
    timeout: "Status"
    interrupted: "Status"
    invalid_input: "Status"
    no_solution: "Status"
    name: str
    value: int

TERM_KEYS: tuple[str, ...]
GRAVITY: float

def status_name(status: Status) -> str: ...
def has_plan(status: Status) -> bool: ...
def kernel_isa() -> str: ...

class World:
    def __init__(self, elevation: npt.NDArray[np.float64], drivable: npt.NDArray[np.bool_],
                 cell_size: float, origin: tuple[float, float],
                 nofly: Sequence[npt.NDArray[np.float64]]) -> None: ...
    rows: int
    cols: int
    cell_size: float
    edt: npt.NDArray[np.float64]
    sdf: npt.NDArray[np.float64]
    def height(self, x: float, y: float) -> float: ...
    def clearance(self, x: float, y: float) -> float: ...
    def nofly_distance(self, x: float, y: float) -> float: ...

class Limits:
    uav_v_max: float; ugv_v_max: float; uav_a_max: float; ugv_a_max: float
    h_min_m: float; h_max_m: float; uav_clearance_m: float; ugv_clearance_m: float; link_max_m: float
    uav_pitch_rate_max: float; uav_yaw_rate_max: float; uav_pitch_max: float
    ugv_steer_max: float; ugv_steer_rate_max: float; wheelbase_m: float
    ugv_lat_acc_max: float; uav_bank_max: float
    def validate(self) -> None: ...
    def control_box(self) -> list[float]: ...

class Weights:
    b1: float; b2: float; b3: float; b4: float; b5: float
    def validate(self) -> None: ...

class Margins:
    band: float; clearance: float; nofly: float; link: float; lat: float; bank: float
    @staticmethod
    def zero() -> "Margins": ...
    def validate(self) -> None: ...

class Scenario:
    start_uav: npt.NDArray[np.float64]; goal_uav: npt.NDArray[np.float64]
    start_ugv: npt.NDArray[np.float64]; goal_ugv: npt.NDArray[np.float64]
    heading_uav: float; heading_ugv: float; N: int; dt: float
    speed_uav: float; pitch_uav: float; speed_ugv: float; steer_ugv: float
    limits: Limits; weights: Weights; penalty_weight: float; terminal_weight: float
    def validate(self) -> None: ...

class Tolerances:
    bound: float; substep: float; consistency: float; angle_consistency: float
    start: float; start_state: float; goal: float; parked_speed: float; max_samples: int

def simulate(world: World, scenario: Scenario, controls: npt.NDArray[np.float64],
             margins: Margins = ...) -> dict: ...
def evaluate_states(world: World, scenario: Scenario, uav: npt.NDArray[np.float64],
                    ugv: npt.NDArray[np.float64], margins: Margins = ...) -> dict: ...
def evaluate_fast(world: World, scenario: Scenario, controls: npt.NDArray[np.float64],
                  margins: Margins) -> list[float]: ...

class Progress:
    def __init__(self) -> None: ...
    def cancel(self) -> None: ...
    cancelled: bool
    iteration: int
    best_cost: float

class PsoConfig:
    particles: int; iterations: int; c1: float; c2: float; w_max: float; w_min: float
    adaptive_inertia: bool; w_fixed: float; velocity_clamp: float; threads: int; seed: int
    exact_candidates: int
    swarm_terms: bool  # also return each particle's personal-best terms
    def validate(self) -> None: ...

class PlanOutput:
    status: Status
    controls: npt.NDArray[np.float64]
    best_cost: float
    history: list[float]
    # (n, len(TERM_KEYS)) reported terms of each particle's personal best, with
    # PsoConfig.swarm_terms; (0, 0) otherwise.
    swarm_terms: npt.NDArray[np.float64]
    iterations: int
    evaluations: int
    runtime_s: float
    message: str
    profile: dict[str, float]

class SwarmPlanner:
    def __init__(self, config: PsoConfig) -> None: ...
    name: str
    def plan(self, world: World, scenario: Scenario, margins: Margins,
             initial: Sequence[npt.NDArray[np.float64]] = ..., time_limit_s: float = ...,
             progress: Optional[Progress] = ...) -> PlanOutput: ...

class Route:
    def __init__(self) -> None: ...
    ds: float
    x: list[float]; y: list[float]; tx: list[float]; ty: list[float]; v_limit: list[float]
    width_left: list[float]; width_right: list[float]; ground: list[float]
    uav_x: list[float]; uav_y: list[float]; uav_tx: list[float]; uav_ty: list[float]
    uav_ratio: list[float]; uav_width_left: list[float]; uav_width_right: list[float]
    @property
    def length(self) -> float: ...
    def __len__(self) -> int: ...
    def validate(self) -> None: ...

class TrackerConfig:
    def __init__(self) -> None: ...
    knots: int; lead_max: float; offset_max: float; speed_min: float; speed_max: float
    accel_fraction: float; stop_brake: float; uav_stop_brake: float; lat_fraction: float
    bank_fraction: float; speed_gain: float; uav_gain: float; yaw_gain: float
    climb_gain: float; lost_clearance: float
    def validate(self) -> None: ...

def tracker_box(config: TrackerConfig, limits: Limits,
                margins: Margins) -> tuple[list[float], list[float]]: ...
def simulate_tracker(world: World, scenario: Scenario, route: Route, config: TrackerConfig,
                     knots: npt.NDArray[np.float64], margins: Margins = ...) -> dict: ...
def evaluate_tracker_fast(world: World, scenario: Scenario, route: Route,
                          config: TrackerConfig, knots: npt.NDArray[np.float64],
                          margins: Margins, stop_early: bool = ...) -> list[float]: ...
