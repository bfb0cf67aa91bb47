"""The CLI's contract: files, keys, columns and exit codes other tools rely on."""
import json

import numpy as np
import pytest

from agplan.cli import main

RESULT_KEYS = {"planner", "seed", "status", "feasible", "violations", "settings", "scenario",
               "objective", "metrics", "runtime_s"}
OBJECTIVE_KEYS = {"F", "F_plain_sum", "F_UAV_H", "F_UAV_E", "F_UAV_D", "F_UGV_E", "F_UGV_D",
                  "punish_uav", "punish_ugv"}
METRIC_KEYS = {"goal_deviation_uav_m", "goal_deviation_ugv_m", "max_link_m",
               "min_uav_clearance_m", "min_ugv_clearance_m"}
LIMIT_KEYS = {"link_max_m", "h_min_m", "h_max_m", "uav_clearance_m", "ugv_clearance_m",
              "uav_v_max", "ugv_v_max"}
COLUMNS = ["t", "uav_x", "uav_y", "uav_z", "uav_v", "uav_roll", "uav_pitch", "uav_yaw", "ugv_x",
           "ugv_y", "ugv_v", "ugv_heading", "ugv_steer"]


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    out = tmp_path_factory.mktemp("plan")
    code = main(["plan", "--experiment", "1", "--particles", "30", "--iterations", "5",
                 "--seed", "4", "--out", str(out), "--quiet", "--no-plots"])
    return code, out


@pytest.mark.slow
def test_plan_writes_the_contract_files(planned):
    code, out = planned
    assert code == 0
    doc = json.loads((out / "result.json").read_text())
    assert RESULT_KEYS <= doc.keys()
    assert doc["feasible"] is True and doc["violations"] == []
    assert OBJECTIVE_KEYS <= doc["objective"].keys()
    assert METRIC_KEYS <= doc["metrics"].keys()
    rt = doc["runtime_s"]
    assert {"optimize", "total", "plan", "startup", "world", "write", "figures"} <= rt.keys()
    # total is the whole command: every phase of it, and the plan with its optimisation
    assert rt["total"] >= rt["startup"] + rt["world"] + rt["plan"] + rt["write"] + rt["figures"] - 1e-6
    assert rt["plan"] >= rt["optimize"] > 0 and min(rt.values()) >= 0
    # --no-plots: no figure drawn (not a time bound, which a loaded runner could miss)
    assert not list(out.glob("*.png")) and rt["startup"] <= rt["total"]
    assert {"particles", "iterations", "N", "dt", "weights"} <= doc["settings"].keys()
    sc = doc["scenario"]
    assert sc["start_uav"] == [515.0, 75.0, 15.0] and sc["goal_ugv"] == [875.0, 1092.0]
    assert LIMIT_KEYS <= sc["limits"].keys()
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert header[:len(COLUMNS)] == COLUMNS
    table = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    assert table.shape[0] == 501 and table[0, 0] == 0.0


@pytest.mark.slow
def test_verify_accepts_and_rejects(planned, tmp_path, capsys):
    _, out = planned
    assert main(["verify", str(out)]) == 0
    # Tamper with one UGV position: the verifier must notice from the states alone.
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "result.json").write_text((out / "result.json").read_text())
    lines = (out / "trajectory.csv").read_text().splitlines()
    cells = lines[200].split(",")
    cells[COLUMNS.index("ugv_y")] = str(float(cells[COLUMNS.index("ugv_y")]) + 40.0)
    lines[200] = ",".join(cells)
    (bad / "trajectory.csv").write_text("\n".join(lines) + "\n")
    assert main(["verify", str(bad)]) == 3
    assert "INFEASIBLE" in capsys.readouterr().out
    # A saved setting of the wrong kind is bad input, named with its file and value.
    doc = json.loads((out / "result.json").read_text())
    doc["settings"]["lateral_limits"] = "yes"
    (bad / "result.json").write_text(json.dumps(doc))
    assert main(["verify", str(bad)]) == 2
    assert "result.json: settings.lateral_limits must be true or false, got 'yes'" in \
        capsys.readouterr().err


def test_world_save_has_the_npz_keys(tmp_path):
    path = tmp_path / "w.npz"
    assert main(["world", "--save", str(path)]) == 0
    with np.load(path) as z:
        assert {"elevation", "drivable", "cell_size", "origin", "nofly_json"} <= set(z.files)
        polys = json.loads(str(z["nofly_json"]))
        assert len(polys) >= 3 and len(polys[0][0]) == 2
        assert z["drivable"].dtype == bool and z["elevation"].shape == z["drivable"].shape


