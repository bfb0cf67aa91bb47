"""PCHIP smoothing (docs/model.md §6), objective_from_states and the energy metrics."""
import json
import math

import numpy as np
import pytest

import agplan
from agplan.model import reference
from agplan.planners.guided import guided_plan, resolve_headings
from agplan.scenario import Margins, experiment
from agplan.planners.smoothing import SmoothParams, smooth, states_from_positions
from agplan.check.verify import (EnergyModel, excess, metrics, uav_energy_j, uav_power_w,
                                 ugv_energy_j, verify)

CHEAP = dict(particles=20, iterations=5, seed=1)


@pytest.fixture(scope="module")
def exp1(world):
    return resolve_headings(world, experiment(1))


@pytest.fixture(scope="module")
def cheap_plan(world):
    # The paper's per-step encoding from the guided seeds: a pure-pursuit plan at moderate
    # speed, which PCHIP smoothing keeps smooth.
    return agplan.plan(experiment(1), world, options={"encoding": "controls"}, **CHEAP)


QUICK = dict(particles=60, iterations=40, seed=1)
HEADINGS = ("heading_change_ugv_rad", "heading_change_uav_rad")


@pytest.fixture(scope="module")
def default_plans(world):
    """The default planner's plans (tracker encoding) of Experiments 1-4 at a small budget."""
    return {n: agplan.plan(experiment(n), world, progress=False, **QUICK) for n in (1, 2, 3, 4)}


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_default_plans_are_smoothed_within_every_limit(world, default_plans, n):
    # The tracker's plans ride the lateral and bank limits: the path method smooths them
    # without breaking one, and never raises either vehicle's heading change.
    res = default_plans[n]
    assert res.raw["feasible"], [str(v) for v in res.raw["violations"]]
    assert res.smoothing["method"] == "path"
    assert res.smoothing["returned"] == "smoothed", res.smoothing
    assert verify(world, res.scenario, res.uav, res.ugv) == []
    assert res.feasible and res.violations == []
    assert not np.array_equal(res.uav, res.raw["uav"])   # something was smoothed
    for k in HEADINGS:
        assert res.metrics[k] <= res.raw["metrics"][k], (k, res.raw["metrics"][k], res.metrics[k])
    assert sum(res.metrics[k] for k in HEADINGS) < sum(res.raw["metrics"][k] for k in HEADINGS)
    # The objective and the metrics are those of the returned states.
    _, obj = reference.objective_from_states(world, res.scenario, res.uav, res.ugv, penalty=excess)
    assert obj["F"] == pytest.approx(res.objective["F"], rel=1e-9)
    assert res.metrics == dict(metrics(world, res.scenario, res.uav, res.ugv),
                               smoothing_outcome=res.smoothing["outcome"])


def test_path_smoothing_keeps_the_raw_timing(default_plans):
    # Every step covers the same fraction of the (shorter) smoothed path as of the raw one,
    # so speeds and accelerations are the raw ones scaled by one factor close to 1.
    from agplan.planners.smoothing import path_smooth
    raw = default_plans[1].raw["ugv"][:, :2]
    out, fade = path_smooth(raw, 20.0)
    step_raw = np.hypot(*np.diff(raw, axis=0).T)
    moving = step_raw > 1e-6
    # Chords of the smoothed polyline, not its arc: equal to the raw step times the length
    # ratio up to the curvature of the 0.5 m resampling.
    ratio = np.hypot(*np.diff(out, axis=0).T)[moving] / step_raw[moving]
    assert 0.99 < np.median(ratio) <= 1.0
    np.testing.assert_allclose(ratio, np.median(ratio), rtol=2e-3)
    np.testing.assert_array_equal(out[[0, -1]], raw[[0, -1]])
    assert fade[0] == 0.0 and fade[-1] == 0.0 and fade.max() == 1.0
    # A window of 0 m changes nothing.
    same, none = path_smooth(raw, 0.0)
    np.testing.assert_array_equal(same, raw)
    assert not none.any()


