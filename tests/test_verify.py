"""The independent verifier: a clean trajectory passes, each constraint broken on purpose
is named. Trajectories are made by the NumPy reference (often under relaxed limits, so that
they stay dynamically consistent and break only the bound under test) or by hand."""
import dataclasses
import json
import math

import numpy as np
import pytest

from agplan.model.reference import simulate
from agplan.scenario import Limits, Scenario
from agplan.check.verify import CONSTRAINTS, MAX_PER_CODE, Violation, metrics, verify
from agplan.world import World

DT = 0.2
N = 60
SQUARE = [(60.0, 75.0), (70.0, 75.0), (70.0, 85.0), (60.0, 85.0)]


def make_world(nofly=(SQUARE,)):
    """300 m x 120 m, 2 m cells, flat with a road along y = 40 (drivable |y - 40| <= 15),
    a 25 m cone at (90, 70), a one-cell 30 m spike at (40, 100) and a no-fly square."""
    cs = 2.0
    xs, ys = np.arange(151) * cs, np.arange(61) * cs
    X, Y = np.meshgrid(xs, ys)
    elev = np.maximum(0.0, 25.0 * (1 - np.hypot(X - 90, Y - 70) / 10))
    elev[50, 20] = 30.0
    return World(elev, np.abs(Y - 40) <= 15, cs, (0.0, 0.0), [np.array(p) for p in nofly])


WORLD = make_world()

# Relaxed limits for making trajectories that break one bound of the default ones.
WIDE = Limits(uav_v_max=100, ugv_v_max=100, uav_a_max=60, ugv_a_max=60, uav_pitch_rate_max=3,
              uav_yaw_rate_max=3, uav_pitch_max=1.2, ugv_steer_max=1.2, ugv_steer_rate_max=3)


def clean_controls():
    """Both vehicles: 5 steps at +10 m/s^2, cruise at 10 m/s, 5 steps at -10, hold."""
    c = np.zeros((N, 5))
    c[:5, [0, 3]] = 10.0
    c[50:55, [0, 3]] = -10.0
    return c


def run(c, limits=WIDE, start=(11.0, 40.0, 20.0)):
    sc = Scenario(start_uav=start, goal_uav=(0, 0, 0), start_ugv=start[:2], goal_ugv=(0, 0),
                  N=len(c), dt=DT, heading_uav=0.0, heading_ugv=0.0, limits=limits)
    r = simulate(None, sc, c)
    return r.uav.copy(), r.ugv.copy()


CLEAN_UAV, CLEAN_UGV = run(clean_controls(), limits=Limits())
SC = Scenario(start_uav=(11.0, 40.0, 20.0), goal_uav=tuple(CLEAN_UAV[-1, :3]),
              start_ugv=(11.0, 40.0), goal_ugv=tuple(CLEAN_UGV[-1, :2]), N=N, dt=DT,
              heading_uav=0.0, heading_ugv=0.0)


def codes(vs):
    return {v.constraint for v in vs}


def check(uav, ugv, sc=SC, world=WORLD, **kw):
    vs = verify(world, sc, uav, ugv, **kw)
    for v in vs:
        assert isinstance(v, Violation) and v.constraint in CONSTRAINTS
        assert v.constraint in v.message
    return vs


# --- the clean case ----------------------------------------------------------------------

def test_clean_trajectory_passes():
    assert CLEAN_UAV[-1, 0] == pytest.approx(111.0)
    assert check(CLEAN_UAV, CLEAN_UGV) == []
    assert check(CLEAN_UAV, CLEAN_UGV, lateral_limits=False, consistency_tol_m=None) == []


