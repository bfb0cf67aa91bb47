"""The RRT* baseline through plan(): honest result, reproducible per seed, options checked."""
import numpy as np
import pytest

import agplan
from agplan import planners

pytestmark = pytest.mark.skipif(not hasattr(agplan._core, "RrtStarPlanner"),
                                reason="built without OMPL")

# Enough samples for both trees to reach their goals on Experiment 1 with seed 3 (about
# 7 s), stopping on the count so that the run is repeatable.
FAST = {"iterations": 8000, "time_limit_s": 120.0}


def test_rrtstar_registered():
    assert "rrtstar" in planners.names()


def test_experiment1_reaches_goals_or_says_so():
    res = agplan.plan(agplan.experiment(1), planner="rrtstar", seed=3, time_limit_s=6.0,
                      options={"iterations": 100000})
    if res.status == "no_solution":
        assert any(v.constraint == "no_plan" for v in res.violations)
    else:
        assert res.metrics["goal_deviation_ugv_m"] <= 1.0
        assert res.metrics["goal_deviation_uav_m"] <= 1.0
        assert res.uav.shape == (501, 7) and res.ugv.shape == (501, 5)


def test_same_seed_same_path():
    sc = agplan.experiment(1)
    a = agplan.plan(sc, planner="rrtstar", seed=3, options=FAST)
    b = agplan.plan(sc, planner="rrtstar", seed=3, options=FAST)
    assert a.status == b.status == "solved"       # a path to compare, not two failures
    np.testing.assert_array_equal(a.ugv, b.ugv)
    np.testing.assert_array_equal(a.uav, b.uav)


@pytest.mark.parametrize("key,value", [("range", -1.0), ("goal_bias", 2.0), ("nonsense", 1)])
def test_bad_option_names_it(key, value):
    with pytest.raises(ValueError, match=key):
        agplan.plan(agplan.experiment(1), planner="rrtstar", seed=1, options={key: value})
