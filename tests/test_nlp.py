"""The NLP of planner "ipopt" is the core's model: dynamics, objective and constraint
penalties agree with agplan._core.simulate on random seeded states and controls; its
smooth lookups and no-fly constraints are conservative; and IPOPT, end to end, returns a
verified plan cheaper than the one it starts from, and stops on its time budget and on
Ctrl-C."""
import math
import os
import signal

import numpy as np
import pytest

ca = pytest.importorskip("casadi")

import agplan  # noqa: E402
from agplan import _core, planners  # noqa: E402
from agplan.world.polygons import signed_distance  # noqa: E402
from agplan.model.scenario import Limits, Margins, Scenario  # noqa: E402
from agplan.planners import guided, ipopt, nlp  # noqa: E402
from agplan.world import World, circle  # noqa: E402


def _hills(rng, rows=150, cols=150, cs=2.0):
    y, x = np.mgrid[0:rows, 0:cols] * cs
    elev = np.zeros((rows, cols))
    for _ in range(6):
        cx, cy = rng.uniform(0, cols * cs), rng.uniform(0, rows * cs)
        elev += rng.uniform(5, 30) * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2 * rng.uniform(15, 40) ** 2))
    drivable = elev < np.quantile(elev, 0.7)
    return World(elev, drivable, cs, (0.0, 0.0), [])


def _random_case(rng, world, N=20):
    """A scenario starting at a random state in the middle of the map, and random
    commanded controls beyond the box's rates and mild accelerations, so that the clamps
    of speed (at 0), pitch and steering act and both vehicles stay on the map."""
    xmin, xmax, ymin, ymax = world.bounds
    p = rng.uniform([xmin + 130, ymin + 130], [xmax - 130, ymax - 130])
    q = p + rng.uniform(-20, 20, 2)
    z = float(world.height(*p)) + rng.uniform(5, 40)
    sc = Scenario(start_uav=(p[0], p[1], z), goal_uav=tuple(rng.uniform(0, 150, 3)),
                  start_ugv=(q[0], q[1]), goal_ugv=tuple(rng.uniform(0, 150, 2)), N=N,
                  heading_uav=rng.uniform(-np.pi, np.pi), heading_ugv=rng.uniform(-np.pi, np.pi),
                  speed_uav=rng.uniform(0, 10), pitch_uav=rng.uniform(-0.4, 0.4),
                  speed_ugv=rng.uniform(0, 8), steer_ugv=rng.uniform(-0.5, 0.5),
                  # Tight lateral limits, so that every case has violations to compare.
                  limits=Limits(ugv_lat_acc_max=1.0, uav_bank_max=math.radians(5.0)))
    box = np.array([4.0, 1.0, 1.0, 4.0, 1.6])
    return sc, rng.uniform(-box, box, size=(N, 5))


@pytest.mark.parametrize("seed", range(4))
def test_nlp_is_the_core_model(seed):
    rng = np.random.default_rng(seed)
    world = _hills(rng)
    sc, commanded = _random_case(rng, world)
    roll = _core.simulate(planners.core_world(world), planners.core_scenario(sc), commanded,
                          _core.Margins.zero())
    T = nlp.Transcription(world, sc, Margins.zero(), lookups="bilinear", eps=0.0)
    w = T.pack(nlp.states_from_core(roll["uav"], roll["ugv"]), roll["controls"])
    # Dynamics: the core's states are the NLP's step of the core's effective controls.
    defects = T.constraint_values(w)["dynamics"][0]
    assert np.abs(defects).max() < 1e-9
    # The clamps are the NLP's bounds: the core's states and effective controls keep
    # them (the goal is not reached, so leave the fixed goal out of the comparison).
    X, U = T.unpack(w)
    lo, hi = T.unpack(T.lbx)[0], T.unpack(T.ubx)[0]
    free = np.ones_like(X, dtype=bool)
    free[-1, [nlp.UX, nlp.UY, nlp.UZ, nlp.GX, nlp.GY]] = False
    assert np.all((X >= lo - 1e-9)[free]), np.argwhere(~(X >= lo - 1e-9) & free)
    assert np.all((X <= hi + 1e-9)[free]), np.argwhere(~(X <= hi + 1e-9) & free)
    ulo, uhi = T.unpack(T.lbx)[1], T.unpack(T.ubx)[1]
    assert np.all(U >= ulo - 1e-12) and np.all(U <= uhi + 1e-12)
    # Objective terms and the constraint penalty, term by term: the penalty of the
    # optimiser's model (states only, bilinear lookups), which the NLP's constraints are.
    terms = roll["optimiser_terms"]
    for k, v in T.terms(w).items():
        assert v == pytest.approx(terms[k], rel=1e-9, abs=1e-9), k
    pen = terms["punish_constraints"] / sc.penalty_weight
    assert pen > 0, "a case that exercises the constraints"
    assert T.violation(w) == pytest.approx(pen, rel=1e-8)


