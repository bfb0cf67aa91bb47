"""`agplan plan --dem` and `agplan world --dem` on a DEM the test writes: Z of --start and
--goal is over the ground, result files hold absolute z, the world is found again."""
import json

import numpy as np
import pytest

from agplan.cli import main
from agplan.io import read_dem

X0, Y0, CS = 500000.0, 4100000.0, 5.0
START, GOAL = (X0 + 30, Y0 + 130, 15.0), (X0 + 560, Y0 + 105, 15.0)


def write_valley(path, rows=50, cols=120):
    """A winding valley with a floor rising 4 % to the east and 60 % walls."""
    x = CS / 2 + np.arange(cols) * CS
    y = CS / 2 + np.arange(rows) * CS
    X, Y = np.meshgrid(x, y)
    off = np.abs(Y - 125.0 - 20 * np.sin(X / 120.0))
    elev = 200.0 + 0.04 * X + np.where(off > 30.0, 0.6 * (off - 30.0), 0.0)
    lines = [f"ncols {cols}", f"nrows {rows}", f"xllcorner {X0!r}", f"yllcorner {Y0!r}",
             f"cellsize {CS!r}"]
    lines += [" ".join(f"{v:.4f}" for v in r) for r in elev[::-1]]
    path.write_text("\n".join(lines) + "\n")
    return path


def _pt(p):
    return ",".join(repr(v) for v in p)


@pytest.fixture(scope="module")
def dem(tmp_path_factory):
    return write_valley(tmp_path_factory.mktemp("dem") / "valley.asc")


@pytest.fixture(scope="module")
def planned(dem, tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    code = main(["plan", "--dem", str(dem), "--start", _pt(START), "--goal", _pt(GOAL),
                 "--particles", "20", "--iterations", "5", "--seed", "1", "--out", str(out),
                 "--quiet", "--no-plots"])
    return code, out


def test_plan_on_a_dem_holds_absolute_z(planned, dem):
    code, out = planned
    assert code == 0
    doc = json.loads((out / "result.json").read_text())
    w = read_dem(dem)
    for key, p in (("start_uav", START), ("goal_uav", GOAL)):
        assert doc["scenario"][key] == [p[0], p[1], float(w.height(p[0], p[1])) + p[2]]
    assert doc["world"]["kind"] == "dem"
    z = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)[:, 3]
    assert z[0] == doc["scenario"]["start_uav"][2] and z.min() > 200.0
    assert main(["verify", str(out)]) == 0


def test_world_dem_save_plans_the_same(dem, tmp_path, planned):
    path = tmp_path / "w.npz"
    assert main(["world", "--dem", str(dem), "--save", str(path)]) == 0
    with np.load(path) as z:
        assert {"elevation", "drivable", "cell_size", "origin", "nofly_json"} <= set(z.files)
        np.testing.assert_array_equal(z["elevation"], read_dem(dem).elevation)
    out = tmp_path / "run"
    assert main(["plan", "--world", str(path), "--start", _pt(START), "--goal", _pt(GOAL),
                 "--particles", "20", "--iterations", "5", "--seed", "1", "--out", str(out),
                 "--quiet", "--no-plots"]) == 0
    a = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    b = np.loadtxt(planned[1] / "trajectory.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(a, b)


def test_nofly_geojson_reaches_the_world(dem, tmp_path):
    pytest.importorskip("shapely")
    ring = [[X0 + 300, Y0 + 200], [X0 + 340, Y0 + 200], [X0 + 320, Y0 + 240], [X0 + 300, Y0 + 200]]
    (tmp_path / "z.geojson").write_text(json.dumps(
        {"type": "Feature", "properties": {}, "geometry": {"type": "Polygon", "coordinates": [ring]}}))
    path = tmp_path / "w.npz"
    assert main(["world", "--dem", str(dem), "--nofly", str(tmp_path / "z.geojson"),
                 "--save", str(path)]) == 0
    with np.load(path) as z:
        assert json.loads(str(z["nofly_json"])) == [ring[:-1]]


def test_z_over_ground_changes_nothing_on_the_built_in_world(tmp_path):
    from agplan.model.scenario import EXPERIMENTS
    start, goal = EXPERIMENTS[1]
    out = tmp_path / "run"
    assert main(["plan", "--start", _pt(start), "--goal", _pt(goal), "--particles", "10",
                 "--iterations", "2", "--seed", "3", "--out", str(out), "--quiet", "--no-plots"]) == 0
    sc = json.loads((out / "result.json").read_text())["scenario"]
    assert sc["start_uav"] == list(start) and sc["goal_uav"] == list(goal)


@pytest.mark.parametrize("extra, match", [
    (["--world", "w.npz"], "--dem and --world"),
    (["--max-slope", "95"], "max_slope_deg"),
])
def test_bad_dem_input_exits_2(dem, tmp_path, capsys, extra, match):
    args = ["plan", "--dem", str(dem), "--start", _pt(START), "--goal", _pt(GOAL),
            "--out", str(tmp_path / "o"), "--quiet", "--no-plots"] + extra
    assert main(args) == 2
    assert match in capsys.readouterr().err


def test_road_mask_needs_dem(tmp_path, capsys):
    assert main(["world", "--road-mask", str(tmp_path / "r.asc")]) == 2
    assert "--road-mask goes with --dem" in capsys.readouterr().err


def test_help_says_z_is_over_the_ground(capsys):
    assert main(["plan", "--help"]) == 0
    assert "height over the ground under the UGV" in " ".join(capsys.readouterr().out.split())
