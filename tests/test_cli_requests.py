"""Requests a new user makes: bad output folders, odd points, the wrong flags for a
planner, worlds that are not where a result says. Each is answered before any planning,
with a message that names the flag, and never with a traceback."""
import importlib
import json
import subprocess
import sys

import numpy as np
import pytest

import agplan
from agplan import _core, planners
from agplan.model.validation import nearest_road_point, validate_problem
from agplan.cli import main
from agplan.scenario import EXPERIMENTS, Limits, Scenario

TINY = ["--particles", "20", "--iterations", "2", "--seed", "1", "--quiet", "--no-plots"]


def _err(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err


# --------------------------------------------------------------------------- --out

def test_out_that_is_a_file_is_refused_before_planning(tmp_path, capsys, no_planning):
    f = tmp_path / "notes.md"
    f.write_text("mine\n")
    assert main(["plan", "--out", str(f)] + TINY) == 2
    assert "--out" in _err(capsys)
    assert f.read_text() == "mine\n"
    assert main(["plan", "--out", str(f / "run")] + TINY) == 2
    assert "is a file, not a folder" in _err(capsys)


def test_out_with_foreign_files_is_refused(tmp_path, capsys, no_planning):
    d = tmp_path / "photos"
    d.mkdir()
    (d / "a.jpg").write_bytes(b"\xff\xd8")
    assert main(["plan", "--out", str(d)] + TINY) == 2
    assert "holds no agplan result" in _err(capsys)
    assert sorted(p.name for p in d.iterdir()) == ["a.jpg"]


@pytest.mark.slow
def test_earlier_result_is_replaced_only_with_force(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["plan", "--out", str(out)] + TINY) == 0
    first = (out / "result.json").read_text()
    again = ["plan", "--out", str(out), "--particles", "20", "--iterations", "2",
             "--seed", "2", "--quiet", "--no-plots"]
    assert main(again) == 2
    assert "--force" in _err(capsys)
    assert (out / "result.json").read_text() == first
    assert main(again + ["--force"]) == 0
    assert json.loads((out / "result.json").read_text())["seed"] == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]   # nothing left beside it


def test_empty_existing_folder_is_used(tmp_path):
    out = tmp_path / "empty"
    out.mkdir()
    assert main(["plan", "--out", str(out)] + TINY) == 0
    assert {"result.json", "trajectory.csv"} <= {p.name for p in out.iterdir()}


