"""Worlds and result folders that are wrong in the ways real files are: each is refused
with a message naming what is wrong (or, where the input is odd but well-formed, handled
consistently), never a crash or a traceback."""
import io
import json
import math
import zipfile

import numpy as np
import pytest

import agplan
from agplan import _core
from agplan.cli import main
from agplan.model.validation import validate_problem
from agplan.world import World
from agplan.world.grid import MAX_CELLS

GOOD = dict(elevation=np.zeros((20, 30)), drivable=np.ones((20, 30), bool), cell_size=2.0)


def _world(**kw):
    args = dict(GOOD, **kw)
    return World(args["elevation"], args["drivable"], args["cell_size"],
                 kw.get("origin", (0.0, 0.0)), kw.get("nofly", ()))


@pytest.mark.parametrize("kw, match", [
    ({"elevation": np.full((20, 30), np.nan)}, r"elevation must be finite, got nan at cell \[0, 0\]"),
    ({"elevation": np.where(np.eye(20, 30) > 0, np.inf, 0.0)}, "elevation must be finite"),
    ({"elevation": np.zeros((1, 1)), "drivable": np.ones((1, 1), bool)}, "at least 2 x 2"),
    ({"elevation": np.zeros((0, 0)), "drivable": np.ones((0, 0), bool)}, "at least 2 x 2"),
    ({"elevation": np.zeros((0, 5)), "drivable": np.ones((0, 5), bool)}, "at least 2 x 2"),
    ({"elevation": np.zeros(7)}, "2-D grid"),
    ({"elevation": [[0, 1], [2]]}, "2-D grid of numbers"),
    ({"elevation": [["a", "b"], ["c", "d"]]}, "2-D grid of numbers"),
    ({"drivable": np.ones((20, 31), bool)}, "shape of elevation"),
    ({"drivable": np.full((20, 30), 2)}, "boolean"),
    ({"cell_size": 0.0}, "cell_size must be finite and > 0"),
    ({"cell_size": -2.0}, "cell_size must be finite and > 0"),
    ({"cell_size": math.nan}, "cell_size must be finite and > 0"),
    ({"cell_size": math.inf}, "cell_size must be finite and > 0"),
    ({"cell_size": "two"}, "cell_size must be a number"),
    ({"origin": (0.0, math.nan)}, "origin must be two finite numbers"),
    ({"nofly": [[(0, 0), (1, 1)]]}, r"nofly\[0\] must have >= 3 vertices"),
    ({"nofly": [[(0, 0), (1, math.nan), (2, 0)]]}, r"nofly\[0\] vertices must be finite"),
    ({"nofly": [[(0, 0, 0), (1, 1, 1), (2, 0, 0)]]}, r"nofly\[0\] must have shape \(k, 2\)"),
    ({"nofly": [{"x": 1}]}, r"nofly\[0\]"),
])
def test_malformed_worlds_are_refused(kw, match):
    with pytest.raises(ValueError, match=match):
        _world(**kw)


def test_grids_too_large_are_refused_before_memory_is_taken():
    side = int(math.isqrt(MAX_CELLS)) + 1
    huge = np.broadcast_to(0.0, (side, side))     # no memory behind it
    with pytest.raises(ValueError, match="more than agplan handles"):
        World(huge, np.broadcast_to(True, (side, side)), 1.0)
    with pytest.raises(ValueError, match="more than agplan handles"):
        agplan.paper_world(cell_size=0.1)
    with pytest.raises(ValueError, match="needs at least 2 x 2"):
        agplan.paper_world(cell_size=5000.0)


def test_npz_claiming_a_huge_grid_is_refused_from_its_header(tmp_path):
    # An elevation array whose header says 100000 x 100000 but holds no data: the loader
    # must refuse it by its header, not try to allocate 80 GB.
    w = _world()
    path = tmp_path / "huge.npz"
    w.save(path)
    with zipfile.ZipFile(path) as z:
        members = {n: z.read(n) for n in z.namelist()}
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": "<f8", "fortran_order": False, "shape": (100000, 100000)})
    members["elevation.npy"] = header.getvalue()
    with zipfile.ZipFile(path, "w") as z:
        for n, data in members.items():
            z.writestr(n, data)
    with pytest.raises(ValueError, match="more than agplan handles"):
        World.load(path)


@pytest.mark.parametrize("kw, match", [
    ({"cell_size": 0.0}, "cell_size"),
    ({"elevation": np.zeros((1, 30)), "drivable": np.ones((1, 30), bool)}, None),
    ({"drivable": np.ones((20, 29), bool)}, None),
])
def test_core_world_refuses_bad_grids_without_aborting(kw, match):
    args = dict(GOOD, **kw)
    with pytest.raises(ValueError, match=match):
        _core.World(np.ascontiguousarray(args["elevation"], float),
                    np.ascontiguousarray(args["drivable"], bool), float(args["cell_size"]),
                    (0.0, 0.0), [])


