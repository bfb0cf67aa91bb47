"""agplan.plan end to end at small budgets: feasibility is the verifier's verdict."""
import math
import time

import numpy as np
import pytest

import agplan
from agplan.scenario import Limits, Scenario, Weights, experiment

SMALL = dict(particles=40, iterations=15)


@pytest.mark.slow
def test_guided_plan_is_feasible_and_reaches_the_goal(world):
    res = agplan.plan(experiment(1), world, seed=3, **SMALL)
    assert res.status == "solved"
    assert res.feasible, [str(v) for v in res.violations]
    assert res.metrics["goal_deviation_ugv_m"] < 1.0
    assert res.metrics["goal_deviation_uav_m"] < 1.0
    assert res.uav.shape == (501, 7) and res.ugv.shape == (501, 5) and res.controls.shape == (500, 5)
    assert np.all(np.diff(res.history) <= 0)
    # The reported objective is the exact re-simulation without the optimiser's margins:
    # never above what the optimiser saw with them.
    assert res.objective["F"] <= res.history[-1] * (1 + 1e-4)
    assert res.objective["punish_constraints"] == 0.0   # accepted: charged nothing
    assert res.objective["F_plain_sum"] == pytest.approx(sum(
        res.objective[k] for k in ("F_UAV_H", "F_UAV_E", "F_UAV_D", "F_UGV_E", "F_UGV_D")))


@pytest.mark.slow
def test_same_seed_same_result_on_one_and_two_threads(world):
    a = agplan.plan(experiment(2), world, seed=11, threads=1, **SMALL)
    b = agplan.plan(experiment(2), world, seed=11, threads=2, **SMALL)
    np.testing.assert_array_equal(a.controls, b.controls)
    np.testing.assert_array_equal(a.history, b.history)


@pytest.mark.slow
def test_unseeded_run_records_its_seed(world):
    res = agplan.plan(experiment(1), world, particles=8, iterations=2)
    again = agplan.plan(experiment(1), world, particles=8, iterations=2, seed=res.seed)
    np.testing.assert_array_equal(res.controls, again.controls)


def test_zero_time_budget_returns_promptly_with_status(world):
    t = time.perf_counter()
    res = agplan.plan(experiment(1), world, seed=1, particles=40, iterations=1000, time_limit_s=0.0)
    assert time.perf_counter() - t < 30
    assert res.status == "timeout"
    assert res.settings["iterations_run"] == 0


def test_papers_random_initialisation_is_reported_infeasible(world):
    # The paper's set-up: per-step controls from a uniform random swarm.
    res = agplan.plan(experiment(1), world, seed=5, init="random",
                      options={"encoding": "controls"}, **SMALL)
    assert res.status == "solved"
    assert not res.feasible
    codes = {v.constraint for v in res.violations}
    assert "ugv_goal" in codes or "uav_goal" in codes


@pytest.mark.slow
def test_other_road_points(world):
    # Two road points that are not an experiment's: from Experiment 2's start to
    # Experiment 4's goal.
    sc = Scenario.from_points((742.0, 60.0, 18.0), (630.0, 946.0, 18.0))
    res = agplan.plan(sc, world, seed=2, **SMALL)
    assert res.feasible, [str(v) for v in res.violations]


BAD = [
    (dict(start_uav=(-50.0, 75.0, 15.0)), "start_uav"),
    (dict(goal_ugv=(875.0, 5000.0)), "goal_ugv"),
    (dict(start_uav=(515.0, float("nan"), 15.0)), "start_uav"),
    (dict(goal_uav=(875.0, 1092.0, float("inf"))), "goal_uav"),
    (dict(start_ugv=(300.0, 300.0), start_uav=(300.0, 300.0, 200.0)), "start_ugv"),
    (dict(start_uav=(515.0, 75.0, 5.0)), "start_uav"),
    (dict(start_uav=(515.0, 75.0, 60.0)), "start_uav"),
    (dict(start_uav=(600.0, 75.0, 15.0)), "start separation"),
    (dict(weights=Weights(0.2, 0.2, 0.3, 0.2, 0.3)), "sum"),
    (dict(weights=Weights(-0.1, 0.2, 0.3, 0.3, 0.3)), "weights.b1"),
    (dict(N=0), "N"),
    (dict(dt=0.0), "dt"),
    (dict(dt=float("nan")), "dt"),
    (dict(limits=Limits(link_max_m=-1.0)), "link_max_m"),
    (dict(speed_uav=-1.0), "speed_uav"),
    (dict(speed_ugv=50.0), "speed_ugv"),
    (dict(pitch_uav=0.9), "pitch_uav"),
    (dict(steer_ugv=float("nan")), "steer_ugv"),
]


@pytest.mark.parametrize("change,field", BAD, ids=[f for _, f in BAD])
def test_bad_input_names_the_field(world, change, field):
    sc = experiment(1).with_(**change)
    with pytest.raises(ValueError, match=field):
        agplan.plan(sc, world, seed=1, particles=4, iterations=1)


