"""The NumPy oracle (agplan.model.reference) against hand-computed steps and objective terms."""
import math

import numpy as np
import pytest

from agplan.model.reference import G, TERM_KEYS, objective, simulate, step
from agplan.scenario import Limits, Margins, Scenario

DT = 0.2
LIM = Limits()


class AnalyticWorld:
    """World lookups as simple closed forms, so that every term can be computed by hand."""
    nofly = []

    def height(self, x, y):
        return 0.5 * np.asarray(x) + 0.25 * np.asarray(y)

    def clearance(self, x, y):
        return 4.0 + np.asarray(x)          # below d_ugv = 5 until x = 1

    def nofly_sdf(self, x, y):
        return 0.5 - np.asarray(x) + 0.0 * np.asarray(y)   # "inside" beyond x = 0.5


def uav_state(x=0.0, y=0.0, z=20.0, v=0.0, roll=0.0, pitch=0.0, yaw=0.0):
    return np.array([x, y, z, v, roll, pitch, yaw])


def ugv_state(x=0.0, y=0.0, v=0.0, heading=0.0, steer=0.0):
    return np.array([x, y, v, heading, steer])


# --- single steps ------------------------------------------------------------------------

def test_straight_line_constant_speed():
    s, g, u, roll = step(uav_state(1.0, 2.0, 20.0, v=10.0, yaw=0.3),
                         ugv_state(3.0, 4.0, v=8.0, heading=-0.4), np.zeros(5), DT, LIM)
    np.testing.assert_allclose(s, [1.0 + 10 * math.cos(0.3) * DT, 2.0 + 10 * math.sin(0.3) * DT,
                                   20.0, 10.0, 0.0, 0.0, 0.3], atol=1e-15)
    np.testing.assert_allclose(g, [3.0 + 8 * math.cos(-0.4) * DT, 4.0 + 8 * math.sin(-0.4) * DT,
                                   8.0, -0.4, 0.0], atol=1e-15)
    np.testing.assert_array_equal(u, np.zeros(5))
    assert roll == 0.0


def test_climb_moves_along_pitch():
    s, _, _, _ = step(uav_state(v=10.0, pitch=0.2, yaw=0.0), ugv_state(), np.zeros(5), DT, LIM)
    np.testing.assert_allclose(s[:3], [10 * math.cos(0.2) * DT, 0.0, 20 + 10 * math.sin(0.2) * DT])


def test_constant_rate_turn():
    s0, g0 = uav_state(v=10.0, yaw=0.0), ugv_state(v=10.0, steer=0.2)
    c = np.array([0.0, 0.0, 0.5, 0.0, 0.0])
    s, g, u, roll = step(s0, g0, c, DT, LIM)
    # Position uses the heading at the start of the step (explicit Euler).
    np.testing.assert_allclose(s[:2], [10 * DT, 0.0], atol=1e-15)
    assert s[6] == pytest.approx(0.5 * DT)
    assert roll == pytest.approx(math.atan(10 * 0.5 / G))
    assert s[4] == roll
    assert g[3] == pytest.approx(10 * math.tan(0.2) / 2.5 * DT)
    assert g[4] == pytest.approx(0.2)
    # Two more steps keep the rate: yaw grows linearly, roll stays.
    for _ in range(2):
        s, g, u, roll = step(s, g, c, DT, LIM)
    assert s[6] == pytest.approx(1.5 * DT)
    assert roll == pytest.approx(math.atan(10 * 0.5 / G))
    assert g[3] == pytest.approx(3 * 10 * math.tan(0.2) / 2.5 * DT)


