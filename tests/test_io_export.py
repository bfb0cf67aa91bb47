"""`agplan export`: every format read back by a reader that is not agplan's."""
import csv
import json
import math
import shutil
import sqlite3
import subprocess

import numpy as np
import pytest

from agplan.cli import main
from agplan.io import read_dem

pyproj = pytest.importorskip("pyproj")
shapely_geometry = pytest.importorskip("shapely.geometry")

from test_cli_terrain import GOAL, START, X0, Y0, _pt, write_valley  # noqa: E402

UTM = "EPSG:32616"
ZONE = [[X0 + 300, Y0 + 200], [X0 + 340, Y0 + 200], [X0 + 320, Y0 + 240]]


def _plan(dem, out, *extra):
    code = main(["plan", "--dem", str(dem), "--start", _pt(START), "--goal", _pt(GOAL),
                 "--particles", "20", "--iterations", "5", "--out", str(out), "--quiet",
                 "--no-plots", *extra])
    assert code == 0
    return out


@pytest.fixture(scope="module")
def georun(tmp_path_factory):
    """A run on a DEM in UTM zone 16N (its .prj beside the .asc) with one no-fly zone."""
    d = tmp_path_factory.mktemp("geo")
    dem = write_valley(d / "valley.asc")
    (d / "valley.prj").write_text(pyproj.CRS(UTM).to_wkt())
    (d / "zone.geojson").write_text(json.dumps(
        {"type": "Polygon", "coordinates": [ZONE + ZONE[:1]]}))
    return _plan(dem, d / "run", "--seed", "2", "--nofly", str(d / "zone.geojson")), dem


@pytest.fixture(scope="module")
def localrun(tmp_path_factory):
    d = tmp_path_factory.mktemp("local")
    return _plan(write_valley(d / "valley.asc"), d / "run", "--seed", "2")


def _states(run):
    table = np.loadtxt(run / "trajectory.csv", delimiter=",", skiprows=1)
    return table[:, 1:8], table[:, 8:13]


