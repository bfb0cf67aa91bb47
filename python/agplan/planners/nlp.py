"""A direct multiple-shooting NLP of the discrete model (docs/discretisation.md), solved by
IPOPT through CasADi: the gradient-based ceiling a swarm is measured against (planner
"ipopt") and the polish of a finished plan (plan(polish=True)). Needs `pip install .[nlp]`.

The transcription is the model step for step (explicit Euler, coordinated-turn roll, roll
rate by finite difference, the objective's five weighted terms). What differs is all on
the feasible side:
- the step's clamps of speed, pitch and steering become bounds on the states: where those
  hold the clamps are the identity, so the controls IPOPT returns re-simulate (plan() does
  that with the core) to its states;
- the goals are hard terminal constraints, so the 1e7 terminal terms are about 0;
- every penalised bound is a hard constraint, tightened by NLP_MARGINS, at every state and
  at the midpoint of every segment (the verifier checks the segments too);
- terrain and UGV clearance are cubic B-splines of the grids (the bilinear lookups have
  no derivative across cell edges); the margins cover the difference;
- a no-fly polygon whose vertices lie on a circle is kept out of that circle (the circle
  contains the polygon), any other one out of a B-spline of its exact signed distance;
- |d| in the distance terms is sqrt(d^2 + eps^2) - eps, at most eps below |d| per step.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, Optional

import casadi as ca
import numpy as np

from ..world.polygons import signed_distance
from ..model.reference import G, control_box
from ..model.scenario import Margins, Scenario
from ..world.grid import points_in_polygon

__all__ = ["NLP_MARGINS", "NlpResult", "IpoptProblem", "Transcription", "HESSIANS", "STATE_NAMES",
           "states_from_core", "controls_of"]

# NLP state columns. Roll is not a state: it is atan(v r cos(pitch) / g) of state and
# control (docs/discretisation.md), held over the segment.
STATE_NAMES = ("uav_x", "uav_y", "uav_z", "uav_v", "uav_pitch", "uav_yaw",
               "ugv_x", "ugv_y", "ugv_v", "ugv_heading", "ugv_steer")
NX, NU = len(STATE_NAMES), 5
UX, UY, UZ, UV, UP, UYAW, GX, GY, GV, GH, GS = range(NX)
HESSIANS = ("exact", "limited-memory")
_UAV_COLS = [0, 1, 2, 3, 5, 6]       # of the core's UAV state (x, y, z, v, roll, pitch, yaw)


# How far inside each bound the NLP keeps its plan (agplan.Margins' fields), so that the
# verifier's bilinear lookups and its checks between states accept it. Band, clearances
# and link cover the splines' difference from the bilinear grids and what happens between
# a segment's ends and its midpoint; lateral acceleration and bank are computed exactly as
# the verifier does, so they need no more than IPOPT's tolerance; a zone's circle
# contains its polygon, so the no-fly margin covers only the midpoint check.
NLP_MARGINS = Margins(band=0.3, clearance=0.3, nofly=0.3, link=0.3, lat=0.01, bank=0.001)


# --------------------------------------------------------------------------- lookups

def _grid_axes(world):
    rows, cols = world.shape
    ox, oy = world.origin
    return ox + np.arange(cols) * world.cell_size, oy + np.arange(rows) * world.cell_size


def bspline(name: str, world, grid: np.ndarray, pad: int = 3) -> "ca.Function":
    """The cubic B-spline interpolating `grid` (the world's shape) at every cell centre,
    as a CasADi function of (x, y). The grid is padded by its edge values first, so the
    spline is defined (and flat-ish) a little beyond the map as well."""
    g = np.pad(np.asarray(grid, dtype=float), pad, mode="edge")
    from scipy import ndimage  # lazily: start-up time
    coef = ndimage.spline_filter(g, order=3, mode="mirror")
    cs = world.cell_size
    ox, oy = world.origin
    # Coefficient j (padded index) belongs to the cubic B-spline centred on cell j - pad,
    # whose uniform knots run two cells either side.
    kx = [ox + (j - pad - 2) * cs for j in range(coef.shape[1] + 4)]
    ky = [oy + (j - pad - 2) * cs for j in range(coef.shape[0] + 4)]
    # CasADi's coefficients run over the first dimension (x, the columns) fastest.
    return ca.Function.bspline(name, [kx, ky], coef.ravel(order="C").tolist(), [3, 3], 1, {})


def bilinear(name: str, world, grid: np.ndarray) -> "ca.Function":
    """The doc's bilinear lookup of `grid` as a CasADi function (exact inside the map)."""
    xs, ys = _grid_axes(world)
    return ca.interpolant(name, "linear", [xs.tolist(), ys.tolist()],
                          np.asarray(grid, dtype=float).ravel(order="C").tolist())


def nofly_circles(world, tolerance: float = 0.02):
    """(circles [(cx, cy, r)], other polygons): a zone with >= 8 vertices all within
    `tolerance` (relative) of one distance from their mean is represented by the circle
    through its farthest vertex, which contains the polygon (its edges are chords)."""
    circles, others = [], []
    for p in getattr(world, "nofly", []) or []:
        p = np.asarray(p, dtype=float).reshape(-1, 2)
        c = p.mean(axis=0)
        r = np.hypot(*(p - c).T)
        if len(p) >= 8 and r.max() > 0 and r.max() - r.min() <= tolerance * r.max():
            circles.append((float(c[0]), float(c[1]), float(r.max())))
        else:
            others.append(p)
    return circles, others


def polygon_sdf_grid(world, polys) -> np.ndarray:
    """Exact signed distance (m, negative inside) of every cell centre to `polys`."""
    X, Y = world.cell_centres()
    P = np.column_stack([X.ravel(), Y.ravel()])
    inside = np.zeros(len(P), dtype=bool)
    for p in polys:
        inside |= points_in_polygon(P[:, 0], P[:, 1], p)
    return signed_distance(P, polys, inside).reshape(world.shape)


# --------------------------------------------------------------------------- conversions

def states_from_core(uav: np.ndarray, ugv: np.ndarray) -> np.ndarray:
    """NLP states (N+1, 11) of the core's UAV (N+1, 7) and UGV (N+1, 5) states."""
    return np.hstack([np.asarray(uav, float)[:, _UAV_COLS], np.asarray(ugv, float)])


def controls_of(w: np.ndarray, N: int) -> np.ndarray:
    """The controls (N, 5) held in an NLP vector."""
    return np.asarray(w, float)[NX * (N + 1):].reshape(N, NU)


@dataclass
class NlpResult:
    """One IPOPT run. status: solved (IPOPT converged, or stopped otherwise: see
    ipopt_status), timeout or interrupted; w the last iterate; objective / infeasibility
    per IPOPT iteration (the NLP's objective, unscaled: F without its penalty terms, |.|
    smoothed; the largest violation of a bound or constraint)."""
    status: str
    ipopt_status: str
    w: np.ndarray
    iterations: int
    objective: list
    infeasibility: list
    runtime_s: float
    message: str = ""


class _IterationCallback(ca.Callback):
    """IPOPT's per-iteration hook: records the objective and the violation, keeps the
    lowest nearly feasible iterate, and stops IPOPT when told to (returning 1)."""

    def __init__(self, nx: int, ng: int, watch: Callable[[int, float, float, np.ndarray], bool]):
        ca.Callback.__init__(self)
        self._nx, self._ng, self._watch = nx, ng, watch
        self.construct("agplan_ipopt_iteration", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "stop"

    def get_sparsity_in(self, i):
        n = ca.nlpsol_out(i)
        if n == "f":
            return ca.Sparsity.scalar()
        if n in ("x", "lam_x"):
            return ca.Sparsity.dense(self._nx)
        if n in ("g", "lam_g"):
            return ca.Sparsity.dense(self._ng)
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        x = np.asarray(arg[0]).ravel()
        g = np.asarray(arg[2]).ravel()
        return [1 if self._watch(float(arg[1]), x, g) else 0]


# --------------------------------------------------------------------------- the NLP

class IpoptProblem:
    """An NLP in CasADi symbols solved by IPOPT: what a subclass builds (w_sym, f_sym,
    g_sym and its function g_fn, the bounds lbx, ubx, lbg, ubg, n_w and the objective's scale) and how it is
    solved. Transcription is one pair's; the fleet's joint NLP (planners.fleet_ipopt)
    stacks several."""

    def max_violation(self, w) -> float:
        """The largest violation of any bound or constraint at w (what IPOPT calls the
        primal infeasibility, unscaled)."""
        w = np.asarray(w, float).ravel()
        g = np.asarray(self.g_fn(w)).ravel()
        return self._max_violation(w, g)

    def _max_violation(self, w, g) -> float:
        return float(max(np.max(np.maximum(self.lbg - g, g - self.ubg), initial=0.0),
                         np.max(np.maximum(self.lbx - w, w - self.ubx), initial=0.0)))

    # ----------------------------------------------------------------- solving
    def solve(self, w0, *, max_iter: int = 3000, time_limit_s: float = math.inf,
              hessian: str = "exact", tol: float = 1e-8,
              cancelled: Callable[[], bool] = lambda: False,
              on_iteration: Optional[Callable[[int, np.ndarray], bool]] = None,
              ipopt_options: Optional[dict] = None) -> NlpResult:
        """IPOPT from w0. Stops when it converges, after max_iter iterations, when
        time_limit_s has passed (checked every iteration, and IPOPT's own wall-time limit)
        or when cancelled() turns true (polled every iteration). on_iteration(k, w) sees
        every iterate (its NLP objective, unscaled, is self.iterate_objective then);
        returning True stops IPOPT as converged (the caller's own test, e.g. on the
        re-simulated objective). Returns the last iterate."""
        if hessian not in HESSIANS:
            raise ValueError(f"hessian must be one of {', '.join(HESSIANS)}, got {hessian!r}")
        t0 = time.perf_counter()
        deadline = t0 + time_limit_s
        rec = {"obj": [], "inf": [], "why": None}

        def watch(f, x, g):
            rec["obj"].append(f / self.scale)
            self.iterate_objective = rec["obj"][-1]   # for on_iteration
            rec["inf"].append(self._max_violation(x, g))
            if on_iteration is not None and on_iteration(len(rec["obj"]) - 1, x):
                rec["why"] = "solved"
            if cancelled():
                rec["why"] = "interrupted"
            elif rec["why"] is None and time.perf_counter() >= deadline:
                rec["why"] = "timeout"
            return rec["why"] is not None

        cb = _IterationCallback(self.n_w, self.g_sym.shape[0], watch)
        opts = {"ipopt.max_iter": int(max_iter), "ipopt.tol": float(tol),
                "ipopt.hessian_approximation": hessian, "ipopt.linear_solver": "mumps",
                "ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False,
                "ipopt.mu_init": 1e-3, "ipopt.bound_push": 1e-8, "ipopt.bound_frac": 1e-8,
                "iteration_callback": cb}
        if math.isfinite(time_limit_s):
            opts["ipopt.max_wall_time"] = max(1e-3, float(time_limit_s))
        opts.update(ipopt_options or {})
        solver = ca.nlpsol("agplan_nlp", "ipopt",
                           {"x": self.w_sym, "f": self.f_sym, "g": self.g_sym}, opts)
        w0 = np.clip(np.asarray(w0, float).ravel(), self.lbx, self.ubx)
        sol = solver(x0=w0, lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg)
        stats = solver.stats()
        self.last_stats = stats   # IPOPT's timings and counts, for profiling
        ipopt_status = str(stats.get("return_status", "unknown"))
        if rec["why"] is not None:
            status = rec["why"]
            if status == "solved":
                ipopt_status = "Stopped_By_Convergence_Test"
        elif ipopt_status in ("Maximum_WallTime_Exceeded", "Maximum_CpuTime_Exceeded"):
            status = "timeout"
        else:
            status = "solved"
        return NlpResult(status=status, ipopt_status=ipopt_status, w=np.asarray(sol["x"]).ravel(),
                         iterations=int(stats.get("iter_count", len(rec["obj"]))),
                         objective=rec["obj"], infeasibility=rec["inf"],
                         runtime_s=time.perf_counter() - t0, message=f"IPOPT: {ipopt_status}")


@dataclass(frozen=True)
class _Block:
    name: str
    kind: str              # "dynamics" | "state" | "midpoint" | "segment"
    rows: int
    count: int             # columns: steps it covers


class Transcription(IpoptProblem):
    """The NLP of one scenario on one world. Variables w = [vec(X), vec(U)] with X the
    states (11 x N+1, STATE_NAMES; column 0 fixed to the start, the goal positions of
    column N fixed too) and U the controls (5 x N) of steps 0..N-1.

    `lookups` "spline" (cubic B-splines, what IPOPT needs) or "bilinear" (the doc's exact
    lookups: for comparing the transcription with the core)."""

    def __init__(self, world, scenario: Scenario, margins: Optional[Margins] = None, *,
                 lookups: str = "spline", eps: float = 1e-3,
                 objective_scale: float = 0.01, horizon: Optional[int] = None):
        if lookups not in ("spline", "bilinear"):
            raise ValueError(f"lookups must be 'spline' or 'bilinear', got {lookups!r}")
        if scenario.heading_uav is None or scenario.heading_ugv is None:
            raise ValueError("the scenario's headings must be resolved (guided.resolve_headings)")
        self.margins = NLP_MARGINS if margins is None else margins
        self.margins.validate()
        self.world, self.scenario = world, scenario
        self.N_full = int(scenario.N)
        if horizon is not None and not (isinstance(horizon, (int, np.integer))
                                        and 1 <= horizon <= self.N_full):
            raise ValueError(f"horizon must be an integer in [1, {self.N_full}] (the scenario's "
                             f"N), got {horizon!r}")
        # The NLP's steps: the scenario's N, or its first `horizon` steps, after which both
        # vehicles stand at rest on their goals (the tail: see padded()).
        self.N = self.N_full if horizon is None else int(horizon)
        self.rest = self.N < self.N_full
        self.eps, self.scale = float(eps), float(objective_scale)
        t0 = time.perf_counter()
        make = bspline if lookups == "spline" else bilinear
        self._H = make("H", world, world.elevation)
        self._E = make("EDT", world, world.edt_grid)
        self.circles, others = nofly_circles(world)
        self._S = make("SDF", world, polygon_sdf_grid(world, others)) if others else None
        self._build()
        self._ends = None
        self.build_s = time.perf_counter() - t0

    # ----------------------------------------------------------------- model pieces
    def _step(self) -> "ca.Function":
        """One explicit-Euler step (docs/discretisation.md) with the clamps inactive."""
        sc, L = self.scenario, self.scenario.limits
        dt, wb = float(sc.dt), float(L.wheelbase_m)
        x, u = ca.SX.sym("x", NX), ca.SX.sym("u", NU)
        v, p, yaw, gv, h, s = x[UV], x[UP], x[UYAW], x[GV], x[GH], x[GS]
        nxt = ca.vertcat(
            x[UX] + v * ca.cos(p) * ca.cos(yaw) * dt,
            x[UY] + v * ca.cos(p) * ca.sin(yaw) * dt,
            x[UZ] + v * ca.sin(p) * dt,
            v + u[0] * dt,
            p + u[1] * dt,
            yaw + u[2] * dt,
            x[GX] + gv * ca.cos(h) * dt,
            x[GY] + gv * ca.sin(h) * dt,
            gv + u[3] * dt,
            h + gv * ca.tan(s) / wb * dt,
            s + u[4] * dt)
        return ca.Function("step", [x, u], [nxt])

    def _roll(self) -> "ca.Function":
        x, u = ca.SX.sym("x", NX), ca.SX.sym("u", NU)
        return ca.Function("roll", [x, u], [ca.atan(x[UV] * u[2] * ca.cos(x[UP]) / G)])

    def _geometry(self) -> "ca.Function":
        """The geometric quantities of one pair of positions, given the lookups there:
        height over the ground under the UGV, UAV clearance, UGV clearance, link length,
        squared distance to each circular zone, signed distance to the other zones."""
        pu, pg = ca.SX.sym("pu", 3), ca.SX.sym("pg", 2)
        hg, hu, e, sd = (ca.SX.sym(n) for n in ("Hg", "Hu", "E", "S"))
        h = pu[2] - hg
        out = [h, pu[2] - hu, e, ca.sqrt((pu[0] - pg[0]) ** 2 + (pu[1] - pg[1]) ** 2 + h ** 2)]
        out += [(pu[0] - cx) ** 2 + (pu[1] - cy) ** 2 for cx, cy, _ in self.circles]
        if self._S is not None:
            out.append(sd)
        return ca.Function("geometry", [pu, pg, hg, hu, e, sd], [ca.vertcat(*out)])

    def _geometry_bounds(self):
        L, m = self.scenario.limits, self.margins
        lb = [L.h_min_m + m.band, L.uav_clearance_m + m.clearance,
              L.ugv_clearance_m + m.clearance, -np.inf]
        ub = [L.h_max_m - m.band, np.inf, np.inf, L.link_max_m - m.link]
        lb += [(r + m.nofly) ** 2 for _, _, r in self.circles]
        ub += [np.inf] * len(self.circles)
        if self._S is not None:
            # The spline of a distance field with kinks: half a cell more.
            lb.append(m.nofly + 0.5 * self.world.cell_size)
            ub.append(np.inf)
        return np.array(lb), np.array(ub)

    def _geometry_at(self, P, Q, K: int):
        """The geometry function over K columns of UAV positions P (3 x K), UGV Q (2 x K)."""
        hg = self._H.map(K)(Q)
        hu = self._H.map(K)(P[0:2, :])
        e = self._E.map(K)(Q)
        sd = self._S.map(K)(P[0:2, :]) if self._S is not None else ca.MX.zeros(1, K)
        return self._geometry().map(K)(P, Q, hg, hu, e, sd), hg

    # ----------------------------------------------------------------- assembly
    def _build(self) -> None:
        sc, L, N = self.scenario, self.scenario.limits, self.N
        wts = sc.weights
        X = ca.MX.sym("X", NX, N + 1)
        U = ca.MX.sym("U", NU, N)
        w = ca.vertcat(ca.vec(X), ca.vec(U))
        blocks, gs, lbs, ubs = [], [], [], []

        def add(name, kind, g, lb, ub):
            rows, count = g.shape
            blocks.append(_Block(name, kind, rows, count))
            gs.append(ca.vec(g))
            lbs.append(np.tile(np.asarray(lb, float).reshape(rows, 1), (1, count)).ravel(order="F"))
            ubs.append(np.tile(np.asarray(ub, float).reshape(rows, 1), (1, count)).ravel(order="F"))

        add("dynamics", "dynamics", X[:, 1:] - self._step().map(N)(X[:, :N], U),
            np.zeros(NX), np.zeros(NX))
        glb, gub = self._geometry_bounds()
        Pu, Pg = X[UX:UZ + 1, 1:], X[GX:GY + 1, 1:]
        geo, hg = self._geometry_at(Pu, Pg, N)
        add("geometry", "state", geo, glb, gub)
        Mu = 0.5 * (X[UX:UZ + 1, :N] + X[UX:UZ + 1, 1:])
        Mg = 0.5 * (X[GX:GY + 1, :N] + X[GX:GY + 1, 1:])
        add("geometry_mid", "midpoint", self._geometry_at(Mu, Mg, N)[0], glb, gub)
        roll = self._roll().map(N)(X[:, :N], U)
        # An infinite limit is switched off (plan(lateral_limits=False)).
        if math.isfinite(L.ugv_lat_acc_max):
            lat = X[GV, 1:] ** 2 * ca.tan(X[GS, 1:]) / L.wheelbase_m
            a_lat = L.ugv_lat_acc_max - self.margins.lat
            add("lateral", "state", lat, [-a_lat], [a_lat])
        if math.isfinite(L.uav_bank_max):
            b = L.uav_bank_max - self.margins.bank
            add("bank", "segment", roll, [-b], [b])
        self._blocks = blocks

        # Objective (docs/discretisation.md), states 1..N and controls 0..N-1.
        eps = self.eps
        gu = np.asarray(sc.goal_uav, float)[:3].reshape(3, 1)
        gg = np.asarray(sc.goal_ugv, float)[:2].reshape(2, 1)
        h_mid = 0.5 * (L.h_min_m + L.h_max_m)
        dist = lambda D: ca.sqrt(ca.sum1(D ** 2) + eps ** 2) - eps  # noqa: E731
        roll_rate = ca.horzcat(roll[:, 0], roll[:, 1:] - roll[:, :N - 1]) / sc.dt
        tail_h, tail_roll = 0.0, 0.0
        if self.rest:
            # The tail, steps N..N_full-1 at rest on the goals with zero controls: its
            # roll is 0 (speed 0), so its first step's roll rate is -roll_{N-1} / dt, and
            # each of its states adds the goal's height term; the distances are 0.
            h_goal = float(gu[2, 0]) - float(self._H(ca.DM(gg)))
            tail_h = (self.N_full - N) * (h_goal - h_mid) ** 2
            tail_roll = ca.sumsqr(roll[:, N - 1] / sc.dt)
        terms = ca.vertcat(
            ca.sumsqr(Pu[2, :] - hg - h_mid) + tail_h,
            ca.sumsqr(U[0:3, :]) + ca.sumsqr(roll_rate) + tail_roll,
            ca.sum2(dist(Pu - gu)),
            ca.sumsqr(U[3:5, :]),
            ca.sum2(dist(Pg - gg)))
        weighted = ca.dot(ca.DM(list(wts.as_tuple())), terms)
        self.w_sym, self.n_w = w, w.shape[0]
        self.g_sym = ca.vertcat(*gs)
        self.lbg, self.ubg = np.concatenate(lbs), np.concatenate(ubs)
        self.f_sym = self.scale * weighted
        self.terms_fn = ca.Function("terms", [w], [terms])
        self.g_fn = ca.Function("g", [w], [self.g_sym])
        self.lbx, self.ubx = self._variable_bounds()

    def _variable_bounds(self):
        sc, L, N = self.scenario, self.scenario.limits, self.N
        xmin, xmax, ymin, ymax = self.world.bounds
        lo = np.full((N + 1, NX), -np.inf)
        hi = np.full((N + 1, NX), np.inf)
        lo[:, [UX, GX]], hi[:, [UX, GX]] = xmin, xmax
        lo[:, [UY, GY]], hi[:, [UY, GY]] = ymin, ymax
        # The step's clamps, as bounds: speeds in [0, v_max], pitch and steering in range.
        lo[:, UV], hi[:, UV] = 0.0, L.uav_v_max
        lo[:, GV], hi[:, GV] = 0.0, L.ugv_v_max
        lo[:, UP], hi[:, UP] = -L.uav_pitch_max, L.uav_pitch_max
        lo[:, GS], hi[:, GS] = -L.ugv_steer_max, L.ugv_steer_max
        x0 = self.start_state()
        lo[0], hi[0] = x0, x0
        goal = [UX, UY, UZ, GX, GY]
        gv = np.concatenate([np.asarray(sc.goal_uav, float)[:3], np.asarray(sc.goal_ugv, float)[:2]])
        lo[N, goal], hi[N, goal] = gv, gv
        if self.rest:
            lo[N, [UV, GV]], hi[N, [UV, GV]] = 0.0, 0.0
        box = control_box(L)
        ulo, uhi = np.tile(-box, N), np.tile(box, N)
        return np.concatenate([lo.ravel(), ulo]), np.concatenate([hi.ravel(), uhi])

    def start_state(self) -> np.ndarray:
        sc = self.scenario
        x0 = np.zeros(NX)
        x0[[UX, UY, UZ]] = np.asarray(sc.start_uav, float)[:3]
        x0[UV], x0[UP], x0[UYAW] = sc.speed_uav, sc.pitch_uav, sc.heading_uav
        x0[[GX, GY]] = np.asarray(sc.start_ugv, float)[:2]
        x0[GV], x0[GH], x0[GS] = sc.speed_ugv, sc.heading_ugv, sc.steer_ugv
        return x0

    # ----------------------------------------------------------------- goals
    def reach_goals(self, controls, simulate: Callable, iterations: int = 3,
                    tol_m: float = 1e-10) -> np.ndarray:
        """The controls changed by the least amount (weighted by the control box) that
        makes the exact re-simulation end on both goals (at rest there, for an NLP over
        the first N of N_full steps). An iterate of a solve that stopped early has
        defects, so its controls drift off the goals, and every metre there costs
        terminal_weight in F. Gauss-Newton on the end positions (and speeds) of the
        unclamped step; entries whose clamp is active, or nearly, are left alone.

        controls: the NLP's (N, 5), or the full horizon's (N_full, 5);
        simulate(controls (N_full, 5)) -> (uav (N_full+1, 7), ugv (N_full+1, 5), effective
        controls (N_full, 5)). Returns controls of the full horizon, its tail zero."""
        sc, L, N = self.scenario, self.scenario.limits, self.N
        ends = [UX, UY, UZ, GX, GY] + ([UV, GV] if self.rest else [])
        if self._ends is None:
            U = ca.MX.sym("U", NU, N)
            X = self._step().mapaccum("rollout", N)(ca.DM(self.start_state()), U)
            e = X[ends, N - 1]
            self._ends = ca.Function("ends", [U], [ca.jacobian(e, ca.vec(U))]).expand()
        goal = np.concatenate([np.asarray(sc.goal_uav, float)[:3], np.asarray(sc.goal_ugv, float)[:2],
                               np.zeros(len(ends) - 5)])
        box = control_box(L)
        U = self.pad_controls(controls)
        tail = U[N:]
        for _ in range(iterations):
            uav, ugv, eff = simulate(U)
            end = np.concatenate([uav[N, :3], ugv[N, :2], [uav[N, 3], ugv[N, 2]][:len(ends) - 5]])
            miss = end - goal
            if np.linalg.norm(miss) <= tol_m:
                break
            near = 1e-6
            eff = eff[:N]
            free = np.ones((N, NU), dtype=bool)
            free[:, 0] = (uav[:N, 3] > near) & (uav[:N, 3] < L.uav_v_max - near)
            free[:, 1] = np.abs(uav[:N, 5]) < L.uav_pitch_max - near
            free[:, 3] = (ugv[:N, 2] > near) & (ugv[:N, 2] < L.ugv_v_max - near)
            free[:, 4] = np.abs(ugv[:N, 4]) < L.ugv_steer_max - near
            free &= np.abs(eff) < box - near
            weight = (free * box ** 2).ravel()
            J = np.asarray(self._ends(eff.T))
            A = (J * weight) @ J.T
            try:
                step = -weight * (J.T @ np.linalg.solve(A, miss))
            except np.linalg.LinAlgError:
                break
            U = np.vstack([np.clip(eff + step.reshape(N, NU), -box, box), tail])
        return U

    # ----------------------------------------------------------------- vectors
    def pack(self, states: np.ndarray, controls: np.ndarray) -> np.ndarray:
        """w of NLP states (N+1, 11) and controls (N, 5)."""
        return np.concatenate([np.asarray(states, float).ravel(), np.asarray(controls, float).ravel()])

    def pad_controls(self, controls) -> np.ndarray:
        """Controls of the NLP's horizon (N, 5), or already of the full one, on the full
        horizon (N_full, 5): the tail's are zero."""
        U = np.asarray(controls, float).reshape(-1, NU)
        if len(U) not in (self.N, self.N_full):
            raise ValueError(f"controls must have {self.N} or {self.N_full} rows, got {len(U)}")
        return np.vstack([U, np.zeros((self.N_full - len(U), NU))])

    def padded(self, w):
        """(states (N_full+1, 11), controls (N_full, 5)) of w on the full horizon: the
        tail's states are state N with the goal positions and zero speeds exactly (what
        the bounds fix it to), its controls zero."""
        X, U = self.unpack(w)
        end = X[-1].copy()
        if self.rest:
            end[[UX, UY, UZ, GX, GY]] = np.concatenate(
                [np.asarray(self.scenario.goal_uav, float)[:3],
                 np.asarray(self.scenario.goal_ugv, float)[:2]])
            end[[UV, GV]] = 0.0
        tail = np.tile(end, (self.N_full - self.N, 1))
        return np.vstack([X, tail]), self.pad_controls(U)

    def unpack(self, w):
        w = np.asarray(w, float).ravel()
        n = NX * (self.N + 1)
        return w[:n].reshape(self.N + 1, NX), w[n:].reshape(self.N, NU)

    def terms(self, w) -> dict:
        """The NLP's five objective terms at w (|.| smoothed by eps)."""
        t = np.asarray(self.terms_fn(w)).ravel()
        return dict(zip(("F_UAV_H", "F_UAV_E", "F_UAV_D", "F_UGV_E", "F_UGV_D"), t.tolist()))

    def constraint_values(self, w) -> dict:
        """Per block: (values (rows x count), lower, upper) at w."""
        g = np.asarray(self.g_fn(w)).ravel()
        out, k = {}, 0
        for b in self._blocks:
            n = b.rows * b.count
            out[b.name] = (g[k:k + n].reshape(b.count, b.rows).T,
                           self.lbg[k:k + n].reshape(b.count, b.rows).T,
                           self.ubg[k:k + n].reshape(b.count, b.rows).T)
            k += n
        return out

    def blocks(self):
        return list(self._blocks)

    def violation(self, w, kinds=("state", "segment")) -> float:
        """Sum over the blocks of `kinds` of max(0, lower - g) + max(0, g - upper): with
        bilinear lookups and zero margins, the core's constraint penalty divided by rho."""
        total = 0.0
        kind_of = {b.name: b.kind for b in self._blocks}
        for name, (g, lo, hi) in self.constraint_values(w).items():
            if kind_of[name] in kinds:
                total += float(np.sum(np.maximum(0.0, lo - g) + np.maximum(0.0, g - hi)))
        return total