def test_speed_clamped_at_v_max_and_zero():
    c = np.array([20.0, 0.0, 0.0, 10.0, 0.0])
    s, g, u, _ = step(uav_state(v=44.0), ugv_state(v=44.5), c, DT, LIM)
    assert u[0] == pytest.approx((45.0 - 44.0) / DT) and s[3] == pytest.approx(45.0)
    assert u[3] == pytest.approx((45.0 - 44.5) / DT) and g[2] == pytest.approx(45.0)
    c = np.array([-20.0, 0.0, 0.0, -10.0, 0.0])
    s, g, u, _ = step(uav_state(v=1.0), ugv_state(v=0.5), c, DT, LIM)
    assert u[0] == pytest.approx(-1.0 / DT) and s[3] == pytest.approx(0.0, abs=1e-15)
    assert u[3] == pytest.approx(-0.5 / DT) and g[2] == pytest.approx(0.0, abs=1e-15)
    # A vehicle at rest cannot brake further.
    s, g, u, _ = step(uav_state(v=0.0), ugv_state(v=0.0), c, DT, LIM)
    assert u[0] == 0.0 and u[3] == 0.0 and s[3] == 0.0 and g[2] == 0.0


def test_pitch_and_steer_clamped_at_their_bounds():
    c = np.array([0.0, 0.5, 0.0, 0.0, 0.8])
    s, g, u, _ = step(uav_state(pitch=0.45), ugv_state(steer=0.55), c, DT, LIM)
    assert u[1] == pytest.approx(0.05 / DT) and s[5] == pytest.approx(0.5)
    assert u[4] == pytest.approx(0.05 / DT) and g[4] == pytest.approx(0.6)
    s, g, u, _ = step(uav_state(pitch=-0.48), ugv_state(steer=-0.58), -c, DT, LIM)
    assert u[1] == pytest.approx(-0.02 / DT) and s[5] == pytest.approx(-0.5)
    assert u[4] == pytest.approx(-0.02 / DT) and g[4] == pytest.approx(-0.6)
    # Inside the bounds nothing is clamped.
    s, g, u, _ = step(uav_state(pitch=0.1), ugv_state(steer=0.1), c, DT, LIM)
    np.testing.assert_allclose(u, c)


def test_commands_outside_the_box_are_clipped_to_it():
    c = np.array([100.0, -3.0, 7.0, -50.0, 9.0])
    _, _, u, roll = step(uav_state(v=20.0), ugv_state(v=20.0), c, DT, LIM)
    np.testing.assert_allclose(u, [20.0, -0.5, 1.0, -10.0, 0.8])
    assert roll == pytest.approx(math.atan(20.0 * 1.0 / G))


def test_step_broadcasts_over_leading_axes():
    rng = np.random.default_rng(1)
    s = np.concatenate([rng.uniform(0, 100, (4, 3, 3)), rng.uniform(0, 45, (4, 3, 1)),
                        np.zeros((4, 3, 1)), rng.uniform(-0.5, 0.5, (4, 3, 1)),
                        rng.uniform(-4, 4, (4, 3, 1))], axis=-1)
    g = np.concatenate([rng.uniform(0, 100, (4, 3, 2)), rng.uniform(0, 45, (4, 3, 1)),
                        rng.uniform(-4, 4, (4, 3, 1)), rng.uniform(-0.6, 0.6, (4, 3, 1))], axis=-1)
    c = rng.uniform(-1, 1, (4, 3, 5)) * [25, 0.6, 1.2, 12, 1.0]
    out = step(s, g, c, DT, LIM)
    assert [o.shape for o in out] == [(4, 3, 7), (4, 3, 5), (4, 3, 5), (4, 3)]
    for i in range(4):
        for j in range(3):
            one = step(s[i, j], g[i, j], c[i, j], DT, LIM)
            for a, b in zip(out, one):
                np.testing.assert_array_equal(a[i, j], b)


# --- simulate ----------------------------------------------------------------------------

def small_scenario(N=3, **kw):
    base = dict(start_uav=(0.0, 0.0, 20.0), goal_uav=(10.0, 0.0, 25.0), start_ugv=(0.0, 0.0),
                goal_ugv=(10.0, 0.0), N=N, dt=DT, heading_uav=0.0, heading_ugv=0.0)
    base.update(kw)
    return Scenario(**base)