def _line_plan(world, y, n=40):
    """A constant-speed straight run along y at 2 m/s, both vehicles together."""
    sc = agplan.Scenario(start_uav=(4.0, y, 20.0), goal_uav=(4.0 + 2 * 0.2 * n, y, 20.0),
                         start_ugv=(4.0, y), goal_ugv=(4.0 + 2 * 0.2 * n, y), N=n,
                         heading_uav=0.0, heading_ugv=0.0, speed_uav=2.0, speed_ugv=2.0)
    x = 4.0 + 2.0 * 0.2 * np.arange(n + 1)
    uav = np.column_stack([x, np.full(n + 1, y), np.full(n + 1, 20.0), np.full(n + 1, 2.0),
                           np.zeros((n + 1, 3))])
    ugv = np.column_stack([x, np.full(n + 1, y), np.full(n + 1, 2.0), np.zeros((n + 1, 2))])
    return sc, uav, ugv


@pytest.mark.parametrize("poly, crossed", [
    ([(10, 10), (20, 30), (20, 10), (10, 30)], True),     # a bow tie, crossing itself
    ([(10, 10), (15, 20), (20, 30)], False),              # collinear: no area
    ([(10, 10), (10, 10), (20, 10), (20, 30), (20, 30)], True),   # repeated vertices
    ([(12, 20), (12, 20), (12, 20)], False),              # one point
])
def test_odd_polygons_are_judged_consistently(poly, crossed):
    w = _world(elevation=np.zeros((40, 60)), drivable=np.ones((40, 60), bool), nofly=[poly])
    sc, uav, ugv = _line_plan(w, y=20.0)
    codes = {v.constraint for v in agplan.verify(w, sc, uav, ugv, goal_tolerance_m=1.0)}
    assert ("nofly" in codes) == crossed, codes
    # The optimiser's grid and the exact polygon agree on which cell centres are inside.
    X, Y = w.cell_centres()
    assert np.array_equal(w.nofly_mask, w.in_nofly(X, Y))
    if not w.nofly_mask.any():
        assert np.all(w.sdf_grid == agplan.world.NO_ZONE_SDF)


def test_world_without_roads_says_so():
    w = _world(drivable=np.zeros((20, 30), bool))
    sc = agplan.Scenario.from_points((10.0, 10.0, 15.0), (40.0, 20.0, 15.0))
    with pytest.raises(ValueError, match="the world has no road cell with that clearance"):
        validate_problem(w, sc)
    with pytest.raises(ValueError, match="off the road"):
        agplan.plan(sc, w, particles=4, iterations=1, seed=1, progress=False)


# ------------------------------------------------------------------ result folders

@pytest.fixture(scope="module")
def good_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("good") / "run"
    assert main(["plan", "--experiment", "1", "--particles", "20", "--iterations", "2",
                 "--seed", "3", "--out", str(out), "--quiet", "--no-plots"]) == 0
    return out


def _damaged(good, tmp_path, how):
    d = tmp_path / "bad"
    d.mkdir()
    doc = (good / "result.json").read_text()
    csv = (good / "trajectory.csv").read_text()
    lines = csv.splitlines()
    if how == "no result.json":
        (d / "trajectory.csv").write_text(csv)
        return d
    if how == "no trajectory.csv":
        (d / "result.json").write_text(doc)
        return d
    doc = {
        "truncated json": doc[: len(doc) // 2],
        "json list": "[1, 2]",
        "binary json": "\udcff".encode("utf-8", "surrogateescape").decode("latin-1") * 3,
        "no scenario": json.dumps({k: v for k, v in json.loads(doc).items() if k != "scenario"}),
        "scenario N text": doc.replace('"N": 500', '"N": "five hundred"'),
        "start as text": doc.replace('"start_uav": [', '"start_uav": ["x", '),
        "settings list": json.dumps(dict(json.loads(doc), settings=[1])),
        "world kind odd": json.dumps(dict(json.loads(doc), world={"kind": "npz", "path": 5})),
        "world cell text": json.dumps(dict(json.loads(doc), world={"kind": "builtin",
                                                                  "cell_size": "2"})),
    }.get(how, doc)
    csv = {
        "csv text cell": "\n".join(lines[:5] + [lines[5].replace(lines[5].split(",")[2], "abc")]
                                   + lines[6:]),
        "csv no header columns": "\n".join(["a,b,c"] + lines[1:]),
        "csv header only": lines[0] + "\n",
        "csv short row": "\n".join(lines[:9] + [",".join(lines[9].split(",")[:4])] + lines[10:]),
        "csv nan row": "\n".join(lines[:9] + [",".join(["nan"] * len(lines[9].split(",")))]
                                 + lines[10:]),
        "csv empty": "",
    }.get(how, csv)
    (d / "result.json").write_text(doc)
    (d / "trajectory.csv").write_text(csv)
    return d


DAMAGE = ["no result.json", "no trajectory.csv", "truncated json", "json list", "binary json",
          "no scenario", "scenario N text", "start as text", "settings list", "world kind odd",
          "world cell text", "csv text cell", "csv no header columns", "csv header only",
          "csv short row", "csv nan row", "csv empty"]


@pytest.mark.parametrize("how", DAMAGE)
def test_damaged_result_folders(good_run, tmp_path, capsys, how):
    d = _damaged(good_run, tmp_path, how)
    code = main(["verify", str(d)])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    # A NaN row is a readable trajectory that the verifier rejects; all else is bad input.
    assert code == (3 if how == "csv nan row" else 2), (code, err)
    if how == "settings list":   # the figures do not need the settings
        return
    code = main(["plot", str(d)])
    err = capsys.readouterr().err
    assert code == 2 and "agplan: error:" in err and "Traceback" not in err, (code, err)
