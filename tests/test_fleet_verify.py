"""The fleet verifier: pairs by the pair verifier, separation and extra links between
vehicles, against a brute-force check by dense sampling (NumPy only)."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from agplan.check.fleet_verify import closest_approach, fleet_metrics, verify_fleet
from agplan.check.verify import TOLERANCES
from agplan.model import bridge
from agplan.model.fleet import Fleet, Separation, Vehicle
from agplan.model.scenario import Limits, Scenario

from conftest import examples

TOL = TOLERANCES.bound
DENSE = 400       # samples per step of the brute-force check


def dense_min_distance(A, B, d):
    """Brute force: both points sampled DENSE times per step, linearly, least distance."""
    s = np.linspace(0.0, 1.0, DENSE + 1)
    PA = A[:-1, None, :d] + s[None, :, None] * (A[1:, None, :d] - A[:-1, None, :d])
    PB = B[:-1, None, :d] + s[None, :, None] * (B[1:, None, :d] - B[:-1, None, :d])
    return np.linalg.norm(PA - PB, axis=2).min(axis=1)


@settings(max_examples=examples(200))
@given(st.lists(st.floats(-50, 50), min_size=12, max_size=12))
def test_closest_approach_against_dense_sampling(c):
    A = np.array([c[0:3], c[3:6]], dtype=float)
    B = np.array([c[6:9], c[9:12]], dtype=float)
    exact, s = closest_approach(A, B)
    brute = dense_min_distance(A, B, 3)
    rel = np.linalg.norm((A[1] - B[1]) - (A[0] - B[0]))
    assert exact[0] <= brute[0] + 1e-9
    assert brute[0] - exact[0] <= rel / DENSE + 1e-9       # the sampling's own error
    assert 0.0 <= s[0] <= 1.0


def random_fleet_states(rng, N=12):
    """Two pairs of random (not dynamically consistent) states near each other; only the
    fleet's own codes are compared."""
    names = ("g1", "a1", "g2", "a2")
    base = np.array([500.0, 300.0])
    st_ = {}
    for n in names:
        xy = base + np.cumsum(rng.normal(0, 4, size=(N + 1, 2)), axis=0) + rng.normal(0, 6, 2)
        if n.startswith("a"):
            z = 15 + np.cumsum(rng.normal(0, 1.5, N + 1))
            st_[n] = np.column_stack([xy, z, np.zeros((N + 1, 4))])
        else:
            st_[n] = np.column_stack([xy, np.zeros((N + 1, 3))])
    vs = (Vehicle("g1", "ugv", tuple(st_["g1"][0, :2]), tuple(st_["g1"][-1, :2])),
          Vehicle("a1", "uav", tuple(st_["a1"][0, :3]), tuple(st_["a1"][-1, :3]), escorts="g1"),
          Vehicle("g2", "ugv", tuple(st_["g2"][0, :2]), tuple(st_["g2"][-1, :2])),
          Vehicle("a2", "uav", tuple(st_["a2"][0, :3]), tuple(st_["a2"][-1, :3]),
                  Limits(link_max_m=15.0), escorts="g2"))
    return Fleet(vehicles=vs, N=N, links=(("a1", "a2"),),
                 separation=Separation(uav_m=8.0, ugv_m=8.0)), st_