def test_simulate_start_state_and_roll_storage():
    sc = small_scenario(N=4, heading_uav=0.7, heading_ugv=None)
    c = np.array([[10, 0, 0, 5, 0], [0, 0, 0.5, 0, 0], [0, 0, 1, 0, 0], [0, 0, -1, 0, 0]], float)
    r = simulate(None, sc, c)
    assert r.uav.shape == (5, 7) and r.ugv.shape == (5, 5)
    assert r.controls.shape == (4, 5) and r.roll_rate.shape == (4,)
    np.testing.assert_array_equal(r.uav[0, [0, 1, 2, 3, 5, 6]], [0, 0, 20, 0, 0, 0.7])
    np.testing.assert_array_equal(r.ugv[0], [0, 0, 0, 0.0, 0])     # None heading -> 0.0
    roll = [0.0, math.atan(2 * 0.5 / G), math.atan(2 * 1.0 / G), math.atan(-2 * 1.0 / G)]
    np.testing.assert_allclose(r.uav[:4, 4], roll, atol=1e-15)     # state i carries roll_i
    assert r.uav[4, 4] == r.uav[3, 4]                              # the last keeps roll_{N-1}
    np.testing.assert_allclose(r.roll_rate, np.diff(roll, prepend=0.0) / DT, atol=1e-12)


def test_simulate_rejects_a_wrong_horizon():
    with pytest.raises(ValueError, match="scenario.N"):
        simulate(None, small_scenario(N=3), np.zeros((4, 5)))


# --- objective on a hand-built 3-step case -----------------------------------------------

def hand_case():
    lim = Limits(uav_bank_max=0.05, ugv_lat_acc_max=0.01)
    sc = small_scenario(N=3, start_uav=(0.0, 0.0, 8.0), limits=lim)
    c = np.array([[10.0, 0.0, 0.5, 5.0, 0.4],
                  [0.0, 0.0, 0.5, 0.0, 0.0],
                  [-5.0, 0.0, 0.0, 0.0, 0.0]])
    # UAV, written out step by step (pitch stays 0, z stays 8).
    v = [0.0, 2.0, 2.0, 1.0]
    yaw = [0.0, 0.1, 0.2, 0.2]
    x = [0.0, 0.0, 2 * math.cos(0.1) * DT, 2 * math.cos(0.1) * DT + 2 * math.cos(0.2) * DT]
    y = [0.0, 0.0, 2 * math.sin(0.1) * DT, 2 * math.sin(0.1) * DT + 2 * math.sin(0.2) * DT]
    roll = [0.0, math.atan(2 * 0.5 / G), 0.0]
    rr = [0.0, roll[1] / DT, -roll[1] / DT]
    # UGV.
    gv = [0.0, 1.0, 1.0, 1.0]
    steer = [0.0, 0.08, 0.08, 0.08]
    h2 = 1.0 * math.tan(0.08) / 2.5 * DT
    gx = [0.0, 0.0, 0.2, 0.2 + math.cos(h2) * DT]
    gy = [0.0, 0.0, 0.0, math.sin(h2) * DT]
    return sc, c, dict(v=v, yaw=yaw, x=x, y=y, roll=roll, rr=rr, gv=gv, steer=steer, gx=gx, gy=gy)


def test_hand_case_states():
    sc, c, e = hand_case()
    r = simulate(None, sc, c)
    np.testing.assert_allclose(r.uav[:, 0], e["x"], atol=1e-14)
    np.testing.assert_allclose(r.uav[:, 1], e["y"], atol=1e-14)
    np.testing.assert_allclose(r.uav[:, 3], e["v"], atol=1e-14)
    np.testing.assert_allclose(r.uav[:, 6], e["yaw"], atol=1e-14)
    np.testing.assert_allclose(r.uav[:3, 4], e["roll"], atol=1e-14)
    np.testing.assert_allclose(r.roll_rate, e["rr"], atol=1e-12)
    np.testing.assert_allclose(r.ugv[:, 0], e["gx"], atol=1e-14)
    np.testing.assert_allclose(r.ugv[:, 1], e["gy"], atol=1e-14)
    np.testing.assert_allclose(r.ugv[:, 4], e["steer"], atol=1e-14)
    np.testing.assert_allclose(r.controls, c, atol=1e-14)      # nothing clamped here