def _stopping_case(rng, world, N=30, M=20, free=12):
    """A scenario of N steps whose plan moves for `free` random steps, brakes evenly to
    rest at step M (turning as it brakes, so that the roll before the stop is not 0) and
    stands still after it; its goals are where it stops. Returns (scenario, commanded
    controls (N, 5), the core's rollout)."""
    sc, commanded = _random_case(rng, world, N=N)
    L, dt = sc.limits, sc.dt
    box = np.array([L.uav_a_max, 1.0, 1.0, L.ugv_a_max, 1.6])
    U = np.zeros((N, 5))
    U[:free] = commanded[:free]
    def run():
        return _core.simulate(planners.core_world(world), planners.core_scenario(sc), U,
                              _core.Margins.zero())
    for k in range(free, M):
        r = run()
        left = (M - k) * dt
        U[k, 0] = -r["uav"][k, 3] / left - (1e-9 if k == M - 1 else 0.0)
        U[k, 3] = -r["ugv"][k, 2] / left - (1e-9 if k == M - 1 else 0.0)
        U[k, 2] = 0.3 * (-1) ** k
    assert np.all(np.abs(U) <= box), "the braking fits the control box"
    r = run()
    # At rest from M on (the clamp of the speed at 0 is exact to rounding).
    assert abs(r["uav"][M, 3]) < 1e-12 and abs(r["ugv"][M, 2]) < 1e-12
    assert r["uav"][M - 1, 3] > 0.1 and abs(r["uav"][M - 1, 4]) > 1e-3
    sc = sc.with_(goal_uav=tuple(r["uav"][M, :3]), goal_ugv=tuple(r["ugv"][M, :2]))
    r = run()
    return sc, U, r


def test_active_horizon_pads_the_tail_at_the_goal_and_keeps_F():
    """An NLP over the first M of N steps: its tail is at rest exactly on the goals, its
    objective (tail included) is the core's on the full horizon of the padded controls,
    and the full-horizon NLP agrees on the padded vector."""
    rng = np.random.default_rng(5)
    world = _hills(rng)
    N, M = 30, 20
    sc, U, r = _stopping_case(rng, world, N, M)
    T = nlp.Transcription(world, sc, Margins.zero(), lookups="bilinear", eps=0.0, horizon=M)
    full = nlp.Transcription(world, sc, Margins.zero(), lookups="bilinear", eps=0.0)
    assert (T.N, T.N_full, T.rest) == (M, N, True) and T.n_w == 11 * (M + 1) + 5 * M
    X = nlp.states_from_core(r["uav"], r["ugv"])
    w = T.pack(X[:M + 1], r["controls"][:M])
    Xp, Up = T.padded(w)
    # The tail is the goal at rest, exactly what the core's rollout does there.
    assert np.array_equal(Xp[M + 1:, [nlp.UX, nlp.UY, nlp.UZ]], np.tile(sc.goal_uav, (N - M, 1)))
    assert np.array_equal(Xp[M + 1:, [nlp.GX, nlp.GY]], np.tile(sc.goal_ugv, (N - M, 1)))
    assert np.all(Xp[M + 1:, [nlp.UV, nlp.GV]] == 0.0) and np.all(Up[M:] == 0.0)
    np.testing.assert_allclose(Xp, X, rtol=0, atol=1e-9)
    # F on the full horizon: the core's terms of the padded controls.
    core = _core.simulate(planners.core_world(world), planners.core_scenario(sc), Up,
                          _core.Margins.zero())["optimiser_terms"]
    weights = np.array(sc.weights.as_tuple())
    ours, theirs = T.terms(w), full.terms(full.pack(Xp, Up))
    keys = ("F_UAV_H", "F_UAV_E", "F_UAV_D", "F_UGV_E", "F_UGV_D")
    for k in keys:
        assert ours[k] == pytest.approx(core[k], rel=1e-6, abs=1e-9), k
        assert theirs[k] == pytest.approx(core[k], rel=1e-6, abs=1e-9), k
    F = weights @ [ours[k] for k in keys]
    assert F == pytest.approx(weights @ [core[k] for k in keys], rel=1e-6)
    # The tail's terms are in it: the goal's height term and the roll rate of the stop.
    short = nlp.Transcription(world, sc.with_(N=M), Margins.zero(), lookups="bilinear", eps=0.0)
    cut = short.terms(short.pack(X[:M + 1], r["controls"][:M]))
    assert ours["F_UAV_H"] > cut["F_UAV_H"] and ours["F_UAV_E"] > cut["F_UAV_E"]
    # The bounds fix the goal and rest at step M, and leave step M-1 free.
    lo, hi = T.unpack(T.lbx)[0], T.unpack(T.ubx)[0]
    for c in (nlp.UV, nlp.GV):
        assert lo[M, c] == hi[M, c] == 0.0 and lo[M - 1, c] < hi[M - 1, c]


