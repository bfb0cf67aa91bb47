"""Replanning during the mission (issue 20): replan() from a reached state, simulate() and
`agplan simulate` on held-out scenarios with events built here (a new zone ahead of the
UAV, a delayed UGV, a road cut on the only route): every executed trajectory passes the
verifier with the events and an independent NumPy check (tests/mission_oracle.py), is
continuous at every replan, and the cut road ends in a safe stop (no_solution, exit 3)."""
import json
import math
import re
import time

import numpy as np
import pytest

import agplan
import mission_oracle
from agplan import cli
from agplan.check.verify import verify
from agplan.model.events import Event

SMALL = dict(particles=60, iterations=40, smooth=False, progress=False)
# Replans capped by iterations, not by the clock (a deadline on a loaded machine would make
# the runs differ): a budget that does not bind.
REPLAN = dict(budget_s=30.0, replan_iterations=30)


def _box(c, h):
    c = np.asarray(c, float)[:2]
    return [tuple(c + d) for d in ((-h, -h), (h, -h), (h, h), (-h, h))]


@pytest.fixture(scope="module")
def plans(world):
    """A small plan of each experiment used, seed 2 (made once)."""
    return {n: agplan.plan(agplan.experiment(n), world, seed=2, **SMALL) for n in (1, 2, 3, 4)}


@pytest.fixture(scope="module")
def world_npz(world, tmp_path_factory):
    p = tmp_path_factory.mktemp("world") / "paper.npz"
    world.save(p)
    return p


def test_replan_starts_exactly_at_the_reached_state(world, plans):
    r = plans[1]
    zone = Event.nofly(20.0, _box(r.uav[150], 15))
    later = Event.nofly(60.0, _box(r.uav[300], 15))
    n = agplan.replan(r, 20.0, events=[zone, later], budget_s=30.0, iterations=30)
    assert n.extra["t0_s"] == pytest.approx(20.0)
    assert n.scenario.N == r.scenario.N - 100
    # Every state; the roll is the coordinated turn of the segment that starts there.
    state = [0, 1, 2, 3, 5, 6]
    assert np.array_equal(n.uav[0, state], r.uav[100, state]) and np.array_equal(n.ugv[0], r.ugv[100])
    sc = n.scenario
    assert (sc.speed_uav, sc.pitch_uav, sc.heading_uav) == tuple(r.uav[100, [3, 5, 6]])
    assert (sc.speed_ugv, sc.heading_ugv, sc.steer_ugv) == tuple(r.ugv[100, [2, 3, 4]])
    # The zone known at 20 s binds it; the one of 60 s is not known yet.
    assert [e["t"] for e in n.extra["events"]] == [20.0]
    assert n.feasible, [v.message for v in n.violations]
    assert verify(world, sc, n.uav, n.ugv, events=[zone], t0=20.0) == []
    info = n.extra["replan"]
    assert info["F_before"] > 1e6 > info["F_after"]     # the old plan flew into the zone
    with pytest.raises(ValueError, match="t must be within"):
        agplan.replan(r, 100.0, events=[zone])
    for bad in (0, math.nan, "1s", True):
        with pytest.raises(ValueError, match=f"^budget_s must be .*, got {re.escape(repr(bad))}$"):
            agplan.replan(r, 20.0, events=[zone], budget_s=bad)
    with pytest.raises(ValueError, match=r"events\[0\]\.delay\.vehicle"):
        agplan.replan(r, 20.0, events=[Event.delay(20.0, "truck", 2.0)])


def _held_out(plans):
    r2, r3, r4 = plans[2], plans[3], plans[4]
    return {
        # A zone appears ahead of the UAV, where it would be 6 s later.
        "zone_ahead_exp2": (2, [Event.nofly(10.0, _box(r2.uav[80], 15))]),
        # The UGV is held up for 6 s; later a zone appears ahead.
        "delayed_ugv_exp3": (3, [Event.delay(12.0, "ugv", 6.0),
                                 Event.nofly(24.0, _box(r3.uav[150], 12))]),
        "zone_and_delay_exp4": (4, [Event.nofly(6.0, _box(r4.uav[60], 12)),
                                    Event.delay(14.0, "ugv", 3.0)]),
    }


