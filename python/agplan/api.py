"""`agplan.plan`: the one entry point that validates, seeds, runs a planner in the core,
re-simulates its best controls in double precision and lets the verifier judge them."""
from __future__ import annotations

import math
import secrets
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from . import _core
from .checks import validate_problem, validate_settings
from .scenario import Margins, Scenario
from .verify import Violation, metrics as compute_metrics, verify

__all__ = ["PlanResult", "plan", "PLANNERS", "INITS", "core_world", "core_scenario"]

PLANNERS = ("aiwpso", "pso")
INITS = ("guided", "random")
OBJECTIVE_KEYS = ("F", "F_plain_sum", "F_UAV_H", "F_UAV_E", "F_UAV_D", "F_UGV_E", "F_UGV_D",
                  "punish_uav", "punish_ugv", "punish_constraints")


@dataclass
class PlanResult:
    """Everything one planning run produced. `feasible` is the verifier's verdict."""
    planner: str
    seed: int
    status: str
    feasible: bool
    violations: list
    scenario: Scenario
    settings: dict
    uav: np.ndarray          # (N+1, 7): x, y, z, v, roll, pitch, yaw
    ugv: np.ndarray          # (N+1, 5): x, y, v, heading, steer
    controls: np.ndarray     # (N, 5) effective controls
    objective: dict
    metrics: dict
    runtime_s: dict
    history: np.ndarray      # best F (optimiser's view) after init and each iteration
    message: str = ""
    world_source: dict = field(default_factory=dict)

    @property
    def t(self) -> np.ndarray:
        return np.arange(self.uav.shape[0]) * self.scenario.dt

    def __repr__(self) -> str:
        return (f"<PlanResult {self.planner} seed={self.seed} status={self.status} "
                f"feasible={self.feasible} F={self.objective.get('F', float('nan')):.6g} "
                f"violations={len(self.violations)}>")

    def save(self, out_dir) -> None:
        from .results import save_result
        save_result(self, out_dir)


_WORLD_CACHE: dict = {}


def core_world(world) -> "_core.World":
    """The core's copy of a Python World (built once per World object)."""
    key = id(world)
    hit = _WORLD_CACHE.get(key)
    if hit is not None and hit[0] is world:
        return hit[1]
    cw = _core.World(np.ascontiguousarray(world.elevation, dtype=float),
                     np.ascontiguousarray(world.drivable, dtype=bool), float(world.cell_size),
                     (float(world.origin[0]), float(world.origin[1])),
                     [np.asarray(p, dtype=float) for p in world.nofly])
    _WORLD_CACHE.clear()  # one world at a time is the common case; keep memory bounded
    _WORLD_CACHE[key] = (world, cw)
    return cw


def core_scenario(sc: Scenario) -> "_core.Scenario":
    c = _core.Scenario()
    c.start_uav = np.asarray(sc.start_uav, dtype=float)
    c.goal_uav = np.asarray(sc.goal_uav, dtype=float)
    c.start_ugv = np.asarray(sc.start_ugv, dtype=float)
    c.goal_ugv = np.asarray(sc.goal_ugv, dtype=float)
    c.heading_uav = float(sc.heading_uav or 0.0)
    c.heading_ugv = float(sc.heading_ugv or 0.0)
    c.N = int(sc.N)
    c.dt = float(sc.dt)
    L, cl = sc.limits, _core.Limits()
    cl.uav_v_max, cl.ugv_v_max = L.uav_v_max, L.ugv_v_max
    cl.uav_a_max, cl.ugv_a_max = L.uav_a_max, L.ugv_a_max
    cl.h_min, cl.h_max = L.h_min_m, L.h_max_m
    cl.uav_clearance, cl.ugv_clearance = L.uav_clearance_m, L.ugv_clearance_m
    cl.link_max = L.link_max_m
    cl.uav_pitch_rate_max, cl.uav_yaw_rate_max = L.uav_pitch_rate_max, L.uav_yaw_rate_max
    cl.uav_pitch_max, cl.ugv_steer_max = L.uav_pitch_max, L.ugv_steer_max
    cl.ugv_steer_rate_max, cl.wheelbase = L.ugv_steer_rate_max, L.wheelbase_m
    cl.ugv_lat_acc_max, cl.uav_bank_max = L.ugv_lat_acc_max, L.uav_bank_max
    c.limits = cl
    w = _core.Weights()
    w.b1, w.b2, w.b3, w.b4, w.b5 = sc.weights.as_tuple()
    c.weights = w
    c.penalty_weight = float(sc.penalty_weight)
    c.terminal_weight = float(sc.terminal_weight)
    return c


