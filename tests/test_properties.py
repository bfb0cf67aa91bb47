"""Properties over random worlds, starts and goals (hypothesis, derandomised):

* the verifier agrees with a brute-force check written here from the constraint list
  alone (plain per-step bounds, geometry at 0.1 m samples, point-in-polygon);
* every feasible result satisfies every constraint at every step and along every segment;
* its controls, integrated from the scenario's start, reproduce its states;
* the same seed gives the same bits on 1 and on 2 threads.
"""
import math

import numpy as np
import pytest
from hypothesis import event, given, settings, strategies as st

import agplan
from agplan import _core, planners
from agplan.planners.guided import guided_plan
from agplan.model.constants import TOLERANCES as _TOL
from agplan.world import World, circle, points_in_polygon

from conftest import examples

G = 9.81
DT = 0.2
# The speed below which the verifier takes the UGV as parked (its one tolerance here).
PARKED_SPEED = _TOL.parked_speed


# --------------------------------------------------------------------------- cases

@st.composite
def worlds(draw):
    """A valley road winding along x (16-24 m wide, flat at 0 m), hills beside it, and
    maybe a no-fly circle near the road (the UAV has to go round it)."""
    rows = draw(st.integers(36, 50))
    cols = draw(st.integers(70, 110))
    cs = 2.0
    amp = draw(st.floats(0.0, 10.0))
    wave = draw(st.floats(60.0, 200.0))
    half = draw(st.floats(8.0, 12.0))
    y0 = rows * cs / 2
    X, Y = np.meshgrid(np.arange(cols) * cs, np.arange(rows) * cs)
    centre = y0 + amp * np.sin(X / wave * 2 * np.pi)
    off = np.abs(Y - centre)
    road = off <= half
    steep = draw(st.floats(0.02, 0.2))
    elev = np.where(road, 0.0, steep * (off - half) ** 2)
    zones = []
    if draw(st.booleans()):
        zx = draw(st.floats(0.35, 0.65)) * cols * cs
        side = draw(st.sampled_from([-1.0, 1.0]))
        r = draw(st.floats(3.0, 6.0))
        zc = y0 + amp * math.sin(zx / wave * 2 * math.pi) + side * (half + r + 1.0)
        zones.append(circle(zx, zc, r, n=draw(st.integers(5, 16))))
    world = World(elev, road, cs, (0.0, 0.0), zones)
    x_s, x_g = 10.0, (cols - 6) * cs
    ys = y0 + amp * math.sin(x_s / wave * 2 * math.pi)
    yg = y0 + amp * math.sin(x_g / wave * 2 * math.pi)
    z_s, z_g = draw(st.floats(14.0, 30.0)), draw(st.floats(14.0, 30.0))
    N = draw(st.integers(50, 90))
    sc = agplan.Scenario(start_uav=(x_s, ys, z_s), goal_uav=(x_g, yg, z_g),
                         start_ugv=(x_s, ys), goal_ugv=(x_g, yg), N=N, dt=DT, name="random")
    return world, sc


# --------------------------------------------------------------------------- brute force