def test_csv_per_vehicle(georun):
    run, dem = georun
    assert main(["export", str(run), "--to", "csv"]) == 0
    uav, ugv = _states(run)
    with open(run / "uav.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["z"]) for r in rows] == uav[:, 2].tolist()
    with open(run / "ugv.csv") as fh:
        rows = list(csv.DictReader(fh))
    w = read_dem(dem)
    assert [float(r["x"]) for r in rows] == ugv[:, 0].tolist()
    np.testing.assert_array_equal([float(r["z"]) for r in rows], w.height(ugv[:, 0], ugv[:, 1]))


def test_geojson_in_dem_crs_and_wgs84(georun):
    run, _ = georun
    assert main(["export", str(run), "--to", "geojson"]) == 0
    uav, ugv = _states(run)
    doc = json.loads((run / "trajectory.geojson").read_text())
    assert pyproj.CRS(doc["crs"]["properties"]["name"]).equals(pyproj.CRS(UTM))
    lines = {f["properties"]["vehicle"]: shapely_geometry.shape(f["geometry"])
             for f in doc["features"] if f["geometry"]["type"] == "LineString"}
    assert lines["uav"].has_z and lines["ugv"].has_z
    np.testing.assert_array_equal(np.asarray(lines["uav"].coords), uav[:, :3])
    zones = [shapely_geometry.shape(f["geometry"]) for f in doc["features"]
             if f["geometry"]["type"] == "Polygon"]
    assert len(zones) == 1 and zones[0].equals(shapely_geometry.Polygon(ZONE))
    assert not lines["ugv"].intersects(zones[0])   # the route keeps out of the zone

    wgs = json.loads((run / "trajectory.wgs84.geojson").read_text())
    assert "crs" not in wgs   # RFC 7946: WGS84 longitude, latitude
    line = shapely_geometry.shape(wgs["features"][0]["geometry"])
    lon, lat, z = np.asarray(line.coords).T
    assert np.all((-90 < lon) & (lon < -84)) and np.all((36 < lat) & (lat < 38))
    back = pyproj.Transformer.from_crs("EPSG:4326", UTM, always_xy=True)
    x, y = back.transform(lon, lat)
    np.testing.assert_allclose(np.column_stack([x, y]), uav[:, :2], rtol=0, atol=1e-6)
    np.testing.assert_array_equal(z, uav[:, 2])


def test_qgc_plan_has_the_documented_fields(georun):
    run, _ = georun
    assert main(["export", str(run), "--to", "qgc", "--every", "2"]) == 0
    uav, _ = _states(run)
    plan = json.loads((run / "uav.plan").read_text())
    assert plan["fileType"] == "Plan" and plan["version"] == 1
    m = plan["mission"]
    assert m["version"] == 2 and {"firmwareType", "vehicleType", "cruiseSpeed", "hoverSpeed",
                                  "plannedHomePosition", "items"} <= m.keys()
    items = m["items"]
    assert len(items) == math.ceil((len(uav) - 1) / 10) + 1   # 2 s at dt 0.2, and the last step
    fwd = pyproj.Transformer.from_crs("EPSG:4326", UTM, always_xy=True)
    for k, it in enumerate(items):
        assert it["type"] == "SimpleItem" and it["command"] == 16 and it["frame"] == 0
        assert it["doJumpId"] == k + 1 and it["autoContinue"] is True and len(it["params"]) == 7
    lat, lon, alt = (np.array([it["params"][j] for it in items]) for j in (4, 5, 6))
    x, y = fwd.transform(lon, lat)
    np.testing.assert_allclose(x[[0, -1]], uav[[0, -1], 0], atol=1e-6)
    np.testing.assert_allclose(y[[0, -1]], uav[[0, -1], 1], atol=1e-6)
    assert alt[0] == uav[0, 2] and alt[-1] == uav[-1, 2]
    assert m["plannedHomePosition"] == [lat[0], lon[0], alt[0]]
    fence = plan["geoFence"]
    assert fence["version"] == 2 and fence["circles"] == []
    (poly,) = fence["polygons"]
    assert poly["inclusion"] is False and poly["version"] == 1
    px, py = fwd.transform([p[1] for p in poly["polygon"]], [p[0] for p in poly["polygon"]])
    np.testing.assert_allclose(np.column_stack([px, py]), ZONE, atol=1e-6)
    assert plan["rallyPoints"] == {"version": 2, "points": []}


def test_qgc_on_a_local_world_needs_an_origin(localrun, capsys):
    assert main(["export", str(localrun), "--to", "qgc"]) == 2
    assert "--origin LAT,LON" in capsys.readouterr().err
    assert main(["export", str(localrun), "--to", "qgc", "--origin", "36.6,-84.4"]) == 0
    items = json.loads((localrun / "uav.plan").read_text())["mission"]["items"]
    # The start lies X0 east and Y0 north of the origin: far, but in the right direction.
    lat, lon = items[0]["params"][4:6]
    assert lat > 36.6 and lon > -84.4


def test_rosbag_reads_back_as_nav_msgs_path(georun):
    rosbags = pytest.importorskip("rosbags")
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    run, dem = georun
    assert main(["export", str(run), "--to", "rosbag"]) == 0
    uav, ugv = _states(run)
    ts = get_typestore(Stores.ROS2_HUMBLE)
    got = {}
    with Reader(run / "rosbag") as reader:
        for conn, _, raw in reader.messages():
            assert conn.msgtype == "nav_msgs/msg/Path"
            got[conn.topic] = ts.deserialize_cdr(raw, conn.msgtype)
    assert set(got) == {"/agplan/uav/path", "/agplan/ugv/path"}
    for topic, states in (("/agplan/uav/path", uav), ("/agplan/ugv/path", ugv)):
        msg = got[topic]
        assert msg.header.frame_id == "map" and len(msg.poses) == len(states)
        assert all(p.header.frame_id == "map" for p in msg.poses)
        xs = np.array([[p.pose.position.x, p.pose.position.y] for p in msg.poses])
        np.testing.assert_array_equal(xs, states[:, :2])
        q = np.array([[p.pose.orientation.x, p.pose.orientation.y, p.pose.orientation.z,
                       p.pose.orientation.w] for p in msg.poses])
        np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
        # Heading from the quaternion (yaw of a ZYX rotation), compared as angles.
        yaw = np.arctan2(2 * (q[:, 3] * q[:, 2] + q[:, 0] * q[:, 1]),
                         1 - 2 * (q[:, 1] ** 2 + q[:, 2] ** 2))
        want = states[:, 6] if topic.startswith("/agplan/uav") else states[:, 3]
        np.testing.assert_allclose(np.angle(np.exp(1j * (yaw - want))), 0.0, atol=1e-9)
        t = [p.header.stamp.sec + 1e-9 * p.header.stamp.nanosec for p in msg.poses]
        np.testing.assert_allclose(t, np.arange(len(states)) * 0.2, atol=1e-9)
    ugv_z = [p.pose.position.z for p in got["/agplan/ugv/path"].poses]
    np.testing.assert_array_equal(ugv_z, read_dem(dem).height(ugv[:, 0], ugv[:, 1]))
    # A second export would overwrite a bag: refused instead.
    assert main(["export", str(run), "--to", "rosbag"]) == 2


def test_ompl_log_of_several_runs(tmp_path, georun):
    _, dem = georun
    root = tmp_path / "bench"
    for seed in (1, 2):
        _plan(dem, root / f"aiwpso-{seed}", "--seed", str(seed))
    _plan(dem, root / "pso-1", "--seed", "1", "--planner", "pso")
    assert main(["export", str(root), "--to", "ompl-log"]) == 0
    log = (root / "agplan.ompl.log").read_text().splitlines()
    assert log[1] == "Experiment custom" and "2 planners" in log
    tool = shutil.which("ompl_benchmark_statistics")
    if tool is None:
        pytest.skip("ompl_benchmark_statistics (Debian's ompl-demos) is not installed")
    db = tmp_path / "bench.db"
    subprocess.run([tool, str(root / "agplan.ompl.log"), "-d", str(db)], check=True,
                   capture_output=True)
    con = sqlite3.connect(db)
    try:
        rows = con.execute("SELECT plannerConfigs.name, runs.solved, runs.best_cost, runs.seed "
                           "FROM runs JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id "
                           "ORDER BY plannerConfigs.name, runs.seed").fetchall()
        enums = con.execute("SELECT description FROM enums WHERE name = 'status' "
                            "ORDER BY value").fetchall()
    finally:
        con.close()
    want = []
    for name in ("aiwpso-1", "aiwpso-2", "pso-1"):
        d = json.loads((root / name / "result.json").read_text())
        want.append((d["planner"], int(d["feasible"]), d["objective"]["F"], d["seed"]))
    assert sorted(rows) == sorted(want)
    assert enums[0] == ("solved",)


def test_export_without_a_result_is_bad_input(tmp_path, capsys):
    assert main(["export", str(tmp_path), "--to", "csv"]) == 2
    assert "no result.json" in capsys.readouterr().err


def _fresh_copy(run, to):
    """The result alone, without the exports other tests wrote into the shared run."""
    to.mkdir()
    for name in ("result.json", "trajectory.csv"):
        shutil.copy(run / name, to / name)
    return to


@pytest.mark.parametrize("to", ["csv", "geojson", "qgc", "rosbag", "ompl-log"])
def test_second_export_is_refused_without_force(to, georun, tmp_path, capsys):
    """One rule for every format, --out's: an earlier export's file is replaced only with
    --force, and the refusal names it."""
    from agplan.io.export import OUTPUTS
    if to == "rosbag":
        pytest.importorskip("rosbags")
    run = _fresh_copy(georun[0], tmp_path / "run")
    assert main(["export", str(run), "--to", to]) == 0
    capsys.readouterr()
    names = [n for n in OUTPUTS[to] if (run / n).exists()]
    assert names
    for n in names:   # what the user may have done with the earlier export
        target = run / n / "metadata.yaml" if n == "rosbag" else run / n
        target.write_text(target.read_text() + "# edited\n")
    assert main(["export", str(run), "--to", to]) == 2
    err = capsys.readouterr().err
    assert f"{names[0]}" in err and "--force" in err and "Traceback" not in err
    assert all("# edited" in (run / n / "metadata.yaml" if n == "rosbag" else run / n).read_text()
               for n in names)
    assert main(["export", str(run), "--to", to, "--force"]) == 0
    assert not any("# edited" in (run / n / "metadata.yaml" if n == "rosbag" else run / n).read_text()
                   for n in names)
    assert sorted(p.name for p in run.iterdir() if p.name.startswith(".")) == []


def test_force_does_not_replace_a_folder_that_is_no_bag(georun, tmp_path, capsys):
    pytest.importorskip("rosbags")
    run = _fresh_copy(georun[0], tmp_path / "run")
    (run / "rosbag").mkdir()
    (run / "rosbag" / "mine.txt").write_text("keep\n")
    assert main(["export", str(run), "--to", "rosbag", "--force"]) == 2
    assert "not a ROS 2 bag" in capsys.readouterr().err
    assert (run / "rosbag" / "mine.txt").read_text() == "keep\n"


def _ompl_planners(log: str) -> dict:
    """{planner name: run count} of an OMPL benchmark log."""
    lines = log.splitlines()
    k = next(i for i, line in enumerate(lines) if line.endswith(" planners"))
    out = {}
    i = k + 1
    for _ in range(int(lines[k].split()[0])):
        name = lines[i]
        i += 1
        i += int(lines[i].split()[0]) + 1           # common properties
        i += int(lines[i].split()[0]) + 1           # property names
        runs = int(lines[i].split()[0])
        out[name] = runs
        i += runs + 2                               # the runs and the closing "."
    return out


def test_ompl_log_keeps_problems_and_configurations_apart(tmp_path, georun, capsys):
    _, dem = georun
    root = tmp_path / "bench"
    _plan(dem, root / "a1", "--seed", "1")
    _plan(dem, root / "a2", "--seed", "2", "--threads", "1")   # threads: the same configuration
    _plan(dem, root / "a-big", "--seed", "1", "--particles", "24")
    _plan(dem, root / "apso", "--seed", "1", "--planner", "apso")
    _plan(dem, root / "other", "--seed", "1", "--weights", "0.2,0.2,0.2,0.2,0.2")
    assert main(["export", str(root), "--to", "ompl-log"]) == 0
    logs = sorted(root.glob("agplan.ompl*.log"))
    assert [p.name for p in logs] == ["agplan.ompl-1.log", "agplan.ompl-2.log"]
    got = sorted((_ompl_planners(p.read_text()) for p in logs), key=len)
    assert got == [{"aiwpso": 1},
                   {"aiwpso[particles=20]": 2, "aiwpso[particles=24]": 1, "apso": 1}]
    text = max((p.read_text() for p in logs), key=len)
    assert "2 runs per planner" in text and "3 planners" in text
    # Again, over one problem only: one log, and --force removes the two of before.
    shutil.rmtree(root / "other")
    assert main(["export", str(root), "--to", "ompl-log"]) == 2
    assert "agplan.ompl-1.log" in capsys.readouterr().err
    assert main(["export", str(root), "--to", "ompl-log", "--force"]) == 0
    assert [p.name for p in root.glob("agplan.ompl*.log")] == ["agplan.ompl.log"]


@pytest.mark.parametrize("every", [0, -1.0, math.nan, math.inf, "2", True])
def test_every_s_refuses_a_bad_value_naming_it(tmp_path, every):
    from agplan.io.export import export
    with pytest.raises(ValueError) as e:
        export(tmp_path, "qgc", every_s=every)
    assert "every_s must be" in str(e.value) and f"got {every!r}" in str(e.value)


def test_an_unknown_format_is_refused_naming_the_formats(tmp_path):
    from agplan.io.export import export
    with pytest.raises(ValueError, match=r"to must be one of csv, geojson, .*got 'kml'"):
        export(tmp_path, "kml")
