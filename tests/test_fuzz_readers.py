"""Fuzz tests of every reader a user feeds: scenario files (a pair's and a fleet's), ESRI
ASCII and GeoTIFF DEMs, GeoJSON no-fly zones and road lines, world .npz files, and the
result folders `agplan verify`, `plot`, `view` and `export` read (a pair's and a
fleet's). Each reader gets malformed versions of a valid seed file (tests/fuzzing.py:
byte damage, and for YAML and JSON documents edits of their values and keys); in Python
it must give a value or a ValueError naming the file and the field it was given, and on
the command line (in this process: every case) exit 2 with a one-line message and no
traceback. test_cli_in_a_subprocess runs a few cases of each reader as a real `agplan`
process with a timeout (a hang or a crash of the interpreter shows there).

The cases are the same on every run (hypothesis, derandomised); AGPLAN_FUZZ_SCALE
multiplies their counts, e.g. AGPLAN_FUZZ_SCALE=10 pytest tests/test_fuzz_readers.py.
The counts tried per reader are printed at the end of the run (tests/conftest.py).

Adding a reader is one function, as the events files of `agplan simulate` were added:

    @reader("events", seed="events.yaml", kind="yaml", cases=60,
            cli=lambda path, seeds: ["simulate", "--events", str(path), ...])
    def _events(path, seeds):
        load_events(path, World.load(seeds / "small.npz"), horizon_s)

`seed` names a valid file that the `seeds` fixture writes into the seed folder (add it
to `_write_seeds`); `kind` says how it is mutated ("yaml", "json": the parsed document is
edited as well as its bytes; "words": a text's words replaced as well; "bytes": bytes
only); the function reads the file the way
the reader's users do, `path` being the damaged copy beside the seeds (so relative paths
in it still resolve) and `seeds` the seed folder; `cli` (optional) gives the command line
that reads it. A folder reader (`folder=True`) gets a copy of the seed's folder with one
file in it damaged.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

import numpy as np
import pytest
import yaml
from hypothesis import given, settings, strategies as st

import agplan
from agplan.cli import main
from agplan.world import World

from conftest import examples
from fuzzing import count, damaged, edited, refused_properly, reworded

CORPUS = Path(__file__).resolve().parent / "corpus"
PYTHON_DIR = str(Path(agplan.__file__).resolve().parent.parent)


@dataclass
class Reader:
    name: str
    seed: str                 # the seed file, relative to the seed folder
    kind: str                 # "yaml", "json" or "bytes"
    cases: int                # cases per run at AGPLAN_FUZZ_SCALE=1
    read: Callable            # read(path, seeds)
    cli: Optional[Callable]   # cli(path, seeds) -> argv, or None
    folder: bool = False      # the seed's folder is copied for each case
    whole: tuple = ()         # messages about the whole file that may stand for a field


READERS: dict = {}


def reader(name, *, seed, kind, cases, cli=None, folder=False, whole=()):
    def register(fn):
        READERS[name] = Reader(name, seed, kind, cases, fn, cli, folder, whole)
        return fn
    return register


# ----------------------------------------------------------------------------- seeds
UTM = "EPSG:32633"
X0, Y0 = 500000.0, 4000000.0      # the GeoTIFF's south-western corner, UTM 33N


def _valley(rows=16, cols=20):
    """Elevation of a valley along x (flat 12 m wide road in the middle), south row first."""
    y = np.arange(rows)[:, None] * 2.0
    off = np.abs(y - 15.0)
    return np.where(off <= 6.0, 0.0, 0.05 * (off - 6.0) ** 2) + 0.0 * np.arange(cols)[None, :]


def _write_asc(path, elev):
    rows, cols = elev.shape
    lines = [f"ncols {cols}", f"nrows {rows}", "xllcorner 0", "yllcorner 0", "cellsize 2",
             "NODATA_value -9999"]
    lines += [" ".join(f"{v:.3f}" for v in row) for row in elev[::-1]]
    path.write_text("\n".join(lines) + "\n")


def _write_tif(path, elev):
    import rasterio
    from affine import Affine
    rows, cols = elev.shape
    with rasterio.open(path, "w", driver="GTiff", height=rows, width=cols, count=1,
                       dtype="float32", crs=UTM, nodata=-9999.0,
                       transform=Affine(2.0, 0.0, X0, 0.0, -2.0, Y0 + rows * 2.0)) as dst:
        dst.write(elev[::-1].astype("float32"), 1)


def _geojson(features, crs=UTM):
    return {"type": "FeatureCollection",
            "crs": {"type": "name", "properties": {"name": crs}},
            "features": [{"type": "Feature", "properties": {"name": f"f{i}"}, "geometry": g}
                         for i, g in enumerate(features)]}


SCENARIO = {
    "name": "fuzz", "world": {"npz": "small.npz"},
    "start": [6.0, 22.0, 15.0], "goal": [30.0, 22.0, 15.0], "N": 20, "dt": 0.2,
    "limits": {"uav_v_max": 20.0, "ugv_v_max": 8.0},
    "weights": [0.1, 0.1, 0.3, 0.2, 0.3],
    "solver": {"planner": "aiwpso", "particles": 8, "iterations": 2, "init": "guided",
               "options": {"c1": 1.5}},
    "seed": 1}
FLEET = {
    "name": "fuzzfleet", "world": {"npz": "small.npz"},
    "vehicles": [
        {"name": "g1", "kind": "ugv", "start": [6.0, 22.0], "goal": [30.0, 22.0]},
        {"name": "a1", "kind": "uav", "escorts": "g1", "start": [6.0, 22.0, 15.0],
         "goal": [30.0, 22.0, 15.0], "limits": {"uav_v_max": 20.0}}],
    "separation": {"uav_m": 10.0, "ugv_m": 10.0}, "N": 20,
    "solver": {"particles": 8, "iterations": 2}, "seed": 1}


EVENTS = {"events": [
    {"t": 1.0, "nofly": [[50.0, 32.0], [56.0, 32.0], [56.0, 38.0]]},
    {"t": 1.5, "block": [[60.0, 14.0], [64.0, 14.0], [64.0, 30.0], [60.0, 30.0]]},
    {"t": 2.0, "delay": {"vehicle": "ugv", "s": 1.0}}]}


def _write_seeds(d: Path) -> None:
    shutil.copy(CORPUS / "worlds" / "small.npz", d / "small.npz")
    elev = _valley()
    _write_asc(d / "dem.asc", elev)
    _write_tif(d / "dem.tif", elev)
    (d / "zones.geojson").write_text(json.dumps(_geojson([
        {"type": "Polygon", "coordinates": [[[X0 + 10, Y0 + 4], [X0 + 16, Y0 + 4],
                                             [X0 + 16, Y0 + 10], [X0 + 10, Y0 + 4]]]},
        {"type": "MultiPolygon", "coordinates": [[[[X0 + 30, Y0 + 20], [X0 + 34, Y0 + 20],
                                                   [X0 + 34, Y0 + 26], [X0 + 30, Y0 + 20]]]]}])))
    (d / "roads.geojson").write_text(json.dumps(_geojson([
        {"type": "LineString", "coordinates": [[X0 + 2, Y0 + 15], [X0 + 36, Y0 + 15]]},
        {"type": "MultiLineString", "coordinates": [[[X0 + 10, Y0 + 15], [X0 + 10, Y0 + 20]]]}])))
    (d / "scenario.yaml").write_text(yaml.safe_dump(SCENARIO, sort_keys=False))
    (d / "events.yaml").write_text(yaml.safe_dump(EVENTS, sort_keys=False))
    (d / "fleet.yaml").write_text(yaml.safe_dump(FLEET, sort_keys=False))
    # A pair's result and a fleet's, planned on the small world file (recorded by path).
    from agplan.fleet_plan import plan_fleet
    from agplan.io.fleet_file import load_fleet
    from agplan.io.fleet_results import save_fleet_result
    world = World.load(d / "small.npz")
    sc = agplan.Scenario.from_points((6.0, 22.0, 15.0), (30.0, 22.0, 15.0), N=20, name="fuzz")
    agplan.plan(sc, world, particles=8, iterations=2, seed=1, progress=False).save(d / "pair")
    fleet, fworld, _, _ = load_fleet(d / "fleet.yaml")
    save_fleet_result(plan_fleet(fleet, fworld, particles=8, iterations=2, seed=1,
                                 progress=False), d / "fleet")


@pytest.fixture(scope="session")
def seeds(tmp_path_factory):
    d = tmp_path_factory.mktemp("seeds")
    _write_seeds(d)
    return d


# ----------------------------------------------------------------------------- readers
def _usable(world) -> None:
    """A world a reader returns is one agplan can plan on: every derived grid works."""
    assert np.all(np.isfinite(world.edt_grid)) and world.sdf_grid.shape == world.shape
    assert np.isfinite(float(world.height(*world.origin)))


def _no_planning(argv):
    return argv + ["--out", "OUT", "--quiet", "--no-plots", "--no-view"]


@reader("scenario", seed="scenario.yaml", kind="yaml", cases=120,
        cli=lambda p, s: _no_planning(["plan", "--scenario", str(p)]))
def _scenario(path, seeds):
    from agplan.io.scenario_file import load_scenario
    sc, world, solver, seed = load_scenario(path)
    assert np.isfinite(sc.start_uav).all() and np.isfinite(sc.goal_uav).all()


# An edit that takes the vehicles makes it a pair's scenario, missing its start and goal.
@reader("fleet", seed="fleet.yaml", kind="yaml", cases=100, whole=("missing", "vehicle "),
        cli=lambda p, s: _no_planning(["plan", "--scenario", str(p)]))
def _fleet(path, seeds):
    from agplan.io.fleet_file import is_fleet_file, load_fleet
    if is_fleet_file(path):
        load_fleet(path)
    else:   # an edit took its vehicles: it is read as a pair's scenario, as the CLI does
        from agplan.io.scenario_file import load_scenario
        load_scenario(path)


@reader("events", seed="events.yaml", kind="yaml", cases=60,
        cli=lambda p, s: ["simulate", "--scenario", str(s / "scenario.yaml"), "--events",
                          str(p), "--out", "OUT", "--quiet", "--no-plots", "--no-view"])
def _events(path, seeds):
    from agplan.io.events_file import load_events
    load_events(path, World.load(seeds / "small.npz"), SCENARIO["N"] * SCENARIO["dt"])


@reader("asc", seed="dem.asc", kind="words", cases=80,
        cli=lambda p, s: ["world", "--dem", str(p)])
def _asc(path, seeds):
    from agplan.io.terrain import read_dem
    _usable(read_dem(path))


@reader("geotiff", seed="dem.tif", kind="bytes", cases=50,
        cli=lambda p, s: ["world", "--dem", str(p)])
def _geotiff(path, seeds):
    from agplan.io.terrain import read_dem
    _usable(read_dem(path))


@reader("nofly", seed="zones.geojson", kind="json", cases=100,
        cli=lambda p, s: ["world", "--dem", str(s / "dem.tif"), "--nofly", str(p)])
def _nofly(path, seeds):
    from agplan.io.terrain import read_dem
    _usable(read_dem(seeds / "dem.tif", nofly=path))


@reader("roads", seed="roads.geojson", kind="json", cases=80, whole=("no LineString",),
        cli=lambda p, s: ["world", "--dem", str(s / "dem.tif"), "--road-mask", str(p)])
def _roads(path, seeds):
    from agplan.io.terrain import read_dem
    _usable(read_dem(seeds / "dem.tif", road_mask=path))


@reader("npz", seed="small.npz", kind="bytes", cases=60,
        cli=lambda p, s: ["world", "--world", str(p), "--info"])
def _npz(path, seeds):
    try:
        _usable(World.load(path))
    except FileNotFoundError:
        raise AssertionError(f"{path} is there") from None


def _pair_readers(folder, seeds):
    """What verify, plot, view and export read of a pair's folder."""
    from agplan.check.verify import verify
    from agplan.io.export import export
    from agplan.report.page import view_data
    from agplan.report.plots import _Run
    _Run(folder)
    view_data(folder, None, verify)
    for to in ("csv", "geojson", "ompl-log"):
        export(folder, to, force=True)
    export(folder, "qgc", origin=(45.0, 7.0), force=True)


