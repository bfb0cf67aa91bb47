"""Planner "ipopt" on a fleet of more than one escort pair: one NLP over every vehicle.

Each escort pair is today's transcription (planners.nlp.Transcription: its dynamics, its
own constraints, its objective), and the fleet's NLP stacks the pairs' variables and adds
what lies between them:
- separation: UAV-UAV (3-D) and UGV-UGV (2-D) squared distance at least (separation +
  SEPARATION_MARGIN_M)^2 at every state and at SEPARATION_SUBSTEPS - 1 points inside every
  segment. The verifier takes the exact closest approach within a step; between two
  sub-samples at most 1/SEPARATION_SUBSTEPS of a step apart, the distance of two points
  passing at d dips by at most (L / SEPARATION_SUBSTEPS)^2 / (8 d) below the samples (L
  the relative motion in a step, at most 18 m at the speed limits: 0.25 m at d = 10 m),
  which the margin covers;
- the extra links: 3-D distance at most link_max_m - the NLP's link margin, at every
  state and at every segment's midpoint (a UGV's z: the ground under it, as a spline);
- a UGV that several UAVs escort is one UGV: the UGV states and controls of each further
  pair are held equal to its first pair's, and its terms are counted once.
The objective is the sum of the pairs' (a shared UGV's terms once), as the fleet's F.

Every iterate is brought onto the goals and re-simulated by the core pair by pair (as the
single-pair planner does), and the returned plan is the iterate with the least fleet F
that the fleet verifier accepts, or the warm start when none is better.
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import asdict
from typing import Dict, List, Optional

import casadi as ca
import numpy as np

from ..check.fleet_verify import verify_between, verify_fleet
from ..model import bridge
from ..model.fleet import Fleet
from ..model.scenario import Margins
from .. import planners
from .ipopt import OPTIONS, IpoptOptions, show_best, stalled
from .nlp import (GS, GX, GY, NLP_MARGINS, NU, NX, UX, UZ, IpoptProblem, Transcription,
                  bspline, controls_of, states_from_core)

__all__ = ["FleetTranscription", "solve_fleet", "SEPARATION_MARGIN_M", "SEPARATION_SUBSTEPS"]

# The NLP keeps this much more than the separation (m), and checks it at this many points
# per step (the state and SEPARATION_SUBSTEPS - 1 inside the segment).
SEPARATION_MARGIN_M = 0.5
SEPARATION_SUBSTEPS = 4
# The pair verifier judges the best iterate since its last verdict this often.
VERIFY_EVERY = 10
_UGV_ROWS = slice(GX, GS + 1)     # a UGV's NLP state rows: x, y, v, heading, steer
_UGV_CONTROLS = slice(3, 5)       # a UGV's controls: a, steering rate


class FleetTranscription(IpoptProblem):
    """The joint NLP of `fleet` on `world`: w = [w_1, ..., w_P], w_i the variables of the
    i-th escort pair's Transcription (fleet.pairs() order) for `scenarios[uav name]` (its
    headings resolved)."""

    def __init__(self, world, fleet: Fleet, scenarios: Dict[str, object],
                 margins: Optional[Margins] = None, *,
                 separation_margin_m: float = SEPARATION_MARGIN_M,
                 substeps: int = SEPARATION_SUBSTEPS):
        t0 = time.perf_counter()
        self.world, self.fleet, self.N = world, fleet, int(fleet.N)
        self.margins = NLP_MARGINS if margins is None else margins
        self.pairs = fleet.pairs()
        self.parts = [Transcription(world, scenarios[p.uav], self.margins) for p in self.pairs]
        first: Dict[str, int] = {}
        for i, p in enumerate(self.pairs):
            first.setdefault(p.ugv, i)
        self.first = [first[p.ugv] for p in self.pairs]   # the pair that owns each UGV
        sizes = [t.n_w for t in self.parts]
        self.offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
        self.scale = self.parts[0].scale
        self._H = bspline("H_links", world, world.elevation) if fleet.links else None
        self._build(float(separation_margin_m), int(substeps))
        self.build_s = time.perf_counter() - t0

    # ----------------------------------------------------------------- symbols
    def _states(self, i: int):
        t = self.parts[i]
        return ca.reshape(t.w_sym[:NX * (self.N + 1)], NX, self.N + 1)

    def _controls(self, i: int):
        t = self.parts[i]
        return ca.reshape(t.w_sym[NX * (self.N + 1):], NU, self.N)

    def _position(self, name: str, dims: int):
        """The vehicle's positions (dims x N+1): a UAV's x, y, z; a UGV's x, y (and, for
        dims 3, the ground under it)."""
        v = self.fleet.vehicle(name)
        if v.kind == "uav":
            i = next(k for k, p in enumerate(self.pairs) if p.uav == name)
            return self._states(i)[UX:UZ + 1, :]
        X = self._states(self.first[next(k for k, p in enumerate(self.pairs) if p.ugv == name)])
        Q = X[GX:GY + 1, :]
        return Q if dims == 2 else ca.vertcat(Q, self._H.map(self.N + 1)(Q))

    @staticmethod
    def _samples(R, substeps: int):
        """R (d x N+1) at states 1..N and at j/substeps inside every segment."""
        cols = [R[:, 1:]]
        cols += [(1.0 - s) * R[:, :-1] + s * R[:, 1:]
                 for s in (j / substeps for j in range(1, substeps))]
        return ca.horzcat(*cols)

    def _build(self, margin_m: float, substeps: int) -> None:
        fleet = self.fleet
        gs, lbs, ubs = [t.g_sym for t in self.parts], [t.lbg for t in self.parts], \
            [t.ubg for t in self.parts]

        def add(g, lb, ub):
            g = ca.vec(g)
            gs.append(g)
            lbs.append(np.full(g.shape[0], lb, dtype=float))
            ubs.append(np.full(g.shape[0], ub, dtype=float))

        # A shared UGV: every further pair's UGV is its first pair's.
        for i, j in enumerate(self.first):
            if i != j:
                add(self._states(i)[_UGV_ROWS, 1:] - self._states(j)[_UGV_ROWS, 1:], 0.0, 0.0)
                add(self._controls(i)[_UGV_CONTROLS, :] - self._controls(j)[_UGV_CONTROLS, :],
                    0.0, 0.0)
        self.separation_rows = 0
        for kind, dims in (("uav", 3), ("ugv", 2)):
            names = [v.name for v in fleet.of_kind(kind)]
            least = (fleet.separation.of(kind) + margin_m) ** 2
            for a_i, a in enumerate(names):
                for b in names[a_i + 1:]:
                    R = self._position(a, dims) - self._position(b, dims)
                    d2 = ca.sum1(self._samples(R, substeps) ** 2)
                    add(d2, least, np.inf)
                    self.separation_rows += d2.shape[1]
        for a, b in fleet.links:
            R = self._position(a, 3) - self._position(b, 3)
            most = (fleet.link_limit(a, b) - self.margins.link) ** 2
            add(ca.sum1(self._samples(R, 2) ** 2), -np.inf, most)
        f = 0
        for i, t in enumerate(self.parts):
            if self.first[i] == i:
                f = f + t.f_sym
            else:   # the UAV's three terms: its UGV's are its first pair's
                w = t.scenario.weights.as_tuple()
                f = f + t.scale * ca.dot(ca.DM(list(w[:3]) + [0.0, 0.0]), t.terms_fn(t.w_sym))
        self.w_sym = ca.vertcat(*[t.w_sym for t in self.parts])
        self.n_w = self.w_sym.shape[0]
        self.f_sym = f
        self.g_sym = ca.vertcat(*gs)
        self.g_fn = ca.Function("g", [self.w_sym], [self.g_sym])
        self.lbg, self.ubg = np.concatenate(lbs), np.concatenate(ubs)
        self.lbx = np.concatenate([t.lbx for t in self.parts])
        self.ubx = np.concatenate([t.ubx for t in self.parts])

    # ----------------------------------------------------------------- vectors
    def split(self, w) -> List[np.ndarray]:
        """Each pair's part of w."""
        w = np.asarray(w, float).ravel()
        return [w[self.offsets[i]:self.offsets[i + 1]] for i in range(len(self.parts))]

    def pack(self, states: Dict[str, np.ndarray], controls: Dict[str, np.ndarray]) -> np.ndarray:
        """w of every vehicle's core states (by name) and controls (a UAV's (N, 3), a UGV's
        (N, 2))."""
        out = []
        for p, t in zip(self.pairs, self.parts):
            U = np.hstack([np.asarray(controls[p.uav], float), np.asarray(controls[p.ugv], float)])
            out.append(t.pack(states_from_core(states[p.uav], states[p.ugv]), U))
        return np.concatenate(out)


