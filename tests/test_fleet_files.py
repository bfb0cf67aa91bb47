"""Fleet files through the command line: the vehicles: list, result.json's vehicles,
vehicles/NAME.csv, agplan verify and plot on a fleet folder, exit codes naming the vehicle."""
import json
from pathlib import Path

import numpy as np
import pytest

from agplan.cli import main
from agplan.io.fleet_results import VEHICLE_COLUMNS, read_vehicle_csv

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "fleet"
FAST = ["--particles", "30", "--iterations", "10", "--quiet"]


@pytest.fixture(scope="module")
def convoy(tmp_path_factory):
    out = tmp_path_factory.mktemp("convoy") / "run"
    code = main(["plan", "--scenario", str(EXAMPLES / "convoy.yaml"), "--out", str(out), *FAST])
    return code, out


def test_fleet_folder_contract(convoy, world):
    code, out = convoy
    doc = json.loads((out / "result.json").read_text())
    assert code == (0 if doc["feasible"] else 3)
    names = ["lead", "lead_eye", "middle", "middle_eye", "last", "last_eye"]
    assert [v["name"] for v in doc["vehicles"]] == names
    for v in doc["vehicles"]:
        assert {"name", "kind", "escorts", "csv", "metrics", "arrival_time_s"} <= v.keys()
        assert (v["escorts"] is None) == (v["kind"] == "ugv")
        lines = (out / v["csv"]).read_text().splitlines()
        assert lines[0] == ",".join(VEHICLE_COLUMNS[v["kind"]])
        assert len(lines) == 1 + 501
        last = lines[-1].split(",")
        assert last[-1] == "" and last[-2] == "" and all(c != "" for c in last[:-3])
        if v["kind"] == "ugv":          # z is the ground under it
            table = np.array([[float(c) for c in ln.split(",")[:4]] for ln in lines[1:]])
            assert np.allclose(table[:, 3], world.height(table[:, 1], table[:, 2]))
    assert not (out / "trajectory.csv").exists()
    assert {"topview.png", "speed.png", "separation.png"} <= {p.name for p in out.iterdir()}
    assert main(["verify", str(out)]) == code


def test_verify_catches_an_edited_csv_naming_the_vehicles(convoy, tmp_path, capsys):
    import shutil
    code, out = convoy
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    # middle's UGV put onto lead's track: separation broken, named.
    lead = (copy / "vehicles" / "lead.csv").read_text()
    (copy / "vehicles" / "middle.csv").write_text(lead)
    capsys.readouterr()
    assert main(["verify", str(copy)]) == 3
    text = capsys.readouterr().out
    assert "lead/middle: ugv_separation" in text


def test_verify_refuses_a_cut_vehicle_csv_as_bad_input(convoy, tmp_path, capsys):
    import shutil
    _, out = convoy
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    csv = copy / "vehicles" / "middle.csv"
    csv.write_text("\n".join(csv.read_text().splitlines()[:3]) + "\n")
    capsys.readouterr()
    assert main(["verify", str(copy)]) == 2      # not 3: no plan was judged
    err = capsys.readouterr().err
    assert "middle.csv" in err and "2 rows" in err and "501" in err


def test_read_vehicle_csv_round_trips(convoy):
    _, out = convoy
    s = read_vehicle_csv(out / "vehicles" / "lead_eye.csv", "uav")
    assert s.shape == (501, 7)
    g = read_vehicle_csv(out / "vehicles" / "lead.csv", "ugv")
    assert g.shape == (501, 5) and g[0, 0] == 520.0 and g[0, 1] == 68.0
    with pytest.raises(ValueError, match="header"):
        read_vehicle_csv(out / "vehicles" / "lead.csv", "uav")


