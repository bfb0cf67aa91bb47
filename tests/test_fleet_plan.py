"""Planning a fleet: the 1 + 1 fleet is today's plan; pairs coordinated by delays; a
UGV with two UAVs; the verdict is the fleet verifier's."""
from pathlib import Path

import numpy as np
import pytest

import agplan
from agplan.check.fleet_verify import verify_fleet
from agplan.fleet_plan import plan_fleet
from agplan.io.fleet_file import load_fleet
from agplan.model.fleet import Fleet

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "fleet"
SMALL = dict(particles=40, iterations=20, progress=False)


def test_one_plus_one_is_todays_plan(world):
    sc = agplan.experiment(1)
    want = agplan.plan(sc, world, seed=5, **SMALL)
    got = plan_fleet(Fleet.from_scenario(sc), world, seed=5, **SMALL)
    assert got.objective["F"] == want.objective["F"]
    assert np.array_equal(got.states["uav"], want.uav) and np.array_equal(got.states["ugv"], want.ugv)
    assert got.feasible == want.feasible and got.coordination[0]["delay_s"] == 0.0
    assert np.array_equal(got.controls["ugv"], want.controls[:, 3:])


def test_convoy_coordinated_and_judged(world):
    fleet = load_fleet(EXAMPLES / "convoy.yaml")[0]
    res = plan_fleet(fleet, world, seed=1, **SMALL)
    assert [c["uav"] for c in res.coordination] == ["lead_eye", "middle_eye", "last_eye"]
    assert res.feasible == (verify_fleet(world, fleet, res.states) == [])
    assert [v.message for v in res.violations] == [v.message for v in verify_fleet(world, fleet, res.states)]
    for c in res.coordination:
        k = int(round(c["delay_s"] / fleet.dt))
        s = res.states[c["ugv"]]
        assert np.array_equal(s[:k + 1], np.repeat(s[:1], k + 1, axis=0))   # waits at its start
    # A delayed pair is charged no penalty when the fleet is feasible (its headings are
    # judged as plan() judges them).
    if res.feasible:
        assert all(o["punish_constraints"] == 0.0 for o in res.objective["pairs"].values())
    assert set(res.metrics) == set(fleet.names)
    assert res.fleet_metrics["min_ugv_separation_m"] is not None


def test_shared_ugv_keeps_one_trajectory(world):
    fleet = load_fleet(EXAMPLES / "relay.yaml")[0]
    res = plan_fleet(fleet, world, seed=1, smooth=False, **SMALL)
    first = res.pairs[0]
    assert len(res.pairs) == 1                       # one UGV: one planner run
    assert np.array_equal(res.states["truck"], first.ugv)
    assert res.coordination[1]["how"].startswith("sibling") or not res.feasible
    if res.coordination[1]["how"].startswith("sibling"):
        assert res.feasible
        assert res.fleet_metrics["min_uav_separation_m"] >= fleet.separation.uav_m
    assert set(res.objective["vehicles"]) == {"truck", "eye", "relay"}


def test_a_shared_ugv_is_smoothed_with_its_uavs(world):
    # The relay's UGV and both its UAVs smoothed together: every pair verified, the fleet
    # as feasible as the raw plan, no vehicle's heading change higher, and F the fleet's
    # own scenarios' (the first pair is planned in a height layer: not that layer's band).
    from agplan.check.verify import verify
    from agplan.model import bridge
    fleet = load_fleet(EXAMPLES / "relay.yaml")[0]
    raw = plan_fleet(fleet, world, seed=1, smooth=False)
    res = plan_fleet(fleet, world, seed=1)
    notes = [c.get("smoothing", "") for c in res.coordination]
    assert raw.feasible and res.feasible, [v.message for v in res.violations]
    assert all(n.startswith("smoothed with its 2 UAVs") for n in notes), notes
    assert not np.array_equal(res.states["truck"], raw.states["truck"])
    for name in fleet.names:
        assert (res.metrics[name]["heading_change_rad"]
                <= raw.metrics[name]["heading_change_rad"] + 1e-9), name
    for pair in fleet.pairs():
        assert verify(world, pair.scenario, res.states[pair.uav], res.states[pair.ugv]) == []
        want = bridge.evaluate_states(world, pair.scenario, res.states[pair.uav],
                                      res.states[pair.ugv], lateral_limits=True)[1]
        for term in ("F_UAV_H", "F_UAV_D"):   # of the UAV's own band, not the layer's
            assert res.objective["vehicles"][pair.uav][term] == pytest.approx(
                want[term], rel=1e-9), (pair.uav, term)
    # Smoothing moves F by well under a percent, as for a single pair.
    assert res.objective["F"] == pytest.approx(raw.objective["F"], rel=0.005)


