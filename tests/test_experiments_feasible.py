"""The generated paper world makes Experiments 1-4 (and other road trips) feasible: a road
path with the UGV's clearance exists, and the guided controls, re-simulated by the NumPy
reference, pass the independent verifier at every step."""
import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from agplan.planners.guided import guided_controls, guided_plan, resolve_headings
from agplan.model.reference import control_box, simulate
from agplan.world.roads import road_heading, road_path
from agplan.scenario import EXPERIMENTS, Scenario, experiment
from agplan.check.verify import metrics, verify
from agplan.world import World
from agplan.world.worldgen import ROUTES, ZONES, paper_world, route_centreline


def road_point(route, metres_from_end):
    """A point on a route's centreline, `metres_from_end` m before its end (its start if
    negative), so the test pairs are deterministic and on the road."""
    C = route_centreline(route, spacing=0.5)
    k = int(round(2 * abs(metres_from_end)))
    return tuple(float(v) for v in (C[k] if metres_from_end < 0 else C[-1 - k]))


# Five road trips that are not experiments: reversed, branch to branch, dead end to dead end.
OTHER_PAIRS = {
    "exp1_reversed": ((875.0, 1092.0), (515.0, 75.0)),
    "west_branch_to_exp4_goal": (road_point("branch_west", 20), (630.0, 946.0)),
    "northeast_branch_to_exp2_goal": (road_point("south_east", 20), (803.0, 1079.0)),
    "south_west_end_to_northeast_end": (road_point("south_east", -15), road_point("south_east", 20)),
    "exp4_goal_to_west_branch": ((630.0, 946.0), road_point("branch_west", 20)),
}


def check_guided(world, sc):
    sc = resolve_headings(world, sc)
    plan = guided_plan(world, sc)
    u = plan.controls
    assert u.shape == (sc.N, 5) and u.dtype == np.float64 and np.all(np.isfinite(u))
    assert np.all(np.abs(u) <= control_box(sc.limits) + 1e-12)
    r = simulate(world, sc, u)
    # The controls reproduce the controller's own simulation exactly.
    np.testing.assert_array_equal(r.uav, plan.uav)
    np.testing.assert_array_equal(r.ugv, plan.ugv)
    violations = verify(world, sc, r.uav, r.ugv)
    assert violations == [], [str(v) for v in violations]
    m = metrics(world, sc, r.uav, r.ugv)
    assert m["goal_deviation_ugv_m"] < 0.3 and m["goal_deviation_uav_m"] < 0.3
    assert m["max_link_m"] <= sc.limits.link_max_m
    assert m["min_ugv_clearance_m"] >= sc.limits.ugv_clearance_m
    # Both park at their goals and the controls are zero from then on (to the rounding of
    # the tracker's last steering correction, -steer / dt applied over dt).
    assert plan.arrival_ugv is not None and plan.arrival_uav is not None
    hold = max(plan.arrival_ugv, plan.arrival_uav)
    assert np.all(np.abs(u[hold:]) <= 1e-12)
    return plan, m


def test_generation_is_deterministic():
    # Its time is a benchmark's business (a timed assertion failed the sanitizer build).
    a = paper_world()
    b = paper_world()
    np.testing.assert_array_equal(a.elevation, b.elevation)
    np.testing.assert_array_equal(a.drivable, b.drivable)
    assert a.shape == (600, 500) and a.cell_size == 2.0 and a.origin == (0.0, 0.0)


def test_world_layout(world):
    assert np.all(world.elevation[world.drivable] == 0.0)
    assert world.elevation[~world.drivable].min() > 0.0
    # Mountains far above the UAV's 35 m ceiling.
    assert world.elevation.max() > 120.0
    # Every start and goal lies on the road with room to spare.
    for start, goal in EXPERIMENTS.values():
        for p in (start, goal):
            assert world.clearance(*p[:2]) >= 6.0, p
    # Terrain beside every road stays low enough to fly beside it.
    X, Y = world.cell_centres()
    cells = np.column_stack([X.ravel(), Y.ravel()])
    d = np.full(len(cells), np.inf)
    for name in ROUTES:
        d = np.minimum(d, cKDTree(route_centreline(name)).query(cells, distance_upper_bound=41.0)[0])
    assert world.elevation.ravel()[d <= 40.0].max() < 8.0
    # At least two zones over the road of Experiment 1, with low terrain round them.
    path = road_path(world, *[p[:2] for p in EXPERIMENTS[1]])
    over = 0
    for cx, cy, r in ZONES:
        if np.hypot(path[:, 0] - cx, path[:, 1] - cy).min() < r:
            over += 1
            near = np.hypot(X - cx, Y - cy) <= r + 25.0
            assert world.elevation[near].max() < 5.0
    assert over >= 2
    assert len(world.nofly) >= 4


