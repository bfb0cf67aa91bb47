"""The contract every registered planner keeps (cf. OMPL's PlannerTest): repeatable with a
seed, prompt on a tiny budget, honest on a world where the goal is cut off, and a best-cost
history that never increases and ends at the returned plan's cost. New planners join by
registering themselves; CONTRACT (and HISTORY_END) let a planner registered elsewhere run
the same checks."""
import time

import numpy as np
import pytest

import agplan
from agplan import planners
from agplan.scenario import Scenario, experiment

TINY = dict(particles=12, iterations=3, progress=False)
# Planners whose budget is not particles x iterations get a small sample budget instead, so
# that they stop on a count (repeatable) rather than on the clock.
TINY_OPTIONS = {"rrtstar": {"iterations": 8000},
                "ipopt": {"max_iter": 5}}


def tiny(name):
    return dict(TINY, options=TINY_OPTIONS.get(name))


def _cut_scenario():
    # Headings given: the road graph is never asked for a path that does not exist.
    return Scenario.from_points((20.0, 40.0, 20.0), (270.0, 40.0, 20.0), N=80,
                                heading_uav=0.0, heading_ugv=0.0)


# The contract, one function per promise; a planner defined elsewhere (tests/
# test_tiny_planner.py) runs the same functions. Each takes the planner's name and the
# world it needs.

def assert_penalty_is_the_verifiers_verdict(res):
    """Raw and returned plans alike: a constraint penalty exactly when the verifier finds a
    violation (goal misses aside: the terminal terms charge those)."""
    for objective, violations in ((res.objective, res.violations),
                                  (res.raw["objective"], res.raw["violations"])):
        codes = {v.constraint for v in violations} - {"uav_goal", "ugv_goal", "no_plan"}
        assert (objective["punish_constraints"] == 0.0) == (not codes), (objective, codes)


def check_same_seed_same_result(name, world):
    a = agplan.plan(experiment(1), world, planner=name, seed=3, **tiny(name))
    b = agplan.plan(experiment(1), world, planner=name, seed=3, **tiny(name))
    assert a.status == b.status
    assert a.status != "no_solution", "a plan to compare, not two failures"
    np.testing.assert_array_equal(a.controls, b.controls)
    np.testing.assert_array_equal(a.uav, b.uav)
    np.testing.assert_array_equal(a.ugv, b.ugv)


def _exact_f(res, world) -> float:
    return res.raw["objective"]["F"]


# What a planner's history ends at, when it is not the returned (raw) plan's exact F: the
# planner's own measure of the plan it returns. A planner registered elsewhere adds its own.
HISTORY_END = {
    "apso": lambda res, world: sum(s["best_cost"] for s in res.extra["apso"]["segments"]),
    "rrtstar": lambda res, world: res.extra["ugv_path_length_m"],
}


def check_history_ends_at_the_returned_plans_cost(name, world):
    """The best-cost history is finite, never increases, and its last entry is the cost of
    the plan returned (not of some other plan the search saw, nor a stale value)."""
    res = agplan.plan(experiment(1), world, planner=name, seed=3, **tiny(name))
    assert res.status != "no_solution", "a plan whose cost to compare"
    h = np.asarray(res.history, dtype=float)
    assert h.size >= 1 and np.all(np.isfinite(h)), h
    assert np.all(np.diff(h) <= 0), h
    want = HISTORY_END.get(name, _exact_f)(res, world)
    assert h[-1] == pytest.approx(want, rel=1e-9), (h[-1], want)
    assert_penalty_is_the_verifiers_verdict(res)


def check_tiny_time_budget_returns_promptly_with_a_status(name, world):
    # CPU seconds of this process, not wall time: a busy machine stretches the wall clock
    # (16 s once at a load of 15) but not the work done after the budget ran out.
    t = time.process_time()
    res = agplan.plan(experiment(1), world, planner=name, seed=1, particles=40,
                      iterations=100000, time_limit_s=0.01, progress=False)
    assert time.process_time() - t < 10
    assert res.status in {"timeout", "no_solution"}
    if res.status == "timeout":
        assert res.uav.shape == (experiment(1).N + 1, 7)


def check_goal_cut_off_is_never_claimed_feasible(name, cut_world):
    res = agplan.plan(_cut_scenario(), cut_world, planner=name, seed=2, **tiny(name))
    assert res.status in {"no_solution", "solved", "timeout"}
    assert not res.feasible
    assert res.violations
    assert_penalty_is_the_verifiers_verdict(res)
    if res.status == "no_solution":
        assert any(v.constraint == "no_plan" for v in res.violations)


def check_controls_reproduce_states(name, world):
    """The returned controls, integrated from the scenario's start state with the model's
    Euler step, give the returned states (raw and returned plans alike)."""
    from agplan import _core
    from agplan.planners import core_scenario, core_world
    res = agplan.plan(experiment(1), world, planner=name, seed=4, **tiny(name))
    assert res.status != "no_solution", "a plan to integrate"
    for plan in ({"controls": res.controls, "uav": res.uav, "ugv": res.ugv}, res.raw):
        sim = _core.simulate(core_world(world), core_scenario(res.scenario),
                             np.asarray(plan["controls"]), _core.Margins.zero())
        np.testing.assert_allclose(sim["uav"], plan["uav"], rtol=0, atol=1e-6)
        np.testing.assert_allclose(sim["ugv"], plan["ugv"], rtol=0, atol=1e-6)


# (check, the fixture that gives its world)
CONTRACT = [(check_same_seed_same_result, "world"),
            (check_history_ends_at_the_returned_plans_cost, "world"),
            (check_tiny_time_budget_returns_promptly_with_a_status, "world"),
            (check_controls_reproduce_states, "world"),
            (check_goal_cut_off_is_never_claimed_feasible, "cut_world")]


# Marked slow (left out of make test-fast): the planners whose tiny budget still takes
# seconds, and the check that plans twice.
SLOW_PLANNERS = ("rrtstar", "ipopt")
SLOW_CHECKS = (check_same_seed_same_result,)


def _slow_if(slow: bool):
    return (pytest.mark.slow,) if slow else ()


@pytest.mark.parametrize("check,world_fixture", [
    pytest.param(c, w, id=c.__name__[6:], marks=_slow_if(c in SLOW_CHECKS)) for c, w in CONTRACT])
@pytest.mark.parametrize("name", [
    pytest.param(n, marks=_slow_if(n in SLOW_PLANNERS)) for n in planners.names()])
def test_contract(request, name, check, world_fixture):
    check(name, request.getfixturevalue(world_fixture))


def test_apso_reports_no_solution_when_the_road_is_cut(cut_world):
    if "apso" not in planners.names():
        pytest.skip("APSO not built")
    res = agplan.plan(_cut_scenario(), cut_world, planner="apso", seed=2, **TINY)
    assert res.status == "no_solution"
    assert "A*" in res.message


@pytest.mark.parametrize("options,field", [({"min_steps": 0}, "min_steps"),
                                           ({"key_spacing_m": 0}, "key_spacing_m"),
                                           ({"turn_deg": "x"}, "turn_deg"),
                                           ({"astar_margin_m": float("nan")}, "astar_margin_m")])
def test_apso_bad_option_value_is_named(world, options, field):
    if "apso" not in planners.names():
        pytest.skip("APSO not built")
    with pytest.raises(ValueError, match=field):
        agplan.plan(experiment(1), world, planner="apso", seed=1, options=options, **TINY)