def test_bad_fleet_raises_naming_the_vehicle(world):
    fleet = load_fleet(EXAMPLES / "convoy.yaml")[0]
    vs = list(fleet.vehicles)
    vs[3] = agplan.model.fleet.Vehicle("middle_eye", "uav", (490, 68, 90), (846, 1085, 18),
                                       escorts="middle")
    with pytest.raises(ValueError, match="middle_eye"):
        plan_fleet(fleet.with_(vehicles=tuple(vs)), world, seed=1, **SMALL)


def test_a_conflict_nothing_clears_is_replanned_then_reported(world):
    """Head-on on a road 20 m wide for the UGVs' centres: 25 m of separation cannot hold
    when they pass, whatever the delay or the seed; the verifier says so by name."""
    from agplan.model.fleet import Separation
    fleet = load_fleet(EXAMPLES / "head_on.yaml")[0].with_(separation=Separation(ugv_m=25.0))
    res = plan_fleet(fleet, world, seed=1, replans=2, refine=False, **SMALL)
    # Only the later pair of the kept order is planned again (the other's plan is what
    # its delays were searched against), once per attempt.
    assert res.runtime_s["plans"] == 4 and sorted(c["plans"] for c in res.coordination) == [1, 3]
    assert not res.feasible
    sep = [v for v in res.violations if v.constraint == "ugv_separation"]
    assert sep and sep[0].vehicles == ("north", "south")
    assert sep[0].message.startswith("north/south: ugv_separation")
    assert res.coordination[1]["conflict_steps"] > 0


def test_a_pass_that_delays_cannot_clear_is_refined_jointly(world):
    """Head-on with 14 m between the UGVs on a road 20 m wide: the pairs must take lanes.
    The coordination (delays, a replan) leaves a conflict; the joint refinement of both
    pairs' knots (planners.fleet_refine: the core's FleetSwarmPlanner) clears it, and the
    verifier agrees."""
    from agplan.model.fleet import Separation
    fleet = load_fleet(EXAMPLES / "head_on.yaml")[0].with_(separation=Separation(ugv_m=14.0))
    res = plan_fleet(fleet, world, seed=1, replans=1, **SMALL)
    ref = res.settings["refinement"]
    assert ref["start_metres"] > 0 and ref["accepted"] and ref["metres"] == 0.0
    assert ref["core"] == "FleetSwarmPlanner" and ref["status"] == "solved"
    assert ref["conflict_steps"]["before"] > ref["conflict_steps"]["after"] == [0, 0]
    assert ref["evaluations"] == ref["particles"] * (ref["iterations"] + 1)
    assert res.feasible and verify_fleet(world, fleet, res.states) == []
    assert res.fleet_metrics["min_ugv_separation_m"] >= 14.0
    assert all(c["how"].endswith("refined jointly with the other pairs") for c in res.coordination)
    # The refined pairs are the tracker's rollouts of the knots they carry.
    from agplan.planners.guided import resolve_headings
    from agplan.planners.swarm import rollout_knots, tracker_config
    for p, pr in zip(fleet.pairs(), res.pairs):
        uav, ugv = rollout_knots(world, resolve_headings(world, p.scenario),
                                 tracker_config(pr.settings), np.asarray(pr.extra["knots"]))
        assert np.array_equal(uav, pr.uav) and np.array_equal(ugv, pr.ugv)


def test_the_core_fleet_swarm_names_a_bad_field(world):
    """The joint refinement's request is checked by the core, field by field."""
    from agplan import _core
    from agplan.model.scenario import Margins
    from agplan.planners import fleet_refine
    from agplan.planners.guided import resolve_headings
    from agplan.planners.swarm import centreline_knots
    fleet = Fleet.from_scenario(agplan.experiment(1))
    pairs = fleet.pairs()
    sc = resolve_headings(world, pairs[0].scenario)
    tracker = _core.TrackerConfig()
    knots = [centreline_knots(tracker, sc, Margins())]
    with pytest.raises(ValueError, match=r"pairs\[0\]\.delay must be in \[0, N\), got 500"):
        fleet_refine.refine_knots(world, fleet, pairs, [sc], [tracker], [sc.N], knots, seed=1)
    with pytest.raises(ValueError, match=r"initial\[0\] must be K x 5P = 16 x 5"):
        fleet_refine.refine_knots(world, fleet, pairs, [sc], [tracker], [0], [knots[0][:4]],
                                  seed=1)


