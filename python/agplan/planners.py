"""The planner registry: every algorithm agplan runs sits behind one function signature,
so that plan() validates, verifies and reports all of them the same way.

A planner is `fn(ctx: PlanContext) -> RawPlan`. It returns either a control sequence (the
usual case: plan() re-simulates it exactly) or finished states (planners whose output is a
geometric path smoothed afterwards, such as RRT*), never both.
"""
from __future__ import annotations

import math
import sys
import threading
from dataclasses import dataclass, field
from typing import Callable, Dict, Optional

import numpy as np

from . import _core
from .reference import control_box
from .scenario import Margins, Scenario

__all__ = ["PlanContext", "RawPlan", "register", "get", "names", "has_nlp", "run_interruptible",
           "core_world", "core_scenario", "core_margins", "guided_seeds", "jittered_seeds",
           "swarm_config"]


@dataclass
class PlanContext:
    """What a planner receives: the validated problem and the run's settings."""
    world: object
    scenario: Scenario            # headings resolved
    particles: int
    iterations: int
    seed: int
    init: str                     # "guided" | "random"
    guided_fraction: float
    threads: int
    time_limit_s: Optional[float]
    margins: Margins
    progress: Optional[bool]      # None: a bar when stderr is a terminal
    options: dict = field(default_factory=dict)  # planner-specific keyword options

    @property
    def time_limit(self) -> float:
        return math.inf if self.time_limit_s is None else float(self.time_limit_s)


@dataclass
class RawPlan:
    status: str                               # a Status name (types.hpp)
    controls: Optional[np.ndarray] = None     # (N, 5) commanded controls, or
    uav: Optional[np.ndarray] = None          # (N+1, 7) and
    ugv: Optional[np.ndarray] = None          # (N+1, 5) finished states
    history: np.ndarray = field(default_factory=lambda: np.zeros(0))
    iterations: int = 0
    evaluations: int = 0
    runtime_s: float = 0.0
    message: str = ""
    settings: dict = field(default_factory=dict)  # planner-specific settings to record
    extra: dict = field(default_factory=dict)     # planner-specific results to record


_REGISTRY: Dict[str, Callable[[PlanContext], RawPlan]] = {}


def register(name: str, fn: Callable[[PlanContext], RawPlan]) -> None:
    _REGISTRY[name] = fn


# Planners whose module needs an optional extra, and the extra that brings it.
OPTIONAL_EXTRAS = {"ipopt": "nlp"}


def get(name: str) -> Callable[[PlanContext], RawPlan]:
    _load_optional()
    if name not in _REGISTRY:
        if name in OPTIONAL_EXTRAS:
            raise ValueError(f"planner {name!r} needs CasADi: pip install "
                             f"'agplan[{OPTIONAL_EXTRAS[name]}]' (or pip install casadi)")
        raise ValueError(f"planner must be one of {', '.join(names())}, got {name!r}")
    return _REGISTRY[name]


def names() -> list:
    _load_optional()
    return sorted(_REGISTRY)


def has_nlp() -> bool:
    """True when CasADi (the extra `nlp`) is installed: planner "ipopt" and polish."""
    import importlib.util
    return importlib.util.find_spec("casadi") is not None


def _load_optional() -> None:
    # Baselines register themselves on import; a build without them still plans.
    try:
        from . import baselines  # noqa: F401
    except ImportError:
        pass
    if has_nlp():
        from . import nlp_planner  # noqa: F401  (registers "ipopt")


# --- conversion to the core's types -----------------------------------------------------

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
    c.speed_uav, c.pitch_uav = float(sc.speed_uav), float(sc.pitch_uav)
    c.speed_ugv, c.steer_ugv = float(sc.speed_ugv), float(sc.steer_ugv)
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


# --- running the core off the main thread -----------------------------------------------

def run_interruptible(fn, total: int, show: Optional[bool], desc: str = "planning"):
    """Run fn(progress) on a worker thread (the core releases the GIL) so that the main
    thread can draw progress and turn Ctrl-C into a cancel request. `progress` is a
    `_core.Progress` the core polls once per iteration."""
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
        bar = tqdm(total=total, unit="it", desc=desc, leave=False)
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


