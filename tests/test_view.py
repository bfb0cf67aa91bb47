"""agplan view without a browser: the data the page reads (vehicles as a list, links,
the verifier's verdict), the fleet's files, the page's self-containment and the command
line. tests/test_view_browser.py opens the pages in Chromium."""
import json
import re
import shutil

import numpy as np
import pytest

from agplan.check.verify import verify
from agplan.cli import main
from agplan.report.results import load_result
from agplan.report.page import GRID_TARGET, VIEW_FILE, _cap, _ear_triangles, view, view_data
from test_plots import fake_run


def page_data(path):
    """The JSON document embedded in a written page."""
    text = path.read_text()
    m = re.search(r'<script type="application/json" id="view-data">(.*?)</script>', text, re.S)
    assert m, "the page holds no data element"
    return json.loads(m.group(1).replace("<\\/", "</"))


def break_band(run_dir, steps=range(20, 26), lift=40.0):
    """Raise the UAV 40 m at a few steps of trajectory.csv: above the 35 m band."""
    path = run_dir / "trajectory.csv"
    header = path.read_text().splitlines()[0]
    table = np.loadtxt(path, delimiter=",", skiprows=1)
    col = header.split(",").index("uav_z")
    table[list(steps), col] += lift
    np.savetxt(path, table, delimiter=",", fmt="%.17g", header=header, comments="")


def write_fleet(run_dir, pairs=2):
    """Turn a pair's folder into a fleet's (io.fleet_results' format: result.json with
    `fleet` and `vehicles`, vehicles/NAME.csv by its writer); pair k is shifted k * 3 m
    north; a separation violation between the UAVs is recorded."""
    from agplan.io.fleet_results import write_vehicle_csv
    from agplan.world import World
    doc, uav, ugv = load_result(run_dir)
    world = World.load(doc["world"]["path"])
    dt = doc["scenario"]["dt"]
    limits = doc["scenario"]["limits"]
    (run_dir / "vehicles").mkdir(exist_ok=True)
    entries, specs = [], []
    for k in range(pairs):
        a, g = uav.copy(), ugv.copy()
        a[:, 1] += 3.0 * k
        g[:, 1] += 3.0 * k
        write_vehicle_csv(run_dir / f"vehicles/g{k}.csv", "ugv", g, np.zeros((len(g) - 1, 2)), dt, world)
        write_vehicle_csv(run_dir / f"vehicles/a{k}.csv", "uav", a, np.zeros((len(a) - 1, 3)), dt, world)
        entries += [{"name": f"g{k}", "kind": "ugv", "escorts": None, "csv": f"vehicles/g{k}.csv"},
                    {"name": f"a{k}", "kind": "uav", "escorts": f"g{k}", "csv": f"vehicles/a{k}.csv"}]
        specs += [{"name": f"g{k}", "kind": "ugv", "limits": limits},
                  {"name": f"a{k}", "kind": "uav", "limits": limits}]
    doc["vehicles"] = entries
    doc["fleet"] = {"name": "two pairs", "N": len(uav) - 1, "dt": dt, "vehicles": specs,
                    "links": [["a0", "a1"]] if pairs > 1 else []}
    del doc["scenario"]
    doc["feasible"] = False
    doc["violations"] = [{"constraint": "separation", "vehicles": ["a0", "a1"], "step": 5,
                          "value": 3.0, "limit": 10.0, "message": "a0-a1 3 m apart at step 5"}]
    (run_dir / "result.json").write_text(json.dumps(doc))
    return uav, ugv