def test_path_smoothing_that_never_verifies_returns_the_raw_plan(world, default_plans):
    # A 400 m window cuts the road's bends and one try leaves no pull-back: the raw plan
    # comes back, feasible, and the result says so.
    res = default_plans[1]
    sc = res.scenario
    s = smooth(world, sc, res.raw["uav"], res.raw["ugv"],
               SmoothParams(path_window_m=400.0, t_max=0), encoding="tracker")
    assert s.method == "path" and s.outcome == "fallback_raw" and not s.smoothed
    assert "raw plan is returned" in s.reason and "1 tries" in s.reason
    np.testing.assert_array_equal(s.uav, res.raw["uav"])
    np.testing.assert_array_equal(s.ugv, res.raw["ugv"])
    # And through plan(): the fallback is reported, the raw plan returned.
    r2 = agplan.plan(experiment(1), world, progress=False, **QUICK,
                     smooth_params=SmoothParams(path_window_m=400.0, t_max=0))
    assert r2.smoothing["outcome"] == "fallback_raw" and r2.smoothing["returned"] == "raw"
    assert r2.metrics["smoothing_outcome"] == "fallback_raw"
    np.testing.assert_array_equal(r2.uav, r2.raw["uav"])
    assert r2.objective == r2.raw["objective"] and r2.feasible


def test_a_vehicle_whose_heading_change_would_rise_keeps_its_raw_path(world, default_plans,
                                                                     monkeypatch):
    # A smoothing that adds a gentle sideways weave (20 cm, 2 s) to the UAV's path (within
    # its limits, but more turning): the UAV keeps its raw path, the UGV's is still
    # smoothed, and the reason names the vehicle.
    from agplan.planners import smoothing as sm
    res = default_plans[2]
    raw_uav_xy, yaw = res.raw["uav"][:, :2], res.raw["uav"][:, 6]
    side = np.column_stack([-np.sin(yaw), np.cos(yaw)])
    real = sm.path_smooth

    def weaving(xy, window_m):
        out, fade = real(xy, window_m)
        if np.array_equal(xy, raw_uav_xy):
            out = out + 1.0 * np.sin(np.arange(len(xy)) * 2 * np.pi / 20)[:, None] * side
        return out, fade

    monkeypatch.setattr(sm, "path_smooth", weaving)
    s = smooth(world, res.scenario, res.raw["uav"], res.raw["ugv"], encoding="tracker")
    assert s.smoothed, s.reason
    assert "UAV kept its raw path" in s.reason
    np.testing.assert_allclose(s.uav[:, :3], res.raw["uav"][:, :3], atol=1e-9)
    assert not np.allclose(s.ugv[:, :2], res.raw["ugv"][:, :2], atol=1e-6)
    assert verify(world, res.scenario, s.uav, s.ugv) == []
    for k in HEADINGS:
        assert metrics(world, res.scenario, s.uav, s.ugv)[k] <= res.raw["metrics"][k]


def test_the_paper_encoding_keeps_pchip(world, cheap_plan):
    # "auto" is PCHIP for the per-step encoding (agplan reproduce's set-up) and for
    # planners that record no encoding; "path" only for the tracker's.
    from agplan.planners.smoothing import resolve_method
    assert cheap_plan.smoothing["method"] == "pchip"
    assert cheap_plan.settings["encoding"] == "controls"
    assert [resolve_method("auto", e) for e in ("tracker", "controls", None)] == ["path", "pchip", "pchip"]
    assert resolve_method("pchip", "tracker") == "pchip"


def test_guided_plan_is_smoothed_and_feasible(cheap_plan):
    res = cheap_plan
    assert res.smoothing["returned"] == "smoothed", res.smoothing
    assert res.smoothing["outcome"] in ("smoothed", "smoothed_after_projection")
    assert res.feasible and res.raw["feasible"], [str(v) for v in res.violations]
    assert res.metrics["smoothing_outcome"] == res.smoothing["outcome"]
    # The guided plan is already smooth (a pure-pursuit tracker): smoothing keeps it so.
    for k in ("heading_change_ugv_rad", "heading_change_uav_rad"):
        assert res.metrics[k] <= 1.05 * res.raw["metrics"][k]
    # The objective is that of the returned states.
    _, obj = reference.objective_from_states(agplan.paper_world(), res.scenario, res.uav, res.ugv,
                                             penalty=excess)
    assert obj["F"] == pytest.approx(res.objective["F"], rel=1e-12)