# --- the swarm planners: AIWPSO (default) and standard PSO (Experiment 5) ---------------

def guided_seeds(ctx: PlanContext, n: int) -> list:
    """The guided initialisation: closed-loop tracking of the road path at several cruise
    speeds (distinct seeds are what a swarm can combine), plus jittered copies."""
    from .guided import guided_controls
    sc = ctx.scenario
    k = max(1, int(round(ctx.guided_fraction * n)))
    scales = np.linspace(0.7, 1.6, min(k, 7))
    base = []
    for s in scales:
        try:
            base.append(guided_controls(ctx.world, sc, speed_scale=float(s)))
        except ValueError:
            continue
    if not base:
        raise ValueError("no road path connects start_ugv and goal_ugv with the UGV clearance")
    return jittered_seeds(base, k, np.random.default_rng(ctx.seed), sc.limits)


def jittered_seeds(base: list, k: int, rng, limits) -> list:
    """`base` plus copies with 1 % noise (of each control's range) up to k seeds."""
    box = control_box(limits)
    seeds = list(base)
    while len(seeds) < k:
        u = base[len(seeds) % len(base)] + rng.normal(0.0, 0.01, size=base[0].shape) * box
        seeds.append(np.clip(u, -box, box))
    return seeds


def swarm_config(ctx: PlanContext, adaptive: bool) -> "_core.PsoConfig":
    cfg = _core.PsoConfig()
    cfg.particles, cfg.iterations, cfg.threads, cfg.seed = (
        ctx.particles, ctx.iterations, ctx.threads, ctx.seed)
    cfg.adaptive_inertia = adaptive
    return cfg


# The swarm's own coefficients a run may override through options= (or the CLI's
# --option KEY=VALUE); PsoConfig.validate() checks the values and names the field.
SWARM_OPTIONS = ("c1", "c2", "w_max", "w_min", "w_fixed", "velocity_clamp")


def swarm_options(ctx: PlanContext, cfg: "_core.PsoConfig") -> "_core.PsoConfig":
    unknown = sorted(set(ctx.options) - set(SWARM_OPTIONS))
    if unknown:
        raise ValueError(f"options {unknown} are not options of the swarm planners; "
                         f"known: {', '.join(SWARM_OPTIONS)}")
    for key, value in ctx.options.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"option {key} must be a number, got {value!r}")
        setattr(cfg, key, float(value))
    try:
        cfg.validate()
    except ValueError as e:
        raise ValueError(f"option {e}") from None
    return cfg


def _swarm(adaptive: bool):
    def run(ctx: PlanContext) -> RawPlan:
        initial, note = [], ""
        if ctx.init == "guided":
            try:
                initial = guided_seeds(ctx, ctx.particles)
            except ValueError as e:  # e.g. the goal is cut off: search anyway, say so
                note = f"guided seeds unavailable ({e}); uniform initialisation only. "
        cfg = swarm_options(ctx, swarm_config(ctx, adaptive))
        solver = _core.SwarmPlanner(cfg)
        cw, csc, cm = core_world(ctx.world), core_scenario(ctx.scenario), core_margins(ctx.margins)
        out = run_interruptible(
            lambda prog: solver.plan(cw, csc, cm, initial, ctx.time_limit, prog),
            ctx.iterations, ctx.progress)
        settings = {"c1": cfg.c1, "c2": cfg.c2, "w_max": cfg.w_max, "w_min": cfg.w_min,
                    "w_fixed": None if adaptive else cfg.w_fixed,
                    "velocity_clamp": cfg.velocity_clamp, "kernel": _core.kernel_isa(),
                    "guided_seeds": len(initial)}
        status = _core.status_name(out.status)
        return RawPlan(status=status, controls=np.asarray(out.controls) if _core.has_plan(out.status) else None,
                       history=np.asarray(out.history), iterations=int(out.iterations),
                       evaluations=int(out.evaluations), runtime_s=float(out.runtime_s),
                       message=note + out.message, settings=settings)
    return run


register("aiwpso", _swarm(True))
register("pso", _swarm(False))