def fake_simulate(run):
    """A simulate run's folder as issue 20 writes it: result.json with `events` and
    `replans`, the replan's plan in plans/0 (an ordinary result folder: the run's own,
    its UAV 6 m further north, the whole plan counted from the replan's t)."""
    doc = json.loads((run / "result.json").read_text())
    zone = {"t": 6.0, "kind": "nofly", "polygon": [[150, 110], [170, 110], [170, 130], [150, 130]]}
    doc["events"] = [zone, {"t": 8.0, "kind": "block", "polygon": [[200, 90], [210, 90], [210, 110], [200, 110]]},
                     {"t": 2.0, "kind": "delay", "vehicle": "ugv", "s": 1.0}]
    plan = run / "plans" / "0"
    shutil.copytree(run, plan, ignore=shutil.ignore_patterns("plans", "view.html"))
    path = plan / "trajectory.csv"
    header = path.read_text().splitlines()[0].split(",")
    table = np.loadtxt(path, delimiter=",", skiprows=1)
    table[:, header.index("uav_y")] += 6.0
    np.savetxt(path, table, delimiter=",", fmt="%.17g", header=",".join(header), comments="")
    doc["replans"] = [{"t": 6.0, "event": zone, "wall_s": 0.12, "budget_s": 0.2, "status": "solved",
                       "feasible": True, "F_before": 2.3e6, "F_after": 2.1e6, "plan": "plans/0"}]
    (run / "result.json").write_text(json.dumps(doc))
    return run


def test_a_pair_is_two_vehicles_and_one_link(tmp_path):
    run = fake_run(tmp_path)
    doc, uav, ugv = load_result(run)
    d = view_data(run)
    kinds = {v["name"]: (v["kind"], v["escorts"]) for v in d["vehicles"]}
    assert kinds == {"uav": ("uav", "ugv"), "ugv": ("ugv", None)}
    by = {v["name"]: v for v in d["vehicles"]}
    np.testing.assert_allclose(by["uav"]["z"], uav[:, 2])
    np.testing.assert_allclose(by["ugv"]["v"], ugv[:, 2])
    # The road of the fake world lies at 0: height over ground is z, the link is 3-D.
    np.testing.assert_allclose(by["uav"]["hog"], uav[:, 2], atol=1e-9)
    [link] = d["links"]
    assert (link["a"], link["b"], link["limit"]) == ("uav", "ugv", 70.0)
    np.testing.assert_allclose(link["d"], np.sqrt((uav[:, 1] - ugv[:, 1]) ** 2 + uav[:, 2] ** 2),
                               atol=1e-9)
    assert by["uav"]["limits"]["h_min"] == 10.0 and by["ugv"]["limits"]["clearance_min"] == 5.0
    assert by["uav"]["color"] != by["ugv"]["color"]
    assert len(d["t"]) == uav.shape[0] and d["t"][1] == pytest.approx(0.2)
    assert d["world"]["nofly"] and d["world"]["ceiling"] == pytest.approx(35.0)


def test_the_verdict_is_the_verifiers_on_the_saved_states(tmp_path):
    run = fake_run(tmp_path)
    before = {(v["constraint"], v["step"]) for v in view_data(run, verifier=verify)["verdict"]["violations"]}
    break_band(run)
    recorded = view_data(run)["verdict"]   # without the verifier: result.json's word
    assert recorded["source"] == "result.json" and recorded["violations"] == []
    vd = view_data(run, verifier=verify)["verdict"]
    assert vd["source"] == "verifier" and vd["feasible"] is False
    band = [v for v in vd["violations"] if v["constraint"] == "band"]
    assert band and ("band", band[0]["step"]) not in before
    assert 19 <= band[0]["step"] <= 25 and band[0]["vehicles"] == ["uav"]
    assert "band" in band[0]["message"] or "35" in band[0]["message"]


def test_a_fleet_reads_its_vehicle_files(tmp_path):
    run = fake_run(tmp_path)
    uav, _ = write_fleet(run)
    (run / "trajectory.csv").unlink()   # the fleet's files alone
    d = view_data(run)
    assert [v["name"] for v in d["vehicles"]] == ["g0", "a0", "g1", "a1"]
    assert [(l["a"], l["b"]) for l in d["links"]] == [("a0", "g0"), ("a1", "g1"), ("a0", "a1")]
    np.testing.assert_allclose(d["links"][2]["d"], 3.0)   # the relay link, 3 m apart
    assert d["title"].startswith("two pairs") and d["t"][-1] == pytest.approx(12.0)
    assert len({v["color"] for v in d["vehicles"]}) == 4
    np.testing.assert_allclose(d["vehicles"][3]["y"], uav[:, 1] + 3.0)
    vd = d["verdict"]
    assert vd["source"] == "result.json" and vd["feasible"] is False
    assert vd["violations"][0]["vehicles"] == ["a0", "a1"]


