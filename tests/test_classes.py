"""Route classes (planners/classes.py): each road path and each side of every no-fly zone
within the UAV's reach is a class; plan() screens them, plans the best and records them
all as result.json's `alternatives`."""
import json

import numpy as np
import pytest

import agplan
from agplan.model.scenario import Margins
from agplan.planners.classes import ClassSearch, enumerate_classes, link_reach, seed_knots
from agplan.planners.guided import resolve_headings
from agplan.planners.route import core_route
from agplan.planners.swarm import rollout_knots
from agplan.world import World
from agplan.world.grid import circle
from agplan.world.roads import road_paths
from conftest import validate_result_file

ROAD_Y = 60.0
# Small swarms: what is checked is the bookkeeping, not the quality of the plans.
# Classes asked for: unasked, plan() screens them only from 160 particles and 100,000
# particle-iterations.
SMALL = {"particles": 40, "iterations": 16, "progress": False, "classes": True}


def _segments_distance(X, Y, polyline):
    d = np.full(X.shape, np.inf)
    for a, b in zip(polyline[:-1], polyline[1:]):
        a, b = np.asarray(a, float), np.asarray(b, float)
        v = b - a
        t = np.clip(((X - a[0]) * v[0] + (Y - a[1]) * v[1]) / (v @ v), 0.0, 1.0)
        d = np.minimum(d, np.hypot(X - a[0] - t * v[0], Y - a[1] - t * v[1]))
    return d


def road_world(polylines, size=(400.0, 160.0), half=12.0, zones=()):
    """Flat ground (the UAV flies anywhere), drivable within `half` m of the polylines,
    circular no-fly zones (cx, cy, r)."""
    xs, ys = np.arange(0.0, size[0] + 1e-9, 2.0), np.arange(0.0, size[1] + 1e-9, 2.0)
    X, Y = np.meshgrid(xs, ys)
    d = np.full(X.shape, np.inf)
    for pl in polylines:
        d = np.minimum(d, _segments_distance(X, Y, pl))
    return World(np.zeros(X.shape), d <= half, 2.0, (0.0, 0.0), [circle(*z) for z in zones])


STRAIGHT = [[(10.0, ROAD_Y), (390.0, ROAD_Y)]]


def straight_scenario():
    return agplan.Scenario.from_points((20.0, ROAD_Y, 15.0), (380.0, ROAD_Y, 15.0), N=300)


@pytest.fixture(scope="module")
def zone_world():
    """A straight road along y = 60 and one zone just north of it (centre 10 m off the
    road, radius 15): the UAV can pass north (31 m off the road) or south (11 m)."""
    return road_world(STRAIGHT, zones=[(200.0, ROAD_Y + 10.0, 15.0)])


def _classes(world, sc):
    sc = resolve_headings(world, sc)
    return sc, enumerate_classes(world, sc, Margins())


def test_one_zone_beside_a_straight_road_gives_two_classes_on_opposite_sides(zone_world):
    sc, found = _classes(zone_world, straight_scenario())
    assert len(found) == 2
    centre = np.array([200.0, ROAD_Y + 10.0])
    signs = []
    for c in found:
        # The class's guided seed (the swarm's centreline knots on its route), rolled out.
        uav, _ = rollout_knots(zone_world, sc, agplan._core.TrackerConfig(),
                               seed_knots(agplan._core.TrackerConfig(), sc, Margins())[0],
                               core_route(c.route))
        k = int(np.argmin(np.abs(uav[:, 0] - centre[0])))
        # Signed side of the zone centre the UAV passes on: + north (left of the road,
        # which runs east), - south.
        side = np.sign(uav[k, 1] - centre[1])
        assert abs(uav[k, 1] - centre[1]) > 15.0, "the seed flies through the zone"
        signs.append(side)
        assert (("north" in c.description) == (side > 0)
                and ("south" in c.description) == (side < 0)), c.description
    assert sorted(signs) == [-1.0, 1.0]
    assert [c.default for c in found].count(True) == 1
    # The default class is the side the one route takes: the smaller detour, south.
    assert "south" in next(c for c in found if c.default).description


def test_a_zone_whose_far_side_is_out_of_the_links_reach_gives_one_class():
    # Radius 40 centred 40 m north of the road: south needs 6 m, north 86 m of offset,
    # beyond the link's horizontal reach (about 69 m at the band's bottom).
    w = road_world(STRAIGHT, size=(400.0, 240.0), zones=[(200.0, ROAD_Y + 40.0, 40.0)])
    assert link_reach(agplan.Limits()) < 86.0
    _, found = _classes(w, straight_scenario())
    assert len(found) == 1 and found[0].default
    assert "zone" not in found[0].description   # no choice to describe
    res = agplan.plan(straight_scenario(), w, seed=1, smooth=False, **SMALL)
    (alt,) = res.extra["alternatives"]
    assert alt["chosen"] and alt["screen_F"] is None and alt["stage"] == "final"
    assert alt["F"] == pytest.approx(res.objective["F"], rel=1e-12)
    assert res.settings["classes"]["count"] == 1