@pytest.mark.parametrize("case", ["zone_ahead_exp2", "delayed_ugv_exp3", "zone_and_delay_exp4"])
def test_a_simulated_mission_holds_every_constraint_from_its_events_time(case, world, plans,
                                                                       world_npz, tmp_path):
    n, events = _held_out(plans)[case]
    first = plans[n]
    sim = agplan.simulate(first.scenario, world, events, first=first, **REPLAN)
    ex = sim.executed
    assert sim.status == "solved" and sim.feasible, [v.message for v in ex.violations]
    assert len(sim.replans) == len(events) and all(e["feasible"] for e in sim.replans)
    sim.save(tmp_path / "run")
    assert mission_oracle.check(tmp_path / "run", world_npz) == []
    doc = json.loads((tmp_path / "run" / "result.json").read_text())
    assert doc["events"] == [e.to_dict() for e in sorted(events, key=lambda e: e.t)]
    assert [r["event"] for r in doc["replans"]] == doc["events"]
    dt = first.scenario.dt
    for k, entry in enumerate(doc["replans"]):
        assert entry["plan"] == f"plans/{k + 1}"
        # Continuous at the replan: the plan starts at the state reached, to the bit.
        p = agplan.io.results.load_result(tmp_path / "run" / entry["plan"])
        step = int(round(entry["t_replan"] / dt))
        assert np.array_equal(p[1][0], ex.uav[step]) and np.array_equal(p[2][0], ex.ugv[step])
        assert p[0]["t0_s"] == pytest.approx(entry["t_replan"])
    for ev in events:
        if ev.kind == "delay":     # brakes from t, stands still until t + s
            a, b = int(np.ceil(ev.t / dt)), int(np.floor(ev.end / dt))
            v = ex.ugv[a:b + 1, 2]
            assert np.all(np.diff(v) <= 0) and v[-1] == 0.0
    assert cli.main(["verify", str(tmp_path / "run")]) == 0


def test_the_oracle_sees_a_zone_from_its_time_and_a_control_that_does_not_replay(
        world, plans, world_npz, tmp_path):
    r = plans[1]
    sim = agplan.simulate(r.scenario, world, [Event.delay(5.0, "ugv", 2.0)], first=r, **REPLAN)
    sim.save(tmp_path / "run")
    assert mission_oracle.check(tmp_path / "run", world_npz) == []
    doc = json.loads((tmp_path / "run" / "result.json").read_text())
    # A zone round where the UAV is at 30 s (on its way): broken from 25 s on, not from 35 s.
    for t, broken in ((25.0, True), (35.0, False)):
        zone = {"t": t, "kind": "nofly", "polygon": [list(p) for p in _box(sim.executed.uav[150], 8)]}
        (tmp_path / "run" / "result.json").write_text(json.dumps(dict(doc, events=[zone])))
        found = mission_oracle.check(tmp_path / "run", world_npz)
        assert bool(found) is broken and all("event 0" in f for f in found)
        # agplan verify reads the events too.
        assert cli.main(["verify", str(tmp_path / "run")]) == (3 if broken else 0)
    csv = tmp_path / "run" / "trajectory.csv"
    lines = csv.read_text().splitlines()
    cells = lines[200].split(",")
    cells[-2] = str(float(cells[-2]) + 0.5)          # one UGV acceleration changed
    lines[200] = ",".join(cells)
    csv.write_text("\n".join(lines) + "\n")
    assert any("replay" in f for f in mission_oracle.check(tmp_path / "run", world_npz))