@reader("result", seed="pair/result.json", kind="json", cases=80, folder=True,
        cli=lambda p, s: ["verify", str(p.parent)])
def _result(path, seeds):
    _pair_readers(path.parent, seeds)


@reader("trajectory", seed="pair/trajectory.csv", kind="bytes", cases=40, folder=True,
        cli=lambda p, s: ["export", str(p.parent), "--to", "csv", "--force"])
def _trajectory(path, seeds):
    _pair_readers(path.parent, seeds)


def _fleet_readers(folder, seeds):
    from agplan.check.fleet_verify import verify_fleet
    from agplan.check.verify import verify
    from agplan.io.fleet_results import load_fleet_result
    from agplan.io.results import load_world_for
    from agplan.report.page import view_data
    doc, fleet, states = load_fleet_result(folder)
    verify_fleet(load_world_for(doc), fleet, states)
    view_data(folder, None, verify)


@reader("fleet-result", seed="fleet/result.json", kind="json", cases=60, folder=True,
        cli=lambda p, s: ["verify", str(p.parent)])
def _fleet_result(path, seeds):
    _fleet_readers(path.parent, seeds)


@reader("vehicle-csv", seed="fleet/vehicles/a1.csv", kind="bytes", cases=30, folder=True,
        cli=lambda p, s: ["verify", str(p.parent.parent)])
