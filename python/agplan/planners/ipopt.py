"""Planner "ipopt" and the polish of a finished plan: the NLP of agplan.planners.nlp
warm-started from a plan, every IPOPT iterate re-simulated by the core (so the history is the model's exact
F), the result judged by the verifier. Registered when CasADi is installed
(`pip install .[nlp]`)."""
from __future__ import annotations

import math
import signal
import sys
import threading
import time
from contextlib import contextmanager, nullcontext
from dataclasses import asdict, dataclass, fields, replace
from typing import Optional

import numpy as np

from .. import planners
from ..check.verify import verify
from ..model import bridge
from ..model.fields import checked
from ..model.scenario import Margins, Scenario
from .. import interrupts
# CasADi (with .nlp, which builds on it) is imported where the NLP is built: registering
# this planner must not cost every command its import.

__all__ = ["OPTIONS", "DEFAULT_MAX_ITER", "DEFAULT_POLISH_TIME_S", "PolishSettings",
           "DEFAULT_POLISH", "FULL_HORIZON_POLISH", "run", "polish", "solve_from",
           "active_horizon", "coarse_warm_start", "HISTORY", "stalled", "show_best"]

DEFAULT_POLISH_TIME_S = 8.0


@dataclass(frozen=True)
class PolishSettings:
    """How polish() sets up its NLP (benchmarks/polish.py measures each choice,
    docs/results.md "Polish"). horizon_slack: the NLP covers the plan's active horizon
    (active_horizon: the steps until both vehicles stand on their goals, plus this
    fraction of them), at rest on the goals after it; None: all N steps.
    objective_scale: the NLP's (nlp.Transcription). ipopt_options: over
    IpoptProblem.solve's defaults. hessian: "limited-memory" or "exact"."""
    horizon_slack: Optional[float] = 0.1
    objective_scale: float = 1e-3
    # IPOPT's barrier monotone from mu 1e-2, the warm start pushed 1e-2 into its bounds:
    # limited-memory IPOPT's default adaptive barrier went back up to mu 0.4 after about
    # 40 iterations on Experiment 1 and spent 40 more coming down again.
    ipopt_options: tuple = (("ipopt.mu_strategy", "monotone"), ("ipopt.mu_init", 1e-2),
                            ("ipopt.bound_push", 1e-2), ("ipopt.bound_frac", 1e-2))
    hessian: str = "limited-memory"
    # coarse_iter > 0: first the same NLP at twice the step (half the steps) for at most
    # this many iterations, its solution interpolated back to the model's step as the
    # warm start (coarse_warm_start). The coarse NLP costs half per iteration and moves
    # the plan's timing and the UAV's line as far as the fine one does; from it the fine
    # NLP comes within 0.1 % of its best in about 25 iterations.
    coarse_iter: int = 150
    # ... and for at most this share of the budget (the fine stage needs the rest).
    coarse_share: float = 0.5
    # The NLP's margins (nlp.NLP_MARGINS) with this clearance (m): the coarse stage's lines
    # ride the road's edge, where 0.3 m let the UGV dip under its clearance between two
    # checks of a segment (no iterate verified, on 1 of 4 plans); each 0.15 m more cost
    # Experiment 1 about 0.4 % of F.
    clearance_margin: float = 0.45
    # The fine stage stops, as converged, when its best F has improved by less than
    # stall_rtol over stall_iter iterations.
    stall_iter: int = 50
    stall_rtol: float = 1e-4

    def describe(self) -> dict:
        return {"horizon_slack": self.horizon_slack, "objective_scale": self.objective_scale,
                "ipopt_options": dict(self.ipopt_options), "hessian": self.hessian,
                "coarse_iter": self.coarse_iter, "coarse_share": self.coarse_share,
                "clearance_margin": self.clearance_margin,
                "stall_iter": self.stall_iter, "stall_rtol": self.stall_rtol}


DEFAULT_POLISH = PolishSettings()
# What --polish did before issue 22 (for benchmarks/polish.py): the full horizon, the
# planner's scale and IPOPT's own barrier.
FULL_HORIZON_POLISH = PolishSettings(horizon_slack=None, objective_scale=0.01, ipopt_options=(),
                                     coarse_iter=0, clearance_margin=0.3, stall_iter=200)
