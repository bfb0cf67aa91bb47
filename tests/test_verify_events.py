"""The verifier with time-stamped zones (issue 20): a no-fly zone binds the UAV, a road
block the UGV (its exact distance to the polygon at least the UGV clearance), each from its
time on; a delay is no constraint."""
import numpy as np
import pytest

from agplan.check.verify import CONSTRAINTS, verify
from agplan.model.events import Event
from agplan.model.scenario import Scenario
from agplan.world import World

DT, V, N = 0.2, 10.0, 100          # 20 s at 10 m/s along y = 40: x from 10 to 210


@pytest.fixture(scope="module")
def road():
    rows, cols = 40, 150
    y = np.arange(rows)[:, None] * 2.0 * np.ones((1, cols))
    return World(np.zeros((rows, cols)), np.abs(y - 40.0) <= 14.0, 2.0, (0.0, 0.0), [])


def _straight():
    x = 10.0 + V * DT * np.arange(N + 1)
    uav = np.column_stack([x, np.full(N + 1, 40.0), np.full(N + 1, 20.0), np.full(N + 1, V),
                           np.zeros((N + 1, 3))])
    ugv = np.column_stack([x, np.full(N + 1, 40.0), np.full(N + 1, V), np.zeros((N + 1, 2))])
    uav[0, 3] = ugv[0, 2] = V
    sc = Scenario(start_uav=(10.0, 40.0, 20.0), goal_uav=(float(x[-1]), 40.0, 20.0),
                  start_ugv=(10.0, 40.0), goal_ugv=(float(x[-1]), 40.0), N=N, dt=DT,
                  heading_uav=0.0, heading_ugv=0.0, speed_uav=V, speed_ugv=V)
    return sc, uav, ugv


def _box(x0, x1, y0, y1):
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def test_the_trajectory_is_feasible_without_events(road):
    sc, uav, ugv = _straight()
    assert verify(road, sc, uav, ugv) == []


def test_a_zone_binds_the_uav_from_its_time_on(road):
    sc, uav, ugv = _straight()
    zone = _box(105, 115, 30, 50)              # the UAV is over it for t in [9.5, 10.5] s
    hit = verify(road, sc, uav, ugv, events=[Event.nofly(5.0, zone)])
    assert {v.constraint for v in hit} == {"nofly"}
    assert "no-fly zone" in hit[0].message and "event 0" in hit[0].message
    assert hit[0].step == 47                     # x = 104 -> 106 enters at t = 9.5 s
    assert verify(road, sc, uav, ugv, events=[Event.nofly(10.6, zone)]) == []
    # From 10.2 s on only the part still inside counts: steps 51 (x 112) and 52 (x 114).
    late = verify(road, sc, uav, ugv, events=[Event.nofly(10.2, zone)], max_listed=10)
    assert sorted({v.step for v in late}) == [51, 52]
    # The states' times start at t0: the same zone at 15 s binds a plan that starts at 6 s.
    assert verify(road, sc, uav, ugv, events=[Event.nofly(15.0, zone)], t0=6.0) != []


def test_a_crossing_between_samples_is_caught(road):
    sc, uav, ugv = _straight()
    sliver = _box(100.1, 100.3, 30, 50)          # narrower than the 0.5 m samples
    assert {v.constraint for v in verify(road, sc, uav, ugv,
                                         events=[Event.nofly(0.0, sliver)])} == {"nofly"}


def test_a_block_binds_the_ugv_with_its_clearance(road):
    sc, uav, ugv = _straight()
    beside = _box(100, 110, 44.5, 50)            # 4.5 m beside the road's line: too near
    hit = verify(road, sc, uav, ugv, events=[Event.block(0.0, beside)])
    assert {v.constraint for v in hit} == {"road_block"} and "road_block" in CONSTRAINTS
    assert hit[0].limit == pytest.approx(sc.limits.ugv_clearance_m)
    assert verify(road, sc, uav, ugv, events=[Event.block(0.0, _box(100, 110, 45.5, 50))]) == []
    # A block the UGV has passed when it appears binds nothing.
    assert verify(road, sc, uav, ugv, events=[Event.block(12.0, beside)]) == []
    # The UAV flies over a block freely: the zone of the same place is its.
    assert {v.constraint for v in verify(road, sc, uav, ugv, events=[
        Event.nofly(0.0, beside)])} == set()


def test_a_delay_is_no_constraint(road):
    sc, uav, ugv = _straight()
    assert verify(road, sc, uav, ugv, events=[Event.delay(1.0, "ugv", 5.0)]) == []