def test_pair_run_writes_vehicle_files_too(tmp_path):
    out = tmp_path / "pair"
    assert main(["plan", "--experiment", "1", "--seed", "4", "--out", str(out), "--no-plots",
                 *FAST]) == 0
    doc = json.loads((out / "result.json").read_text())
    assert [(v["name"], v["kind"], v["escorts"]) for v in doc["vehicles"]] == [
        ("uav", "uav", "ugv"), ("ugv", "ugv", None)]
    traj = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    uav = read_vehicle_csv(out / "vehicles" / "uav.csv", "uav")
    ugv = read_vehicle_csv(out / "vehicles" / "ugv.csv", "ugv")
    assert np.array_equal(uav, traj[:, 1:8]) and np.array_equal(ugv, traj[:, 8:13])
    assert doc["vehicles"][1]["arrival_time_s"] == doc["metrics"]["arrival_time_ugv_s"]
    assert main(["verify", str(out)]) == 0


BASE = """name: t
world: {builtin: paper}
vehicles:
  - {name: g1, kind: ugv, start: [440, 70], goal: [890, 1100]}
  - {name: a1, kind: uav, escorts: g1, start: [440, 70, 18], goal: [890, 1100, 18]}
"""


@pytest.mark.parametrize("extra, words", [
    ("  - {name: a2, kind: uav, escorts: g9, start: [440, 90, 18], goal: [890, 1100, 25]}\n",
     ["'a2'", "g9"]),
    ("  - {name: a2, kind: uav, start: [440, 90, 18], goal: [890, 1100, 25]}\n", ["'a2'", "escorts"]),
    ("  - {name: a1, kind: uav, escorts: g1, start: [440, 90, 18], goal: [890, 1100, 25]}\n",
     ["'a1'", "two vehicles"]),
    ("  - {name: g2, kind: ugv, start: [445, 70], goal: [500, 68]}\n"
     "  - {name: a2, kind: uav, escorts: g2, start: [470, 70, 18], goal: [500, 68, 18]}\n",
     ["'g2'", "separation"]),
    ("  - {name: a2, kind: uav, escorts: g1, start: [440, 70, 18], goal: [890, 1100, 30], colour: red}\n",
     ["'a2'", "colour"]),
    ("  - {name: a2, kind: uav, escorts: g1, start: [440, 70], goal: [890, 1100, 30]}\n",
     ["'a2'", "start"]),
    ("  - {name: a2, kind: uav, escorts: g1, start: [440, 70, 25], goal: [890, 1100, 30], "
     "limits: {h_max_m: 20}}\n", ["'a2'"]),
    ("flock: 3\n", ["flock"]),
    # Off the map: refused as typed, before an extrapolated ground gives it a z.
    ("  - {name: g2, kind: ugv, start: [5000, 70], goal: [500, 68]}\n"
     "  - {name: a2, kind: uav, escorts: g2, start: [5000, 70, 18], goal: [500, 68, 18]}\n",
     ["'g2': start [5000, 70]", "'a2': start [5000, 70, 18]", "outside the map",
      "nearest valid road point"]),
])
def test_bad_fleet_files_exit_2_naming_the_vehicle(tmp_path, capsys, extra, words):
    f = tmp_path / "bad.yaml"
    f.write_text(BASE + extra)
    assert main(["plan", "--scenario", str(f), "--out", str(tmp_path / "o"), *FAST]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    for w in words:
        assert w in err, err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("sep, words", [
    ("{uav_m: -3}", ["separation.uav_m", ">= 0", "-3"]),
    ("{ugv_m: .nan}", ["separation.ugv_m", "finite", "nan"]),
    ("{ugv_m: far}", ["separation.ugv_m", "a number", "'far'"]),
])
def test_a_bad_separation_in_a_fleet_file_is_named(tmp_path, sep, words):
    from agplan.io.fleet_file import load_fleet
    f = tmp_path / "sep.yaml"
    f.write_text(BASE + f"separation: {sep}\n")
    with pytest.raises(ValueError) as e:
        load_fleet(f)
    for w in words + [str(f)]:
        assert w in str(e.value), (w, str(e.value))