def _vehicle_csv(path, seeds):
    _fleet_readers(path.parent.parent, seeds)


# ----------------------------------------------------------------------------- cases
def _text(obj, kind: str) -> bytes:
    if kind == "yaml":
        return yaml.safe_dump(obj, sort_keys=False, allow_unicode=True).encode()
    return json.dumps(obj).encode()


# Whole documents a hand edit or a wrong file makes, beyond edits of the seed's values.
ODD_TEXTS = {
    "yaml": [b"[" * 5000 + b"]" * 5000, b"a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1]\n" + b"".join(
        b"%c: &%c [*%c, *%c, *%c, *%c, *%c, *%c, *%c, *%c]\n" % ((98 + i, 98 + i) + (97 + i,) * 8)
        for i in range(8)) + b"start: *i\n", b"!!python/object:os.system\n", b"- 1\n- 2\n",
        b"start: [1, 2\n", b"\t\tbad: indent\n", b"? [a, b]\n: c\n", b"~\n", b"3\n"],
    "json": [b"[" * 100000 + b"]" * 100000, b"{\"type\": " * 3000 + b"1" + b"}" * 3000,
             b"NaN", b"[]", b"{\"type\": \"Feature\"}", b"null"],
}


@st.composite
def case(draw, r: Reader, seed_bytes: bytes):
    """(the bytes of a damaged file, the fields a refusal must name)."""
    if r.kind in ("yaml", "json"):
        how = draw(st.sampled_from(["edit", "edit", "edit", "bytes", "odd"]))
        if how == "edit":
            doc = yaml.safe_load(seed_bytes) if r.kind == "yaml" else json.loads(seed_bytes)
            doc, keys = draw(edited(doc))
            return _text(doc, r.kind), {k for k in keys if k}
        if how == "odd":
            return draw(st.sampled_from(ODD_TEXTS[r.kind])), set()
    if r.kind == "words" and draw(st.booleans()):
        return draw(reworded(seed_bytes)), set()
    return draw(damaged(seed_bytes)), set()


