"""`agplan.plan`: the one entry point that validates, seeds, runs a planner in the core,
re-simulates its best controls in double precision and lets the verifier judge them."""
from __future__ import annotations

import secrets
import time
from dataclasses import asdict, dataclass, field
from typing import Optional

import numpy as np

from . import planners
from .model import bridge
from .model.fields import checked, one_of
from .model.validation import validate_problem, validate_settings
from .model.scenario import Margins, Scenario
from .model.status import Status
from . import interrupts
from .planners import classes as classes_module
from .planners.smoothing import SmoothParams, smooth as smooth_plan
from .planners.swarm import PSO_DEFAULTS
from .check.verify import Violation, metrics as compute_metrics, verify

__all__ = ["PlanResult", "plan", "finish", "INITS", "SmoothParams"]

INITS = ("guided", "random")
OBJECTIVE_KEYS = bridge.OBJECTIVE_KEYS


@dataclass
class PlanResult:
    """Everything one planning run produced. `feasible` is the verifier's verdict."""
    planner: str
    seed: int
    status: Status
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
    extra: dict = field(default_factory=dict)   # planner-specific results, saved as is
    # The plan before smoothing: uav, ugv, controls, objective, metrics, feasible,
    # violations (result.json keeps all but the arrays under "raw").
    raw: dict = field(default_factory=dict)
    # What smoothing did: enabled, returned ("smoothed" | "raw"), outcome, reason, ...
    smoothing: dict = field(default_factory=dict)
    # The world planned on (not saved; the ground under the UGV in vehicles/ugv.csv).
    world: object = field(default=None, repr=False, compare=False)

    @property
    def t(self) -> np.ndarray:
        return np.arange(self.uav.shape[0]) * self.scenario.dt

    def __repr__(self) -> str:
        return (f"<PlanResult {self.planner} seed={self.seed} status={self.status} "
                f"feasible={self.feasible} F={self.objective.get('F', float('nan')):.6g} "
                f"violations={len(self.violations)}>")

    def save(self, out_dir, *, force: bool = False) -> None:
        """Write out_dir/result.json and trajectory.csv atomically; an earlier result
        there is replaced only with `force` (ValueError otherwise)."""
        from .io.results import save_result
        save_result(self, out_dir, force=force)


def plan(scenario: Scenario, world=None, planner: str = "aiwpso", *,
         particles: Optional[int] = None, iterations: Optional[int] = None,
         seed: Optional[int] = None, init: str = "guided",
         guided_fraction: float = 0.15, threads: int = 0, time_limit_s: Optional[float] = None,
         margins: Optional[Margins] = None, lateral_limits: bool = True,
         progress: Optional[bool] = None, options: Optional[dict] = None,
         smooth: bool = True, smooth_params: Optional[SmoothParams] = None,
         polish: bool = False, polish_time_limit_s: Optional[float] = None,
         classes=None, cancel: Optional[interrupts.CancelToken] = None) -> PlanResult:
    """Plan both vehicles' trajectories for `scenario` on `world` (default: the built-in
    paper world). Raises ValueError on bad input; a well-formed but infeasible problem
    comes back with `feasible=False` and the violations named.

    `smooth` (default on) runs the PCHIP smoothing of docs/model.md §6 on every
    planner's plan and returns the smoothed trajectory when the verifier accepts it, the
    raw one otherwise; `res.raw` and `res.smoothing` say what happened.

    `particles` and `iterations` default to Table 2's 600 x 1000, or with `polish` on a
    swarm planner to POLISH_SWARM (300 x 300: the NLP ends as close to the optimum).

    `polish` (needs the extra `nlp`) warm-starts the NLP of planner "ipopt" from the
    planner's plan and solves it for at most `polish_time_limit_s` seconds (default
    agplan.planners.ipopt.DEFAULT_POLISH_TIME_S); the polished plan replaces the planner's
    only if the verifier accepts it and its F is lower. `res.extra["polish"]` records
    both.

    `classes` (default None: on for aiwpso and pso in the tracker encoding, from 160
    particles and 100,000 particle-iterations) plans the scenario's route classes (agplan.planners.classes: each road path and each side of
    every no-fly zone within the UAV's reach) within the same budget and keeps the best;
    True asks for them (ValueError where the planner cannot take them), False plans the
    scenario's one route, and a `ClassSearch` sets how (screening share, finalists,
    workers, a Dask scheduler). `res.extra["alternatives"]` lists every class's F and
    verdict.

    Ctrl-C (SIGINT) during the run, or `cancel.request()` from another thread, stops
    whichever phase is running (seeding, the core, smoothing) within a fraction of a
    second; the best plan so far comes back with status interrupted."""
    token = cancel if cancel is not None else interrupts.CancelToken()
    with interrupts.active(token), interrupts.on_signals(token):
        return _plan(scenario, world, planner, particles=particles, iterations=iterations,
                     seed=seed, init=init, guided_fraction=guided_fraction, threads=threads,
                     time_limit_s=time_limit_s, margins=margins, lateral_limits=lateral_limits,
                     progress=progress, options=options, smooth=smooth,
                     smooth_params=smooth_params, polish=polish,
                     polish_time_limit_s=polish_time_limit_s, classes=classes, token=token)


