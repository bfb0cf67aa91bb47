"""One judgement: the reported F charges a constraint penalty exactly when the verifier finds
a violation (goal misses aside: the terminal terms charge those), and the core's
evaluate_states agrees with its NumPy oracle on random seeded states."""
import dataclasses

import numpy as np
import pytest

from agplan import _core
from agplan.check.verify import excess, verify
from agplan.model import reference
from agplan.model.bridge import core_margins, core_scenario, core_world
from agplan.scenario import Margins, Scenario, experiment
from agplan.world import World

DT = 0.2
SQUARE = [(60.0, 75.0), (70.0, 75.0), (70.0, 85.0), (60.0, 85.0)]
GOAL_CODES = {"uav_goal", "ugv_goal"}


def make_world(nofly=(SQUARE,)):
    """300 m x 120 m, 2 m cells, flat with a 25 m cone at (90, 70), a road along y = 40
    (drivable |y - 40| <= 15) and the no-fly zones."""
    xs, ys = np.arange(151) * 2.0, np.arange(61) * 2.0
    X, Y = np.meshgrid(xs, ys)
    elev = np.maximum(0.0, 25.0 * (1 - np.hypot(X - 90, Y - 70) / 10))
    return World(elev, np.abs(Y - 40) <= 15, 2.0, (0.0, 0.0), [np.array(p) for p in nofly])


WORLD = make_world()


def scenario(uav0, ugv0, N, **kw):
    return Scenario(start_uav=tuple(uav0), goal_uav=tuple(uav0), start_ugv=tuple(ugv0),
                    goal_ugv=tuple(ugv0), N=N, dt=DT, heading_uav=kw.pop("heading_uav", 0.0),
                    heading_ugv=kw.pop("heading_ugv", 0.0), **kw)


def rollout(sc, controls):
    """States of `controls` by the NumPy reference, the goals moved to where they end."""
    r = reference.simulate(None, sc, controls)
    sc = sc.with_(goal_uav=tuple(r.uav[-1, :3]), goal_ugv=tuple(r.ugv[-1, :2]))
    return sc, r.uav.copy(), r.ugv.copy()


def judged(sc, uav, ugv, world=WORLD, margins=Margins.zero()):
    return _core.evaluate_states(core_world(world), core_scenario(sc), np.ascontiguousarray(uav),
                                 np.ascontiguousarray(ugv), core_margins(margins))


def violations(sc, uav, ugv, world=WORLD):
    return [v for v in verify(world, sc, uav, ugv) if v.constraint not in GOAL_CODES]


def assert_one_judgement(sc, uav, ugv, world=WORLD):
    """The verifier's verdict and the reported penalty say the same; returns the verdict."""
    vs = violations(sc, uav, ugv, world)
    pen = judged(sc, uav, ugv, world)["terms"]["punish_constraints"]
    assert (pen == 0.0) == (not vs), (pen, [str(v) for v in vs[:3]])
    return not vs


# --- random seeded cases, both outcomes --------------------------------------------------

def random_flight(rng, N=60):
    """Both vehicles along the road from x = 11 with random smooth controls: some cases
    stay clean, others break the band, the link, clearances or the lateral limits."""
    sc = scenario((11.0, 40.0 + rng.uniform(-3, 3), rng.uniform(12, 30)), (11.0, 40.0), N)
    t = np.arange(N) * DT
    c = np.zeros((N, 5))
    for k, amp in enumerate((4.0, 0.05, 0.25, 3.0, 0.3)):
        c[:, k] = rng.uniform(0, amp) * np.sin(rng.uniform(0.2, 1.5) * t + rng.uniform(0, 6))
    c[:15, [0, 3]] += rng.uniform(0, 4)                 # get moving
    return rollout(sc, c)


@pytest.mark.parametrize("seed", range(40))
def test_random_flights_are_judged_as_the_verifier_judges_them(seed):
    sc, uav, ugv = random_flight(np.random.default_rng(seed))
    assert_one_judgement(sc, uav, ugv)


def test_random_flights_give_both_verdicts():
    # The cases above are worth something only if both verdicts occur among them.
    verdicts = {not violations(*random_flight(np.random.default_rng(s))) for s in range(40)}
    assert verdicts == {True, False}


@pytest.mark.parametrize("seed", range(12))
def test_hovering_beside_a_no_fly_zone(seed):
    # The square's west edge is x = 60; the SDF grid reads negative up to about a metre
    # outside it, the exact polygon does not.
    d = np.random.default_rng(seed).uniform(-1.0, 1.0) if seed else 0.5
    sc = scenario((60.0 - d, 80.0, 20.0), (60.0 - d, 48.0), 20)
    sc, uav, ugv = rollout(sc, np.zeros((20, 5)))
    accepted = assert_one_judgement(sc, uav, ugv)
    assert accepted == (d > 0)
    out = judged(sc, uav, ugv)
    if d < 0:
        assert out["excess"]["nofly"] == pytest.approx(21 * (-d - 1e-6), rel=1e-9)
    if d == 0.5:   # the optimiser's grid charges this plan, the reported F does not
        sim = _core.simulate(core_world(WORLD), core_scenario(sc), np.zeros((20, 5)))
        assert sim["terms"]["punish_constraints"] == 0.0
        assert sim["optimiser_terms"]["punish_constraints"] > 1e6