def test_clean_metrics():
    m = metrics(WORLD, SC, CLEAN_UAV, CLEAN_UGV)
    json.dumps(m)
    assert all(v is None or type(v) is float for v in m.values())
    assert m["goal_deviation_uav_m"] == 0.0 and m["goal_deviation_ugv_m"] == 0.0
    assert m["max_link_m"] == pytest.approx(20.0)
    assert m["min_uav_clearance_m"] == pytest.approx(20.0)
    # Nearest non-drivable centre: the ring outside the map at x = -2, 13 m from the start.
    assert m["min_ugv_clearance_m"] == pytest.approx(13.0)
    assert m["min_uav_height_m"] == pytest.approx(20.0)
    assert m["max_uav_height_m"] == pytest.approx(20.0)
    assert m["min_nofly_distance_m"] == pytest.approx(35.0)  # (60, 40) to the corner (60, 75)
    assert m["heading_change_ugv_rad"] == 0.0 and m["heading_change_uav_rad"] == 0.0
    assert m["max_speed_uav"] == pytest.approx(10.0) and m["max_speed_ugv"] == pytest.approx(10.0)
    assert m["max_abs_acc_uav"] == pytest.approx(10.0)
    assert m["max_abs_acc_ugv"] == pytest.approx(10.0)
    # State 54 is 0.4 m short of the goal and stays within 1 m: arrival 10.8 s.
    assert m["arrival_time_uav_s"] == pytest.approx(54 * DT)
    assert m["arrival_time_ugv_s"] == pytest.approx(54 * DT)


def test_metrics_heading_change_is_wrapped_and_arrival_none():
    uav, ugv = CLEAN_UAV.copy(), CLEAN_UGV.copy()
    ugv[30:, 3] = 2 * math.pi - 0.1          # +2 pi - 0.1 from 0 is a 0.1 rad turn
    uav[30:, 6] = -3.0
    m = metrics(WORLD, SC.with_(goal_uav=(0.0, 0.0, 0.0)), uav, ugv)
    assert m["heading_change_ugv_rad"] == pytest.approx(0.1)
    assert m["heading_change_uav_rad"] == pytest.approx(3.0)
    assert m["arrival_time_uav_s"] is None
    assert metrics(make_world(()), SC, uav, ugv)["min_nofly_distance_m"] is None


# --- each constraint broken on purpose ----------------------------------------------------

def test_uav_speed_above_v_max():
    c = clean_controls()
    c[5:15, 0] = 20.0                         # 10 -> 50 m/s: above 45
    uav, ugv = run(c)
    vs = check(uav, ugv)
    assert {"uav_speed", "uav_travel_speed"} <= codes(vs)
    v = next(v for v in vs if v.constraint == "uav_speed")
    assert v.value > 45 and v.limit == 45.0
    assert f"step {v.step}" in v.message and "45" in v.message and "UAV speed" in v.message
    assert "uav_consistency" not in codes(vs)


def test_negative_speed():
    uav, ugv = CLEAN_UAV.copy(), CLEAN_UGV.copy()
    ugv[58:, 2] = -1.0
    vs = [v for v in check(uav, ugv) if v.constraint == "ugv_speed"]
    assert [v.step for v in vs] == [58, 59, 60] and vs[0].limit == 0.0 and vs[0].value == -1.0


def test_acceleration():
    c = clean_controls()
    c[0, 0], c[1, 0] = 30.0, -10.0            # UAV +30 m/s^2 once
    c[20, 3] = -15.0                          # UGV -15 m/s^2 once
    vs = check(*run(c))
    assert {"uav_acceleration", "ugv_acceleration"} <= codes(vs)
    ua = [v for v in vs if v.constraint == "uav_acceleration"]
    assert ua[0].step == 0 and ua[0].value == pytest.approx(30.0) and ua[0].limit == 20.0
    ga = [v for v in vs if v.constraint == "ugv_acceleration"]
    assert ga[0].step == 20 and ga[0].value == pytest.approx(-15.0) and ga[0].limit == -10.0
    assert not codes(vs) & {"uav_consistency", "ugv_consistency"}


def test_pitch_bound_and_pitch_rate():
    c = clean_controls()
    c[10:16, 1], c[16:22, 1] = 0.5, -0.5      # pitch up to 0.6 rad at the default rate
    vs = check(*run(c))
    assert "uav_pitch" in codes(vs) and "uav_pitch_rate" not in codes(vs)
    c = clean_controls()
    c[10, 1], c[11, 1] = 1.0, -1.0            # twice the pitch rate, pitch 0.2
    vs = check(*run(c))
    assert "uav_pitch_rate" in codes(vs) and "uav_pitch" not in codes(vs)