def test_uav_in_nofly_zone_is_rejected(world):
    zone = np.asarray(world.nofly[0])
    cx, cy = zone.mean(axis=0)
    sc = experiment(1).with_(goal_uav=(float(cx), float(cy), 20.0))
    with pytest.raises(ValueError, match="no-fly"):
        agplan.plan(sc, world, seed=1, particles=4, iterations=1)


@pytest.mark.parametrize("kw,field", [(dict(particles=1), "particles"), (dict(iterations=0), "iterations"),
                                      (dict(planner="astar"), "planner"), (dict(init="zero"), "init"),
                                      (dict(seed=-3), "seed"),
                                      (dict(margins=agplan.Margins(nofly=float("nan"))), "margins.nofly"),
                                      (dict(time_limit_s="abc"), "time_limit_s"),
                                      (dict(threads=True), "threads")])
def test_bad_settings_name_the_field(world, kw, field):
    args = dict(particles=4, iterations=1, seed=1)
    args.update(kw)
    with pytest.raises(ValueError, match=field):
        agplan.plan(experiment(1), world, **args)


@pytest.mark.parametrize("margins", [0, {"band": 1.0}, "tight"])
def test_margins_that_are_not_margins_are_named_with_the_value(world, margins):
    # 0 was taken for "no margins given" and planned with the defaults.
    with pytest.raises(ValueError) as e:
        agplan.plan(experiment(1), world, seed=1, particles=4, iterations=1, margins=margins)
    assert "margins must be an agplan.Margins" in str(e.value)
    assert f"got {margins!r}" in str(e.value)


def test_initial_state_round_trips_through_result_files():
    from agplan.report.results import scenario_from_dict, scenario_to_dict
    sc = experiment(1).with_(speed_uav=3.0, pitch_uav=0.1, speed_ugv=4.0, steer_ugv=-0.2)
    assert scenario_from_dict(scenario_to_dict(sc)) == sc
    old = scenario_to_dict(experiment(1))
    for k in ("speed_uav", "pitch_uav", "speed_ugv", "steer_ugv"):
        del old[k]  # files written before these fields existed read as starting at rest
    assert scenario_from_dict(old).speed_ugv == 0.0


@pytest.mark.parametrize("edit, words", [
    (lambda d: d.update(N=0), ["scenario.N", ">= 1", "got 0"]),
    (lambda d: d.update(N=2.5), ["scenario.N", "an integer", "2.5"]),
    (lambda d: d.update(dt="0.1"), ["scenario.dt", "a number", "'0.1'"]),
    (lambda d: d.update(heading_uav=True), ["scenario.heading_uav", "a number or null", "True"]),
    (lambda d: d["start_ugv"].__setitem__(1, "y"), ["scenario.start_ugv[1]", "'y'"]),
    (lambda d: d["limits"].update(h_max_m=[3]), ["scenario.limits.h_max_m", "[3]"]),
    (lambda d: d.update(speed_uav={}), ["scenario.speed_uav", "{}"]),
])
def test_a_damaged_scenario_in_a_result_names_the_key_and_the_value(edit, words):
    from agplan.report.results import scenario_from_dict, scenario_to_dict
    d = scenario_to_dict(experiment(1))
    edit(d)
    with pytest.raises(ValueError) as e:
        scenario_from_dict(d)
    for w in ["result.json"] + words:
        assert w in str(e.value), (w, str(e.value))


def test_angle_limits_must_stay_below_a_right_angle():
    from agplan.scenario import Limits
    with pytest.raises(ValueError, match="uav_pitch_max"):
        Limits(uav_pitch_max=2.0).validate()


@pytest.mark.parametrize("pool", ["shared", "adaptive"])
def test_same_bits_whether_the_pool_shares_passes_or_not(world, monkeypatch, pool):
    # 96 particles are three blocks per pass, so the second thread takes real work (the
    # pool's adaptive mode may also run passes alone); the bits must not move.
    monkeypatch.setenv("AGPLAN_POOL", pool)
    kw = dict(particles=96, iterations=12, seed=5, smooth=False)
    a = agplan.plan(experiment(1), world, threads=1, **kw)
    b = agplan.plan(experiment(1), world, threads=2, **kw)
    np.testing.assert_array_equal(a.controls, b.controls)
    np.testing.assert_array_equal(a.history, b.history)
    assert b.extra["threads"]["used"] == 2
    if pool == "shared":
        assert b.extra["threads"]["solo_passes"] == 0


@pytest.mark.parametrize("cell", ["two", True, None])
def test_a_damaged_cell_size_in_a_result_names_the_key_and_the_value(cell):
    from agplan.io.results import load_world_for
    with pytest.raises(ValueError) as e:
        load_world_for({"world": {"kind": "builtin", "name": "paper", "cell_size": cell}})
    assert "result.json: world.cell_size must be a number" in str(e.value)
    assert f"got {cell!r}" in str(e.value)