def test_an_event_after_the_pair_has_arrived_keeps_the_plan(world, plans):
    # Nothing is left to plan once both are on their goals: the plan that holds is kept
    # (not a safe stop, status no_solution, exit 3).
    first = plans[1]
    t_late = first.scenario.dt * (first.scenario.N - 20)
    far = Event.nofly(t_late, [(100.0, 1000.0), (140.0, 1000.0), (140.0, 1040.0), (100.0, 1040.0)])
    sim = agplan.simulate(first.scenario, world, [far], first=first, **REPLAN)
    assert sim.status == "solved" and sim.feasible, sim.replans
    assert not sim.replans[0].get("safe_stop")
    assert sim.replans[0]["status"] == "solved"


def test_a_road_cut_on_the_only_route_ends_in_a_safe_stop(world, plans, world_npz, tmp_path,
                                                          capsys):
    r = plans[1]
    cut = _box(r.ugv[95], 14)                       # the road ahead of the UGV at 10 s
    (tmp_path / "events.yaml").write_text(
        "events:\n  - {t: 10.0, block: %s}\n" % json.dumps([list(p) for p in cut]))
    out = tmp_path / "run"
    code = cli.main(["simulate", "--experiment", "1", "--events", str(tmp_path / "events.yaml"),
                     "--out", str(out), "--particles", "60", "--iterations", "40", "--seed", "2"])
    text = capsys.readouterr().out
    assert code == 3, text
    doc = json.loads((out / "result.json").read_text())
    assert doc["status"] == "no_solution" and "safe stop" in doc["message"]
    entry = doc["replans"][0]
    assert entry["safe_stop"] and entry["status"] == "no_solution" and "no road" in entry["message"]
    # Only the goals are missed: standing still, clear of the block, link and band kept.
    assert {v["constraint"] for v in doc["violations"]} == {"uav_goal", "ugv_goal"}
    assert mission_oracle.check(out, world_npz) == []
    assert (out / "replans.png").stat().st_size > 10_000
    assert cli.main(["verify", str(out)]) == 3
    assert cli.main(["verify", str(out / "plans" / "0")]) == 0


def test_bad_events_exit_2_naming_the_event(tmp_path, capsys, no_planning):
    (tmp_path / "e.yaml").write_text(
        "events:\n  - {t: 5, nofly: [[600, 300], [650, 300]]}\n"
        "  - {t: 7, delay: {vehicle: truck, s: 2}}\n")
    code = cli.main(["simulate", "--experiment", "1", "--events", str(tmp_path / "e.yaml"),
                     "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert code == 2
    assert "events[0].nofly" in err and "events[1].delay.vehicle" in err and "'truck'" in err
    assert not (tmp_path / "run").exists()
    code = cli.main(["simulate", "--experiment", "1", "--events", str(tmp_path / "e.yaml"),
                     "--out", str(tmp_path / "run"), "--replan-budget", "-1"])
    assert code == 2 and "--replan-budget" in capsys.readouterr().err


@pytest.mark.slow
def test_a_budgeted_replan_costs_a_tenth_of_a_cold_plan(world, plans):
    """The budget as a ratio to a cold plan (agplan.plan at the paper's 600 x 1000) from the
    same state in the same world, timed in the same run: never an absolute time. (The
    quality against the cold plan is benchmarks/replan.py's, at the paper's settings.)"""
    from agplan.mission import world_with
    r = plans[1]
    zone = Event.nofly(20.0, _box(r.uav[150], 15))
    n = agplan.replan(r, 20.0, events=[zone], budget_s=0.2)
    t = time.perf_counter()
    cold = agplan.plan(n.scenario, world_with(world, [zone]), seed=1, progress=False,
                       smooth=False)
    cold_s = time.perf_counter() - t
    assert cold.feasible, [v.message for v in cold.violations]
    assert n.extra["replan"]["wall_s"] <= 0.1 * cold_s
    # Within the budget the plan followed is feasible or a safe stop (only its goals
    # missed), never one that breaks a constraint: on a loaded machine the swarm may get
    # few iterations.
    assert n.feasible or (n.extra["replan"]["safe_stop"] and {
        v.constraint for v in n.violations} == {"uav_goal", "ugv_goal"})