def _wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def brute_force(world, sc, uav, ugv, step_m=0.1):
    """{constraint: worst excess beyond its bound} for every constraint violated (excess
    > 0), computed without agplan's verifier: loops over steps, samples every step_m."""
    L = sc.limits
    N = len(uav) - 1
    worst = {}

    def over(code, value, lo=-math.inf, hi=math.inf):
        e = max(lo - value, value - hi)
        if e > 0:
            worst[code] = max(worst.get(code, 0.0), e)

    for i in range(N + 1):
        over("uav_speed", uav[i, 3], 0.0, L.uav_v_max)
        over("ugv_speed", ugv[i, 2], 0.0, L.ugv_v_max)
        over("uav_pitch", uav[i, 5], -L.uav_pitch_max, L.uav_pitch_max)
        over("ugv_steer", ugv[i, 4], -L.ugv_steer_max, L.ugv_steer_max)
    for i in range(N):
        over("uav_acceleration", (uav[i + 1, 3] - uav[i, 3]) / DT, -L.uav_a_max, L.uav_a_max)
        over("ugv_acceleration", (ugv[i + 1, 2] - ugv[i, 2]) / DT, -L.ugv_a_max, L.ugv_a_max)
        over("uav_pitch_rate", (uav[i + 1, 5] - uav[i, 5]) / DT,
             -L.uav_pitch_rate_max, L.uav_pitch_rate_max)
        yaw_rate = _wrap(uav[i + 1, 6] - uav[i, 6]) / DT
        over("uav_yaw_rate", yaw_rate, -L.uav_yaw_rate_max, L.uav_yaw_rate_max)
        over("uav_bank", math.atan(uav[i, 3] * yaw_rate * math.cos(uav[i, 5]) / G),
             -L.uav_bank_max, L.uav_bank_max)
        over("ugv_steer_rate", (ugv[i + 1, 4] - ugv[i, 4]) / DT,
             -L.ugv_steer_rate_max, L.ugv_steer_rate_max)
        turn = abs(_wrap(ugv[i + 1, 3] - ugv[i, 3]))
        # Curvature is that of a moving car: a parked one's heading noise is no turn (its
        # heading change is held to Eq. 2 by the consistency check instead).
        if ugv[i, 2] > PARKED_SPEED:
            over("ugv_curvature", turn / (ugv[i, 2] * DT),
                 hi=math.tan(L.ugv_steer_max) / L.wheelbase_m)
        over("ugv_lateral_acceleration", ugv[i, 2] * turn / DT, hi=L.ugv_lat_acc_max)
        # The segment, sampled: both vehicles at the same fraction of it.
        du = math.dist(uav[i, :3], uav[i + 1, :3])
        dg = math.dist(ugv[i, :2], ugv[i + 1, :2])
        m = max(1, math.ceil(max(du, dg) / step_m))
        f = np.linspace(0.0, 1.0, m + 1)[:, None]
        p = uav[i, :3] + f * (uav[i + 1, :3] - uav[i, :3])
        q = ugv[i, :2] + f * (ugv[i + 1, :2] - ugv[i, :2])
        ground = world.height(q[:, 0], q[:, 1])
        h = p[:, 2] - ground
        for k in range(len(f)):
            over("band", h[k], L.h_min_m, L.h_max_m)
        over("uav_clearance", float(np.min(p[:, 2] - world.height(p[:, 0], p[:, 1]))),
             lo=L.uav_clearance_m)
        over("ugv_clearance", float(np.min(world.clearance(q[:, 0], q[:, 1]))),
             lo=L.ugv_clearance_m)
        link = np.sqrt((p[:, 0] - q[:, 0]) ** 2 + (p[:, 1] - q[:, 1]) ** 2 + h ** 2)
        over("link", float(link.max()), hi=L.link_max_m)
        for poly in world.nofly:
            inside = points_in_polygon(p[:, 0], p[:, 1], poly)
            if inside.any():
                worst["nofly"] = 1.0
    over("uav_goal", math.dist(uav[N, :3], sc.goal_uav), hi=1.0)
    over("ugv_goal", math.dist(ugv[N, :2], sc.goal_ugv), hi=1.0)
    return worst


# Codes the brute force checks, and by how much two honest implementations may differ
# near a bound (finite sampling of the segments for the geometric ones).
CHECKED = {"uav_speed": 1e-6, "ugv_speed": 1e-6, "uav_pitch": 1e-6, "ugv_steer": 1e-6,
           "uav_acceleration": 1e-6, "ugv_acceleration": 1e-6, "uav_pitch_rate": 1e-6,
           "uav_yaw_rate": 1e-6, "uav_bank": 1e-6, "ugv_steer_rate": 1e-6,
           "ugv_curvature": 1e-6, "ugv_lateral_acceleration": 1e-6, "band": 0.02,
           "uav_clearance": 0.02, "ugv_clearance": 0.02, "link": 0.02, "nofly": 0.0,
           "uav_goal": 1e-6, "ugv_goal": 1e-6}


def _compare(world, sc, uav, ugv):
    found = {v.constraint: v for v in agplan.verify(world, sc, uav, ugv)}
    brute = brute_force(world, sc, uav, ugv)
    for code, margin in CHECKED.items():
        excess = brute.get(code, 0.0)
        if excess > margin:
            assert code in found, (code, excess, sorted(found))
        if code in found and code != "nofly":
            v = found[code]
            assert excess > 0 or abs(v.value - v.limit) <= margin + 1e-6, (code, v.message)
    return found, brute