def test_yaw_rate_and_bank():
    c = clean_controls()
    c[10, 2], c[11, 2] = 2.0, -2.0
    vs = check(*run(c))
    assert "uav_yaw_rate" in codes(vs)
    c = clean_controls()
    c[10, 2], c[11, 2] = 1.0, -1.0            # allowed rate, but 38.6 deg of bank at 10 m/s
    vs = check(*run(c))
    assert "uav_bank" in codes(vs) and "uav_yaw_rate" not in codes(vs)
    b = next(v for v in vs if v.constraint == "uav_bank")
    assert b.value == pytest.approx(math.atan(10.0 / 9.81), rel=1e-9)
    assert b.limit == pytest.approx(math.radians(35))
    assert "uav_bank" not in codes(check(*run(c), lateral_limits=False))


def test_yaw_rate_is_wrapped():
    uav, ugv = CLEAN_UAV.copy(), CLEAN_UGV.copy()
    uav[30:, 6] += 2 * math.pi                # a full turn in one step is no turn
    assert check(uav, ugv) == []


def test_steering_and_steering_rate():
    c = clean_controls()
    c[10:15, 4], c[15:20, 4] = 0.8, -0.8      # steer up to 0.8 rad
    assert "ugv_steer" in codes(check(*run(c)))
    c = clean_controls()
    c[10, 4], c[11, 4] = 1.5, -1.5
    vs = check(*run(c))
    assert "ugv_steer_rate" in codes(vs) and "ugv_steer" not in codes(vs)


def test_curvature():
    c = clean_controls()
    c[10, 4], c[11, 4] = 2.5, -2.5            # steer 0.5 on a 1 m wheelbase
    uav, ugv = run(c, limits=dataclasses.replace(WIDE, wheelbase_m=1.0))
    vs = check(uav, ugv)
    assert "ugv_curvature" in codes(vs) and "ugv_steer" not in codes(vs)
    v = next(v for v in vs if v.constraint == "ugv_curvature")
    assert v.step == 11 and v.value == pytest.approx(math.tan(0.5))
    assert v.limit == pytest.approx(math.tan(0.6) / 2.5)
    assert "ugv_consistency" not in codes(vs)


def test_lateral_acceleration():
    c = clean_controls()
    c[10:12, 4], c[20:22, 4] = 0.75, -0.75    # steer 0.3 at 10 m/s: 12.4 m/s^2 sideways
    vs = check(*run(c))
    assert "ugv_lateral_acceleration" in codes(vs)
    assert not codes(vs) & {"ugv_curvature", "ugv_steer", "ugv_steer_rate"}
    v = next(v for v in vs if v.constraint == "ugv_lateral_acceleration")
    assert v.value == pytest.approx(10.0 * math.tan(0.15) / 2.5 * 10.0)   # steer 0.15 at step 11
    assert "ugv_lateral_acceleration" not in codes(check(*run(c), lateral_limits=False))


def test_heading_turn_at_rest_is_not_curvature():
    uav, ugv = CLEAN_UAV.copy(), CLEAN_UGV.copy()
    ugv[57:, 3] = 0.3                         # standing still at the goal
    # Not a curvature or steering violation (no division by a zero speed), but Eq. 2 cannot
    # turn a vehicle that stands still: the heading column is inconsistent with it.
    assert codes(check(uav, ugv)) == {"ugv_heading_consistency"}
    assert check(uav, ugv, consistency_tol_m=None) == []


def test_steering_and_roll_columns_must_match_the_motion():
    uav, ugv = CLEAN_UAV.copy(), CLEAN_UGV.copy()
    ugv[20, 4] += 0.05                        # a steering angle the heading did not follow
    uav[30, 4] += 0.05                        # a roll the turn rate does not give
    vs = check(uav, ugv)
    assert {"ugv_heading_consistency", "uav_roll_consistency"} <= codes(vs)
    steps = {v.constraint: v.step for v in vs}
    assert steps["ugv_heading_consistency"] == 20 and steps["uav_roll_consistency"] == 30


def test_dynamic_consistency():
    uav, ugv = CLEAN_UAV.copy(), CLEAN_UGV.copy()
    uav[20:, 1] += 0.5
    ugv[30:, 0] += 0.01
    vs = check(uav, ugv)
    assert codes(vs) == {"uav_consistency", "ugv_consistency"}
    assert [v.step for v in vs] == [19, 29]
    assert vs[0].value == pytest.approx(0.5) and vs[0].limit == 1e-3
    assert check(uav, ugv, consistency_tol_m=None) == []
    assert check(uav, ugv, consistency_tol_m=0.6) == []