def _place(r: Reader, seeds: Path, tmp: Path, data: bytes) -> Path:
    """Write the damaged file where the reader reads it: beside the seeds (its relative
    paths resolve there) or in a copy of its folder."""
    if r.folder:
        top = Path(r.seed).parts[0]
        shutil.copytree(seeds / top, tmp / top)
        path = tmp / r.seed
    else:
        path = seeds / f"case-{tmp.name}{Path(r.seed).suffix}"
    path.write_bytes(data)
    return path


class _Planned(Exception):
    """The command got as far as planning: the file was accepted."""


@pytest.fixture
def cli_in_process(monkeypatch, capsys):
    """main(argv) -> (exit code, stderr) with planning and drawing stubbed out (a command
    that gets that far has accepted its input)."""
    import agplan.api
    import agplan.fleet_plan
    import agplan.mission
    import agplan.report.page as page

    def planned(*a, **k):
        raise _Planned
    monkeypatch.setattr(agplan.api, "plan", planned)
    monkeypatch.setattr(agplan.fleet_plan, "plan_fleet", planned)
    monkeypatch.setattr(agplan.mission, "simulate", planned)
    monkeypatch.setattr(page, "_page", lambda data: "")

    def run(argv):
        capsys.readouterr()
        try:
            with warnings.catch_warnings():   # printed for a user, not raised
                warnings.simplefilter("ignore")
                code = main(argv)
        except _Planned:
            code = None
        out, err = capsys.readouterr()
        return code, err
    return run


