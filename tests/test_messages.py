"""What the command line says to a new user's mistakes: points that are not numbers or lie
off the map, points in a no-fly zone, coordinates of UTM size, misspelt flags, scenario
files with several bad keys, and a plan with no points at all. Each answer is an exit 2
(or a notice) that names the field and the value, never a traceback."""
import re

import numpy as np
import pytest

import agplan
from agplan.cli import main
from agplan.model.validation import fmt_m

TINY = ["--particles", "20", "--iterations", "2", "--seed", "1", "--quiet", "--no-plots"]
GOAL = "875,1092,18"


def _err(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err


# --------------------------------------------------------------------------- points

@pytest.mark.parametrize("start, field", [("nan,75,15", "X"), ("515,inf,15", "Y"),
                                          ("515,75,-inf", "Z"), ("515,75,NaN", "Z")])
def test_non_finite_start_names_the_field(start, field, tmp_path, capsys, no_planning):
    assert main(["plan", "--start", start, "--goal", GOAL, "--out", str(tmp_path / "o")]
                + TINY) == 2
    err = _err(capsys)
    assert f"--start: {field} must be a finite number, got {start!r}" in err


def test_start_off_the_map_keeps_the_typed_z(tmp_path, capsys, no_planning):
    assert main(["plan", "--start", "5000,75,15", "--goal", GOAL, "--out", str(tmp_path / "o")]
                + TINY) == 2
    err = _err(capsys)
    assert "--start 5000,75,15: (5000, 75) is outside the map x [0, 998], y [0, 1198]" in err
    assert "nearest valid road point" in err
    assert "126.7" not in err          # no z from a ground extrapolated off the map


def test_goal_off_the_map_in_a_scenario_file(tmp_path, capsys, no_planning):
    f = tmp_path / "s.yaml"
    f.write_text("start: [515, 75, 15]\ngoal: [875, -40, 18]\n")
    assert main(["plan", "--scenario", str(f), "--out", str(tmp_path / "o")] + TINY) == 2
    assert "goal [875, -40, 18]: (875, -40) is outside the map" in _err(capsys)


def test_goal_in_a_no_fly_zone_names_the_nearest_valid_point(world, tmp_path, capsys):
    assert bool(world.in_nofly(610.0, 170.0))
    assert main(["plan", "--start", "515,75,15", "--goal", "610,170,18",
                 "--out", str(tmp_path / "o")] + TINY) == 2
    err = _err(capsys)
    assert "goal_uav (610, 170, 18) is inside a no-fly zone" in err
    x, y = (float(v) for v in re.search(r"nearest valid road point is \(([^)]*)\)", err)
            .group(1).split(","))
    assert not bool(world.in_nofly(x, y)) and world.clearance(x, y) >= 5.0


# --------------------------------------------------------------------------- UTM sizes

def test_fixed_notation_for_coordinates():
    assert fmt_m(4047390.5) == "4047390.5" and fmt_m(512300.0) == "512300"
    assert fmt_m(126.7274) == "126.727" and fmt_m(-0.0001) == "0" and fmt_m(15.0) == "15"


def test_utm_sized_world_prints_plain_numbers(world, tmp_path, capsys):
    x0, y0 = 512000.0, 4047000.0
    utm = agplan.World(world.elevation, world.drivable, world.cell_size, (x0, y0), [])
    path = tmp_path / "utm.npz"
    utm.save(path)
    assert main(["world", "--world", str(path), "--nearest", f"{x0 + 300:.0f},{y0 + 300:.0f}"]) == 0
    out = capsys.readouterr().out
    assert "e+0" not in out
    assert re.search(r"--start 512\d{3}(\.\d+)?,4047\d{3}(\.\d+)?,", out), out
    assert main(["plan", "--world", str(path), "--start", f"{x0 + 300:.0f},{y0 + 300:.0f},15",
                 "--goal", f"{x0 + 875:.0f},{y0 + 1092:.0f},18", "--out", str(tmp_path / "o")]
                + TINY) == 2
    err = _err(capsys)
    assert "e+0" not in err and "(512300, 4047300)" in err and "nearest valid road point" in err
    assert main(["world", "--world", str(path), "--info"]) == 0
    assert "x [512000, 512998] m, y [4047000, 4048198] m" in capsys.readouterr().out


# --------------------------------------------------------------------------- flags

@pytest.mark.parametrize("typo, flag", [("--partcles", "--particles"), ("--iteratons", "--iterations"),
                                        ("--fource", "--force"), ("--experimnt", "--experiment")])
def test_misspelt_flag_gets_a_suggestion(typo, flag, tmp_path, capsys, no_planning):
    assert main(["plan", typo, "5", "--out", str(tmp_path / "o")]) == 2
    assert f"{typo}: did you mean {flag}?" in _err(capsys)


def test_misspelt_flag_of_another_command(tmp_path, capsys):
    assert main(["export", str(tmp_path), "--to", "csv", "--orgin", "1,2"]) == 2
    assert "--orgin: did you mean --origin?" in _err(capsys)
    assert main(["plan", "--xyzzy", "--out", str(tmp_path / "o")]) == 2
    assert "did you mean" not in _err(capsys)     # nothing close: no guess


def test_plan_without_points_says_it_plans_experiment_1(tmp_path, capsys):
    assert main(["plan", "--out", str(tmp_path / "o")] + TINY[:-2] + ["--no-plots"]) == 0
    err = _err(capsys)
    assert "planning the paper's Experiment 1 (515,75,15 -> 875,1092,18)" in err
    assert main(["plan", "--out", str(tmp_path / "q")] + TINY) == 0
    assert "Experiment 1" not in _err(capsys)      # --quiet: nothing but errors