def test_band_above_and_below():
    for dz, limit in ((+16.0, 35.0), (-11.0, 10.0)):
        uav = CLEAN_UAV.copy()
        uav[:, 2] += dz
        vs = check(uav, CLEAN_UGV, sc=SC.with_(start_uav=tuple(uav[0, :3]),
                                                 goal_uav=tuple(uav[-1, :3])))
        assert codes(vs) == {"band"}
        assert vs[0].limit == limit and vs[0].count == N + 1 and len(vs) == MAX_PER_CODE
        assert f"{N + 1} steps violate band" in vs[0].message


def shifted(dy_uav=0.0, dy_ugv=0.0, uav=None, ugv=None):
    """The clean trajectory moved sideways (still consistent), with matching start/goal."""
    uav = (CLEAN_UAV if uav is None else uav).copy()
    ugv = (CLEAN_UGV if ugv is None else ugv).copy()
    uav[:, 1] += dy_uav
    ugv[:, 1] += dy_ugv
    sc = SC.with_(start_uav=tuple(uav[0, :3]), goal_uav=tuple(uav[-1, :3]),
                  start_ugv=tuple(ugv[0, :2]), goal_ugv=tuple(ugv[-1, :2]))
    return uav, ugv, sc


def test_uav_terrain_clearance_at_steps():
    uav, ugv, sc = shifted(dy_uav=30.0)       # over the 25 m cone at (90, 70)
    vs = check(uav, ugv, sc=sc)
    assert codes(vs) == {"uav_clearance"}
    assert vs[0].limit == 2.0 and vs[0].value < 2.0


def test_uav_terrain_clearance_between_steps():
    uav, ugv, sc = shifted(dy_uav=60.0)       # states at x = 39 and 41 beside the spike at 40
    k = int(np.nonzero(uav[:, 0] == 39.0)[0][0])
    assert uav[k + 1, 0] == 41.0
    vs = check(uav, ugv, sc=sc)
    assert codes(vs) == {"uav_clearance"}
    assert vs[0].step == k and vs[0].value == pytest.approx(20.0 - 30.0)
    assert f"between steps {k} and {k + 1}" in vs[0].message
    assert check(uav, ugv, sc=sc, substep_m=1e3) == []    # the states alone miss it


def test_ugv_clearance():
    uav, ugv, sc = shifted(dy_uav=12.0, dy_ugv=12.0)   # 4 m from the road's edge cells
    vs = check(uav, ugv, sc=sc)
    assert codes(vs) == {"ugv_clearance"}
    assert vs[0].value == pytest.approx(4.0) and vs[0].limit == 5.0


def test_nofly_inside():
    uav, ugv, sc = shifted(dy_uav=40.0)       # y = 80 through the square
    vs = check(uav, ugv, sc=sc)
    assert codes(vs) == {"nofly"}
    assert vs[0].limit == 0.0 and vs[0].value < 0
    assert min(v.value for v in vs) >= -5.0 - 1e-9        # at most 5 m deep in a 10 m square
    m = metrics(WORLD, sc, uav, ugv)
    assert m["min_nofly_distance_m"] == pytest.approx(-5.0, abs=0.3)


def tiny_triangle(cx, cy, r):
    return [(cx - r, cy - r), (cx + r, cy - r), (cx, cy + r)]


def test_nofly_segment_crossing_with_both_endpoints_outside():
    k = 30
    x0, x1 = CLEAN_UAV[k, 0], CLEAN_UAV[k + 1, 0]
    tri = tiny_triangle((x0 + x1) / 2, 40.0, 0.1)
    world = make_world((SQUARE, tri))
    assert not world.in_nofly(CLEAN_UAV[:, 0], CLEAN_UAV[:, 1]).any()
    for substep in (0.5, 1e3):                # 1e3: only the exact edge test can see it
        vs = check(CLEAN_UAV, CLEAN_UGV, world=world, substep_m=substep)
        assert codes(vs) == {"nofly"} and [v.step for v in vs] == [k]
        assert vs[0].value < 0
    assert metrics(world, SC, CLEAN_UAV, CLEAN_UGV, substep_m=1e3)["min_nofly_distance_m"] < 0