def _jittery(world, sc, c=0.05):
    """The guided plan with a period-4 sideways zigzag of c * (step length) on both
    vehicles while they cruise: an exact Euler plan within the paper's bounds whose
    heading jitters like a heuristic optimiser's (the paper's exact model, no lateral
    limits, since a jitter this fast turns at more than 6 m/s^2)."""
    gp = guided_plan(world, sc)
    P, Q = gp.uav[:, :3].copy(), gp.ugv[:, :2].copy()
    pattern = np.resize([0.0, 1.0, 0.0, -1.0], len(P))
    for X, v, yaw in ((P, gp.uav[:, 3], gp.uav[:, 6]), (Q, gp.ugv[:, 2], gp.ugv[:, 3])):
        amp = np.where(v > 15.0, c * v * sc.dt, 0.0) * pattern
        X[:, 0] -= amp * np.sin(yaw)
        X[:, 1] += amp * np.cos(yaw)
    return states_from_positions(P, Q, sc.dt, sc.limits.wheelbase_m, yaw0=gp.uav[0, 6],
                                 heading0=gp.ugv[0, 3])


def test_smoothing_removes_optimiser_jitter(world, exp1):
    uav, ugv = _jittery(world, exp1)
    assert verify(world, exp1, uav, ugv, lateral_limits=False) == []
    before = metrics(world, exp1, uav, ugv)
    s = smooth(world, exp1, uav, ugv, lateral_limits=False)
    assert s.smoothed, s.reason
    assert verify(world, exp1, s.uav, s.ugv, lateral_limits=False) == []
    after = metrics(world, exp1, s.uav, s.ugv)
    for k in ("heading_change_ugv_rad", "heading_change_uav_rad"):
        assert after[k] <= 0.5 * before[k], (k, before[k], after[k])
    # Controls reconstructed and clipped to the box; the energy term falls with the jitter.
    assert np.all(np.abs(s.controls) <= reference.control_box(exp1.limits) + 1e-12)
    _, raw_obj = reference.objective_from_states(world, exp1, uav, ugv, lateral_limits=False,
                                                 penalty=excess)
    assert s.objective["F_UAV_E"] < raw_obj["F_UAV_E"]


def test_unsmoothable_plan_falls_back_to_raw(world):
    # Two control points (plus the ends' anchors) and no retry: the straight cut across
    # the mountains cannot be made feasible, so the raw plan comes back, feasible.
    res = agplan.plan(experiment(1), world, **CHEAP,
                      smooth_params=SmoothParams(m_point=2, t_max=0))
    assert res.smoothing["outcome"] == "fallback_raw"
    assert res.smoothing["returned"] == "raw"
    assert "raw plan is returned" in res.smoothing["reason"]
    assert res.feasible
    np.testing.assert_array_equal(res.uav, res.raw["uav"])
    np.testing.assert_array_equal(res.controls, res.raw["controls"])
    assert res.objective == res.raw["objective"]


def test_no_smooth_returns_the_raw_plan(world, cheap_plan, tmp_path):
    res = agplan.plan(experiment(1), world, options={"encoding": "controls"}, **CHEAP, smooth=False)
    assert res.smoothing["outcome"] == "off" and res.smoothing["returned"] == "raw"
    np.testing.assert_array_equal(res.uav, cheap_plan.raw["uav"])
    res.save(tmp_path)
    doc = json.loads((tmp_path / "result.json").read_text())
    assert doc["smoothing"]["outcome"] == "off"
    assert doc["raw"]["feasible"] is True and "F" in doc["raw"]["objective"]
    assert doc["metrics"]["arrival_time_uav_s"] is not None
    assert doc["settings"]["smooth"] is False