def core_margins(m: Margins) -> "_core.Margins":
    c = _core.Margins()
    c.band, c.clearance, c.nofly, c.link, c.lat, c.bank = (
        m.band, m.clearance, m.nofly, m.link, m.lat, m.bank)
    return c


def _seed_controls(world, sc: Scenario, n: int, fraction: float, seed: int) -> list:
    """The guided initialisation: closed-loop tracking of the road path at several cruise
    speeds (distinct seeds are what a swarm can combine), plus jittered copies."""
    from .guided import guided_controls
    k = max(1, int(round(fraction * n)))
    scales = np.linspace(0.7, 1.3, min(k, 9))
    base = []
    for s in scales:
        try:
            base.append(guided_controls(world, sc, speed_scale=float(s)))
        except ValueError:
            continue
    if not base:
        raise ValueError("no road path connects start_ugv and goal_ugv with the UGV clearance")
    rng = np.random.default_rng(seed)
    box = np.array([sc.limits.uav_a_max, sc.limits.uav_pitch_rate_max, sc.limits.uav_yaw_rate_max,
                    sc.limits.ugv_a_max, sc.limits.ugv_steer_rate_max])
    seeds = list(base)
    while len(seeds) < k:
        u = base[len(seeds) % len(base)] + rng.normal(0.0, 0.01, size=base[0].shape) * box
        seeds.append(np.clip(u, -box, box))
    return seeds