def _check_cli(r, code, err, outcome, argv):
    assert "Traceback" not in err, err
    if outcome == "refused":
        assert code == 2, (argv, code, err)
    else:
        assert code in (None, 0, 2, 3), (argv, code, err)
    if code == 2:
        last = err.strip().splitlines()[-1] if err.strip() else ""
        assert last.startswith("agplan: error: "), f"{r.name}: not a one-line message: {err!r}"


@pytest.mark.parametrize("name", sorted(READERS))
def test_reader_refuses_malformed_input(name, seeds, tmp_path_factory, cli_in_process,
                                        monkeypatch):
    r = READERS[name]
    seed_bytes = (seeds / r.seed).read_bytes()
    monkeypatch.chdir(tmp_path_factory.mktemp("cwd"))

    @settings(max_examples=examples(r.cases))
    @given(data=st.data())
    def one_case(data):
        text, fields = data.draw(case(r, seed_bytes))
        tmp = tmp_path_factory.mktemp(name)
        path = _place(r, seeds, tmp, text)
        try:
            names = [path.name] + ([Path(r.seed).parts[0]] if r.folder else [])
            outcome = refused_properly(name, lambda: r.read(path, seeds), names, fields,
                                       r.whole)
            if r.cli is not None:
                argv = [str(tmp / "out") if a == "OUT" else a for a in r.cli(path, seeds)]
                code, err = cli_in_process(argv)
                # A folder's readers are several (verify, plot, view, export); the command
                # reads with one of them.
                _check_cli(r, code, err, None if r.folder else outcome, argv)
        finally:
            if not r.folder:
                path.unlink()
    one_case()


def test_seeds_are_accepted(seeds, tmp_path_factory):
    """The seeds themselves are valid: a reader that refused everything would pass the
    fuzz test above without reading anything."""
    for r in READERS.values():
        tmp = tmp_path_factory.mktemp(r.name)
        path = _place(r, seeds, tmp, (seeds / r.seed).read_bytes())   # exports go there
        assert refused_properly("seeds", lambda: r.read(path, seeds), [path.name]) == "accepted", r.name
        if not r.folder:
            path.unlink()