def _plan(scenario, world, planner, *, particles, iterations, seed, init, guided_fraction,
          threads, time_limit_s, margins, lateral_limits, progress, options, smooth,
          smooth_params, polish, polish_time_limit_s, classes, token) -> PlanResult:
    t_start = time.perf_counter()
    particles, iterations = _budget(planner, particles, iterations, polish)
    smooth_params = smooth_params or SmoothParams()
    smooth_params.validate()
    one_of("init", init, INITS)
    checked("guided_fraction", guided_fraction, "number", above=0, maximum=1)
    run = planners.get(planner)
    validate_settings(particles, iterations, seed, threads, time_limit_s)
    polish = checked("polish", polish, "bool")
    checked("polish_time_limit_s", polish_time_limit_s, "number", above=0, finite=True,
            optional=True)
    if polish and not planners.has_nlp():
        raise ValueError("polish needs the extra 'nlp': pip install 'agplan[nlp]'")
    search = _class_search(classes, planner, options)
    if world is None:
        from .world import paper_world
        interrupts.phase("world")
        world = paper_world()
        world_source = {"kind": "builtin", "name": "paper", "cell_size": float(world.cell_size)}
    else:
        world_source = getattr(world, "source", None) or {"kind": "user"}
    margins = Margins() if margins is None else checked("margins", margins, Margins)
    margins.validate()
    if not lateral_limits:
        scenario = scenario.with_(limits=bridge.without_lateral(scenario.limits))
    validate_problem(world, scenario)
    from .planners.guided import resolve_headings
    scenario = resolve_headings(world, scenario)
    if seed is None:
        seed = secrets.randbits(63)
    seed = int(seed)

    ctx = planners.PlanContext(world=world, scenario=scenario, particles=particles,
                               iterations=iterations, seed=seed, init=init,
                               guided_fraction=guided_fraction, threads=threads,
                               time_limit_s=time_limit_s, margins=margins, progress=progress,
                               options=dict(options or {}))
    if token.requested:   # e.g. Ctrl-C while the world was built: nothing planned yet
        raw = planners.RawPlan(status=Status.interrupted, message=f"{token.reason} before planning")
    elif _at_goal(scenario):
        raw = planners.RawPlan(status=Status.solved, controls=np.zeros((scenario.N, 5)),
                               message="both vehicles start at rest on their goals: "
                                       "standing still is the plan (nothing searched)")
    else:
        try:
            if search is not None and classes_module.uses_classes(planner, ctx,
                                                                  asked=classes is not None):
                raw = classes_module.plan_classes(planner, ctx, search)
            else:
                raw = run(ctx)
        except interrupts.Interrupted as e:   # a Python phase stopped before any plan
            raw = planners.RawPlan(status=Status.interrupted, message=f"{e} before a plan")
    if Status.of(raw.status) is Status.invalid_input:
        raise ValueError(raw.message)
    if polish and Status.of(raw.status) is not Status.interrupted and not token.requested:
        interrupts.phase("polishing")
        from .planners.ipopt import DEFAULT_POLISH_TIME_S, polish as polish_plan
        raw = polish_plan(ctx, raw, DEFAULT_POLISH_TIME_S if polish_time_limit_s is None
                          else float(polish_time_limit_s), lateral_limits=lateral_limits)
    return finish(ctx, planner, raw, world_source, lateral_limits, t_start,
                  smooth=smooth, smooth_params=smooth_params)