def expected_terms(sc, e, m, lateral):
    lim, w = sc.limits, sc.weights
    z, H = 8.0, lambda px, py: 0.5 * px + 0.25 * py
    t = {k: 0.0 for k in TERM_KEYS}
    pen = 0.0
    for i in (1, 2, 3):
        h = z - H(e["gx"][i], e["gy"][i])
        t["F_UAV_H"] += (h - 22.5) ** 2
        t["F_UAV_D"] += math.dist((e["x"][i], e["y"][i], z), (10.0, 0.0, 25.0))
        t["F_UGV_D"] += math.dist((e["gx"][i], e["gy"][i]), (10.0, 0.0))
        pen += max(0, 10 + m.band - h) + max(0, h - (35 - m.band))
        pen += max(0, 2 + m.clearance - (z - H(e["x"][i], e["y"][i])))
        pen += max(0, 5 + m.clearance - (4.0 + e["gx"][i]))
        pen += max(0, m.nofly - (0.5 - e["x"][i]))
        d = math.sqrt((e["x"][i] - e["gx"][i]) ** 2 + (e["y"][i] - e["gy"][i]) ** 2 + h ** 2)
        pen += max(0, d - (70 - m.link))
        if lateral:
            lat = e["gv"][i] ** 2 * abs(math.tan(e["steer"][i])) / 2.5
            pen += max(0, lat - (lim.ugv_lat_acc_max - m.lat))
    if lateral:
        pen += sum(max(0, abs(r) - (lim.uav_bank_max - m.bank)) for r in e["roll"])
    rr = e["rr"]
    t["F_UAV_E"] = (100 + rr[0] ** 2 + 0.25) + (rr[1] ** 2 + 0.25) + (25 + rr[2] ** 2)
    t["F_UGV_E"] = (25 + 0.16) + 0 + 0
    t["punish_uav"] = 1e7 * math.dist((e["x"][3], e["y"][3], z), (10.0, 0.0, 25.0))
    t["punish_ugv"] = 1e7 * math.dist((e["gx"][3], e["gy"][3]), (10.0, 0.0))
    t["punish_constraints"] = 1e6 * pen
    t["F_plain_sum"] = t["F_UAV_H"] + t["F_UAV_E"] + t["F_UAV_D"] + t["F_UGV_E"] + t["F_UGV_D"]
    t["F"] = (w.b1 * t["F_UAV_H"] + w.b2 * t["F_UAV_E"] + w.b3 * t["F_UAV_D"] + w.b4 * t["F_UGV_E"]
              + w.b5 * t["F_UGV_D"] + t["punish_uav"] + t["punish_ugv"] + t["punish_constraints"])
    return t, pen


@pytest.mark.parametrize("lateral", [True, False])
@pytest.mark.parametrize("margins", [Margins.zero(), Margins()])
def test_hand_case_terms(lateral, margins):
    sc, c, e = hand_case()
    want, pen = expected_terms(sc, e, margins, lateral)
    assert pen > 0
    got = objective(AnalyticWorld(), sc, c, margins=margins, lateral_limits=lateral)
    assert set(got) == set(TERM_KEYS)
    for k in TERM_KEYS:
        assert isinstance(got[k], float)
        assert got[k] == pytest.approx(want[k], rel=1e-12, abs=1e-9), k