def test_reach_goals_of_an_active_horizon_stops_on_the_goals():
    """Perturbed controls of an NLP over M of N steps, repaired: the full horizon's
    re-simulation stands on both goals from step M on, the tail's controls zero."""
    rng = np.random.default_rng(6)
    world = _hills(rng)
    N, M = 30, 20
    sc, U, r = _stopping_case(rng, world, N, M)
    T = nlp.Transcription(world, sc, Margins.zero(), horizon=M)

    def simulate(V):
        o = _core.simulate(planners.core_world(world), planners.core_scenario(sc), V,
                           _core.Margins.zero())
        return o["uav"], o["ugv"], o["controls"]
    moved = r["controls"][:M] + rng.normal(0.0, 0.05, (M, 5)) * [1, 0, 0, 1, 0]
    uav0 = simulate(T.pad_controls(moved))[0]
    assert np.linalg.norm(uav0[N, :3] - sc.goal_uav) > 1e-3    # off the goal before
    V = T.reach_goals(moved, simulate, iterations=5)
    assert V.shape == (N, 5) and np.all(V[M:] == 0.0)
    uav, ugv, _ = simulate(V)
    for k in (M, N):
        assert np.linalg.norm(uav[k, :3] - sc.goal_uav) < 1e-7
        assert np.linalg.norm(ugv[k, :2] - sc.goal_ugv) < 1e-7
    assert abs(uav[M, 3]) < 1e-9 and abs(ugv[M, 2]) < 1e-9


def test_active_horizon_of_a_plan():
    sc = Scenario.from_points((0.0, 0.0, 20.0), (100.0, 0.0, 20.0), N=100, heading_uav=0.0,
                              heading_ugv=0.0)
    uav, ugv = np.zeros((101, 7)), np.zeros((101, 5))
    uav[:, :3], ugv[:, :2] = (100.0, 0.0, 20.0), (100.0, 0.0)
    ugv[:40, 0] = np.linspace(0.0, 99.0, 40)          # the UGV is off its goal until 39
    assert ipopt.active_horizon(sc, uav, ugv, slack=0.1, least=2) == 40 + 4
    assert ipopt.active_horizon(sc, uav, ugv, slack=0.0, least=10) == 50
    uav[60, 3] = 0.5                                   # the UAV moving at 60, on its goal
    assert ipopt.active_horizon(sc, uav, ugv, slack=0.5, least=0) == 92
    assert ipopt.active_horizon(sc, uav, ugv, slack=1.0) == 100      # at most N
    with pytest.raises(ValueError, match="horizon must be an integer in \\[1, 5\\]"):
        nlp.Transcription(_hills(np.random.default_rng(0)), sc.with_(N=5), horizon=6)