def test_nofly_touching_the_boundary_is_allowed():
    k = 30
    x0 = CLEAN_UAV[k, 0]
    above = [(x0 - 1, 40.0), (x0 + 1, 40.0), (x0 + 1, 41.0), (x0 - 1, 41.0)]   # edge on the path
    assert check(CLEAN_UAV, CLEAN_UGV, world=make_world((above,)), substep_m=1e3) == []
    assert check(CLEAN_UAV, CLEAN_UGV, world=make_world((above,))) == []
    into = [(x, y - 1e-3) for x, y in above]  # 1 mm over the path
    vs = check(CLEAN_UAV, CLEAN_UGV, world=make_world((into,)), substep_m=1e3)
    assert codes(vs) == {"nofly"} and vs[0].value == pytest.approx(-1e-3, rel=0.5)


def test_link_at_a_step():
    uav, ugv = CLEAN_UAV.copy(), CLEAN_UGV.copy()
    uav[25, 1] += 80.0                        # one state far away (also a jump)
    vs = check(uav, ugv)
    link = {v.step: v for v in vs if v.constraint == "link"}
    # The state itself, and the segment leading to it near its end.
    assert set(link) == {24, 25} and link[25].value > 70 and link[25].limit == 70.0
    assert "at step 25" in link[25].message
    assert link[25].value == pytest.approx(math.hypot(80, 20))


def test_link_everywhere_is_counted_not_listed():
    uav, ugv, sc = shifted(dy_uav=-68.0)      # sqrt(68^2 + 20^2) = 70.9 m at every step
    vs = check(uav, ugv, sc=sc)
    # The UAV is now off the map's bottom edge (y = -28) as well.
    link = [v for v in vs if v.constraint == "link"]
    assert len(link) == MAX_PER_CODE and all(v.count == N + 1 for v in link)
    assert link[0].value == pytest.approx(math.hypot(68, 20))
    assert "first 3 are listed" in link[0].message
    assert "uav_map" in codes(vs)


def test_goal():
    vs = check(CLEAN_UAV, CLEAN_UGV, sc=SC.with_(goal_uav=(113.0, 40.0, 20.0),
                                                   goal_ugv=(111.0, 40.5)))
    assert codes(vs) == {"uav_goal"}
    assert vs[0].value == pytest.approx(2.0) and vs[0].limit == 1.0 and vs[0].step == N
    vs = check(CLEAN_UAV, CLEAN_UGV, sc=SC.with_(goal_ugv=(111.0, 42.0)))
    assert codes(vs) == {"ugv_goal"}
    assert check(CLEAN_UAV, CLEAN_UGV, sc=SC.with_(goal_ugv=(111.0, 42.0)),
                 goal_tolerance_m=2.5) == []


def test_nan_states():
    uav = CLEAN_UAV.copy()
    uav[5, 2] = np.nan
    ugv = CLEAN_UGV.copy()
    ugv[7, 3] = np.inf
    vs = check(uav, ugv)
    assert codes(vs) == {"finite"} and [v.step for v in vs] == [5, 7]
    assert "nan" in vs[0].message.lower()


def test_outside_the_map():
    uav, ugv, sc = shifted(dy_uav=0.0)
    uav[:, 0] -= 20.0
    ugv[:, 0] -= 20.0
    sc = sc.with_(start_uav=tuple(uav[0, :3]), goal_uav=tuple(uav[-1, :3]),
                  start_ugv=tuple(ugv[0, :2]), goal_ugv=tuple(ugv[-1, :2]))
    vs = check(uav, ugv, sc=sc)
    assert {"uav_map", "ugv_map"} <= codes(vs)
    v = next(v for v in vs if v.constraint == "uav_map")
    assert v.step == 0 and "outside the map" in v.message


def test_start_horizon_and_shape():
    moved = SC.with_(start_uav=(12.0, 40.0, 20.0))
    assert codes(check(CLEAN_UAV, CLEAN_UGV, sc=moved)) == {"start"}
    assert codes(check(CLEAN_UAV, CLEAN_UGV, sc=SC.with_(N=N + 1))) == {"horizon"}
    assert codes(check(CLEAN_UAV[:, :5], CLEAN_UGV)) == {"shape"}
    assert codes(check(CLEAN_UAV[:-1], CLEAN_UGV)) == {"shape"}