HISTORY = ("best exact F (the core's re-simulation of the controls, zero margins) of the "
           "plan IPOPT starts from and of every IPOPT iterate so far, one entry per iteration")


@dataclass
class IpoptOptions:
    """The planner's options (plan(options=...), --option KEY=VALUE).

    limited_memory 1: L-BFGS. The exact Hessian of this NLP is indefinite almost
    everywhere (IPOPT regularises it at every iteration and then creeps): on Experiment 1
    L-BFGS came within 0.2 % of the optimum in about 750 iterations, where the exact
    Hessian had not passed F 130,000 after 600. retime 1: the warm start is the guided
    plan's paths on the fastest speed profile the limits allow (see retimed), 0: the
    guided plan as it is. stall_iter: stop, as converged, when the best re-simulated F
    has improved by less than stall_rtol over that many iterations (L-BFGS rarely meets
    IPOPT's own tolerance tol)."""
    max_iter: int = 3000
    tol: float = 1e-8
    limited_memory: int = 1
    retime: int = 1
    stall_iter: int = 200
    stall_rtol: float = 1e-4

    def validate(self) -> None:
        for name in ("max_iter", "stall_iter"):
            checked(name, getattr(self, name), "integer", minimum=0)
        for name in ("tol", "stall_rtol"):
            checked(name, getattr(self, name), "number", above=0, finite=True)
        for name in ("limited_memory", "retime"):
            checked(name, getattr(self, name), "integer", minimum=0, maximum=1)

    @property
    def hessian(self) -> str:
        return "limited-memory" if self.limited_memory else "exact"


OPTIONS = tuple(f.name for f in fields(IpoptOptions))
DEFAULT_MAX_ITER = IpoptOptions.max_iter


def _options(ctx_options: dict) -> IpoptOptions:
    return planners.apply_options("ipopt", ctx_options, IpoptOptions(), OPTIONS)


