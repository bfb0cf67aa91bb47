"""The tracker encoding (docs/tracker.md): the route, the closed-loop tracker in the core
and the swarm that searches its knots."""
import numpy as np
import pytest

import agplan
from agplan import _core
from agplan.model.bridge import core_margins, core_scenario, core_world
from agplan.planners.guided import resolve_headings
from agplan.planners.route import build_route, core_route
from agplan.scenario import Margins, Scenario, experiment


@pytest.fixture(scope="module")
def exp1(world):
    return resolve_headings(world, experiment(1))


@pytest.fixture(scope="module")
def route1(world, exp1):
    return build_route(world, exp1)


def _box(cfg, sc):
    lo, hi = _core.tracker_box(cfg, core_scenario(sc).limits, core_margins(Margins()))
    return np.asarray(lo), np.asarray(hi)


def test_route_follows_the_road_and_keeps_its_clearance(world, exp1, route1):
    r = route1
    assert r.xy[0] == pytest.approx(exp1.start_ugv[:2]) and r.xy[-1] == pytest.approx(exp1.goal_ugv[:2])
    step = np.hypot(*np.diff(r.xy, axis=0).T)
    assert step.max() < 1.2 * r.ds and abs(r.length - step.sum()) < 0.05 * r.length
    assert np.allclose(np.hypot(r.tx, r.ty), 1.0)
    # Every point within the free widths keeps the UGV's clearance.
    n = np.column_stack([-r.ty, r.tx])
    for side, w in ((1.0, r.width_left), (-1.0, r.width_right)):
        p = r.xy + side * w[:, None] * n
        assert (world.clearance(p[:, 0], p[:, 1]) >= exp1.limits.ugv_clearance_m).all()
    assert (r.v_limit > 0).all() and (r.v_limit <= exp1.limits.ugv_v_max).all()


def test_random_knots_give_exact_consistent_rollouts(world, exp1, route1, rng):
    """Any knots in the box: the tracker's controls reproduce its states through simulate,
    within the control box, and plans that arrive do so exactly."""
    cfg = _core.TrackerConfig()
    lo, hi = _box(cfg, exp1)
    cw, csc, cr = core_world(world), core_scenario(exp1), core_route(route1)
    box = np.asarray(_core.Limits.control_box(csc.limits)) if hasattr(_core.Limits, "control_box") else None
    arrived = 0
    for _ in range(12):
        kn = lo + rng.uniform(size=(cfg.knots, 5)) * (hi - lo)
        kn[:, 0] = rng.uniform(0.6, 1.2)  # speeds the road can take
        out = _core.simulate_tracker(cw, csc, cr, cfg, kn)
        again = _core.simulate(cw, csc, out["controls"])
        np.testing.assert_array_equal(again["uav"], out["uav"])
        np.testing.assert_array_equal(again["ugv"], out["ugv"])
        if box is not None:
            assert (np.abs(out["controls"]) <= box + 1e-12).all()
        t = out["terms"]
        if t["punish_ugv"] < 1e7 * 1e-3 and t["punish_uav"] < 1e7 * 1e-3:
            arrived += 1
            assert t["punish_ugv"] < 1e-3 and t["punish_uav"] < 1e-3  # to rounding, not mm
    assert arrived >= 8


def test_knots_shape_and_route_are_checked(world, exp1, route1):
    cfg = _core.TrackerConfig()
    with pytest.raises(ValueError, match="knots must be K x 5"):
        _core.simulate_tracker(core_world(world), core_scenario(exp1), core_route(route1), cfg,
                               np.zeros((3, 5)))
    bad = core_route(route1)
    bad.ds = -1.0
    with pytest.raises(ValueError, match="route.ds"):
        bad.validate()
    cfg.knots = 1
    with pytest.raises(ValueError, match="knots"):
        cfg.validate()


@pytest.mark.parametrize("planner", ["aiwpso", "pso"])
def test_swarm_improves_on_its_seed_and_reports_the_exact_history(world, planner):
    res = agplan.plan(experiment(1), world, planner=planner, particles=64, iterations=40,
                      seed=4, progress=False, smooth=False)
    h = np.asarray(res.history)
    assert res.feasible, [str(v) for v in res.violations]
    assert h[-1] < h[0]                               # it moves
    assert (np.diff(h) <= 0).all()                    # an incumbent never gets worse
    assert res.settings["encoding"] == "tracker" and len(res.extra["knots"]) == 16
    assert res.objective["punish_ugv"] < 1e-3 and res.objective["punish_uav"] < 1e-3
    assert res.objective["F"] <= h[0]