def test_objective_from_states_matches_the_rollout(world, exp1, rng):
    box = reference.control_box(exp1.limits)
    u = rng.uniform(-1.0, 1.0, size=(exp1.N, 5)) * box * 0.3
    u[:, 0] += 0.4 * box[0]   # move, so that every term is exercised
    r = reference.simulate(world, exp1, u)
    expected = reference.objective(world, exp1, u, penalty=excess)
    controls, got = reference.objective_from_states(world, exp1, r.uav, r.ugv, penalty=excess)
    np.testing.assert_allclose(controls, r.controls, rtol=0, atol=1e-9)
    for k, v in expected.items():
        assert got[k] == pytest.approx(v, rel=1e-9, abs=1e-6), k
    with pytest.raises(ValueError, match="N"):
        reference.objective_from_states(world, exp1, r.uav[:-1], r.ugv[:-1], penalty=excess)


def test_smoothed_states_are_an_exact_euler_integration(exp1):
    # Positions along a circle: states_from_positions gives states whose Euler step
    # reproduces the positions (the verifier's consistency check, to round-off).
    t = np.arange(exp1.N + 1) * exp1.dt
    P = np.stack([500 + 80 * np.cos(0.05 * t), 500 + 80 * np.sin(0.05 * t), 20 + 0 * t], axis=1)
    uav, ugv = states_from_positions(P, P[:, :2], exp1.dt, 2.5)
    step = uav[:-1, 3, None] * exp1.dt * np.stack(
        [np.cos(uav[:-1, 5]) * np.cos(uav[:-1, 6]), np.cos(uav[:-1, 5]) * np.sin(uav[:-1, 6]),
         np.sin(uav[:-1, 5])], axis=1)
    np.testing.assert_allclose(P[:-1] + step, P[1:], atol=1e-9)
    np.testing.assert_allclose(ugv[:-1, 3] + ugv[:-1, 2] * np.tan(ugv[:-1, 4]) / 2.5 * exp1.dt,
                               ugv[1:, 3], atol=1e-12)
    assert np.allclose(ugv[:-1, 2], 80 * 0.05, rtol=1e-3)


def test_energy_by_hand():
    em = EnergyModel()
    # Hover: P(0) = P0 + P_i.
    assert uav_power_w(0.0) == pytest.approx(79.86 + 88.63)
    # V = 10 m/s, Eq. 7 term by term.
    profile = 79.86 * (1 + 3 * 100 / 120 ** 2)
    induced = 88.63 * math.sqrt(math.sqrt(1 + 10 ** 4 / (4 * 4.03 ** 4)) - 100 / (2 * 4.03 ** 2))
    parasite = 0.5 * 0.6 * 1.225 * 0.05 * 0.503 * 10 ** 3
    assert uav_power_w(10.0) == pytest.approx(profile + induced + parasite, rel=1e-12)
    assert uav_power_w(10.0) == pytest.approx(126.0337, abs=1e-3)
    # 100 segments of 0.2 s at 10 m/s, then 20 hovering ones that the flight leaves out.
    uav = np.zeros((121, 7))
    uav[:100, 3] = 10.0
    assert uav_energy_j(uav, 0.2, until=100) == pytest.approx(126.0337 * 20.0, rel=1e-6)
    # UGV at 5 m/s turning at 0.1 rad/s for 20 s: (1/2 m v^2 + 1/2 I w^2) T.
    ugv = np.zeros((101, 5))
    ugv[:, 2] = 5.0
    ugv[:, 3] = 0.1 * 0.2 * np.arange(101)
    expected = (0.5 * em.ugv_mass_kg * 25 + 0.5 * em.ugv_inertia_kgm2 * 0.01) * 20.0
    assert ugv_energy_j(ugv, 0.2) == pytest.approx(expected, rel=1e-12)


def test_metrics_report_energy_and_extremes(cheap_plan):
    m = cheap_plan.metrics
    for k in ("uav_energy_J", "ugv_energy_J", "min_acc_uav", "max_acc_ugv",
              "arrival_time_uav_s", "arrival_time_ugv_s", "heading_change_ugv_rad"):
        assert m[k] is not None and math.isfinite(m[k]), k
    assert m["uav_energy_J"] > 168.0 * 10   # at least ten seconds of flight
    assert m["min_acc_uav"] <= 0 <= m["max_acc_uav"]