def test_a_fork_gives_two_road_paths_and_two_classes():
    fork = [[(10.0, 150.0), (100.0, 150.0), (140.0, 240.0), (260.0, 240.0), (300.0, 150.0),
             (390.0, 150.0)],
            [(100.0, 150.0), (130.0, 80.0), (270.0, 80.0), (300.0, 150.0)]]
    w = road_world(fork, size=(400.0, 300.0))
    paths = road_paths(w, (20.0, 150.0), (380.0, 150.0))
    assert len(paths) == 2
    mids = sorted(float(p[len(p) // 2, 1]) for p in paths)
    assert mids[0] < 100.0 < 200.0 < mids[1]     # one by the south branch, one by the north
    assert paths[0][len(paths[0]) // 2, 1] < 100.0  # the shorter, south, first
    sc = agplan.Scenario.from_points((20.0, 150.0, 15.0), (380.0, 150.0, 15.0), N=300)
    _, found = _classes(w, sc)
    assert sorted(c.road_index for c in found) == [0, 1]
    assert {c.description.split(" (")[0] for c in found} == {"road 0", "road 1"}
    assert found[0].road_index == 0 and "shortest" in found[0].description
    # The north branch is about 9 % longer: a length factor of 1.05 leaves one road.
    lengths = [float(np.sum(np.hypot(*np.diff(p, axis=0).T))) for p in paths]
    assert 1.05 < lengths[1] / lengths[0] < 1.3
    assert len(road_paths(w, (20.0, 150.0), (380.0, 150.0), length_factor=1.05)) == 1


def test_a_tree_of_roads_has_one_road_path(world):
    sc = agplan.experiment(1)
    assert len(road_paths(world, sc.start_ugv, sc.goal_ugv)) == 1


def test_alternatives_are_in_result_json_and_the_chosen_is_the_best_feasible(zone_world, tmp_path):
    res = agplan.plan(straight_scenario(), zone_world, seed=3, smooth=False, **SMALL)
    alts = res.extra["alternatives"]
    assert len(alts) == 2 and [a["chosen"] for a in alts].count(True) == 1
    chosen = next(a for a in alts if a["chosen"])
    assert chosen["stage"] == "final"
    # The plan returned is the chosen class's, and no feasible alternative beats it.
    assert chosen["F"] == pytest.approx(res.objective["F"], rel=1e-12)
    assert chosen["feasible"] == res.feasible
    feasible = [a["F"] for a in alts if a["feasible"]]
    if res.feasible:
        assert chosen["F"] == min(feasible)
    else:
        assert not feasible
    assert res.settings["classes"]["count"] == 2
    res.save(tmp_path / "run")
    validate_result_file(tmp_path / "run" / "result.json")
    doc = json.loads((tmp_path / "run" / "result.json").read_text())
    assert [a["class"] for a in doc["alternatives"]] == [a["class"] for a in alts]


def test_the_schema_refuses_an_alternative_without_its_verdict(zone_world, tmp_path):
    import jsonschema
    from agplan.report.results import result_schema
    res = agplan.plan(straight_scenario(), zone_world, seed=3, smooth=False, **SMALL)
    res.save(tmp_path / "run")
    doc = json.loads((tmp_path / "run" / "result.json").read_text())
    del doc["alternatives"][0]["feasible"]
    assert list(jsonschema.Draft202012Validator(result_schema()).iter_errors(doc))


def test_the_same_seed_makes_the_same_choice_with_one_or_two_workers(zone_world):
    small = {k: v for k, v in SMALL.items() if k != "classes"}
    runs = [agplan.plan(straight_scenario(), zone_world, seed=5, smooth=False,
                        classes=ClassSearch(workers=w), **small) for w in (1, 2)]
    assert runs[0].extra["alternatives"] == runs[1].extra["alternatives"]
    assert np.array_equal(runs[0].controls, runs[1].controls)


def test_classes_off_plans_the_one_route(zone_world):
    small = {k: v for k, v in SMALL.items() if k != "classes"}
    off = agplan.plan(straight_scenario(), zone_world, seed=5, smooth=False, classes=False,
                      **small)
    assert "alternatives" not in off.extra and "classes" not in off.settings
    on = agplan.plan(straight_scenario(), zone_world, seed=5, smooth=False, classes=True,
                     **small)
    assert "alternatives" in on.extra
    # Unasked, a budget this small goes to the one route: the same plan as classes off.
    auto = agplan.plan(straight_scenario(), zone_world, seed=5, smooth=False, **small)
    assert "alternatives" not in auto.extra
    assert np.array_equal(auto.controls, off.controls)


def test_the_per_step_encoding_and_other_planners_take_no_classes(zone_world):
    res = agplan.plan(straight_scenario(), zone_world, seed=5, smooth=False,
                      options={"encoding": "controls"}, particles=200, iterations=1,
                      progress=False)
    assert "alternatives" not in res.extra
    with pytest.raises(ValueError, match="classes"):
        agplan.plan(straight_scenario(), zone_world, options={"encoding": "controls"},
                    classes=True)
    with pytest.raises(ValueError, match="classes"):
        agplan.plan(straight_scenario(), zone_world, planner="apso", classes=True)
    with pytest.raises(ValueError, match="classes.finalists"):
        agplan.plan(straight_scenario(), zone_world, classes=ClassSearch(finalists=0))


@pytest.mark.parametrize("argv, words", [
    (["--planner", "apso", "--scheduler", "tcp://127.0.0.1:1"], ["--scheduler", "apso"]),
    (["--encoding", "controls", "--scheduler", "tcp://127.0.0.1:1"], ["--scheduler", "controls"]),
    (["--no-classes", "--scheduler", "tcp://127.0.0.1:1"], ["--scheduler", "--no-classes"]),
])
def test_the_command_line_refuses_classes_where_there_are_none(tmp_path, capsys, argv, words,
                                                              no_planning):
    from agplan.cli import main
    assert main(["plan", "--experiment", "1", "--out", str(tmp_path / "r"), "--quiet",
                 *argv]) == 2
    err = capsys.readouterr().err
    assert all(w in err for w in words), err
    assert "Traceback" not in err


def test_no_classes_on_the_command_line_plans_the_one_route(tmp_path):
    from agplan.cli import main
    for flags, name in (([], "on"), (["--no-classes"], "off")):
        assert main(["plan", "--experiment", "4", "--particles", "40", "--iterations", "3",
                     "--seed", "2", "--out", str(tmp_path / name), "--quiet", "--no-plots",
                     "--no-view", "--no-smooth", *flags]) in (0, 3)
    on = json.loads((tmp_path / "on" / "result.json").read_text())
    off = json.loads((tmp_path / "off" / "result.json").read_text())
    # Unasked, 40 x 3 is below the budget that screens classes: the same plan either way.
    assert "alternatives" not in on and "alternatives" not in off
    assert on["objective"]["F"] == off["objective"]["F"]


@pytest.mark.slow
def test_a_dask_cluster_makes_the_local_choice(zone_world):
    distributed = pytest.importorskip("distributed")
    small = {k: v for k, v in SMALL.items() if k != "classes"}
    local = agplan.plan(straight_scenario(), zone_world, seed=7, smooth=False,
                        classes=ClassSearch(workers=2), **small)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster:
        remote = agplan.plan(straight_scenario(), zone_world, seed=7, smooth=False,
                             classes=ClassSearch(scheduler=cluster.scheduler_address), **small)
    assert remote.extra["alternatives"] == local.extra["alternatives"]
    assert remote.settings["classes"]["scheduler"] == cluster.scheduler_address
    assert np.array_equal(remote.controls, local.controls)


@pytest.mark.slow   # the client waits its 10 s timeout
def test_an_unreachable_scheduler_is_named():
    pytest.importorskip("distributed")
    w = road_world(STRAIGHT, zones=[(200.0, ROAD_Y + 10.0, 15.0)])
    small = {k: v for k, v in SMALL.items() if k != "classes"}
    with pytest.raises(ValueError, match="tcp://127.0.0.1:9"):
        agplan.plan(straight_scenario(), w, seed=1,
                    classes=ClassSearch(scheduler="tcp://127.0.0.1:9"), **small)


def test_a_run_cancelled_while_screening_returns_the_best_screened_plan(zone_world, monkeypatch):
    from agplan import interrupts
    from agplan.planners import classes
    token = interrupts.CancelToken()
    judge = classes._judge

    def judge_then_cancel(ctx, r):
        judge(ctx, r)
        token.request()   # as Ctrl-C would, once the first screening is in
    monkeypatch.setattr(classes, "_judge", judge_then_cancel)
    res = agplan.plan(straight_scenario(), zone_world, seed=2, smooth=False, cancel=token,
                      **SMALL)
    assert res.status == "interrupted"
    alts = res.extra["alternatives"]
    assert all(a["stage"] == "screen" for a in alts)
    chosen = next(a for a in alts if a["chosen"])
    assert chosen["F"] == pytest.approx(res.raw["objective"]["F"], rel=1e-12)