def test_seeds_differ_and_repeat(world):
    a = agplan.plan(experiment(2), world, particles=48, iterations=20, seed=1, progress=False, smooth=False)
    b = agplan.plan(experiment(2), world, particles=48, iterations=20, seed=1, progress=False, smooth=False, threads=1)
    c = agplan.plan(experiment(2), world, particles=48, iterations=20, seed=2, progress=False, smooth=False)
    np.testing.assert_array_equal(a.controls, b.controls)   # 1 or 2 threads, same bits
    assert a.objective["F"] != c.objective["F"]


def test_other_road_points(world):
    sc = Scenario.from_points((742.0, 60.0, 18.0), (630.0, 946.0, 18.0))
    res = agplan.plan(sc, world, particles=48, iterations=30, seed=3, progress=False, smooth=False)
    assert res.feasible, [str(v) for v in res.violations]


def test_bad_encoding_is_named(world):
    with pytest.raises(ValueError, match="encoding"):
        agplan.plan(experiment(1), world, particles=8, iterations=1, seed=1,
                    options={"encoding": "knots"})



def test_fast_tracker_rollout_agrees_with_the_exact_one(world, rng):
    """The swarm ranks plans by its float tracker rollout: on plans that arrive clean, it
    must agree with the double one it is re-simulated in, on every experiment."""
    from agplan.planners.swarm import centreline_knots
    cfg, cm, cw = _core.TrackerConfig(), core_margins(Margins()), core_world(world)
    for exp in (1, 2, 3, 4):
        sc = resolve_headings(world, experiment(exp))
        csc, cr = core_scenario(sc), core_route(build_route(world, sc))
        lo, hi = _box(cfg, sc)
        sets = [centreline_knots(cfg, sc, Margins(), s) for s in (0.8, 1.0, 1.2)]
        sets += [np.clip(sets[1] + rng.normal(0, 0.03, sets[1].shape) * (hi - lo), lo, hi)
                 for _ in range(5)]
        fast = _core.evaluate_tracker_fast(cw, csc, cr, cfg, np.vstack(sets), cm)
        assert len(fast) == len(sets)
        clean = 0
        for kn, f in zip(sets, fast):
            t = _core.simulate_tracker(cw, csc, cr, cfg, kn, cm)["optimiser_terms"]
            if t["punish_constraints"] == 0 and t["punish_ugv"] + t["punish_uav"] < 1e-3:
                clean += 1
                assert f == pytest.approx(t["F"], rel=1e-3)
        assert clean >= 3
    with pytest.raises(ValueError, match="knots"):
        _core.evaluate_tracker_fast(cw, csc, cr, cfg, np.zeros((cfg.knots + 1, 5)), cm)


@pytest.mark.slow
def test_default_plan_returns_a_feasible_candidate_when_the_best_break_a_constraint(world):
    """Experiment 4, seed 2: every one of the swarm's 17 best candidates dips under the
    UGV's clearance between two steps (the swarm's margins judge the states); the planner
    looks further down its personal bests and returns one the verifier accepts."""
    res = agplan.plan(experiment(4), world, seed=2, progress=False, smooth=False)
    assert res.feasible, res.violations


def test_a_built_in_worlds_route_is_kept_on_disk_and_read_back_whole(world, exp1, route1,
                                                                       tmp_path, monkeypatch):
    # The same route, array for array, whether built or read back from the cache folder;
    # another scenario is another file; a damaged file is built again; a world of the
    # user's (a DEM's) is not kept.
    from dataclasses import fields, replace
    from agplan.planners import route as route_module
    monkeypatch.setenv("AGPLAN_CACHE_DIR", str(tmp_path))
    assert world.source["kind"] == "builtin"
    built = route_module.stored_build_route(world, exp1)
    (stored,) = (tmp_path / "routes").glob("*.npz")

    def refuse(*a, **k):
        raise AssertionError("built again instead of read back")
    monkeypatch.setattr(route_module, "build_route", refuse)
    read = route_module.stored_build_route(world, exp1)
    for f in fields(route1):
        np.testing.assert_array_equal(getattr(read, f.name), getattr(route1, f.name))
        np.testing.assert_array_equal(getattr(built, f.name), getattr(route1, f.name))
    monkeypatch.undo()
    monkeypatch.setenv("AGPLAN_CACHE_DIR", str(tmp_path))
    other = replace(exp1, limits=replace(exp1.limits, ugv_a_max=exp1.limits.ugv_a_max * 0.9))
    route_module.stored_build_route(world, other)
    assert len(list((tmp_path / "routes").glob("*.npz"))) == 2
    stored.write_bytes(b"damaged")
    again = route_module.stored_build_route(world, exp1)
    np.testing.assert_array_equal(again.x, route1.x)
    user = type(world)(world.elevation, world.drivable, world.cell_size, world.origin, world.nofly)
    user.source = {"kind": "user"}
    assert route_module._stored_route_path(user, exp1) is None
