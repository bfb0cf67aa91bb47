"""APSO: segments along the A* road, each with its route's horizon and (by default) the
tracker encoding; the paper's per-step encoding as an option."""
import numpy as np
import pytest

import agplan
from agplan import planners

pytestmark = pytest.mark.skipif("apso" not in planners.names(), reason="built without A*")


@pytest.mark.slow
def test_tracker_segments_give_a_feasible_plan_on_experiment_1(world):
    res = agplan.plan(agplan.experiment(1), world, planner="apso", seed=1, particles=30,
                      iterations=30, progress=False)
    assert res.status == "solved"
    assert res.feasible, res.violations[:3]
    st = res.settings
    assert st["encoding"] == "tracker"
    assert sum(st["segment_steps"]) == res.scenario.N
    # each segment gets at least the time its route's speed profile needs, when N allows
    if sum(st["tracking_steps"]) <= res.scenario.N:
        assert all(n >= m for n, m in zip(st["segment_steps"], st["tracking_steps"]))
    for seg in res.extra["apso"]["segments"]:
        assert seg["miss_ugv_m"] < 1e-3 and seg["miss_uav_m"] < 1e-3
    assert np.all(np.diff(res.history) <= 0)


@pytest.mark.slow
def test_per_step_encoding_is_an_option(world):
    res = agplan.plan(agplan.experiment(1), world, planner="apso", seed=1, particles=12,
                      iterations=3, progress=False, options={"encoding": "controls"})
    assert res.settings["encoding"] == "controls"
    assert res.status in {"solved", "timeout"}
    assert res.controls.shape == (res.scenario.N, 5)


@pytest.mark.parametrize("options,field", [({"encoding": "knots"}, "encoding"),
                                           ({"knots": 0}, "knots"),
                                           ({"bogus": 1}, "bogus")])
def test_bad_segment_option_is_named(world, options, field):
    with pytest.raises(ValueError, match=field):
        agplan.plan(agplan.experiment(1), world, planner="apso", seed=1, particles=12,
                    iterations=3, progress=False, options=options)