@contextmanager
def _sigint_sets(flag: threading.Event):
    """While the solve runs on this thread, Ctrl-C sets `flag` (polled by the iteration
    callback) instead of raising inside IPOPT. Only the main thread can take signals."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGINT)
    signal.signal(signal.SIGINT, lambda signum, frame: flag.set())
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def stalled(history, stall_iter: int, stall_rtol: float) -> bool:
    """The stall test: the best F (history, one entry per iteration) has improved by at
    most stall_rtol of it over the last stall_iter iterations (0: never)."""
    return (stall_iter > 0 and len(history) > stall_iter
            and history[-1 - stall_iter] - history[-1] <= stall_rtol * abs(history[-1]))


def show_best(bar, k: int, F: float) -> None:
    """A progress bar (or None) at iteration k with the best F so far."""
    if bar is not None:
        bar.n = k
        bar.set_postfix_str(f"best F {F:.6g}", refresh=False)
        bar.refresh()


def solve_from(world, sc: Scenario, uav, ugv, controls, *, time_limit_s: float = math.inf,
               max_iter: int = DEFAULT_MAX_ITER, tol: float = 1e-8,
               hessian: str = "limited-memory", stall_iter: int = 200, stall_rtol: float = 1e-4,
               margins: Optional[Margins] = None, fallback: Optional[np.ndarray] = None,
               progress: Optional[bool] = None, desc: str = "ipopt",
               cancel: Optional[threading.Event] = None, horizon: Optional[int] = None,
               objective_scale: float = 0.01, ipopt_options: Optional[dict] = None) -> dict:
    """IPOPT from the warm start (uav (N+1, 7), ugv (N+1, 5), controls (N, 5)).
    horizon: the NLP's steps (nlp.Transcription; None: all N, else at rest on the goals
    after them), objective_scale: the NLP's, ipopt_options: over IpoptProblem.solve's.

    Returns a dict: controls (N, 5) of the returned plan (the IPOPT iterate that
    re-simulates to the lowest F, or `fallback` (default: the warm start's controls) if
    none is lower than it), F of it and of the fallback,
    history (see HISTORY), status, ipopt_status, iterations, the per-iteration NLP
    objective and violation, runtime_s (building included), returned (which plan)."""
    from .nlp import Transcription, controls_of, states_from_core
    t0 = time.perf_counter()
    cancel = cancel or threading.Event()
    fallback = np.asarray(controls if fallback is None else fallback, float)
    f_warm = bridge.exact_rollout(world, sc, fallback)[3]["F"]
    nlp = Transcription(world, sc, margins, horizon=horizon, objective_scale=objective_scale)
    M = nlp.N
    w0 = nlp.pack(states_from_core(uav, ugv)[:M + 1], np.asarray(controls, float)[:M])
    best = {"F": f_warm, "controls": None, "k": -1}

    def simulate(U):
        return bridge.exact_rollout(world, sc, U)[:3]

    def candidate(w):
        # The iterate's controls, brought onto the goals and re-simulated: what plan()
        # would report for it.
        U = nlp.reach_goals(controls_of(w, M), simulate)
        return U, bridge.exact_rollout(world, sc, U)[3]["F"]
    history = [f_warm]
    times = [time.perf_counter() - t0]

    bar = None
    if progress is None:
        progress = sys.stderr.isatty()
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=max_iter, unit="it", desc=desc, leave=False)

    def on_iteration(k, w):
        # The NLP's objective is F without the terminal and penalty terms, |.| smoothed
        # (below it by at most N eps per distance term): an iterate whose objective is
        # not below the best F does not re-simulate lower unless its repair (reach_goals)
        # happens to save more than that, so it is not re-simulated (about 8 ms each).
        if nlp.iterate_objective < best["F"]:
            U, f = candidate(w)
            if f < best["F"]:
                best.update(F=f, controls=U, k=k)
        history.append(best["F"])
        times.append(time.perf_counter() - t0)
        show_best(bar, k, best["F"])
        return best["controls"] is not None and stalled(history, stall_iter, stall_rtol)

    remaining = time_limit_s - (time.perf_counter() - t0)
    # Within plan() the run's token is the cancel request (set by SIGINT and, from the
    # command line, SIGTERM); outside it, Ctrl-C sets `cancel`.
    token = interrupts.current()
    if token is not None:
        guard, cancelled = nullcontext(), (lambda: cancel.is_set() or token.requested)
    else:
        guard, cancelled = _sigint_sets(cancel), cancel.is_set
    try:
        with guard:
            res = nlp.solve(w0, max_iter=max_iter, time_limit_s=max(remaining, 1e-3),
                            hessian=hessian, tol=tol, cancelled=cancelled,
                            on_iteration=on_iteration, ipopt_options=ipopt_options)
    finally:
        if bar is not None:
            bar.close()
    # IPOPT's returned point is a candidate too (the callback has seen it, unless it
    # was moved into the bounds at the end).
    U, f = candidate(res.w)
    if f < best["F"]:
        best.update(F=f, controls=U, k=res.iterations)
    if best["controls"] is None:
        out_controls, returned = fallback, "warm start"
    else:
        out_controls, returned = best["controls"], f"iterate {best['k']}"
    return {"controls": out_controls, "F": best["F"], "F_warm": f_warm, "history": history,
            "status": res.status, "ipopt_status": res.ipopt_status,
            "iterations": res.iterations, "nlp_objective": res.objective,
            "nlp_infeasibility": res.infeasibility, "returned": returned,
            "runtime_s": time.perf_counter() - t0, "build_s": nlp.build_s,
            "message": res.message, "margins": asdict(nlp.margins), "horizon": M,
            "history_s": times}


def active_horizon(sc: Scenario, uav, ugv, slack: float = 0.1, least: int = 10,
                   tol_m: float = 1e-6) -> int:
    """The steps a plan (uav (N+1, 7), ugv (N+1, 5)) needs: up to the last state in
    which either vehicle is more than tol_m from its goal or moving, plus `slack` of that
    (at least `least` steps), at most the scenario's N. An NLP over these steps, at rest
    on the goals after them, has the plan (nearly) as a point and room to arrive later."""
    N = int(sc.N)
    uav, ugv = np.asarray(uav, float), np.asarray(ugv, float)
    away = ((np.linalg.norm(uav[:, :3] - np.asarray(sc.goal_uav, float)[:3], axis=1) > tol_m)
            | (np.linalg.norm(ugv[:, :2] - np.asarray(sc.goal_ugv, float)[:2], axis=1) > tol_m)
            | (np.abs(uav[:, 3]) > tol_m) | (np.abs(ugv[:, 2]) > tol_m))
    last = int(np.flatnonzero(away).max()) + 1 if away.any() else 1
    return int(min(N, last + max(least, math.ceil(slack * last))))


def coarse_warm_start(world, sc: Scenario, uav, ugv, controls, horizon: int, *,
                      max_iter: int, time_limit_s: float, margins: Margins,
                      objective_scale: float, hessian: str, ipopt_options: dict,
                      cancelled=lambda: False):
    """The NLP over the first `horizon` steps (rounded up to even) at twice the step:
    every other state of the warm start (uav (N+1, 7), ugv (N+1, 5)), the mean of each
    pair of controls, solved by IPOPT for at most max_iter iterations. Returns
    (uav, ugv, controls, horizon, IPOPT's NlpResult): of the model's step and horizon, the
    coarse states with their midpoints between them and each coarse control held for both
    steps (not a rollout: a warm start for the multiple-shooting NLP, which accepts the
    defects), and the horizon used; None when the horizon cannot be halved (all N steps,
    or fewer than 4)."""
    from .nlp import NX, Transcription, states_from_core
    N = int(sc.N)
    M = horizon + horizon % 2
    if M >= N or M < 4:
        return None
    half = Transcription(world, sc.with_(N=N // 2, dt=2.0 * float(sc.dt)), margins,
                         horizon=M // 2, objective_scale=objective_scale)
    X = states_from_core(uav, ugv)
    U = np.asarray(controls, float)
    w0 = half.pack(X[0:M + 1:2], 0.5 * (U[0:M:2] + U[1:M:2]))
    res = half.solve(w0, max_iter=max_iter, time_limit_s=time_limit_s, hessian=hessian,
                     cancelled=cancelled, ipopt_options=ipopt_options)
    Xc, Uc = half.unpack(res.w)
    Xf = np.empty((N + 1, NX))
    Xf[0:M + 1:2] = Xc
    Xf[1:M:2] = 0.5 * (Xc[:-1] + Xc[1:])
    Xf[M + 1:] = Xf[M]
    Uf = np.zeros((N, U.shape[1]))
    Uf[:M] = np.repeat(Uc, 2, axis=0)
    uav_f = np.zeros((N + 1, 7))
    uav_f[:, [0, 1, 2, 3, 5, 6]] = Xf[:, :6]     # roll (column 4) is not an NLP state
    return uav_f, Xf[:, 6:], Uf, M, res


def _settings(opts: IpoptOptions, margins: Margins) -> dict:
    import casadi as ca
    return dict(asdict(opts), nlp=f"direct multiple shooting, CasADi {ca.__version__} + "
                f"IPOPT (MUMPS)", hessian=opts.hessian, nlp_margins=asdict(margins),
                history=HISTORY)


def retimed(sc: Scenario, uav, ugv, fraction: float = 0.9):
    """The plan's two paths driven on the fastest speed profile that `fraction` of the
    limits allows: UGV and UAV speed, lateral acceleration and bank along the paths'
    curvature, half the UGV's acceleration to speed up and to brake. Both vehicles keep
    their pairing (the UAV is where it was when the UGV was at the same place).

    Returns states (uav (N+1, 7), ugv (N+1, 5)) that integrate to these positions and
    their controls (N, 5, clipped to the box): not always dynamically feasible, a warm
    start for the NLP (multiple shooting accepts defects), which otherwise has to move
    the whole timing of a slow plan a little per iteration."""
    from ..model.reference import G, controls_from_states
    from .guided import brake_profile, path_curvature
    from .smoothing import states_from_positions
    L, dt, N = sc.limits, float(sc.dt), int(sc.N)
    uav, ugv = np.asarray(uav, float), np.asarray(ugv, float)
    P, Q = uav[:, :3], ugv[:, :2]
    step = np.hypot(*np.diff(Q, axis=0).T)
    moved = np.flatnonzero(np.concatenate([[True], step > 1e-6]))   # drop standing still
    if len(moved) < 4:
        return uav, ugv, controls_from_states(sc, uav, ugv)[0]
    s = np.concatenate([[0.0], np.cumsum(step)])[moved]
    ds = np.diff(s)
    ratio = np.linalg.norm(np.diff(P[moved], axis=0), axis=1) / np.maximum(ds, 1e-9)
    ratio = np.maximum(np.append(ratio, ratio[-1]), 0.2)   # UAV metres per UGV metre
    kq = np.abs(path_curvature(Q[moved]))
    kp = np.abs(path_curvature(P[moved, :2]))
    lat = L.ugv_lat_acc_max if math.isfinite(L.ugv_lat_acc_max) else 2.0 * G
    bank = G * math.tan(L.uav_bank_max) if math.isfinite(L.uav_bank_max) else 2.0 * G
    v = fraction * np.minimum.reduce([
        np.full(len(s), L.ugv_v_max), np.sqrt(lat / np.maximum(kq, 1e-9)),
        L.uav_v_max / ratio, np.sqrt(bank / np.maximum(kp, 1e-9)) / ratio])
    v[0], v[-1] = sc.speed_ugv, 0.0
    acc = 0.5 * fraction * L.ugv_a_max
    for k in range(1, len(v)):
        v[k] = min(v[k], math.sqrt(v[k - 1] ** 2 + 2.0 * acc * ds[k - 1]))
    v = brake_profile(s, v, acc)
    t = np.concatenate([[0.0], np.cumsum(2.0 * ds / np.maximum(v[1:] + v[:-1], 1e-6))])
    if t[-1] > N * dt:   # slower than the plan itself: keep the plan
        return uav, ugv, controls_from_states(sc, uav, ugv)[0]
    # Old (fractional) step index reached at each new step time.
    tau = np.interp(np.interp(np.arange(N + 1) * dt, t, s), s, moved.astype(float))
    i0 = np.minimum(np.floor(tau).astype(int), N - 1)
    f = (tau - i0)[:, None]
    Pn = P[i0] * (1 - f) + P[i0 + 1] * f
    Qn = Q[i0] * (1 - f) + Q[i0 + 1] * f
    Pn[0], Qn[0] = P[0], Q[0]
    su, sg = states_from_positions(Pn, Qn, dt, L.wheelbase_m, yaw0=uav[0, 6],
                                   heading0=ugv[0, 3], steer0=ugv[0, 4], pitch0=uav[0, 5])
    return su, sg, controls_from_states(sc, su, sg)[0]


def run(ctx: planners.PlanContext) -> planners.RawPlan:
    """Planner "ipopt": the NLP from the guided plan (guided.guided_plan), retimed by
    default."""
    from .guided import guided_plan
    from .nlp import NLP_MARGINS
    opts = _options(ctx.options)
    margins = NLP_MARGINS
    settings = dict(_settings(opts, margins),
                    warm_start="guided, retimed" if opts.retime else "guided")
    sc = ctx.scenario
    try:
        g = guided_plan(ctx.world, sc)
    except ValueError as e:
        return planners.RawPlan(status="no_solution", settings=settings,
                                message=f"ipopt needs a warm start; the guided plan failed: {e}")
    uav, ugv, guided_controls, _ = bridge.exact_rollout(ctx.world, sc, g.controls)
    controls = guided_controls
    if opts.retime:
        uav, ugv, controls = retimed(sc, uav, ugv)
    interrupts.phase("nlp")
    out = solve_from(ctx.world, sc, uav, ugv, controls,
                     time_limit_s=ctx.time_limit, max_iter=opts.max_iter, tol=opts.tol,
                     hessian=opts.hessian, stall_iter=opts.stall_iter,
                     stall_rtol=opts.stall_rtol, margins=margins, progress=ctx.progress,
                     fallback=guided_controls)
    extra = {k: out[k] for k in ("ipopt_status", "returned", "F_warm", "build_s",
                                 "nlp_objective", "nlp_infeasibility")}
    return planners.RawPlan(status=out["status"], controls=out["controls"],
                            history=np.asarray(out["history"]), iterations=out["iterations"],
                            evaluations=out["iterations"] + 1, runtime_s=out["runtime_s"],
                            message=out["message"], settings=settings, extra=extra)


def _judge(world, sc, controls, lateral_limits):
    uav, ugv, eff, objective = bridge.exact_rollout(world, sc, controls)
    return (uav, ugv, eff), objective, not verify(world, sc, uav, ugv, lateral_limits=lateral_limits)


def polish(ctx: planners.PlanContext, raw: planners.RawPlan, time_limit_s: float,
           lateral_limits: bool = True, settings: PolishSettings = DEFAULT_POLISH) -> planners.RawPlan:
    """The NLP warm-started from a planner's plan, under time_limit_s (building the NLP
    included), set up as `settings` say. The polished plan replaces the planner's only if
    the verifier accepts it and its F is lower; raw.extra["polish"] records both."""
    t0 = time.perf_counter()
    sc, world = ctx.scenario, ctx.world
    doc = {"time_limit_s": time_limit_s, "accepted": False}
    if raw.controls is None and raw.uav is None:
        doc["reason"] = f"no plan to polish ({raw.status})"
        return replace(raw, extra=dict(raw.extra, polish=doc))
    if raw.controls is not None:
        (uav, ugv, controls), before, feasible0 = _judge(world, sc, raw.controls, lateral_limits)
    else:
        uav, ugv = np.asarray(raw.uav, float), np.asarray(raw.ugv, float)
        controls, before = bridge.evaluate_states(world, sc, uav, ugv, lateral_limits=lateral_limits)
        feasible0 = not verify(world, sc, uav, ugv, lateral_limits=lateral_limits)
    from .nlp import NLP_MARGINS
    margins = NLP_MARGINS
    opts = _options({})
    remaining = time_limit_s - (time.perf_counter() - t0)
    margins = replace(margins, clearance=settings.clearance_margin)
    horizon = (None if settings.horizon_slack is None
               else active_horizon(sc, uav, ugv, slack=settings.horizon_slack))
    warm = (uav, ugv, controls)
    if settings.coarse_iter > 0 and horizon is not None:
        token = interrupts.current()
        coarse = coarse_warm_start(
            world, sc, uav, ugv, controls, horizon, max_iter=settings.coarse_iter,
            time_limit_s=max(settings.coarse_share * remaining, 1e-3), margins=margins,
            objective_scale=settings.objective_scale, hessian=settings.hessian,
            ipopt_options=dict(settings.ipopt_options),
            cancelled=(lambda: token.requested) if token is not None else (lambda: False))
        if coarse is not None:
            *warm, horizon, cres = coarse
            doc["coarse"] = {"iterations": cres.iterations, "ipopt_status": cres.ipopt_status,
                             "runtime_s": cres.runtime_s, "horizon": horizon}
        remaining = time_limit_s - (time.perf_counter() - t0)
    t_fine = time.perf_counter() - t0
    out = solve_from(world, sc, *warm, time_limit_s=max(remaining, 1e-3),
                     max_iter=opts.max_iter, tol=opts.tol, stall_iter=settings.stall_iter,
                     stall_rtol=settings.stall_rtol, margins=margins, progress=ctx.progress,
                     desc="polish", horizon=horizon, objective_scale=settings.objective_scale,
                     hessian=settings.hessian, ipopt_options=dict(settings.ipopt_options),
                     fallback=controls)
    doc.update(_settings(opts, margins))
    doc.update(settings.describe(), hessian=settings.hessian, horizon=out["horizon"])
    doc.update({k: out[k] for k in ("status", "ipopt_status", "iterations", "returned",
                                    "history", "build_s", "nlp_objective", "nlp_infeasibility")})
    doc["history_s"] = [t_fine + t for t in out["history_s"]]   # since the polish began
    doc["objective_before"], doc["feasible_before"] = before, feasible0
    if out["returned"] == "warm start":
        doc["reason"] = "no IPOPT iterate re-simulated to a lower F"
        after, feasible1 = before, feasible0
    else:
        _, after, feasible1 = _judge(world, sc, out["controls"], lateral_limits)
        if not feasible1:
            doc["reason"] = "the polished plan failed verification"
        elif not after["F"] < before["F"]:
            doc["reason"] = "the polished plan is not cheaper"
        else:
            doc["accepted"], doc["reason"] = True, "verified and cheaper"
    doc["objective_after"], doc["feasible_after"] = after, feasible1
    doc["F_before"], doc["F_after"] = before["F"], after["F"]
    doc["runtime_s"] = time.perf_counter() - t0
    status = "interrupted" if out["status"] == "interrupted" else raw.status
    extra = dict(raw.extra, polish=doc)
    if doc["accepted"]:
        return replace(raw, status=status, controls=out["controls"], uav=None, ugv=None,
                       extra=extra, message=(raw.message + " " if raw.message else "")
                       + f"Polished by IPOPT: F {before['F']:.6g} -> {after['F']:.6g}.")
    return replace(raw, status=status, extra=extra)


planners.register("ipopt", run, settings=("time_limit_s",))