# --- seeded random cases ------------------------------------------------------------------

DYNAMIC = {"uav_speed", "ugv_speed", "uav_travel_speed", "ugv_travel_speed", "uav_acceleration",
           "ugv_acceleration", "uav_pitch", "uav_pitch_rate", "uav_yaw_rate", "ugv_steer",
           "ugv_steer_rate", "ugv_curvature", "uav_consistency", "ugv_consistency", "finite"}


@pytest.mark.parametrize("seed", range(25))
def test_random_bounded_controls_pass_the_dynamic_checks(seed):
    rng = np.random.default_rng(seed)
    n_steps = 80
    box = np.array([20.0, 0.5, 1.0, 10.0, 0.8])
    c = rng.uniform(-1, 1, (n_steps, 5)) * box * rng.uniform(0.3, 1.5)
    c[:10, [0, 3]] = np.abs(c[:10, [0, 3]])   # get going
    lim = Limits()
    uav, ugv = run(c, limits=lim, start=(150.0, 60.0, 30.0))
    sc = Scenario(start_uav=tuple(uav[0, :3]), goal_uav=tuple(uav[-1, :3]),
                  start_ugv=tuple(ugv[0, :2]), goal_ugv=tuple(ugv[-1, :2]), N=n_steps, dt=DT)
    vs = check(uav, ugv, sc=sc)
    assert not codes(vs) & DYNAMIC, [v.message for v in vs if v.constraint in DYNAMIC]
    # The re-derived bank and lateral acceleration agree with the model's own.
    roll = uav[:-1, 4]
    lat = ugv[:, 2] ** 2 * np.abs(np.tan(ugv[:, 4])) / lim.wheelbase_m
    assert ("uav_bank" in codes(vs)) == bool(np.any(np.abs(roll) > lim.uav_bank_max + 1e-6))
    assert ("ugv_lateral_acceleration" in codes(vs)) == bool(
        np.any(lat[:-1] > lim.ugv_lat_acc_max + 1e-6))


def dense_inside(world, P, spacing=1e-3):
    """Brute force: does the polyline P enter a zone, sampled every `spacing` metres."""
    for a, b in zip(P[:-1], P[1:]):
        k = max(2, int(np.ceil(np.linalg.norm(b - a) / spacing)) + 1)
        t = np.linspace(0, 1, k)[:, None]
        q = a + t * (b - a)
        if world.in_nofly(q[:, 0], q[:, 1]).any():
            return True
    return False


def dense_distance(world, P, spacing=1e-3):
    best = np.inf
    for a, b in zip(P[:-1], P[1:]):
        k = max(2, int(np.ceil(np.linalg.norm(b - a) / spacing)) + 1)
        q = a + np.linspace(0, 1, k)[:, None] * (b - a)
        for poly in world.nofly:
            A, B = poly, np.roll(poly, -1, axis=0)
            d = B - A
            t = np.einsum("mej,ej->me", q[:, None] - A, d) / np.einsum("ej,ej->e", d, d)
            t = np.clip(t, 0, 1)
            best = min(best, np.linalg.norm(q[:, None] - A - t[..., None] * d, axis=-1).min())
    return best


@pytest.mark.parametrize("seed", range(40))
def test_random_nofly_exact_test_matches_dense_sampling(seed):
    rng = np.random.default_rng(1000 + seed)
    # A random polyline and a few small random zones (triangles to hexagons) near it.
    P = np.cumsum(rng.normal(0, 4, (12, 2)), axis=0) + [150.0, 60.0]
    zones = []
    for _ in range(3):
        k = int(rng.integers(3, 7))
        ang = np.sort(rng.uniform(0, 2 * np.pi, k))
        rad = rng.uniform(0.2, 1.5, k)
        c = P[rng.integers(len(P))] + rng.normal(0, 3.0, 2)
        zones.append(np.column_stack([c[0] + rad * np.cos(ang), c[1] + rad * np.sin(ang)]))
    world = make_world(zones)
    n_steps = len(P) - 1
    uav = np.zeros((n_steps + 1, 7))
    uav[:, :2], uav[:, 2] = P, 30.0
    ugv = np.zeros((n_steps + 1, 5))
    ugv[:, :2] = P
    sc = Scenario(start_uav=tuple(uav[0, :3]), goal_uav=tuple(uav[-1, :3]),
                  start_ugv=tuple(P[0]), goal_ugv=tuple(P[-1]), N=n_steps, dt=DT,
                  limits=Limits(uav_v_max=1e3, ugv_v_max=1e3))
    vs = verify(world, sc, uav, ugv, substep_m=1e3, consistency_tol_m=None)
    assert ("nofly" in codes(vs)) == dense_inside(world, P)
    m = metrics(world, sc, uav, ugv, substep_m=1e3)
    if "nofly" not in codes(vs):
        assert m["min_nofly_distance_m"] >= 0
        assert m["min_nofly_distance_m"] == pytest.approx(dense_distance(world, P), abs=2e-3)
    else:
        assert m["min_nofly_distance_m"] < 0