def test_lateral_limits_switch_only_drops_lat_and_bank():
    sc, c, _ = hand_case()
    on = objective(AnalyticWorld(), sc, c)
    off = objective(AnalyticWorld(), sc, c, lateral_limits=False)
    assert on["punish_constraints"] > off["punish_constraints"]
    for k in ("F_UAV_H", "F_UAV_E", "F_UAV_D", "F_UGV_E", "F_UGV_D", "punish_uav", "punish_ugv"):
        assert on[k] == off[k]
    # With the limits switched off in Limits (inf) the two agree.
    sc_inf = sc.with_(limits=Limits(uav_bank_max=math.inf, ugv_lat_acc_max=math.inf))
    a = objective(AnalyticWorld(), sc_inf, c)
    b = objective(AnalyticWorld(), sc_inf, c, lateral_limits=False)
    assert a["punish_constraints"] == b["punish_constraints"]


# --- vectorised over particles -----------------------------------------------------------

def random_controls(rng, shape):
    box = np.array([20.0, 0.5, 1.0, 10.0, 0.8])
    return rng.uniform(-1, 1, shape + (5,)) * box


@pytest.mark.parametrize("seed", range(5))
def test_batch_equals_one_by_one(seed):
    rng = np.random.default_rng(seed)
    sc = small_scenario(N=40, start_uav=(5.0, -3.0, 21.0), start_ugv=(5.0, -3.0),
                        heading_uav=rng.uniform(-3, 3), heading_ugv=rng.uniform(-3, 3))
    c = random_controls(rng, (6, sc.N))
    c[0] *= 3.0                                  # one particle outside the box
    world = AnalyticWorld()
    rb = simulate(world, sc, c)
    ob = objective(world, sc, c, margins=Margins())
    for k in range(len(c)):
        r1 = simulate(world, sc, c[k])
        np.testing.assert_array_equal(rb.uav[k], r1.uav)
        np.testing.assert_array_equal(rb.ugv[k], r1.ugv)
        np.testing.assert_array_equal(rb.controls[k], r1.controls)
        np.testing.assert_array_equal(rb.roll_rate[k], r1.roll_rate)
        o1 = objective(world, sc, c[k], margins=Margins())
        for key in TERM_KEYS:
            assert ob[key][k] == pytest.approx(o1[key], rel=1e-14, abs=1e-12), key


@pytest.mark.parametrize("seed", range(20))
def test_random_rollouts_stay_in_bounds_and_integrate_their_controls(seed):
    rng = np.random.default_rng(100 + seed)
    sc = small_scenario(N=60)
    r = simulate(None, sc, random_controls(rng, (8, sc.N)) * rng.uniform(0.5, 2.0))
    lim = sc.limits
    assert np.all(np.isfinite(r.uav)) and np.all(np.isfinite(r.ugv))
    assert np.all(r.uav[..., 3] >= -1e-12) and np.all(r.uav[..., 3] <= lim.uav_v_max + 1e-12)
    assert np.all(r.ugv[..., 2] >= -1e-12) and np.all(r.ugv[..., 2] <= lim.ugv_v_max + 1e-12)
    assert np.all(np.abs(r.uav[..., 5]) <= lim.uav_pitch_max + 1e-12)
    assert np.all(np.abs(r.ugv[..., 4]) <= lim.ugv_steer_max + 1e-12)
    box = np.array([20.0, 0.5, 1.0, 10.0, 0.8])
    assert np.all(np.abs(r.controls) <= box + 1e-12)
    # The states are the integral of the effective controls.
    np.testing.assert_allclose(np.diff(r.uav[..., 3], axis=1), r.controls[..., 0] * DT, atol=1e-12)
    np.testing.assert_allclose(np.diff(r.uav[..., 5], axis=1), r.controls[..., 1] * DT, atol=1e-12)
    np.testing.assert_allclose(np.diff(r.uav[..., 6], axis=1), r.controls[..., 2] * DT, atol=1e-12)
    np.testing.assert_allclose(np.diff(r.ugv[..., 2], axis=1), r.controls[..., 3] * DT, atol=1e-12)
    np.testing.assert_allclose(np.diff(r.ugv[..., 4], axis=1), r.controls[..., 4] * DT, atol=1e-12)