def fleet_F(pairs, first, objectives: List[dict], weights) -> float:
    """The fleet's F of the pairs' objectives (the core's): their sum, less a shared UGV's
    terms in every pair but its first."""
    F = sum(o["F"] for o in objectives)
    for i, o in enumerate(objectives):
        if first[i] != i:
            F -= weights.b4 * o["F_UGV_E"] + weights.b5 * o["F_UGV_D"] + o["punish_ugv"]
    return F


def solve_fleet(world, fleet: Fleet, scenarios: Dict[str, object], states: Dict[str, np.ndarray],
                controls: Dict[str, np.ndarray], *, F_warm: float, feasible_warm: bool,
                lateral_limits: bool = True, time_limit_s: float = math.inf,
                max_iter: int = 3000, tol: float = 1e-8, hessian: str = "limited-memory",
                stall_iter: int = 200, stall_rtol: float = 1e-4,
                margins: Optional[Margins] = None, progress: Optional[bool] = None,
                cancelled=lambda: False) -> dict:
    """IPOPT on the fleet's joint NLP from the warm start (`states`, `controls` by vehicle
    name, whose fleet F is F_warm). Returns a dict: `controls` and `states` by name and
    `objectives` per pair (key "UAV/UGV", the core's) of the returned plan, or None for
    all three when no verified iterate beats the warm start (a feasible warm start is
    beaten only by a feasible iterate with a lower F, an infeasible one by any feasible
    iterate); `F`, `history` (the best verified fleet F so far per iteration, the warm
    start's first), `status`, `ipopt_status`, `iterations`, `returned`, `runtime_s`,
    `build_s`, `rows` (separation constraints)."""
    t0 = time.perf_counter()
    nlp = FleetTranscription(world, fleet, scenarios, margins)
    w0 = nlp.pack(states, controls)
    best = {"F": F_warm if feasible_warm else math.inf, "plan": None, "k": -1}
    pending = {"F": math.inf, "plan": None, "k": -1}
    history = [F_warm]

    def candidate(w):
        """(controls by pair, exact rollouts by pair, fleet F) of an iterate."""
        U_all, runs = [], []
        for i, (p, t, wi) in enumerate(zip(nlp.pairs, nlp.parts, nlp.split(w))):
            sc = t.scenario
            U = t.reach_goals(controls_of(wi, nlp.N),
                              lambda u, sc=sc: bridge.exact_rollout(world, sc, u)[:3])
            if nlp.first[i] != i:       # a shared UGV drives its first pair's controls
                U = U.copy()
                U[:, _UGV_CONTROLS] = U_all[nlp.first[i]][:, _UGV_CONTROLS]
            U_all.append(U)
            runs.append(bridge.exact_rollout(world, sc, U))
        return U_all, runs, fleet_F(nlp.pairs, nlp.first, [r[3] for r in runs], fleet.weights)

    def consider(k, w):
        # The cheap checks at once (the pairs' penalties, separation and links); the
        # pair verifier on the best such iterate every VERIFY_EVERY iterations and at the end.
        U_all, runs, F = candidate(w)
        if not (F < best["F"] and (pending["plan"] is None or F < pending["F"])):
            return
        if any(r[3]["punish_constraints"] > 0.0 for r in runs):
            return
        st = {}
        for p, r in zip(nlp.pairs, runs):
            st[p.uav] = r[0]
            st.setdefault(p.ugv, r[1])
        if not verify_between(world, fleet, st, max_listed=1):
            pending.update(F=F, k=k, plan=(U_all, runs, st))

    def settle():
        if pending["plan"] is not None:
            if not verify_fleet(world, fleet, pending["plan"][2], lateral_limits=lateral_limits,
                                max_listed=1):
                best.update(pending)
            pending.update(F=math.inf, k=-1, plan=None)

    bar = None
    if progress is None:
        progress = sys.stderr.isatty()
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=max_iter, unit="it", desc="fleet ipopt", leave=False)

    def on_iteration(k, w):
        consider(k, w)
        if k % VERIFY_EVERY == 0:
            settle()
        history.append(best["F"] if best["plan"] is not None else F_warm)
        show_best(bar, k, history[-1])
        return best["plan"] is not None and stalled(history, stall_iter, stall_rtol)

    remaining = time_limit_s - (time.perf_counter() - t0)
    try:
        res = nlp.solve(w0, max_iter=max_iter, time_limit_s=max(remaining, 1e-3),
                        hessian=hessian, tol=tol, cancelled=cancelled, on_iteration=on_iteration)
    finally:
        if bar is not None:
            bar.close()
    consider(res.iterations, res.w)
    settle()
    out = {"F": F_warm if best["plan"] is None else best["F"],
           "F_warm": F_warm, "history": history, "status": res.status,
           "ipopt_status": res.ipopt_status, "iterations": res.iterations,
           "nlp_objective": res.objective, "nlp_infeasibility": res.infeasibility,
           "build_s": nlp.build_s, "rows": nlp.separation_rows,
           "controls": None, "states": None, "objectives": None}
    if best["plan"] is None:
        out["returned"] = "warm start"
    else:
        U_all, runs, st = best["plan"]
        out["returned"] = f"iterate {best['k']}"
        ctl, objs = {}, {}
        for p, U, r in zip(nlp.pairs, U_all, runs):
            eff = np.asarray(r[2], float)
            ctl[p.uav] = eff[:, :3].copy()
            ctl.setdefault(p.ugv, eff[:, 3:].copy())
            objs[f"{p.uav}/{p.ugv}"] = r[3]
        out.update(controls=ctl, states=st, objectives=objs)
    out["runtime_s"] = time.perf_counter() - t0
    return out


def options_of(options: dict):
    """The NLP's options of --option KEY=VALUE (planner "ipopt"'s; retime, which concerns
    the guided warm start of one pair, is not read: a fleet starts from its coordinated plan)."""
    return planners.apply_options("ipopt", options, IpoptOptions(), OPTIONS)


def settings_of(opts) -> dict:
    """What the run records of the NLP (result.json's settings)."""
    return dict(asdict(opts), nlp=f"joint direct multiple shooting of every pair, CasADi "
                f"{ca.__version__} + IPOPT (MUMPS)", hessian=opts.hessian,
                nlp_margins=asdict(NLP_MARGINS), separation_margin_m=SEPARATION_MARGIN_M,
                separation_substeps=SEPARATION_SUBSTEPS)