# The swarm that `polish` starts from when its size is not given: the NLP reaches the same
# optimum from it as from Table 2's 600 x 1000 (1.013-1.014x the best plan known on
# Experiment 1 either way, docs/results.md "Polish") in a third of the swarm's time.
POLISH_SWARM = (300, 300)


def _budget(planner: str, particles, iterations, polish):
    """plan()'s particles and iterations where not given: Table 2's, or POLISH_SWARM for a
    swarm that is polished."""
    small = polish is True and planner in ("aiwpso", "pso")
    if particles is None:
        particles = POLISH_SWARM[0] if small else PSO_DEFAULTS.particles
    if iterations is None:
        iterations = POLISH_SWARM[1] if small else PSO_DEFAULTS.iterations
    return particles, iterations


def _class_search(classes, planner: str, options):
    """The ClassSearch of plan()'s `classes` argument, or None (classes off)."""
    from .planners.classes import CLASS_PLANNERS, ClassSearch
    if classes is None or classes is False:
        search = ClassSearch() if classes is None and planner in CLASS_PLANNERS else None
    elif classes is True:
        search = ClassSearch()
    else:
        search = checked("classes", classes, ClassSearch)
    if search is None:
        return None
    search.validate()
    if classes is not None and (planner not in CLASS_PLANNERS
                                or (options or {}).get("encoding", "tracker") != "tracker"):
        raise ValueError(f"classes: planner {planner!r} does not plan route classes (only "
                         f"{', '.join(CLASS_PLANNERS)} in the tracker encoding), got "
                         f"classes={classes!r}")
    return search


def _at_goal(sc: Scenario) -> bool:
    """Both vehicles at rest on their goals. Holding still then meets every constraint
    the (validated) start does, with no distance travelled; a search would only add
    motion (a swarm started from nothing turns and banks on the spot)."""
    return (np.array_equal(np.asarray(sc.start_uav, float)[:3], np.asarray(sc.goal_uav, float)[:3])
            and np.array_equal(np.asarray(sc.start_ugv, float)[:2], np.asarray(sc.goal_ugv, float)[:2])
            and sc.speed_uav == 0 and sc.speed_ugv == 0)