def test_priority_order_lets_the_front_pair_go_first(world):
    """Two pairs on the south road's straight, the faster one behind and first in the
    file: only the order front-first clears the conflict, by delaying the one behind."""
    from agplan.fleet_plan import _coordinate, _in_order
    from agplan.model.fleet import Vehicle

    def straight(x0, acc, steps):
        return _straight(world, x0, acc, steps)

    # behind: 48 m in 8 s; front: 100 m in 20 s, caught up with after about 5 s.
    behind, front = straight(450.0, 3.0, 20), straight(480.0, 1.0, 50)
    vs = (Vehicle("gb", "ugv", tuple(behind.ugv[0, :2]), tuple(behind.ugv[-1, :2]), heading=0.0),
          Vehicle("ab", "uav", tuple(behind.uav[0, :3]), tuple(behind.uav[-1, :3]), escorts="gb",
                  heading=0.0),
          Vehicle("gf", "ugv", tuple(front.ugv[0, :2]), tuple(front.ugv[-1, :2]), heading=0.0),
          Vehicle("af", "uav", tuple(front.uav[0, :3]), tuple(front.uav[-1, :3]), escorts="gf",
                  heading=0.0))
    fleet = Fleet(vehicles=vs, N=150)
    groups = fleet.pairs()
    planned = {"gb": behind, "gf": front}
    assert verify_fleet(world, fleet, {"gb": behind.ugv, "ab": behind.uav, "gf": front.ugv,
                                       "af": front.uav})     # they do conflict undelayed
    assert _in_order(world, fleet, groups, planned)[0] > 0     # the file's order: no delay clears it
    delays = {"gb": 0, "gf": 0}
    conflicts = _coordinate(world, fleet, groups, planned, delays)
    assert conflicts == {"gb": 0, "gf": 0}
    assert delays["gf"] == 0 and delays["gb"] > 0


def _straight(world, x0, acc, steps, N=150):
    """A pair driving east on the south road's straight: speeding up at `acc` for `steps`
    steps, braking as long, then standing (uav, ugv states)."""
    from types import SimpleNamespace

    from agplan.model import bridge
    from agplan.model.scenario import Scenario
    sc = Scenario.from_points((x0, 68.0, 18.0), (x0, 68.0, 18.0), N=N, heading_uav=0.0,
                              heading_ugv=0.0)
    u = np.zeros((N, 5))
    u[:steps, 0] = u[:steps, 3] = acc
    u[steps:2 * steps, 0] = u[steps:2 * steps, 3] = -acc
    uav, ugv, _, _ = bridge.exact_rollout(world, sc, u)
    return SimpleNamespace(uav=uav, ugv=ugv)


def test_conflict_table_sums_what_the_whole_check_counts(world):
    """The coordination's table (pairwise counts, each computed once) gives the count of
    one check of a group against all the placed ones, at every delay tried."""
    from agplan.fleet_plan import ConflictTable, _conflicts
    from agplan.model.fleet import delayed_states
    from agplan.model.fleet import Vehicle
    plans = [_straight(world, 450.0, 3.0, 20), _straight(world, 480.0, 1.0, 50),
             _straight(world, 520.0, 2.0, 25)]
    vs = []
    for j, p in enumerate(plans):
        vs += [Vehicle(f"g{j}", "ugv", tuple(p.ugv[0, :2]), tuple(p.ugv[-1, :2]), heading=0.0),
               Vehicle(f"a{j}", "uav", tuple(p.uav[0, :3]), tuple(p.uav[-1, :3]),
                       escorts=f"g{j}", heading=0.0)]
    fleet = Fleet(vehicles=tuple(vs), N=150, links=(("a0", "g1"),))
    groups = {p.ugv: p for p in fleet.pairs()}
    table = ConflictTable(world, fleet)
    seen = set()
    for k0, k1, k2 in ((0, 0, 0), (5, 0, 10), (0, 20, 5), (15, 15, 0)):
        placed = [(groups["g0"], plans[0], k0), (groups["g1"], plans[1], k1)]
        fixed = {}
        for g, p, k in placed:
            fixed[g.uav], fixed[g.ugv] = delayed_states(p.uav, k), delayed_states(p.ugv, k)
        new = {"a2": delayed_states(plans[2].uav, k2), "g2": delayed_states(plans[2].ugv, k2)}
        want = _conflicts(world, fleet, fixed, new)
        assert table.count(groups["g2"], plans[2], k2, placed) == want
        seen.add(want)
    assert len(seen) > 1 and max(seen) > 0      # the cases do differ, and conflict