def test_road_centrelines_are_gentle():
    for name in ROUTES:
        C = route_centreline(name, spacing=0.5)
        d = np.diff(C, axis=0)
        ang = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
        ds = np.hypot(d[:, 0], d[:, 1])
        kappa = np.abs(np.diff(ang)) / (0.5 * (ds[1:] + ds[:-1]))
        assert kappa.max() <= 1.0 / 40.0, name


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_road_path_of_each_experiment(world, n):
    start, goal = EXPERIMENTS[n]
    P = road_path(world, start[:2], goal[:2], clearance=5.0)
    np.testing.assert_array_equal(P[0], start[:2])
    np.testing.assert_array_equal(P[-1], goal[:2])
    seg = np.hypot(*np.diff(P, axis=0).T)
    assert seg.max() < 1.5 and seg.sum() > np.hypot(goal[0] - start[0], goal[1] - start[1])
    assert world.clearance(P[:, 0], P[:, 1]).min() >= 5.0 + 0.75


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_guided_controls_of_each_experiment_are_feasible(world, n):
    check_guided(world, experiment(n))


@pytest.mark.parametrize("name", sorted(OTHER_PAIRS))
def test_guided_controls_between_other_road_points(world, name):
    a, b = OTHER_PAIRS[name]
    sc = Scenario(start_uav=(*a, 15.0), goal_uav=(*b, 18.0), start_ugv=a, goal_ugv=b, name=name)
    check_guided(world, sc)


@pytest.mark.parametrize("scale", [0.7, 1.3])
def test_guided_controls_at_other_speeds(world, scale):
    sc = resolve_headings(world, experiment(1))
    r = simulate(world, sc, guided_controls(world, sc, speed_scale=scale))
    assert verify(world, sc, r.uav, r.ugv) == []


def test_resolve_headings_fills_only_missing_ones(world):
    sc = experiment(1)
    full = resolve_headings(world, sc)
    h = road_heading(world, sc.start_ugv, sc.goal_ugv)
    assert full.heading_ugv == h and full.heading_uav == h
    # Experiment 1 starts on the south road heading east, towards the trunk.
    assert abs(h) < 0.3
    part = resolve_headings(world, sc.with_(heading_uav=1.0))
    assert part.heading_uav == 1.0 and part.heading_ugv == h
    assert resolve_headings(world, full) is full


def test_road_path_errors_name_the_point(world):
    with pytest.raises(ValueError, match=r"start \(300, 300\)"):
        road_path(world, (300.0, 300.0), (875.0, 1092.0))
    with pytest.raises(ValueError, match=r"goal \(875, 1070\)"):
        road_path(world, (515.0, 75.0), (875.0, 1070.0))
    with pytest.raises(ValueError, match="outside the map"):
        road_path(world, (-50.0, 75.0), (875.0, 1092.0))
    # Two roads that do not meet.
    drv = np.zeros((30, 40), bool)
    drv[3:12, :] = True
    drv[18:27, :] = True
    w = World(np.zeros(drv.shape), drv, 2.0)
    with pytest.raises(ValueError, match="no road"):
        road_path(w, (10.0, 15.0), (60.0, 44.0), clearance=5.0, margin=1.5)


def test_road_path_on_an_open_grid():
    w = World(np.zeros((600, 500)), np.ones((600, 500), bool), 2.0)
    P = road_path(w, (20.0, 20.0), (970.0, 1170.0))
    assert np.all(w.clearance(P[:, 0], P[:, 1]) >= 5.0 + 0.75)
