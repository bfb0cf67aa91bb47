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


@pytest.mark.parametrize("key, value, message", [
    ("turn_deg", "x", "turn_deg must be a number, got 'x'"),
    ("turn_deg", float("nan"), "turn_deg must be a number in (0, 180), got nan"),
    ("turn_deg", 180.5, "turn_deg must be a number in (0, 180), got 180.5"),
    ("key_spacing_m", float("inf"), "key_spacing_m must be finite, got inf"),
    ("min_gap_m", -1.5, "min_gap_m must be a number > 0, got -1.5"),
    ("min_steps", 2.5, "min_steps must be an integer, got 2.5"),
    ("min_steps", 0, "min_steps must be an integer >= 1, got 0"),
    ("astar_margin_m", float("nan"), "astar_margin_m must be finite, got nan"),
])
def test_apso_options_refuse_bad_values_naming_key_and_value(key, value, message):
    from agplan.planners.apso import OPTIONS, ApsoOptions
    with pytest.raises(ValueError) as e:
        planners.apply_options("apso", {key: value}, ApsoOptions(), OPTIONS)
    assert str(e.value) == f"apso option {message}"


def test_an_unknown_apso_option_is_refused_with_the_options_and_a_guess(world):
    with pytest.raises(ValueError) as e:
        agplan.plan(agplan.experiment(1), world, planner="apso", seed=1, particles=12,
                    iterations=3, progress=False, options={"turn_dg": 30})
    msg = str(e.value)
    assert msg.startswith("apso option turn_dg: unknown key (allowed: key_spacing_m, turn_deg,")
    assert "encoding" in msg and "knots" in msg and msg.endswith("; did you mean turn_deg?")