def test_fleet_errors_name_the_vehicle(tmp_path):
    run = fake_run(tmp_path)
    write_fleet(run)
    doc = json.loads((run / "result.json").read_text())
    doc["vehicles"][1]["escorts"] = "nobody"
    (run / "result.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="a0 escorts 'nobody'"):
        view_data(run)


def test_the_page_is_one_file_with_everything_inlined(tmp_path):
    run = fake_run(tmp_path)
    path = view(run)
    assert path == run / VIEW_FILE
    text = path.read_text()
    assert "<script src" not in text and "<link" not in text and "@import" not in text
    assert '<input type="range" id="time"' in text
    data = page_data(path)
    assert [v["name"] for v in data["vehicles"]] == ["uav", "ugv"]
    assert len(data["vehicles"][0]["x"]) == 61
    other = view(run, tmp_path / "elsewhere" / "page.html")
    assert other.is_file() and page_data(other)["title"] == data["title"]


def test_view_of_a_plan_result(tmp_path):
    import agplan
    run = fake_run(tmp_path)
    world = agplan.World.load(tmp_path / "world.npz")
    from agplan.report.plots import _Run
    r = _Run(run)
    res = agplan.PlanResult(planner="aiwpso", seed=1, status=agplan.Status.solved, feasible=True,
                            violations=[], scenario=agplan.report.scenario_from_dict(r.doc["scenario"]),
                            settings={}, uav=r.uav, ugv=r.ugv, controls=np.zeros((60, 5)),
                            objective={"F": 1.0}, metrics={}, runtime_s={}, history=np.zeros(1))
    with pytest.raises(ValueError, match="path"):
        view(res)
    out = agplan.report.view(res, tmp_path / "res.html", world=world)
    assert page_data(out)["folder"] == "res" and page_data(out)["F"] == 1.0


def test_the_top_of_a_column_covers_its_zone():
    def area(poly, tris):
        total = 0.0
        for a, b, c in tris:
            (ux, uy), (vx, vy) = poly[b] - poly[a], poly[c] - poly[a]
            total += abs(ux * vy - uy * vx) / 2
        return total
    concave = np.array([[0, 0], [4, 0], [4, 4], [2, 1.5], [0, 4]], dtype=float)
    tris = _ear_triangles(concave)
    assert len(tris) == 3 and area(concave, tris) == pytest.approx(16 - 0.5 * 4 * 2.5)
    assert sorted(_cap(concave)) == sorted(tris)
    square = concave[[0, 1, 2, 4]]
    assert len(_cap(square)) == 2 and area(square, _cap(square)) == pytest.approx(16)


def test_cli_view(tmp_path, capsys):
    run = fake_run(tmp_path)
    assert main(["view", str(run)]) == 0
    assert (run / VIEW_FILE).is_file() and str(run / VIEW_FILE) in capsys.readouterr().out
    assert main(["view", str(run), "--out", str(tmp_path / "v.html")]) == 0
    assert (tmp_path / "v.html").is_file()
    assert main(["view", str(tmp_path / "missing")]) == 2
    assert "missing" in capsys.readouterr().err
    (run / "trajectory.csv").write_text("t,uav_x\n1,2\n")
    assert main(["view", str(run)]) == 2
    assert "trajectory.csv" in capsys.readouterr().err


def test_plan_writes_the_page_unless_told_not_to(tmp_path):
    common = ["plan", "--experiment", "1", "--seed", "1", "--particles", "20", "--iterations", "5",
              "--no-plots", "--quiet"]
    assert main(common + ["--out", str(tmp_path / "a")]) == 0
    page = tmp_path / "a" / VIEW_FILE
    size = page.stat().st_size
    assert 100_000 < size < 1_000_000, size   # Experiment 1: well under 10 MB (0.22 MB)
    d = page_data(page)
    assert d["verdict"]["feasible"] is True and d["planner"] == "aiwpso"
    assert max(len(d["world"]["x"]), len(d["world"]["y"])) <= GRID_TARGET
    assert main(common + ["--no-view", "--out", str(tmp_path / "b")]) == 0
    assert not (tmp_path / "b" / VIEW_FILE).exists()


def test_a_simulate_runs_events_and_replans(tmp_path):
    run = fake_simulate(fake_run(tmp_path))
    d = view_data(run)
    assert [(e["kind"], e["t"]) for e in d["events"]] == [("nofly", 6.0), ("block", 8.0), ("delay", 2.0)]
    assert d["events"][2]["vehicle"] == "ugv" and d["events"][2]["s"] == 1.0
    assert d["events"][0]["column"]["z"].max() == pytest.approx(d["world"]["ceiling"])
    [r] = d["replans"]
    assert (r["t"], r["event"], r["status"], r["F_after"]) == (6.0, "nofly", "solved", 2.1e6)
    # The plan's own t starts at 0: its steps are counted from the replan's t.
    assert r["t_plan"][0] == pytest.approx(6.0) and r["t_plan"][1] == pytest.approx(6.2)
    by = {p["name"]: p for p in r["paths"]}
    main_uav = next(v for v in d["vehicles"] if v["name"] == "uav")
    np.testing.assert_allclose(by["uav"]["y"], main_uav["y"] + 6.0)
    # The events file's own spelling ({t, nofly: [...]}, {t, delay: {...}}) reads the same.
    doc = json.loads((run / "result.json").read_text())
    doc["events"] = [{"t": 6.0, "nofly": doc["events"][0]["polygon"]},
                     {"t": 2.0, "delay": {"vehicle": "ugv", "s": 1.0}}]
    (run / "result.json").write_text(json.dumps(doc))
    assert [(e["kind"], e.get("s")) for e in view_data(run)["events"]] == [("nofly", None), ("delay", 1.0)]


def test_a_simulate_runs_bad_entries_are_named(tmp_path, capsys):
    run = fake_simulate(fake_run(tmp_path))
    doc = json.loads((run / "result.json").read_text())
    shutil.rmtree(run / "plans" / "0")
    with pytest.raises(ValueError, match=r"replans\[0\]\.plan 'plans/0'"):
        view_data(run)
    assert main(["view", str(run)]) == 2
    assert "replans[0].plan" in capsys.readouterr().err
    doc["replans"] = []
    doc["events"][1] = {"t": 8.0, "kind": "flood"}
    (run / "result.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"events\[1\]"):
        view_data(run)
    doc["events"][1] = {"t": 8.0, "kind": "block", "polygon": [[1, 2]]}
    (run / "result.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"events\[1\]\.polygon"):
        view_data(run)


def test_the_page_colours_are_the_figures_terrain_map():
    from agplan.report.plots import terrain_cmap
    from agplan.report.terrain import TERRAIN_RGB
    cmap = terrain_cmap()
    assert TERRAIN_RGB == tuple(tuple(int(c * 255) for c in cmap(k / 10)[:3]) for k in range(11))


def test_the_page_is_written_without_matplotlib(tmp_path):
    # `agplan plan` writes the page while another process draws the figures: the page
    # must not pay for matplotlib's import.
    import subprocess
    import sys
    run_dir = fake_run(tmp_path)
    code = ("import sys; from agplan.report.page import view; from agplan.check.verify import "
            f"verify; view({str(run_dir)!r}, verifier=verify); "
            "print(sorted(m for m in sys.modules if m.startswith('matplotlib'))[:3])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout
    assert (run_dir / VIEW_FILE).is_file()


def test_a_run_named_like_a_placeholder_stays_text(tmp_path):
    # The template is filled in one pass: "{{SCRIPT}}" in the scenario's name must not
    # pull the script into the title and the data.
    run_dir = fake_run(tmp_path)
    doc = json.loads((run_dir / "result.json").read_text())
    doc["scenario"]["name"] = "run {{SCRIPT}} {{DATA}}"
    (run_dir / "result.json").write_text(json.dumps(doc))
    page = view(run_dir)
    data = page_data(page)
    assert data["title"].startswith("run {{SCRIPT}} {{DATA}}")
    # The script is in the page once, where its placeholder was.
    assert page.read_text().count("agplan:ready") == 1