def plan(scenario: Scenario, world=None, planner: str = "aiwpso", *, particles: int = 600,
         iterations: int = 1000, seed: Optional[int] = None, init: str = "guided",
         guided_fraction: float = 0.15, threads: int = 0, time_limit_s: Optional[float] = None,
         margins: Optional[Margins] = None, lateral_limits: bool = True,
         progress: Optional[bool] = None) -> PlanResult:
    """Plan both vehicles' trajectories for `scenario` on `world` (default: the built-in
    paper world). Raises ValueError on bad input; a well-formed but infeasible problem
    comes back with `feasible=False` and the violations named."""
    t_start = time.perf_counter()
    if planner not in PLANNERS:
        raise ValueError(f"planner must be one of {', '.join(PLANNERS)}, got {planner!r}")
    if init not in INITS:
        raise ValueError(f"init must be one of {', '.join(INITS)}, got {init!r}")
    if not (0.0 < guided_fraction <= 1.0):
        raise ValueError(f"guided_fraction must be in (0, 1], got {guided_fraction!r}")
    validate_settings(particles, iterations, seed, threads, time_limit_s)
    if world is None:
        from .worldgen import paper_world
        world = paper_world()
        world_source = {"kind": "builtin", "name": "paper", "cell_size": float(world.cell_size)}
    else:
        world_source = getattr(world, "source", None) or {"kind": "user"}
    margins = margins or Margins()
    if not lateral_limits:
        scenario = scenario.with_(limits=_without_lateral(scenario.limits))
    validate_problem(world, scenario)
    from .guided import resolve_headings
    scenario = resolve_headings(world, scenario)
    if seed is None:
        seed = secrets.randbits(63)
    seed = int(seed)

    t_seed = time.perf_counter()
    initial = _seed_controls(world, scenario, particles, guided_fraction, seed) if init == "guided" else []
    t_seed = time.perf_counter() - t_seed

    cw = core_world(world)
    csc = core_scenario(scenario)
    cfg = _core.PsoConfig()
    cfg.particles, cfg.iterations, cfg.threads, cfg.seed = particles, iterations, threads, seed
    cfg.adaptive_inertia = planner == "aiwpso"
    solver = _core.SwarmPlanner(cfg)
    out = _run_interruptible(
        lambda prog: solver.plan(cw, csc, core_margins(margins), initial,
                                 math.inf if time_limit_s is None else float(time_limit_s), prog),
        iterations, progress)
    status = _core.status_name(out.status)
    if not _core.has_plan(out.status):
        raise ValueError(out.message) if status == "invalid_input" else RuntimeError(out.message)

    roll = _core.simulate(cw, csc, np.ascontiguousarray(out.controls), _core.Margins.zero())
    uav, ugv = roll["uav"], roll["ugv"]
    violations = verify(world, scenario, uav, ugv, lateral_limits=lateral_limits)
    mets = compute_metrics(world, scenario, uav, ugv)
    objective = {k: float(roll["terms"][k]) for k in OBJECTIVE_KEYS}
    settings = {
        "particles": particles, "iterations": iterations, "iterations_run": int(out.iterations),
        "N": scenario.N, "dt": scenario.dt, "weights": list(scenario.weights.as_tuple()),
        "init": init, "guided_fraction": guided_fraction if init == "guided" else 0.0,
        "threads": threads, "time_limit_s": time_limit_s, "lateral_limits": lateral_limits,
        "c1": cfg.c1, "c2": cfg.c2, "w_max": cfg.w_max, "w_min": cfg.w_min,
        "w_fixed": None if cfg.adaptive_inertia else cfg.w_fixed,
        "velocity_clamp": cfg.velocity_clamp, "kernel": _core.kernel_isa(),
        "evaluations": int(out.evaluations),
        "margins": {k: getattr(margins, k) for k in ("band", "clearance", "nofly", "link", "lat", "bank")},
    }
    runtime = {"seed_init": t_seed, "optimize": float(out.runtime_s),
               "total": time.perf_counter() - t_start}
    return PlanResult(planner=planner, seed=seed, status=status, feasible=not violations,
                      violations=violations, scenario=scenario, settings=settings, uav=uav,
                      ugv=ugv, controls=roll["controls"], objective=objective, metrics=mets,
                      runtime_s=runtime, history=np.asarray(out.history), message=out.message,
                      world_source=world_source)


def _without_lateral(L):
    from dataclasses import replace
    return replace(L, ugv_lat_acc_max=math.inf, uav_bank_max=math.inf)


def _run_interruptible(fn, total: int, show: Optional[bool]):
    """Run fn(progress) on a worker thread (the core releases the GIL) so that the main
    thread can draw progress and turn Ctrl-C into a cancel request."""
    prog = _core.Progress()
    box: dict = {}

    def work():
        try:
            box["out"] = fn(prog)
        except BaseException as e:  # handed back to the caller's thread
            box["err"] = e

    th = threading.Thread(target=work, name="agplan-solve", daemon=True)
    bar = None
    if show is None:
        show = sys.stderr.isatty()
    if show:
        from tqdm import tqdm
        bar = tqdm(total=total, unit="it", desc="planning", leave=False)
    th.start()
    try:
        while th.is_alive():
            try:
                th.join(0.1)
            except KeyboardInterrupt:
                prog.cancel()
            if bar is not None:
                bar.n = int(prog.iteration)
                bar.set_postfix_str(f"best {prog.best_cost:.4g}", refresh=False)
                bar.refresh()
    except KeyboardInterrupt:
        prog.cancel()
        th.join()
    finally:
        if bar is not None:
            bar.close()
    if "err" in box:
        raise box["err"]
    return box["out"]