def test_coarse_warm_start_interpolates_the_half_step_nlp():
    """The coarse stage of the polish: an NLP at twice the step over half the steps. With
    no iteration its solution is its warm start (every other state, the mean of each pair
    of controls) moved into its bounds; back on the model's step, the even states are the
    coarse ones, the odd ones their midpoints, each coarse control holds for two steps,
    and the tail stands still after the (even) horizon."""
    rng = np.random.default_rng(8)
    world = _hills(rng)
    N, M = 30, 19
    sc, U, r = _stopping_case(rng, world, N, M)
    out = ipopt.coarse_warm_start(world, sc, r["uav"], r["ugv"], r["controls"], M, max_iter=0,
                                  time_limit_s=10.0, margins=nlp.NLP_MARGINS,
                                  objective_scale=1e-3, hessian="limited-memory",
                                  ipopt_options={})
    uav, ugv, V, horizon, res = out
    assert horizon == 20 and uav.shape == (N + 1, 7) and ugv.shape == (N + 1, 5)
    half = nlp.Transcription(world, sc.with_(N=N // 2, dt=2 * sc.dt), horizon=10)
    Xc, Uc = half.unpack(res.w)
    X = nlp.states_from_core(uav, ugv)
    np.testing.assert_array_equal(X[0:21:2], Xc)
    np.testing.assert_allclose(X[1:20:2], 0.5 * (Xc[:-1] + Xc[1:]), rtol=0, atol=1e-12)
    assert np.all(X[21:] == X[20]) and np.all(V[20:] == 0.0)
    np.testing.assert_array_equal(V[0:20:2], Uc)
    np.testing.assert_array_equal(V[1:20:2], Uc)
    # Unmoved except where a bound pushed it: the warm start's even states and mean controls.
    X0 = nlp.states_from_core(r["uav"], r["ugv"])
    lo, hi = half.unpack(half.lbx)[0], half.unpack(half.ubx)[0]
    np.testing.assert_allclose(Xc[:10], np.clip(X0[0:20:2], lo[:10], hi[:10]), atol=1e-6)
    np.testing.assert_allclose(Uc, 0.5 * (r["controls"][0:20:2] + r["controls"][1:20:2]),
                               atol=1e-6)
    # A horizon that cannot be halved: no coarse stage.
    assert ipopt.coarse_warm_start(world, sc, r["uav"], r["ugv"], r["controls"], N, max_iter=0,
                                   time_limit_s=1.0, margins=nlp.NLP_MARGINS,
                                   objective_scale=1e-3, hessian="limited-memory",
                                   ipopt_options={}) is None


def test_smoothed_distance_is_within_eps():
    rng = np.random.default_rng(7)
    world = _hills(rng)
    sc, commanded = _random_case(rng, world)
    roll = _core.simulate(planners.core_world(world), planners.core_scenario(sc), commanded)
    T = nlp.Transcription(world, sc, lookups="bilinear")
    w = T.pack(nlp.states_from_core(roll["uav"], roll["ugv"]), roll["controls"])
    for k in ("F_UAV_D", "F_UGV_D"):
        assert 0 <= roll["terms"][k] - T.terms(w)[k] <= sc.N * T.eps


def test_splines_interpolate_the_grids(world):
    rng = np.random.default_rng(3)
    H = nlp.bspline("H", world, world.elevation)
    E = nlp.bspline("E", world, world.edt_grid)
    rows, cols = world.shape
    r, c = rng.integers(0, rows, 200), rng.integers(0, cols, 200)
    x, y = world.origin[0] + c * world.cell_size, world.origin[1] + r * world.cell_size
    xy = np.vstack([x, y])
    np.testing.assert_allclose(np.asarray(H.map(200)(xy)).ravel(), world.elevation[r, c], atol=1e-8)
    np.testing.assert_allclose(np.asarray(E.map(200)(xy)).ravel(), world.edt_grid[r, c], atol=1e-8)
    # Between the centres, on the road where the UGV drives, the terrain spline stays
    # well inside the NLP's margin of the bilinear lookup.
    on = np.argwhere(world.edt_grid >= 5.0)
    pick = on[rng.integers(0, len(on), 2000)]
    px = world.origin[0] + (pick[:, 1] + rng.uniform(0, 1, 2000)) * world.cell_size
    py = world.origin[1] + (pick[:, 0] + rng.uniform(0, 1, 2000)) * world.cell_size
    spline = np.asarray(H.map(2000)(np.vstack([px, py]))).ravel()
    assert np.abs(spline - world.height(px, py)).max() < nlp.NLP_MARGINS.band


def test_nofly_constraints_are_conservative():
    """Points that satisfy the NLP's no-fly constraint are at least the margin outside
    the exact polygons, for circular zones (the circle through the vertices) and for any
    other polygon (the spline of its exact distance)."""
    rng = np.random.default_rng(11)
    square = np.array([[60.0, 60.0], [110.0, 60.0], [110.0, 90.0], [60.0, 90.0]])
    zones = [circle(140.0, 120.0, 25.0), square]
    world = World(np.zeros((90, 100)), np.ones((90, 100), bool), 2.0, (0.0, 0.0), zones)
    circles, others = nlp.nofly_circles(world)
    assert len(circles) == 1 and len(others) == 1
    sc = Scenario.from_points((10.0, 10.0, 20.0), (20.0, 10.0, 20.0), N=5, heading_uav=0.0,
                              heading_ugv=0.0)
    T = nlp.Transcription(world, sc)
    K = 3000
    P, Q = ca.MX.sym("P", 3, K), ca.MX.sym("Q", 2, K)
    geometry = ca.Function("geometry", [P, Q], [T._geometry_at(P, Q, K)[0]])
    lb, _ = T._geometry_bounds()
    pts = rng.uniform([0, 0], [198, 178], size=(K, 2))
    uav = np.vstack([pts.T, np.full(K, 20.0)])
    vals = np.asarray(geometry(uav, np.zeros((2, K))))
    nofly_rows = slice(4, None)            # after height, clearances and link
    ok = np.all(vals[nofly_rows] >= lb[nofly_rows, None], axis=0)
    assert ok.sum() > 1000 and (~ok).sum() > 100
    exact = signed_distance(pts, world.nofly, world.in_nofly(pts[:, 0], pts[:, 1]))
    assert exact[ok].min() >= nlp.NLP_MARGINS.nofly - 1e-9


# ---------------------------------------------------------------------- end to end

@pytest.fixture(scope="module")
def valley():
    return valley_world()


def valley_world():
    """A 24 m road along x through a valley, a circular no-fly zone beside it."""
    rows, cols = 50, 160
    y = np.arange(rows)[:, None] * 2.0
    x = np.arange(cols)[None, :] * 2.0
    off = np.abs(y - _centre(x))
    road = off <= 12.0
    elev = np.where(road, 0.0, 0.03 * (off - 12.0) ** 2)
    return World(elev, road, 2.0, (0.0, 0.0), [circle(160.0, 78.0, 12.0)])


def _centre(x):
    return 50.0 + 8.0 * np.sin(x / 60.0)


def _valley_scenario():
    return Scenario.from_points((20.0, _centre(20.0), 20.0), (290.0, _centre(290.0), 20.0),
                                N=60, name="valley")


def test_ipopt_plans_a_verified_plan_cheaper_than_its_start(valley):
    res = agplan.plan(_valley_scenario(), valley, planner="ipopt", progress=False, smooth=False,
                      options={"max_iter": 60})
    assert res.status == "solved"
    assert res.feasible, res.violations
    h = res.history
    assert res.objective["F"] == pytest.approx(h[-1], rel=1e-9)
    assert h[-1] < 0.9 * h[0]          # h[0]: the guided plan it started from
    assert res.extra["returned"] != "warm start"
    assert res.metrics["goal_deviation_ugv_m"] < 1e-4
    assert res.settings["hessian"] == "limited-memory"


@pytest.mark.slow
def test_polish_keeps_only_a_verified_cheaper_plan(valley):
    sc = _valley_scenario()
    base = agplan.plan(sc, valley, particles=10, iterations=3, seed=1, progress=False, smooth=False)
    res = agplan.plan(sc, valley, particles=10, iterations=3, seed=1, progress=False, smooth=False,
                      polish=True, polish_time_limit_s=4.0)
    pol = res.extra["polish"]
    assert pol["F_before"] == pytest.approx(base.objective["F"], rel=1e-12)
    assert pol["accepted"], pol["reason"]
    assert res.feasible and res.objective["F"] == pytest.approx(pol["F_after"], rel=1e-12)
    assert pol["F_after"] < pol["F_before"]
    assert res.runtime_s["polish"] <= 4.0 + 2.0
    assert res.settings["polish"] is True
    smoothed = agplan.plan(sc, valley, particles=10, iterations=3, seed=1, progress=False,
                           polish=True, polish_time_limit_s=4.0)
    assert smoothed.extra["polish"]["accepted"]
    assert smoothed.smoothing["outcome"] == "off" and "polished" in smoothed.smoothing["reason"]


def test_solve_stops_on_cancel_and_on_time(valley):
    sc = guided.resolve_headings(valley, _valley_scenario())
    T = nlp.Transcription(valley, sc)
    g = guided.guided_plan(valley, sc)
    r = _core.simulate(planners.core_world(valley), planners.core_scenario(sc), g.controls)
    w0 = T.pack(nlp.states_from_core(r["uav"], r["ugv"]), r["controls"])
    out = T.solve(w0, cancelled=lambda: True)
    assert out.status == "interrupted" and len(out.objective) == 1
    out = T.solve(w0, time_limit_s=1e-6)
    assert out.status == "timeout" and len(out.objective) <= 2


def test_ctrl_c_interrupts_ipopt(valley, monkeypatch):
    """SIGINT during the solve (sent from the iteration hook, so deterministically
    mid-run) ends IPOPT with status interrupted and still returns a plan."""
    solve = nlp.Transcription.solve

    def solve_with_ctrl_c(self, w0, **kw):
        inner = kw.get("on_iteration")

        def hook(k, w):
            if inner is not None:
                inner(k, w)
            if k == 3:
                os.kill(os.getpid(), signal.SIGINT)
        kw["on_iteration"] = hook
        return solve(self, w0, **kw)

    monkeypatch.setattr(nlp.Transcription, "solve", solve_with_ctrl_c)
    # The handler before the run, restored after it (default_int_handler, or SIG_IGN when
    # the test runner itself was started in the background).
    before = signal.getsignal(signal.SIGINT)
    res = agplan.plan(_valley_scenario(), valley, planner="ipopt", progress=False, smooth=False)
    assert res.status == "interrupted"
    assert res.settings["iterations_run"] <= 5
    assert signal.getsignal(signal.SIGINT) is before


def test_bad_options_name_the_field(valley):
    with pytest.raises(ValueError, match="max_iter"):
        agplan.plan(_valley_scenario(), valley, planner="ipopt", options={"max_iter": -1})
    with pytest.raises(ValueError, match="hessian_thing"):
        agplan.plan(_valley_scenario(), valley, planner="ipopt", options={"hessian_thing": 1})
    with pytest.raises(ValueError, match="polish_time_limit_s"):
        agplan.plan(_valley_scenario(), valley, polish=True, polish_time_limit_s=0.0)
    assert math.isfinite(ipopt.DEFAULT_POLISH_TIME_S)


@pytest.mark.parametrize("key, value, message", [
    ("max_iter", -1, "max_iter must be an integer >= 0, got -1"),
    ("max_iter", 2.5, "max_iter must be an integer, got 2.5"),
    ("tol", float("nan"), "tol must be finite, got nan"),
    ("stall_rtol", 0.0, "stall_rtol must be a number > 0, got 0.0"),
    ("retime", 2, "retime must be an integer in [0, 1], got 2"),
])
def test_ipopt_options_refuse_bad_values_naming_key_and_value(key, value, message):
    with pytest.raises(ValueError) as e:
        planners.apply_options("ipopt", {key: value}, ipopt.IpoptOptions(), ipopt.OPTIONS)
    assert str(e.value) == f"ipopt option {message}"