def test_start_state_must_be_the_scenarios():
    # A plan that is already moving (or pitched, or steering) at t = 0 when the scenario
    # starts at rest has jumped its state: flagged even though every later step is fine.
    for arr, col, value, what in (("uav", 3, 5.0, "UAV speed"), ("uav", 5, 0.1, "UAV pitch"),
                                  ("ugv", 2, 5.0, "UGV speed"),
                                  ("ugv", 4, 0.1, "UGV steering angle")):
        uav, ugv = CLEAN_UAV.copy(), CLEAN_UGV.copy()
        (uav if arr == "uav" else ugv)[0, col] = value
        vs = [v for v in check(uav, ugv, consistency_tol_m=None) if v.constraint == "start_state"]
        assert len(vs) == 1 and vs[0].step == 0 and what in vs[0].message, (what, vs)
        assert vs[0].value == pytest.approx(value) and vs[0].limit == 0.0
    # A scenario that starts moving accepts the same state.
    uav = CLEAN_UAV.copy()
    uav[0, 3] = 5.0
    moving = dataclasses.replace(SC, speed_uav=5.0)
    assert "start_state" not in codes(check(uav, CLEAN_UGV, sc=moving, consistency_tol_m=None))


def test_signed_distance_measures_only_the_zones_that_can_matter_and_agrees_exactly():
    # signed_distance skips the polygons farther than the nearest boundary (by their
    # bounding boxes); every value must still be the one the full matrix of
    # polygon_distances gives, bit for bit: circles, boxes, self-crossing polygons,
    # points on vertices and edges, inside and out, with and without the world's sign.
    from agplan.world import circle
    from agplan.world.polygons import polygon_distances, signed_distance
    rng = np.random.default_rng(5)

    def reference(P, polys, inside_world=None):
        dist, inside = polygon_distances(P, polys)
        if dist.shape[1] == 0:
            return np.full(len(P), np.inf)
        d_out = dist.min(axis=1)
        d_in = np.where(inside, dist, -np.inf).max(axis=1)
        d_in = np.where(np.isfinite(d_in), d_in, d_out)
        return np.where(inside.any(axis=1) if inside_world is None else inside_world,
                        -d_in, d_out)
    for trial in range(60):
        polys = []
        for _ in range(int(rng.integers(0, 6))):
            kind = rng.integers(0, 3)
            if kind == 0:
                polys.append(circle(*rng.uniform(0, 500, 2), rng.uniform(5, 60), int(rng.integers(8, 40))))
            elif kind == 1:
                polys.append(rng.uniform(0, 500, (int(rng.integers(3, 10)), 2)))
            else:
                c, w = rng.uniform(0, 500, 2), rng.uniform(5, 80, 2)
                polys.append(np.array([c, c + [w[0], 0], c + w, c + [0, w[1]]]))
        P = np.concatenate([rng.uniform(-50, 550, (800, 2)),
                            np.round(rng.uniform(0, 500, (200, 2)) / 10) * 10])
        if polys:
            q = polys[0]
            P = np.concatenate([P, q, 0.5 * (q + np.roll(q, -1, axis=0))])
        world_sign = None if trial % 2 else rng.random(len(P)) < 0.1
        np.testing.assert_array_equal(signed_distance(P, polys, world_sign),
                                      reference(P, polys, world_sign))