@pytest.mark.slow
def test_plan_on_a_saved_world(tmp_path):
    path = tmp_path / "w.npz"
    main(["world", "--save", str(path)])
    out = tmp_path / "run"
    assert main(["plan", "--world", str(path), "--experiment", "4", "--particles", "20",
                 "--iterations", "3", "--seed", "1", "--out", str(out), "--quiet", "--no-plots"]) == 0
    assert main(["verify", str(out)]) == 0


@pytest.mark.parametrize("argv", [
    ["plan", "--start=-10,75,15", "--goal", "875,1092,18"],
    ["plan", "--experiment", "1", "--weights", "0.5,0.5,0.5,0,0"],
    ["plan", "--experiment", "1", "--particles", "1"],
    ["plan", "--experiment", "1", "--iterations", "0"],
    ["plan", "--start", "515,75", "--goal", "875,1092,18"],
    ["plan", "--experiment", "9"],
    ["plan", "--experiment", "1", "--option", "velocity_clamp"],
    ["plan", "--experiment", "1", "--option", "velocity_clamp=fast"],
    ["plan", "--experiment", "1", "--option", "velocity_clamp=2"],
    ["plan", "--experiment", "1", "--option", "bogus=1"],
])
def test_bad_input_exits_2(argv, tmp_path, capsys):
    assert main(argv + ["--out", str(tmp_path / "x"), "--quiet", "--no-plots"]) == 2
    assert "error" in capsys.readouterr().err


def test_infeasible_plan_exits_3(tmp_path):
    # The paper's set-up (per-step controls, uniform random swarm) stalls at the first bend.
    out = tmp_path / "rand"
    code = main(["plan", "--experiment", "1", "--init", "random", "--encoding", "controls",
                 "--particles", "20", "--iterations", "3", "--seed", "1", "--out", str(out),
                 "--quiet", "--no-plots"])
    assert code == 3
    doc = json.loads((out / "result.json").read_text())
    assert doc["feasible"] is False and doc["violations"]


def test_option_reaches_the_swarm(tmp_path):
    out = tmp_path / "opt"
    assert main(["plan", "--experiment", "1", "--particles", "30", "--iterations", "2",
                 "--seed", "1", "--option", "velocity_clamp=0.05", "--option", "c1=1.5",
                 "--out", str(out), "--quiet", "--no-plots"]) in (0, 3)
    settings = json.loads((out / "result.json").read_text())["settings"]
    assert settings["velocity_clamp"] == 0.05 and settings["c1"] == 1.5


def test_figures_are_drawn_after_the_result_is_on_disk(tmp_path, monkeypatch, capsys):
    # A figure that fails costs no result, and the time it took is in runtime_s.figures.
    # The figures may be shared with a forked process: what each saw goes to a file.
    import agplan.report.plots as plots
    seen = tmp_path / "seen"

    def failing(run_dir, world=None, names=None):
        with open(seen, "a") as f:
            f.write(f"{(tmp_path / 'out' / 'result.json').is_file()} {names}\n")
        raise RuntimeError("no figures today")
    monkeypatch.setattr(plots, "plot_run", failing)
    code = main(["plan", "--experiment", "1", "--particles", "30", "--iterations", "3",
                 "--seed", "4", "--out", str(tmp_path / "out"), "--quiet"])
    assert code == 0
    calls = seen.read_text().splitlines()
    assert calls and all(c.startswith("True ") for c in calls), calls
    assert "no figures today" in capsys.readouterr().err
    rt = json.loads((tmp_path / "out" / "result.json").read_text())["runtime_s"]
    assert rt["figures"] > 0 and rt["total"] >= rt["figures"]


def test_the_figure_worker_starts_as_the_optimisation_ends_and_leaves_no_process(tmp_path):
    # agplan plan's figures: a process forked at the phase "verifying" (not before: it
    # must not take a core from the optimisation), told the folder once the result is on
    # disk; one that is not told (a failed or interrupted run) ends when stopped.
    import os
    from agplan import cli, interrupts
    from agplan.io.results import FIGURES
    from agplan.world import World
    from test_plots import fake_run
    run_dir = fake_run(tmp_path)
    world = World.load(tmp_path / "world.npz")
    for draws in (True, False):
        token = interrupts.CancelToken()
        worker = cli._FigureWorker.hooked(token)
        if worker is None:
            pytest.skip("the worker needs Linux and two CPUs")
        token.plan_world = world
        token.enter("seeding")
        token.enter("optimising")
        assert not worker.started
        token.enter("verifying")
        assert worker.started
        pid = worker.pid
        if draws:
            assert worker.draw(run_dir)() == ""
            assert sorted(p.stem for p in run_dir.glob("*.png")) == sorted(FIGURES)
        else:
            worker.stop()
        with pytest.raises(ChildProcessError):
            os.waitpid(pid, 0)   # reaped: no process left behind