# A few cases as a real process: a hang, a crash of the interpreter or a traceback printed
# before main() runs shows only there. Slow (a second or more each): few by default.
@settings(max_examples=examples(4))
@given(data=st.data())
def test_cli_in_a_subprocess(data, seeds, tmp_path_factory):
    name = data.draw(st.sampled_from(sorted(n for n, r in READERS.items() if r.cli is not None)))
    r = READERS[name]
    text, _ = data.draw(case(r, (seeds / r.seed).read_bytes()))
    tmp = tmp_path_factory.mktemp(name)
    path = _place(r, seeds, tmp, text)
    argv = [str(tmp / "out") if a == "OUT" else a for a in r.cli(path, seeds)]
    if argv[0] == "plan":   # a file that is accepted plans on the smallest budget
        argv += ["--particles", "4", "--iterations", "1"]
    env = dict(os.environ, PYTHONPATH=PYTHON_DIR)
    try:
        p = subprocess.run([sys.executable, "-m", "agplan.cli"] + argv, env=env,
                           capture_output=True, text=True, timeout=120, cwd=tmp)
    finally:
        if not r.folder:
            path.unlink()
    count(f"{name} (subprocess)", {0: "accepted", 3: "accepted", 2: "refused"}.get(p.returncode, "other"))
    assert p.returncode in (0, 2, 3), (argv, p.returncode, p.stderr[-2000:])
    _check_cli(r, p.returncode, p.stderr, None, argv)


# ----------------------------------------------------------------------------- found
# The defects the fuzzing found, each as its smallest case. Before the fixes: a hang, a
# traceback (RecursionError, CRSError, RasterioIOError, KeyError, AttributeError), a
# message that named no file, or one spread over several lines.
def _refused(call, *words):
    with pytest.raises(ValueError) as e:
        call()
    for w in words:
        assert str(w) in str(e.value), (w, str(e.value))
    return str(e.value)


def _scenario_text(seeds, name, text):
    path = seeds / name
    path.write_text(text)
    return path


def test_found_yaml_alias_bomb_is_refused_not_spelt_out(seeds):
    # Nine lines that stand for 150 million values: showing one in a message never ended.
    text = "a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1]\n" + "".join(
        f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join(['*' + chr(97 + i)] * 8)}]\n"
        for i in range(8)) + "start: *i\n"
    path = _scenario_text(seeds, "bomb.yaml", text)
    _refused(lambda: _scenario(path, seeds), path.name, "aliases")


@pytest.mark.parametrize("load", ["scenario", "fleet-check"])
def test_found_deeply_nested_yaml_is_refused(seeds, load):
    path = _scenario_text(seeds, "deep.yaml", "[" * 5000 + "]" * 5000)
    from agplan.io.fleet_file import is_fleet_file
    if load == "scenario":
        _refused(lambda: _scenario(path, seeds), path.name, "nested too deeply")
    else:   # what the command asks first (a RecursionError went through it)
        assert is_fleet_file(path) is False


def test_found_yaml_error_is_one_line(seeds, cli_in_process, tmp_path):
    path = _scenario_text(seeds, "tag.yaml", "!!python/object:os.system\n")
    code, err = cli_in_process(["plan", "--scenario", str(path), "--out", str(tmp_path / "o")])
    assert code == 2 and len(err.strip().splitlines()) == 1 and path.name in err, err


@pytest.mark.parametrize("reader_name, text, field", [
    ("scenario", "world: true\nstart: [6, 22, 15]\ngoal: [30, 22, 15]\n", "world"),
    ("fleet", "vehicles:\n  - {name: g1, kind: car, start: [6, 22], goal: [30, 22]}\n", "kind"),
])
def test_found_one_problem_names_the_file(seeds, reader_name, text, field):
    # Several problems were reported as "FILE: 2 problems: ...", one alone without FILE.
    path = _scenario_text(seeds, f"one-{reader_name}.yaml", text)
    _refused(lambda: READERS[reader_name].read(path, seeds), path.name, field)


@pytest.mark.parametrize("text", [b"\x80vents: []\n", b"events: []\nextra: 1\n"])
def test_found_events_file_names_the_file(seeds, text):
    path = seeds / "bad-events.yaml"
    path.write_bytes(text)
    _refused(lambda: _events(path, seeds), path.name)


def test_found_asc_that_is_not_text_names_the_file(seeds):
    path = seeds / "latin.asc"
    path.write_bytes("\u00e9\u00e8 ncols 3\n".encode("latin-1"))
    _refused(lambda: _asc(path, seeds), path.name)


