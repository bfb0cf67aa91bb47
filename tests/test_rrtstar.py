"""The RRT* baseline through plan(): honest result, reproducible per seed, options checked."""
import numpy as np
import pytest

import agplan
from agplan import planners

pytestmark = pytest.mark.skipif(not hasattr(agplan._core, "RrtStarPlanner"),
                                reason="built without OMPL")

# Enough samples for the tree to reach the UGV's goal on Experiment 1 with seed 3,
# stopping on the count so that the run is repeatable.
FAST = {"iterations": 8000}


def test_rrtstar_registered():
    assert "rrtstar" in planners.names()


@pytest.mark.slow
def test_default_budget_gives_a_feasible_plan_of_bounded_controls():
    """Default options: a sample budget, so the run ends `solved`; the tracker lands on
    both goals and its controls are the plan."""
    res = agplan.plan(agplan.experiment(1), planner="rrtstar", seed=3, progress=False)
    assert res.status == "solved", res.message
    assert res.feasible, res.violations[:3]
    assert res.metrics["goal_deviation_ugv_m"] < 1e-6
    assert res.metrics["goal_deviation_uav_m"] < 1e-6
    assert res.settings["time_limit_s"] is None
    h = np.asarray(res.history)
    assert h.size >= 1 and np.all(np.diff(h) <= 0)
    # the history is the tree's path length, a few metres above the straight line at least
    straight = np.hypot(*np.subtract(res.scenario.goal_ugv[:2], res.scenario.start_ugv[:2]))
    assert h[-1] >= straight


def test_time_limit_cuts_the_tree_and_says_so():
    res = agplan.plan(agplan.experiment(1), planner="rrtstar", seed=3, time_limit_s=0.05,
                      progress=False, options={"iterations": 10**7})
    assert res.status in {"timeout", "no_solution"}
    assert not res.feasible or res.status == "timeout"


@pytest.mark.slow
def test_same_seed_same_path():
    sc = agplan.experiment(1)
    a = agplan.plan(sc, planner="rrtstar", seed=3, options=FAST)
    b = agplan.plan(sc, planner="rrtstar", seed=3, options=FAST)
    assert a.status == b.status == "solved"       # a path to compare, not two failures
    np.testing.assert_array_equal(a.ugv, b.ugv)
    np.testing.assert_array_equal(a.uav, b.uav)


@pytest.mark.parametrize("key,value", [("range", -1.0), ("goal_bias", 2.0), ("nonsense", 1),
                                       ("max_iterations", -1),
                                       ("speed_scale", 0.0), ("smooth_m", -1.0),
                                       ("smooth_m", "x"), ("smooth_m", float("nan")),
                                       ("speed_scale", True)])
def test_bad_option_names_it(key, value):
    with pytest.raises(ValueError, match=key) as e:
        agplan.plan(agplan.experiment(1), planner="rrtstar", seed=1, options={key: value})
    if key in ("speed_scale", "smooth_m"):     # checked in Python (fields), not the core
        assert f"got {value!r}" in str(e.value)
