"""Scenario files: the built-in experiments written and planned again identically, a DEM
scenario with paths relative to the file, and errors that name the key."""
import json

import numpy as np
import pytest

pytest.importorskip("yaml")

from agplan.cli import main  # noqa: E402
from agplan.io.scenario_file import load_scenario  # noqa: E402
from test_cli_terrain import GOAL, START, write_valley  # noqa: E402

FAST = ["--particles", "20", "--iterations", "3", "--quiet", "--no-plots"]


def _table(out):
    return np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)


@pytest.mark.slow
def test_experiment_file_plans_like_the_flag(tmp_path):
    f = tmp_path / "exp1.yaml"
    assert main(["scenario", "--experiment", "1", "--save", str(f)]) == 0
    assert "height over the ground" in f.read_text()
    assert main(["plan", "--scenario", str(f), "--out", str(tmp_path / "a"), *FAST]) == 0
    assert main(["plan", "--experiment", "1", "--seed", "1", "--out", str(tmp_path / "b"), *FAST]) == 0
    np.testing.assert_array_equal(_table(tmp_path / "a"), _table(tmp_path / "b"))
    doc = json.loads((tmp_path / "a" / "result.json").read_text())
    assert doc["seed"] == 1 and doc["settings"]["particles"] == 20   # the flag overrode the file


def test_dem_scenario_with_relative_paths(tmp_path):
    write_valley(tmp_path / "valley.asc")
    (tmp_path / "s.yaml").write_text(
        "name: valley run\n"
        "world: {dem: valley.asc, max_slope_deg: 15}\n"
        f"start: [{START[0]}, {START[1]}, {START[2]}]\n"
        f"goal: [{GOAL[0]}, {GOAL[1]}, {GOAL[2]}]\n"
        "limits: {link_max_m: 60, ugv_lat_acc_max: .inf}\n"
        "weights: {b1: 0.1, b2: 0.1, b3: 0.3, b4: 0.2, b5: 0.3}\n"
        "solver: {particles: 20, iterations: 4, options: {velocity_clamp: 0.05}}\n"
        "seed: 5\n")
    sc, world, solver, seed = load_scenario(tmp_path / "s.yaml")
    assert sc.start_uav[2] == pytest.approx(float(world.height(*START[:2])) + START[2], abs=0)
    assert sc.limits.link_max_m == 60 and sc.limits.ugv_lat_acc_max == float("inf")
    assert solver["options"] == {"velocity_clamp": 0.05} and seed == 5
    out = tmp_path / "run"
    assert main(["plan", "--scenario", str(tmp_path / "s.yaml"), "--out", str(out), "--quiet",
                 "--no-plots"]) == 0
    doc = json.loads((out / "result.json").read_text())
    assert doc["seed"] == 5 and doc["settings"]["iterations"] == 4
    assert doc["scenario"]["name"] == "valley run" and doc["world"]["kind"] == "dem"
    assert main(["verify", str(out)]) == 0


@pytest.mark.parametrize("text, match", [
    ("start: [0, 0, 10]\ngoal: [1, 1, 10]\nspeed: 3\n", r"bad.yaml: speed: unknown key"),
    ("start: [0, 0]\ngoal: [1, 1, 10]\n", r"start must be \[x, y, Z\]"),
    ("start: [515, 75, 15]\n", "goal: missing"),
    ("start: [515, 75, 15]\ngoal: [875, 1092, 18]\nlimits: {link: 70}\n", "limits.link: unknown key"),
    ("start: [515, 75, 15]\ngoal: [875, 1092, 18]\nlimits: {link_max_m: fast}\n", "limits.link_max_m must be a number"),
    ("start: [515, 75, 15]\ngoal: [875, 1092, 18]\nsolver: {particles: many}\n", "solver.particles must be an integer, got .many."),
    ("start: [515, 75, 15]\ngoal: [875, 1092, 18]\nworld: {builtin: paper, dem: a.asc}\n", "exactly one of builtin, npz, dem"),
    ("start: [515, 75, 15]\ngoal: [875, 1092, 18]\nworld: {builtin: paper, max_slope_deg: 9}\n", "world.max_slope_deg: only for world.dem"),
    ("start: [515, 75, 15]\ngoal: [875, 1092, 18]\nworld: {dem: none.asc}\n", "does not exist"),
    ("start: [515, 75, 15]\ngoal: [875, 1092, 18]\nworld: {builtin: moon}\n",
     "world.builtin must be one of paper, got 'moon'"),
    ("start: [515, 75, 15]\ngoal: [875, 1092, 18]\nweights: [1, 0]\n", "weights must have 5 values"),
    ("- a\n- b\n", "a scenario file is a mapping"),
    ("start: [515, 75\n", "not YAML"),
])
def test_bad_scenario_names_the_key(tmp_path, capsys, text, match):
    (tmp_path / "bad.yaml").write_text(text)
    with pytest.raises(ValueError, match=match):
        load_scenario(tmp_path / "bad.yaml")
    assert main(["plan", "--scenario", str(tmp_path / "bad.yaml"), "--out", str(tmp_path / "o"),
                 "--quiet", "--no-plots"]) == 2


def test_every_bad_key_is_reported_at_once(tmp_path, capsys):
    f = tmp_path / "bad.yaml"
    f.write_text("start: [515, 75, 15]\ngoal: [875, 1092]\nspeed: 3\ncolour: red\n"
                 "limits: {link: 70, h_min_m: low}\nsolver: {particles: many, planer: pso}\n"
                 "world: {builtin: paper, max_slope_deg: 9}\n")
    with pytest.raises(ValueError) as e:
        load_scenario(f)
    msg = str(e.value)
    for part in ("speed, colour: unknown keys", "goal must be [x, y, Z]", "limits.link: unknown key",
                 "limits.h_min_m must be a number", "solver.planer: unknown key",
                 "solver.particles must be an integer", "world.max_slope_deg: only for world.dem"):
        assert part in msg, part
    assert msg.startswith(f"{f}: 7 problems: ")
    assert main(["plan", "--scenario", str(f), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert "7 problems" in capsys.readouterr().err