def test_found_unreadable_prj_is_refused(seeds):
    path = seeds / "prj.asc"
    shutil.copy(seeds / "dem.asc", path)
    path.with_suffix(".prj").write_text("not a crs at all")
    _refused(lambda: _asc(path, seeds), path.name, "crs", "not a CRS")


@pytest.mark.parametrize("crs, words", [
    ({"type": "name", "properties": {"name": "EPSG:no"}}, ["not a CRS"]),
    ({"type": "link"}, ["crs must be"]),
])
def test_found_geojson_crs_member_is_refused_naming_the_file(seeds, crs, words):
    doc = json.loads((seeds / "zones.geojson").read_text())
    doc["crs"] = crs
    path = seeds / "crs.geojson"
    path.write_text(json.dumps(doc))
    _refused(lambda: _nofly(path, seeds), path.name, "crs", *words)


def test_found_geotiff_with_damaged_data_is_refused(seeds):
    data = bytearray((seeds / "dem.tif").read_bytes())
    path = seeds / "cut.tif"
    path.write_bytes(bytes(data[:len(data) - 200]))   # the header whole, the pixels cut off
    _refused(lambda: _geotiff(path, seeds), path.name)


def test_found_geotiff_claiming_a_huge_grid_is_refused_before_reading(seeds):
    import rasterio
    from affine import Affine
    path = seeds / "huge.tif"
    with rasterio.open(path, "w", driver="GTiff", height=60000, width=60000, count=1,
                       dtype="float32", crs=UTM, tiled=True, sparse_ok=True,
                       transform=Affine(2.0, 0.0, X0, 0.0, -2.0, Y0)):
        pass   # nothing written: a small file that says 3.6e9 cells
    _refused(lambda: _geotiff(path, seeds), path.name, "60000 x 60000", "GiB")


def _damaged_pair(seeds, tmp_path, edit):
    d = tmp_path / "pair"
    shutil.copytree(seeds / "pair", d)
    doc = json.loads((d / "result.json").read_text())
    edit(doc)
    (d / "result.json").write_text(json.dumps(doc))
    return d


@pytest.mark.parametrize("edit, field", [
    (lambda doc: doc.update(planner=None), "planner"),
    (lambda doc: doc.update(metrics=None), "metrics"),
    (lambda doc: doc["metrics"].update(goal_deviation_uav_m=""), "goal_deviation_uav_m"),
    (lambda doc: doc.update(seed="1"), "seed"),
])
def test_found_ompl_log_of_a_damaged_result(seeds, tmp_path, edit, field):
    from agplan.io.export import export
    d = _damaged_pair(seeds, tmp_path, edit)
    _refused(lambda: export(d, "ompl-log", force=True), "result.json", field, d.name)


def test_found_export_of_a_result_without_dt(seeds, tmp_path):
    from agplan.io.export import export
    d = _damaged_pair(seeds, tmp_path, lambda doc: doc["scenario"].pop("dt"))
    _refused(lambda: export(d, "csv", force=True), d.name, "dt")


def test_found_verify_and_plot_name_the_folder(seeds, tmp_path, cli_in_process):
    # They said "result.json: the scenario cannot be read", not which folder's.
    from agplan.report.plots import _Run
    d = _damaged_pair(seeds, tmp_path, lambda doc: doc["scenario"].pop("N"))
    _refused(lambda: _Run(d), str(d), "N")
    code, err = cli_in_process(["verify", str(d)])
    assert code == 2 and str(d) in err and "'N'" in err, err


def test_found_fleet_result_names_the_folder(seeds, tmp_path):
    d = tmp_path / "fleet"
    shutil.copytree(seeds / "fleet", d)
    doc = json.loads((d / "result.json").read_text())
    doc["fleet"]["vehicles"][1]["start"] = [22.0, 15.0]
    (d / "result.json").write_text(json.dumps(doc))
    _refused(lambda: _fleet_result(d / "result.json", seeds), str(d), "start")
