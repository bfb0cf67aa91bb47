"""The planner registry: every algorithm agplan runs sits behind one function signature,
so that plan() validates, verifies and reports all of them the same way.

A planner is `fn(ctx: PlanContext) -> RawPlan`. It returns either a control sequence (the
usual case: plan() re-simulates it exactly) or finished states (planners whose output is a
geometric path smoothed afterwards, such as RRT*), never both.
"""
from __future__ import annotations

import atexit
import contextvars
import math
import signal
import sys
import threading
from dataclasses import dataclass, field
from typing import Callable, Dict, Optional

import numpy as np

from . import _core, interrupts
from .reference import control_box
from .scenario import Margins, Scenario
from .status import Status

__all__ = ["PlanContext", "RawPlan", "register", "get", "names", "run_interruptible",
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
    status: Status                            # how the run ended (a name is accepted too)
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
# Which of plan()'s run settings each planner reads (the others do not apply to it).
RUN_SETTINGS = ("particles", "iterations", "init", "threads", "time_limit_s")
_SETTINGS: Dict[str, tuple] = {}
# Planners this build cannot run, with the reason (e.g. the core was built without OMPL).
_UNAVAILABLE: Dict[str, str] = {}


def register(name: str, fn: Callable[[PlanContext], RawPlan],
             settings: tuple = RUN_SETTINGS) -> None:
    unknown = set(settings) - set(RUN_SETTINGS)
    if unknown:
        raise ValueError(f"planner {name}: unknown run settings {sorted(unknown)}")
    _REGISTRY[name] = fn
    _SETTINGS[name] = tuple(settings)
    _UNAVAILABLE.pop(name, None)


def unavailable(name: str, reason: str) -> None:
    """Record that planner `name` is not in this build, and why (get() says so)."""
    if name not in _REGISTRY:
        _UNAVAILABLE[name] = reason


def get(name: str) -> Callable[[PlanContext], RawPlan]:
    _load_optional()
    if name not in _REGISTRY:
        if name in _UNAVAILABLE:
            raise ValueError(f"planner {name!r} is not available in this build: "
                             f"{_UNAVAILABLE[name]}")
        raise ValueError(f"planner must be one of {', '.join(names())}, got {name!r}")
    return _REGISTRY[name]


def settings_of(name: str) -> tuple:
    """The run settings (RUN_SETTINGS) planner `name` reads."""
    get(name)
    return _SETTINGS[name]


def names() -> list:
    _load_optional()
    return sorted(_REGISTRY)


def _load_optional() -> None:
    # Baselines register themselves on import; a build without them still plans.
    try:
        from . import baselines  # noqa: F401
    except ImportError:
        pass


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
    thread can draw progress and pass a cancel request on. `progress` is a `_core.Progress`
    the core polls once per iteration, cancelled with the run's CancelToken (Ctrl-C within
    plan()); outside a run, a KeyboardInterrupt cancels it. Returns only once the worker
    has finished, so that no core thread outlives the call."""
    token = interrupts.current() or interrupts.CancelToken()
    prog = token.progress()
    box: dict = {}
    done = threading.Event()
    context = contextvars.copy_context()

    def work():
        try:
            box["out"] = context.run(fn, prog)
        except BaseException as e:  # handed back to the caller's thread
            box["err"] = e
        finally:
            done.set()
            _LIVE.pop(prog, None)

    th = threading.Thread(target=work, name="agplan-solve", daemon=True)
    bar = None
    if show is None:
        show = sys.stderr.isatty()
    if show:
        from tqdm import tqdm
        bar = tqdm(total=total, unit="it", desc=desc, leave=False)
    _LIVE[prog] = done
    th.start()
    try:
        # Waiting on our own Event, not on Thread.join: a KeyboardInterrupt raised inside
        # join() can leave the thread marked as finished while it still runs.
        while not done.is_set():
            try:
                done.wait(0.1)
                if bar is not None:
                    bar.n = int(prog.iteration)
                    bar.set_postfix_str(f"best {prog.best_cost:.4g}", refresh=False)
                    bar.refresh()
            except KeyboardInterrupt:
                token.request(signal.SIGINT)
    finally:
        if not done.is_set():   # an exception other than Ctrl-C: stop the core, then wait
            prog.cancel()
            done.wait()
        if bar is not None:
            bar.close()
    th.join()
    if "err" in box:
        raise box["err"]
    return box["out"]


# Progress of the core calls still running; at interpreter exit they are cancelled and
# waited for, because a core thread still running when the process exits aborts it.
_LIVE: dict = {}


@atexit.register
def _cancel_live() -> None:
    live = list(_LIVE.items())
    for prog, _ in live:
        prog.cancel()
    for _, done in live:
        done.wait(5.0)


# --- the swarm planners: AIWPSO (default) and standard PSO (Experiment 5) ---------------

def guided_seeds(ctx: PlanContext, n: int) -> list:
    """The guided initialisation: closed-loop tracking of the road path at several cruise
    speeds (distinct seeds are what a swarm can combine), plus jittered copies."""
    from .guided import guided_plan, uav_reference_path
    from .roads import road_path
    sc = ctx.scenario
    k = max(1, int(round(ctx.guided_fraction * n)))
    scales = np.linspace(0.7, 1.6, min(k, 7))
    base = []
    try:
        # The paths do not depend on the speed: found once, tracked at every speed.
        road = road_path(ctx.world, sc.start_ugv[:2], sc.goal_ugv[:2],
                         clearance=sc.limits.ugv_clearance_m)
        z_mid = 0.5 * (sc.limits.h_min_m + sc.limits.h_max_m)
        qpath = uav_reference_path(ctx.world, road, z_mid)[0] if len(road) >= 3 else None
        for s in scales:
            try:
                base.append(guided_plan(ctx.world, sc, speed_scale=float(s), road=road,
                                        uav_path=qpath).controls)
            except ValueError:
                continue
    except ValueError:
        pass
    except interrupts.Interrupted:
        pass   # the seeds so far; the core then returns the best of its first swarm
    if not base:
        if interrupts.current() is not None and interrupts.current().requested:
            return []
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
        # The core's copy of the world first: a run cancelled while seeding still needs
        # it, and then it is not on the way out.
        cw, csc, cm = core_world(ctx.world), core_scenario(ctx.scenario), core_margins(ctx.margins)
        initial, note = [], ""
        if ctx.init == "guided":
            interrupts.phase("seeding")
            try:
                initial = guided_seeds(ctx, ctx.particles)
            except ValueError as e:  # e.g. the goal is cut off: search anyway, say so
                note = f"guided seeds unavailable ({e}); uniform initialisation only. "
        cfg = swarm_options(ctx, swarm_config(ctx, adaptive))
        solver = _core.SwarmPlanner(cfg)
        interrupts.phase("optimising")
        out = run_interruptible(
            lambda prog: solver.plan(cw, csc, cm, initial, ctx.time_limit, prog),
            ctx.iterations, ctx.progress)
        settings = {"c1": cfg.c1, "c2": cfg.c2, "w_max": cfg.w_max, "w_min": cfg.w_min,
                    "w_fixed": None if adaptive else cfg.w_fixed,
                    "velocity_clamp": cfg.velocity_clamp, "kernel": _core.kernel_isa(),
                    "guided_seeds": len(initial)}
        status = Status.of(out.status)
        return RawPlan(status=status, controls=np.asarray(out.controls) if status.has_plan else None,
                       history=np.asarray(out.history), iterations=int(out.iterations),
                       evaluations=int(out.evaluations), runtime_s=float(out.runtime_s),
                       message=note + out.message, settings=settings)
    return run


register("aiwpso", _swarm(True))
register("pso", _swarm(False))