def finish(ctx, planner: str, raw, world_source: dict, lateral_limits: bool,
           t_start: float, *, smooth: bool = True,
           smooth_params: Optional[SmoothParams] = None) -> PlanResult:
    """Turn a planner's raw output into a verified PlanResult: controls are re-simulated in
    double precision, finished states are taken as they are, and the core judges either
    (its penalty measures what the verifier checks); then (if `smooth`) the plan is
    smoothed, and the smoothed one is returned only if the verifier accepts it."""
    sc, world = ctx.scenario, ctx.world
    N = sc.N
    token = interrupts.current()
    interrupts.phase("verifying")
    status = Status.of(raw.status)
    has_plan = raw.controls is not None or raw.uav is not None
    if raw.controls is not None:
        uav, ugv, controls, objective = bridge.exact_rollout(world, sc, raw.controls)
    elif raw.uav is not None:
        uav, ugv = np.asarray(raw.uav, dtype=float), np.asarray(raw.ugv, dtype=float)
        controls, objective = bridge.evaluate_states(world, sc, uav, ugv,
                                                       lateral_limits=lateral_limits)
    else:
        # No plan at all: the start held for the whole horizon stands in, reported infeasible.
        uav, ugv, controls, objective = bridge.exact_rollout(world, sc, np.zeros((N, 5)))
    # The same checks as `agplan verify DIR`, whatever the planner: finished states must be
    # an Euler integration of the model too (a path that is not is not drivable as given).
    violations = verify(world, sc, uav, ugv, lateral_limits=lateral_limits)
    if not has_plan:
        violations = [Violation("no_plan", -1, float("nan"), float("nan"),
                                f"{planner} found no plan ({raw.status}): {raw.message}")] + violations
    mets = compute_metrics(world, sc, uav, ugv)
    raw_doc = {"uav": uav, "ugv": ugv, "controls": controls, "objective": objective,
               "metrics": mets, "feasible": not violations, "violations": violations}

    t_smooth = time.perf_counter()
    params = smooth_params or SmoothParams()
    smoothing = {"enabled": bool(smooth), "returned": "raw", "outcome": "off", "tries": 0,
                 "control_points": 0, "params": asdict(params)}
    s = None
    if not smooth:
        smoothing["reason"] = "smoothing switched off (--no-smooth)"
    elif not has_plan:
        smoothing["reason"] = "no plan to smooth"
    elif (raw.extra or {}).get("polish", {}).get("accepted"):
        # The NLP's local optimum of the same model, at its constraints: a refit can only
        # move it off that optimum, and trying costs seconds of the polish's budget.
        smoothing["reason"] = "the plan is polished (the NLP's optimum): not smoothed"
    elif token is not None and token.requested:
        smoothing.update(outcome="interrupted", reason=f"{token.reason} before smoothing")
    else:
        interrupts.phase("smoothing")
        try:
            s = smooth_plan(world, sc, uav, ugv, params, lateral_limits=lateral_limits,
                            encoding=(raw.settings or {}).get("encoding"))
        except interrupts.Interrupted as e:
            smoothing.update(outcome="interrupted",
                             reason=f"{e} while smoothing; the raw plan is returned")
    if s is not None:
        smoothing.update(outcome=s.outcome, tries=s.tries, control_points=s.control_points,
                         reason=s.reason, method=s.method)
        if s.smoothed:
            # smooth() returns a smoothed plan only when verify() on this world with these
            # limits found nothing (the last thing it does): judging it twice would only
            # repeat the no-fly polygons' exact distances, most of the stage's time.
            uav, ugv, controls, objective = s.uav, s.ugv, s.controls, s.objective
            violations, smoothing["returned"] = [], "smoothed"
            mets = compute_metrics(world, sc, uav, ugv)
    if token is not None and token.requested and status is not Status.interrupted:
        # Cancelled after the planner had finished (e.g. while smoothing): the run as a
        # whole was cut short.
        status = Status.interrupted
    mets = dict(mets, smoothing_outcome=smoothing["outcome"])
    raw_doc["metrics"] = dict(raw_doc["metrics"], smoothing_outcome="off")

    settings = {
        "particles": ctx.particles, "iterations": ctx.iterations,
        "iterations_run": int(raw.iterations), "N": N, "dt": sc.dt,
        "weights": list(sc.weights.as_tuple()), "init": ctx.init,
        "guided_fraction": ctx.guided_fraction if ctx.init == "guided" else 0.0,
        "threads": ctx.threads, "time_limit_s": ctx.time_limit_s,
        "lateral_limits": lateral_limits, "evaluations": int(raw.evaluations),
        "margins": {k: getattr(ctx.margins, k) for k in ("band", "clearance", "nofly", "link", "lat", "bank")},
        "smooth": bool(smooth),
    }
    settings.update(raw.settings)
    now = time.perf_counter()
    runtime = {"optimize": float(raw.runtime_s), "smooth": now - t_smooth, "total": now - t_start}
    settings["polish"] = "polish" in raw.extra
    if "polish" in raw.extra:
        settings["polish_time_limit_s"] = raw.extra["polish"]["time_limit_s"]
        runtime["polish"] = float(raw.extra["polish"].get("runtime_s", 0.0))
    return PlanResult(planner=planner, seed=ctx.seed, status=status, feasible=not violations,
                      violations=violations, scenario=sc, settings=settings, uav=uav, ugv=ugv,
                      controls=controls, objective=objective, metrics=mets, runtime_s=runtime,
                      history=np.asarray(raw.history), message=raw.message,
                      world_source=world_source, extra=dict(raw.extra), raw=raw_doc,
                      smoothing=smoothing, world=world)