@pytest.mark.parametrize("kw, field", [
    (dict(m_point=1), "m_point"), (dict(n_point=0), "n_point"), (dict(t_max=-1), "t_max"),
    (dict(window=-2), "window"), (dict(margin_m=float("nan")), "margin_m"),
    (dict(m_point=2.5), "m_point"), (dict(method="spline"), "method"),
    (dict(path_window_m=-1.0), "path_window_m"), (dict(path_window_m=float("inf")), "path_window_m"),
])
def test_bad_smooth_params_name_the_field(world, kw, field):
    with pytest.raises(ValueError, match=field):
        SmoothParams(**kw).validate()
    with pytest.raises(ValueError, match=field):
        agplan.plan(experiment(1), world, particles=4, iterations=1, seed=1,
                    smooth_params=SmoothParams(**kw))


def test_a_uav_that_turns_at_rest_keeps_its_turn():
    # The tracker's UAV may stop, turn on the spot within its yaw-rate bound and leave in
    # the new direction; states from positions alone would hold the heading while at rest
    # and then jump. The path method takes the raw turn for the steps both stand still.
    from agplan.model.constants import GRAVITY
    from agplan.planners.smoothing import _turn_at_rest_as_raw
    dt, n = 0.2, 40
    v = np.r_[np.full(10, 5.0), 2.5, np.zeros(9), np.linspace(1.0, 8.0, 20)]
    yaw = np.r_[np.zeros(12), -0.15 * np.arange(1, 9), np.full(20, -1.2)]
    raw = np.zeros((n + 1, 7))
    raw[:n, 3], raw[:n, 6] = v, yaw
    raw[n, 3], raw[n, 6] = v[-1], yaw[-1]
    for i in range(n):
        raw[i + 1, :2] = raw[i, :2] + v[i] * dt * np.array([np.cos(yaw[i]), np.sin(yaw[i])])
    raw[:, 2] = 20.0
    su, _ = states_from_positions(raw[:, :3], raw[:, :2], dt, 2.5)
    assert np.abs(np.diff(su[:, 6])).max() > 1.0          # held, then a jump of 1.2 rad
    fixed = _turn_at_rest_as_raw(su, raw, dt)
    np.testing.assert_allclose(fixed[:, 6], raw[:, 6], atol=1e-12)
    assert np.abs(np.diff(fixed[:, 6])).max() <= 0.15 + 1e-12
    # Roll is the coordinated turn of each segment: zero at rest, as the verifier wants.
    rate = np.diff(fixed[:, 6]) / dt
    np.testing.assert_allclose(fixed[:-1, 4], np.arctan(fixed[:-1, 3] * rate * np.cos(fixed[:-1, 5]) / GRAVITY),
                               atol=1e-12)
    np.testing.assert_array_equal(fixed[:, :4], su[:, :4])   # positions and speeds untouched


@pytest.mark.parametrize("kw, message", [
    (dict(margin_m="x"), "smooth_params.margin_m must be a number >= 0, got 'x'"),
    (dict(path_window_m=math.nan), "smooth_params.path_window_m must be finite, got nan"),
    (dict(m_point=1), "smooth_params.m_point must be an integer >= 2 (the two ends), got 1"),
    (dict(window=True), "smooth_params.window must be an integer >= 0, got True"),
    (dict(method="spline"), "smooth_params.method must be one of"),
])
def test_bad_smooth_params_name_the_value(kw, message):
    with pytest.raises(ValueError) as e:
        SmoothParams(**kw).validate()
    assert str(e.value).startswith(message)
    assert repr(next(iter(kw.values()))) in str(e.value)


@pytest.mark.parametrize("scale, message", [(math.nan, "speed_scale must be finite, got nan"),
                                            (0.0, "speed_scale must be a number > 0, got 0.0"),
                                            ("fast", "speed_scale must be a number > 0, got 'fast'")])
def test_guided_speed_scale_is_checked(world, exp1, scale, message):
    with pytest.raises(ValueError) as e:
        guided_plan(world, exp1, speed_scale=scale)
    assert str(e.value) == message