@settings(max_examples=examples(60))
@given(st.integers(0, 2**32 - 1))
def test_separation_and_links_against_brute_force(world, seed):
    fleet, states = random_fleet_states(np.random.default_rng(seed))
    found = {}
    for v in verify_fleet(world, fleet, states, max_listed=10**6):
        found.setdefault(v.constraint, set()).add(v.step)
        if v.constraint in ("uav_separation", "ugv_separation", "fleet_link"):
            assert set(v.vehicles) in ({"a1", "a2"}, {"g1", "g2"})
            assert v.message.startswith("/".join(v.vehicles) + ":")
    for kind, (a, b), d in (("uav", ("a1", "a2"), 3), ("ugv", ("g1", "g2"), 2)):
        brute = dense_min_distance(states[a], states[b], d)
        rel = np.linalg.norm(np.diff(states[a][:, :d] - states[b][:, :d], axis=0), axis=1)
        steps = found.get(f"{kind}_separation", set())
        for k in range(fleet.N):
            if brute[k] < 8.0 - TOL - 1e-9:
                assert k in steps, (kind, k, brute[k])
            if k in steps:
                assert brute[k] - rel[k] / DENSE < 8.0 - TOL + 1e-9
            elif brute[k] - rel[k] / DENSE >= 8.0 - TOL:
                assert k not in steps
    # UAV-UAV link: the 3-D distance over dense samples against a2's 15 m limit.
    s = np.linspace(0, 1, DENSE + 1)
    A, B = states["a1"][:, :3], states["a2"][:, :3]
    dist = np.linalg.norm((A[:-1, None] + s[None, :, None] * (A[1:, None] - A[:-1, None]))
                          - (B[:-1, None] + s[None, :, None] * (B[1:, None] - B[:-1, None])), axis=2)
    lim = fleet.link_limit("a1", "a2") + TOL
    link_steps = found.get("fleet_link", set())
    # The distance of two linear motions is convex in time: a state too far is flagged, a
    # flagged step has a state too far at one of its ends, and every dense sample too far
    # lies in a flagged step or before one.
    far = np.linalg.norm(A - B, axis=1) > lim
    assert set(np.nonzero(far)[0]) <= link_steps
    assert link_steps <= {k for k in range(fleet.N + 1) if far[k:k + 2].any()}
    for k in np.nonzero(dist.max(axis=1) > lim)[0]:
        assert k in link_steps or k + 1 in link_steps


def test_crossing_between_steps_is_caught(world):
    """Two UGVs pass 9.5 m apart halfway through a step, 12.4 m apart at both its ends."""
    N = 1
    g1 = np.zeros((N + 1, 5)); g1[:, 0] = [496.0, 504.0]; g1[:, 1] = 300.0
    g2 = np.zeros((N + 1, 5)); g2[:, 0] = [504.0, 496.0]; g2[:, 1] = 309.5
    a1 = np.zeros((N + 1, 7)); a1[:, 0] = 100.0
    a2 = np.zeros((N + 1, 7)); a2[:, 1] = 50.0
    vs = (Vehicle("g1", "ugv", (0, 0), (0, 0)), Vehicle("a1", "uav", (0, 0, 0), (0, 0, 0), escorts="g1"),
          Vehicle("g2", "ugv", (0, 0), (0, 0)), Vehicle("a2", "uav", (0, 0, 0), (0, 0, 0), escorts="g2"))
    fleet = Fleet(vehicles=vs, N=N)
    states = {"g1": g1, "g2": g2, "a1": a1, "a2": a2}
    assert np.hypot(*(g1[:, :2] - g2[:, :2]).T).min() > 12.0
    sep = [v for v in verify_fleet(world, fleet, states) if v.constraint == "ugv_separation"]
    assert len(sep) == 1 and sep[0].step == 0 and abs(sep[0].value - 9.5) < 1e-9
    assert sep[0].vehicles == ("g1", "g2") and "fraction 0.500" in sep[0].message


