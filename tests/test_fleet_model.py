"""The fleet as data: Vehicle, Fleet, validation naming the vehicle, the 1 + 1 case."""
import math
import re

import pytest

from agplan.model.fleet import Fleet, Separation, Vehicle
from agplan.model.scenario import Limits, experiment


def two_pairs(**kw):
    vs = (Vehicle("g1", "ugv", (440, 70), (890, 1100)),
          Vehicle("a1", "uav", (440, 70, 18), (890, 1100, 18), escorts="g1"),
          Vehicle("g2", "ugv", (900, 250), (340, 520)),
          Vehicle("a2", "uav", (900, 250, 20), (340, 520, 20), escorts="g2"))
    return Fleet(vehicles=vs, **kw)


def test_from_scenario_is_the_pair_and_back():
    sc = experiment(1)
    fl = Fleet.from_scenario(sc)
    fl.validate()
    assert fl.names == ["uav", "ugv"]
    (pair,) = fl.pairs()
    assert (pair.uav, pair.ugv) == ("uav", "ugv")
    assert pair.scenario == sc


def test_pair_limits_take_each_kind_from_its_vehicle():
    fl = two_pairs()
    vs = list(fl.vehicles)
    vs[0] = Vehicle("g1", "ugv", (440, 70), (890, 1100), Limits(ugv_v_max=12.0, uav_v_max=1.0))
    vs[1] = Vehicle("a1", "uav", (440, 70, 18), (890, 1100, 18), Limits(uav_v_max=30.0, ugv_v_max=2.0),
                    escorts="g1")
    sc = fl.with_(vehicles=tuple(vs)).pairs()[0].scenario
    assert sc.limits.ugv_v_max == 12.0 and sc.limits.uav_v_max == 30.0
    assert sc.start_ugv == (440, 70) and sc.goal_uav == (890, 1100, 18)


def test_pairs_in_file_order():
    assert [(p.uav, p.ugv) for p in two_pairs().pairs()] == [("a1", "g1"), ("a2", "g2")]


@pytest.mark.parametrize("change, words", [
    (lambda vs: vs + [Vehicle("a1", "uav", (600, 68, 15), (600, 68, 15), escorts="g1")],
     ["'a1'", "two vehicles"]),
    (lambda vs: vs[:3] + [Vehicle("a2", "uav", (900, 250, 20), (340, 520, 20), escorts="g9")],
     ["'a2'", "'g9'", "no vehicle"]),
    (lambda vs: vs[:3] + [Vehicle("a2", "uav", (900, 250, 20), (340, 520, 20))],
     ["'a2'", "escorts"]),
    (lambda vs: vs[:3] + [Vehicle("a2", "uav", (900, 250, 20), (340, 520, 20), escorts="a1")],
     ["'a2'", "a uav"]),
    (lambda vs: vs[:3], ["'g2'", "no UAV escorts"]),
    (lambda vs: vs[:2] + [Vehicle("g2", "ugv", (445, 72), (340, 520)), vs[3]],
     ["'g2'", "separation.ugv_m"]),
    (lambda vs: vs[:3] + [Vehicle("a2", "uav", (441, 70, 20), (340, 520, 20), escorts="g2")],
     ["'a2'", "separation.uav_m"]),
    (lambda vs: vs[:3] + [Vehicle("a2", "uav", (900, 250), (340, 520, 20), escorts="g2")],
     ["'a2'", "start"]),
    # goals closer than the separation: never feasible, refused before planning
    (lambda vs: vs[:2] + [Vehicle("g2", "ugv", (900, 250), vs[0].goal[:2]), vs[3]],
     ["'g2'", "goal", "separation.ugv_m"]),
    (lambda vs: vs[:3] + [Vehicle("a2", "boat", (900, 250, 20), (340, 520, 20), escorts="g2")],
     ["'a2'", "kind"]),
    (lambda vs: vs[:3] + [Vehicle("a2", "uav", (900, 250, 20), (340, 520, 20), Limits(h_min_m=-1.0),
                                  escorts="g2")],
     ["'a2'", "h_min_m"]),
])
def test_validate_names_the_vehicle(change, words):
    fl = two_pairs()
    fl = fl.with_(vehicles=tuple(change(list(fl.vehicles))))
    with pytest.raises(ValueError) as e:
        fl.validate()
    for w in words:
        assert w in str(e.value), str(e.value)


def test_links_and_separation_validated():
    with pytest.raises(ValueError, match=r"links\[0\].*'zz'"):
        two_pairs(links=(("a1", "zz"),)).validate()
    with pytest.raises(ValueError, match="itself"):
        two_pairs(links=(("a1", "a1"),)).validate()
    with pytest.raises(ValueError, match="separation.uav_m"):
        two_pairs(separation=Separation(uav_m=-1.0)).validate()
    two_pairs(links=(("a1", "a2"),)).validate()
    assert two_pairs().link_limit("a1", "g2") == 70.0


def test_validate_with_world_names_the_pair(world):
    fl = two_pairs()
    vs = list(fl.vehicles)
    vs[2] = Vehicle("g2", "ugv", (900, 600), (340, 520))   # in the mountains
    with pytest.raises(ValueError, match=r"'a2'/'g2'.*start_ugv"):
        fl.with_(vehicles=tuple(vs)).validate(world)
    two_pairs().validate(world)


def test_from_scenario_refuses_a_moving_start():
    with pytest.raises(ValueError, match="speed_ugv"):
        Fleet.from_scenario(experiment(1).with_(speed_ugv=3.0))
    assert math.isclose(Fleet.from_scenario(experiment(2)).vehicle("uav").start[2], 18.0)


@pytest.mark.parametrize("sep, words", [
    (Separation(uav_m=-1.0), ["separation.uav_m", ">= 0", "-1.0"]),
    (Separation(ugv_m=math.nan), ["separation.ugv_m", "finite", "nan"]),
    (Separation(ugv_m="ten"), ["separation.ugv_m", "a number", "'ten'"]),
    (Separation(uav_m=True), ["separation.uav_m", "a number", "True"]),
])
def test_a_bad_separation_names_the_key_and_the_value(sep, words):
    with pytest.raises(ValueError) as e:
        two_pairs(separation=sep).validate()
    for w in words:
        assert w in str(e.value), (w, str(e.value))


def _with_first(**kw):
    vs = list(two_pairs().vehicles)
    vs[1] = Vehicle(**{**vars(vs[1]), **kw})
    return Fleet(vehicles=tuple(vs))


@pytest.mark.parametrize("kw, words", [
    (dict(heading=math.nan), ["vehicle 'a1': heading", "finite", "nan"]),
    (dict(heading="north"), ["vehicle 'a1': heading", "a number", "or None", "'north'"]),
    (dict(heading=True), ["vehicle 'a1': heading", "True"]),
    (dict(limits={"h_max_m": 5}), ["vehicle 'a1': limits", "agplan.Limits", "{'h_max_m': 5}"]),
    (dict(kind="boat"), ["vehicle 'a1': kind", "uav, ugv", "'boat'"]),
])
def test_a_bad_vehicle_field_names_the_vehicle_the_key_and_the_value(kw, words):
    with pytest.raises(ValueError) as e:
        _with_first(**kw).validate()
    for w in words:
        assert w in str(e.value), (w, str(e.value))


def test_a_separation_that_is_not_one_is_named():
    with pytest.raises(ValueError, match=re.escape("separation must be an agplan.Separation, got 10")):
        two_pairs(separation=10).validate()