@pytest.mark.parametrize("seed", range(12))
def test_cutting_a_corner_between_states(seed):
    # 8 m steps south-east past the square's south-west corner (60, 75), the line a random
    # distance off it (> 0: into the square): a cut shorter than the 0.5 m sampling is
    # found by the exact edge test. The UGV keeps pace below on the road.
    off = np.random.default_rng(seed).uniform(-0.3, 0.3)
    along = np.array([1.0, -1.0]) / np.sqrt(2)
    into = np.array([1.0, 1.0]) / np.sqrt(2)
    p0 = np.array([60.0, 75.0]) + off * into - 4.5 * 8.0 * along
    N = 9
    sc = scenario((*p0, 20.0), (p0[0], 40.0), N, heading_uav=-np.pi / 4, speed_uav=40.0,
                  speed_ugv=40.0 / np.sqrt(2))
    sc, uav, ugv = rollout(sc, np.zeros((N, 5)))
    accepted = assert_one_judgement(sc, uav, ugv)
    assert accepted == (off <= 0)
    assert (judged(sc, uav, ugv)["excess"]["nofly"] > 0) == (off > 0)


def test_parked_vehicle_with_rounding_noise_is_clean():
    N = 30
    sc, uav, ugv = rollout(scenario((30.0, 40.0, 20.0), (30.0, 40.0), N), np.zeros((N, 5)))
    ugv[1:, 2] = 1e-15                                    # parked, not quite zero
    ugv[1::2, 3] += 4.4e-16                               # one ulp of heading noise
    assert violations(sc, uav, ugv) == []
    assert judged(sc, uav, ugv)["terms"]["punish_constraints"] == 0.0
    ugv[12:, 3] += 0.3                                    # turned on the spot: Eq. 2 forbids it
    assert {v.constraint for v in violations(sc, uav, ugv)} == {"ugv_heading_consistency"}
    assert_one_judgement(sc, uav, ugv)


# --- the core against its oracle on random seeded states ---------------------------------

def perturbed_states(rng, sc, world):
    box = reference.control_box(sc.limits)
    u = rng.uniform(-1, 1, (sc.N, 5)) * box * 0.3
    u[:, 0] += 0.3 * box[0]
    u[:, 3] += 0.3 * box[3]
    r = reference.simulate(world, sc, u)
    uav, ugv = r.uav.copy(), r.ugv.copy()
    # Noise of every size on a few states: breaks rates, consistency and geometry too.
    for A in (uav, ugv):
        rows = rng.choice(sc.N + 1, size=sc.N // 10, replace=False)
        A[rows] += rng.normal(0, 1, (len(rows), A.shape[1])) * rng.choice([1e-7, 1e-3, 0.3, 3.0])
    return uav, ugv


@pytest.mark.parametrize("margins", [Margins.zero(), Margins()], ids=["no-margins", "margins"])
@pytest.mark.parametrize("exp", [1, 3])
def test_evaluate_states_matches_the_oracle(world, exp, margins):
    rng = np.random.default_rng(100 + exp)
    sc = experiment(exp).with_(heading_uav=1.1, heading_ugv=0.7, N=150)
    for _ in range(4):
        uav, ugv = perturbed_states(rng, sc, world)
        out = judged(sc, uav, ugv, world, margins)
        controls, want = reference.objective_from_states(world, sc, uav, ugv, margins=margins,
                                                             penalty=excess)
        np.testing.assert_allclose(out["controls"], controls, rtol=1e-12, atol=1e-12)
        for k, v in want.items():
            assert out["terms"][k] == pytest.approx(v, rel=1e-9, abs=1e-9), k
        per_code = excess(world, sc, uav, ugv, margins=margins)
        for code, v in out["excess"].items():
            assert v == pytest.approx(per_code.get(code, 0.0), rel=1e-9, abs=1e-9), code
        assert out["terms"]["punish_constraints"] > 0


def test_evaluate_states_rejects_a_wrong_horizon_and_charges_nan(world):
    sc = experiment(1).with_(heading_uav=1.1, heading_ugv=0.7, N=20)
    r = reference.simulate(world, sc, np.zeros((20, 5)))
    with pytest.raises(ValueError, match="N"):
        judged(sc, r.uav[:-1], r.ugv[:-1], world)
    uav = r.uav.copy()
    uav[5, 2] = np.nan
    out = judged(sc, uav, r.ugv, world)
    assert out["terms"]["F"] == np.inf and out["excess"]["finite"] == np.inf
    assert excess(world, sc, uav, r.ugv)["finite"] == np.inf


def test_lateral_limits_off_drops_only_those_checks():
    sc, uav, ugv = random_flight(np.random.default_rng(3))
    off = sc.with_(limits=dataclasses.replace(sc.limits, ugv_lat_acc_max=np.inf,
                                              uav_bank_max=np.inf))
    a, b = judged(sc, uav, ugv)["excess"], judged(off, uav, ugv)["excess"]
    assert b["uav_bank"] == b["ugv_lateral_acceleration"] == 0.0
    for code in set(a) - {"uav_bank", "ugv_lateral_acceleration"}:
        assert a[code] == b[code], code
    assert excess(WORLD, sc, uav, ugv, lateral_limits=False).keys() == (
        excess(WORLD, sc, uav, ugv).keys() - {"uav_bank", "ugv_lateral_acceleration"})