# --------------------------------------------------------------------------- properties

# The share of drawn cases a property must actually exercise (a guided plan to judge, a
# feasible result to check everywhere): a property that returns early on every case
# would pass having checked nothing.
MIN_PLANNED_SHARE = 0.8     # 55 of 61 today
MIN_FEASIBLE_SHARE = 0.5    # 6 of 6 today


def _tally():
    """A counter of the cases a property exercised, and how many it ran in all."""
    return {"ran": 0, "exercised": 0}


@pytest.mark.slow
def test_verifier_agrees_with_brute_force():
    tally = _tally()

    @settings(max_examples=examples(60))
    @given(case=worlds(), data=st.data())
    def check(case, data):
        tally["ran"] += 1
        world, sc = case
        from agplan.planners.guided import resolve_headings
        sc = resolve_headings(world, sc)
        try:
            gp = guided_plan(world, sc)
        except ValueError:
            event("no guided plan")
            return
        tally["exercised"] += 1
        uav, ugv = gp.uav.copy(), gp.ugv.copy()
        found, _ = _compare(world, sc, uav, ugv)          # the tracked plan as it is
        event(f"tracked plan feasible: {not found}")
        # Then damaged: states pushed, speeds and angles changed, at a few steps.
        for _ in range(data.draw(st.integers(1, 4))):
            i = data.draw(st.integers(1, sc.N))
            what = data.draw(st.sampled_from(["uav_xy", "uav_z", "ugv_xy", "uav_v", "ugv_v",
                                              "yaw", "heading", "pitch", "steer"]))
            d = data.draw(st.floats(-30.0, 30.0))
            col = {"uav_xy": (uav, [0, 1]), "uav_z": (uav, [2]), "ugv_xy": (ugv, [0, 1]),
                   "uav_v": (uav, [3]), "ugv_v": (ugv, [2]), "yaw": (uav, [6]),
                   "heading": (ugv, [3]), "pitch": (uav, [5]), "steer": (ugv, [4])}[what]
            scale = 0.05 if what in ("yaw", "heading", "pitch", "steer") else 1.0
            col[0][i, col[1]] += d * scale
        found, brute = _compare(world, sc, uav, ugv)
        event(f"damaged plan: {len(found)} codes from the verifier, {len(brute)} by brute force")

    check()
    assert tally["exercised"] >= MIN_PLANNED_SHARE * tally["ran"] > 0, tally


@pytest.mark.slow
def test_feasible_results_hold_everywhere_and_replay():
    tally = _tally()

    @settings(max_examples=examples(6))
    @given(case=worlds(), seed=st.integers(0, 2**32))
    def check(case, seed):
        tally["ran"] += 1
        world, sc = case
        runs = [agplan.plan(sc, world, particles=16, iterations=4, seed=seed, threads=t,
                            progress=False) for t in (1, 2)]
        a, b = runs
        # The same seed: the same bits whatever the number of threads.
        assert np.array_equal(a.uav, b.uav) and np.array_equal(a.ugv, b.ugv)
        assert np.array_equal(a.controls, b.controls) and a.objective == b.objective
        # The controls, integrated from the scenario's start, give the states.
        rollout = _core.simulate(planners.core_world(world), planners.core_scenario(a.scenario),
                                 np.ascontiguousarray(a.controls), _core.Margins.zero())
        assert np.abs(np.asarray(rollout["uav"])[:, :3] - a.uav[:, :3]).max() < 1e-6
        assert np.abs(np.asarray(rollout["ugv"])[:, :2] - a.ugv[:, :2]).max() < 1e-6
        event(f"feasible: {a.feasible}")
        if a.feasible:
            tally["exercised"] += 1
            brute = brute_force(world, a.scenario, a.uav, a.ugv)
            assert not {c: e for c, e in brute.items() if e > CHECKED[c] + 1e-6}, brute

    check()
    assert tally["exercised"] >= MIN_FEASIBLE_SHARE * tally["ran"] > 0, tally