def straight_pair(world, x0, speed_steps=20, N=40, name_uav="a", name_ugv="g"):
    """A real (consistent) pair on the south road's straight (y = 68): both accelerate
    east, cruise, brake; returns (uav, ugv) states by the core's exact rollout."""
    sc = Scenario.from_points((x0, 68.0, 18.0), (x0, 68.0, 18.0), N=N, heading_uav=0.0,
                              heading_ugv=0.0)
    u = np.zeros((N, 5))
    u[:speed_steps // 2, 0] = u[:speed_steps // 2, 3] = 2.0
    u[speed_steps // 2:speed_steps, 0] = u[speed_steps // 2:speed_steps, 3] = -2.0
    uav, ugv, _, _ = bridge.exact_rollout(world, sc, u)
    return uav, ugv


def test_real_pairs_judged_per_pair_and_between(world):
    N = 40
    uav1, ugv1 = straight_pair(world, 460.0, N=N)
    uav2, ugv2 = straight_pair(world, 490.0, N=N)
    def fleet_for(u1, g1, u2, g2, **kw):
        vs = (Vehicle("g1", "ugv", tuple(g1[0, :2]), tuple(g1[-1, :2]), heading=0.0),
              Vehicle("a1", "uav", tuple(u1[0, :3]), tuple(u1[-1, :3]), escorts="g1", heading=0.0),
              Vehicle("g2", "ugv", tuple(g2[0, :2]), tuple(g2[-1, :2]), heading=0.0),
              Vehicle("a2", "uav", tuple(u2[0, :3]), tuple(u2[-1, :3]), escorts="g2", heading=0.0))
        return Fleet(vehicles=vs, N=N, **kw)
    fl = fleet_for(uav1, ugv1, uav2, ugv2, links=(("a1", "g2"),))
    states = {"g1": ugv1, "a1": uav1, "g2": ugv2, "a2": uav2}
    assert verify_fleet(world, fl, states) == []
    per, whole = fleet_metrics(world, fl, states)
    assert list(per) == ["g1", "a1", "g2", "a2"]
    assert abs(whole["min_ugv_separation_m"] - 30.0) < 1e-6
    assert per["a1"]["arrival_time_s"] is not None and "goal_deviation_m" in per["g1"]
    # A link too short for the 30 m between a1 and g2 (18 m over the road): flagged, named.
    short = fleet_for(uav1, ugv1, uav2, ugv2, links=(("a1", "g2"),))
    vs = list(short.vehicles)
    vs[2] = Vehicle("g2", "ugv", vs[2].start, vs[2].goal, Limits(link_max_m=30.0), heading=0.0)
    bad = [v for v in verify_fleet(world, short.with_(vehicles=tuple(vs)), states)]
    assert bad and all(v.constraint == "fleet_link" and v.vehicles == ("a1", "g2") for v in bad)
    # The second pair's UGV breaks its own bound: named alone; a UAV's bound: the UAV.
    u2 = uav2.copy(); u2[5, 2] = 60.0
    viol = verify_fleet(world, fl, {"g1": ugv1, "a1": uav1, "g2": ugv2, "a2": u2})
    assert viol and all("a2" in v.vehicles for v in viol)
    assert any(v.vehicles == ("a2", "g2") and v.constraint == "band" for v in viol)


def test_shared_ugv_reported_once_and_missing_named(world):
    N = 40
    uav1, ugv1 = straight_pair(world, 460.0, N=N)
    uav2 = uav1.copy(); uav2[:, 2] += 12.0
    ugv_bad = ugv1.copy(); ugv_bad[7, 4] = 1.0          # steering beyond its bound
    vs = (Vehicle("g1", "ugv", tuple(ugv1[0, :2]), tuple(ugv1[-1, :2]), heading=0.0),
          Vehicle("a1", "uav", tuple(uav1[0, :3]), tuple(uav1[-1, :3]), escorts="g1", heading=0.0),
          Vehicle("a2", "uav", tuple(uav2[0, :3]), tuple(uav2[-1, :3]), escorts="g1", heading=0.0))
    fl = Fleet(vehicles=vs, N=N, links=(("a1", "a2"),))
    assert verify_fleet(world, fl, {"g1": ugv1, "a1": uav1, "a2": uav2}) == []
    viol = verify_fleet(world, fl, {"g1": ugv_bad, "a1": uav1, "a2": uav2})
    steer = [v for v in viol if v.constraint == "ugv_steer"]
    assert len(steer) == 1 and steer[0].vehicles == ("g1",)
    # 12 m apart vertically: a separation of 15 m is broken at every step.
    tight = fl.with_(separation=Separation(uav_m=15.0))
    sep = [v for v in verify_fleet(world, tight, {"g1": ugv1, "a1": uav1, "a2": uav2})
           if v.constraint == "uav_separation"]
    assert sep and sep[0].vehicles == ("a1", "a2") and sep[0].count == N
    miss = verify_fleet(world, fl, {"g1": ugv1, "a1": uav1})
    assert [v.vehicles for v in miss] == [("a2",)] and miss[0].constraint == "missing"