@pytest.mark.slow
def test_a_failed_write_leaves_no_half_result(tmp_path, monkeypatch, capsys):
    import agplan.report.results as results
    out = tmp_path / "run"
    assert main(["plan", "--out", str(out)] + TINY) == 0
    def files():   # result.json, trajectory.csv, vehicles/*.csv, figures
        return {str(p.relative_to(out)): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    before = files()
    assert "vehicles/ugv.csv" in before

    def crash(res, folder):
        (folder / "result.json").write_text("{")   # half written, then the crash
        raise OSError("disk full")
    monkeypatch.setattr(results, "write_result_files", crash)
    capsys.readouterr()
    assert main(["plan", "--out", str(out), "--force"] + TINY) == 2   # said, not a traceback
    assert "writing the result failed (disk full" in capsys.readouterr().err
    assert files() == before
    assert main(["plan", "--out", str(tmp_path / "new")] + TINY) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_api_save_is_atomic_and_asks_for_force(tmp_path, world):
    res = agplan.plan(agplan.experiment(1), world, particles=20, iterations=2, seed=1,
                      progress=False)
    res.save(tmp_path / "a")
    with pytest.raises(ValueError, match="force=True"):
        res.save(tmp_path / "a")
    res.save(tmp_path / "a", force=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a"]


# --------------------------------------------------------------------------- points

def test_start_equal_to_goal_stands_still(world):
    p = EXPERIMENTS[1][0]
    for planner in planners.names():
        res = agplan.plan(Scenario.from_points(p, p), world, planner=planner, seed=1,
                          progress=False)
        assert res.feasible and res.status == "solved", (planner, res.violations[:3])
        assert np.all(res.uav[:, :3] == res.uav[0, :3]) and np.all(res.ugv[:, :2] == res.ugv[0, :2])
        assert res.metrics["heading_change_ugv_rad"] == 0 == res.metrics["heading_change_uav_rad"]


@pytest.mark.slow
def test_start_equal_to_goal_on_the_command_line(tmp_path):
    out = tmp_path / "still"
    assert main(["plan", "--start", "515,75,15", "--goal", "515,75,15", "--out", str(out),
                 "--quiet", "--no-plots"]) == 0
    assert main(["verify", str(out)]) == 0


def test_off_road_start_names_a_valid_point(world):
    lim = Limits()
    sc = Scenario.from_points((300.0, 300.0, 60.0), EXPERIMENTS[1][1])
    with pytest.raises(ValueError) as e:
        validate_problem(world, sc)
    msg = str(e.value)
    assert "off the road" in msg and "nearest valid road point" in msg
    x, y = (float(v) for v in msg.split("nearest valid road point is (")[1].split(")")[0].split(","))
    z = float(world.height(x, y)) + 20.0
    validate_problem(world, Scenario.from_points((x, y, z), EXPERIMENTS[1][1]))
    # It is the nearest such point: no cell centre closer to (300, 300) is valid.
    nx, ny, d = nearest_road_point(world, (300.0, 300.0), lim)
    X, Y = world.cell_centres()
    closer = np.hypot(X - 300.0, Y - 300.0) < d - 1e-9
    assert not np.any(closer & (world.edt_grid >= lim.ugv_clearance_m + 1.5) & ~world.nofly_mask)


def test_band_error_gives_the_z_range(world):
    x, y, _ = EXPERIMENTS[1][0]
    with pytest.raises(ValueError, match=r"z must be in \[10\.00, 35\.00\] m"):
        validate_problem(world, Scenario.from_points((x, y, 3.0), EXPERIMENTS[1][1]))


@pytest.mark.slow
def test_world_info_and_nearest(capsys):
    assert main(["world", "--info"]) == 0
    out = capsys.readouterr().out
    assert "map: x [0, 998] m" in out and "over the ground" in out
    for start, goal in EXPERIMENTS.values():   # the built-in roads lie at 0 m
        assert f"{start[0]:g},{start[1]:g},{start[2]:g}" in out
    assert main(["world", "--nearest", "300,300"]) == 0
    out = capsys.readouterr().out
    assert "nearest valid road point" in out and "--start" in out
    assert main(["world", "--nearest", "5000,0"]) == 2
    assert "outside the map" in _err(capsys)


def test_help_says_what_z_means():
    text = subprocess.run([sys.executable, "-m", "agplan.cli", "plan", "--help"],
                          capture_output=True, text=True, check=True).stdout
    assert "height over the ground under the UGV" in " ".join(text.split())


# --------------------------------------------------------------------------- worlds

def test_world_flag_errors_name_the_flag(tmp_path, capsys, no_planning):
    readme = tmp_path / "README.md"
    readme.write_text("# not a world\n")
    assert main(["plan", "--world", str(readme), "--out", str(tmp_path / "o")] + TINY) == 2
    err = _err(capsys)
    assert f"--world {readme}" in err and "not a world .npz" in err and "pickle" not in err
    assert main(["plan", "--world", str(tmp_path / "nope.npz"), "--out", str(tmp_path / "o")]
                + TINY) == 2
    err = _err(capsys)
    assert "--world" in err and "no such file" in err and "Errno" not in err


@pytest.mark.slow
def test_plot_with_world_flag(tmp_path, world, capsys):
    from agplan.report.plots import plot_run
    w = agplan.World(world.elevation, world.drivable, world.cell_size, world.origin, world.nofly)
    res = agplan.plan(agplan.experiment(1), w, particles=20, iterations=2, seed=1, progress=False)
    run = tmp_path / "run"
    res.save(run)
    assert main(["plot", str(run)]) == 2          # a world built in Python is not recorded
    assert "--world" in _err(capsys)
    path = tmp_path / "w.npz"
    w.save(path)
    assert main(["plot", str(run), "--world", str(path)]) == 0
    assert (run / "topview.png").exists()
    assert plot_run(run, world=str(path), html=False)
    # A world file that moved away: the message says how to give it.
    moved = tmp_path / "planned_on.npz"
    w.save(moved)
    run2 = tmp_path / "run2"
    agplan.plan(agplan.experiment(1), agplan.World.load(moved), particles=20, iterations=2,
                seed=1, progress=False).save(run2)
    moved.unlink()
    assert main(["plot", str(run2)]) == 2 and "--world" in _err(capsys)
    assert main(["verify", str(run2)]) == 2 and "--world" in _err(capsys)
    assert main(["verify", str(run2), "--world", str(path)]) == 0


# --------------------------------------------------------------------------- planners

@pytest.mark.parametrize("flag", [["--particles", "5"], ["--iterations", "10"],
                                  ["--init", "random"], ["--threads", "1"]])
def test_flags_that_do_not_apply_are_refused(flag, tmp_path, capsys, no_planning):
    if "rrtstar" not in planners.names():
        pytest.skip("this build has no OMPL")
    assert main(["plan", "--planner", "rrtstar", *flag, "--out", str(tmp_path / "o"),
                 "--quiet"]) == 2
    err = _err(capsys)
    assert f"{flag[0]} do(es) not apply to --planner rrtstar" in err


def test_unknown_planner_names_the_flag(tmp_path, capsys, no_planning):
    assert main(["plan", "--planner", "astar9", "--out", str(tmp_path / "o")]) == 2
    assert "--planner astar9" in _err(capsys)


def test_build_without_ompl_does_not_offer_rrtstar(monkeypatch, tmp_path, capsys):
    from agplan.planners import registry
    monkeypatch.delattr(_core, "RrtStarPlanner", raising=False)
    monkeypatch.delitem(registry._REGISTRY, "rrtstar", raising=False)
    try:
        importlib.reload(planners)   # what importing agplan does in such a build
        assert "rrtstar" not in planners.names()
        with pytest.raises(ValueError, match="without OMPL"):
            planners.get("rrtstar")
        assert main(["plan", "--planner", "rrtstar", "--out", str(tmp_path / "o"), "--quiet"]) == 2
        assert "without OMPL" in _err(capsys)
    finally:
        monkeypatch.undo()
        importlib.reload(planners)
        if hasattr(_core, "RrtStarPlanner"):
            importlib.reload(sys.modules["agplan.planners.rrtstar"])
    assert ("rrtstar" in planners.names()) == hasattr(_core, "RrtStarPlanner")


# --------------------------------------------------------------------------- summary

def test_summary_says_how_many_more_violations(tmp_path, capsys):
    out = tmp_path / "rand"
    assert main(["plan", "--experiment", "1", "--init", "random", "--particles", "20",
                 "--iterations", "3", "--seed", "1", "--encoding", "controls", "--out", str(out),
                 "--no-plots"]) == 3
    text = capsys.readouterr().out
    n = len(json.loads((out / "result.json").read_text())["violations"])
    assert n > 10
    assert text.count("  violation: ") == 10
    assert f"and {n - 10} more violation(s)" in text


def test_narrow_road_is_planned_not_raised():
    """A road wide enough for the UGV's 5 m clearance but too narrow for the road search's
    extra room: the headings fall back to the goal's direction and the run reports."""
    rows, cols = 30, 80
    y = np.arange(rows)[:, None] * 2.0
    road = (np.abs(y - 30.0) <= 5.0) & np.ones((1, cols), bool)   # EDT 6 m at the centre
    w = agplan.World(np.where(road, 0.0, 30.0), road, 2.0)
    sc = Scenario.from_points((10.0, 30.0, 15.0), (140.0, 30.0, 15.0), N=60)
    res = agplan.plan(sc, w, particles=8, iterations=2, seed=1, progress=False)
    assert res.scenario.heading_ugv == 0.0 and res.status in ("solved", "no_solution")
