"""Fuzzing the readers of outside input with a seed corpus (tests/corpus): the world .npz
loader, the result-folder readers behind `agplan verify` and `agplan plot`, and the
command line's parsing. Whatever the bytes or arguments, the answer is a value or a
ValueError naming the problem (exit 2 on the command line), never another exception.

Hypothesis draws the cases (derandomised, so every run tries the same ones);
AGPLAN_FUZZ_SCALE multiplies the counts for a longer hunt."""
import io
import json
import shlex
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from agplan.cli import main
from agplan.report.plots import _Run
from agplan.report.results import load_result, load_world_for, scenario_from_dict
from agplan.world import World

from conftest import examples
from fuzzing import count, mutated, paths

CORPUS = Path(__file__).resolve().parent / "corpus"
WORLDS = sorted((CORPUS / "worlds").glob("*.npz"))
RESULT = CORPUS / "results" / "short"
ARGV = [shlex.split(line) for line in (CORPUS / "cli_argv.txt").read_text().splitlines()
        if line.strip()]


def _load_or_refuse(path, reader="world .npz (corpus)"):
    try:
        w = World.load(path)
    except (ValueError, FileNotFoundError):
        count(reader, "refused")
        return None
    count(reader, "accepted")
    # A world that loads must be usable: its derived grids and lookups work.
    assert np.all(np.isfinite(w.edt_grid)) and w.sdf_grid.shape == w.shape
    assert np.isfinite(float(w.height(*w.origin)))
    return w


@settings(max_examples=examples(150))
@given(data=st.data())
def test_fuzz_world_bytes(data, tmp_path_factory):
    seed = data.draw(st.sampled_from(WORLDS))
    path = tmp_path_factory.mktemp("w") / "w.npz"
    path.write_bytes(data.draw(mutated(seed.read_bytes())))
    _load_or_refuse(path)


ARRAYS = st.one_of(
    st.just(np.zeros((3, 3))), st.just(np.ones((4, 5), bool)), st.just(np.zeros(0)),
    st.just(np.array("text")), st.just(np.array(["[[[0,0],[1,0],[0,1]]]"])),
    st.just(np.array([[np.nan, 1.0], [2.0, 3.0]])), st.just(np.array(2.0)),
    st.just(np.array([1.0, 2.0])), st.just(np.array([1, 2, 3])),
    st.just(np.array("{\"a\": 1}")), st.just(np.array("[[[0, 0], [1, 1]]]")),
    st.just(np.array("[[[0, 0], [1, 0], [0, 1]]]")), st.just(np.zeros((2, 2), complex)),
    st.just(np.array(-1.0)), st.just(np.array(0.0)), st.just(np.array([np.inf, 0.0])),
    st.just(np.array([[1, 0], [0, 2]])), st.just(np.zeros((2, 2, 2))))


@settings(max_examples=examples(150))
@given(data=st.data())
def test_fuzz_world_arrays(data, tmp_path_factory):
    """Well-formed .npz files whose arrays are of the wrong kind, shape or value."""
    seed = data.draw(st.sampled_from(WORLDS))
    with np.load(seed) as z:
        arrays = {k: z[k] for k in z.files}
    for key in data.draw(st.lists(st.sampled_from(sorted(arrays)), min_size=1, max_size=3,
                                  unique=True)):
        if data.draw(st.booleans()):
            arrays[key] = data.draw(ARRAYS)
        else:
            del arrays[key]
    path = tmp_path_factory.mktemp("w") / "w.npz"
    with open(path, "wb") as f:
        np.savez(f, **arrays)
    _load_or_refuse(path)


JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.floats(allow_nan=False)
    | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner,
                                                                 max_size=4),
    max_leaves=10)


def _replace(obj, path, value):
    if not path:
        return value
    obj[path[0]] = _replace(obj[path[0]], path[1:], value)
    return obj


def _copy_result(tmp_path_factory):
    d = tmp_path_factory.mktemp("r") / "run"
    shutil.copytree(RESULT, d)
    return d


def _readers(d, world):
    """What `agplan verify` and `plot` read; ValueError is the only refusal allowed."""
    try:
        doc, uav, ugv = load_result(d)
        scenario_from_dict(doc.get("scenario"))
    except ValueError:
        count("result folder (corpus)", "refused")
        return
    count("result folder (corpus)", "accepted")
    assert uav.shape[1] == 7 and ugv.shape[1] == 5 and len(uav) == len(ugv)
    assert main(["verify", str(d), "--world", str(world)]) in (0, 2, 3)
    try:
        _Run(d, world=str(world))   # everything the figures read, without drawing
    except ValueError:
        pass
    try:
        load_world_for(doc)
    except (ValueError, FileNotFoundError):
        pass


@pytest.mark.slow
@settings(max_examples=examples(150))
@given(data=st.data())
def test_fuzz_result_json(data, tmp_path_factory):
    d = _copy_result(tmp_path_factory)
    doc = json.loads((d / "result.json").read_text())
    for _ in range(data.draw(st.integers(1, 3))):
        path = data.draw(st.sampled_from(list(paths(doc, items=6))))
        doc = _replace(doc, path, data.draw(JSON_VALUES))
    (d / "result.json").write_text(json.dumps(doc))
    _readers(d, WORLDS[0])


@settings(max_examples=examples(150))
@given(data=st.data())
def test_fuzz_result_bytes(data, tmp_path_factory):
    d = _copy_result(tmp_path_factory)
    name = data.draw(st.sampled_from(["result.json", "trajectory.csv"]))
    (d / name).write_bytes(data.draw(mutated((d / name).read_bytes())))
    _readers(d, WORLDS[0])


TOKENS = st.sampled_from([
    "plan", "verify", "plot", "world", "--experiment", "--start", "--goal", "--planner",
    "--particles", "--iterations", "--seed", "--weights", "--init", "--threads",
    "--time-limit", "--world", "--no-lateral-limits", "--no-smooth", "--option", "--no-plots",
    "--out", "--force", "--quiet", "--verbose", "--info", "--nearest", "--save",
    "--cell-size", "1", "0", "-1", "5", "1e309", "nan", "inf", "-inf", "515,75,15",
    "875,1092,18", "1,2", "1,2,3,4", "a,b,c", ",", "", "aiwpso", "pso", "apso", "rrtstar",
    "guided", "random", "velocity_clamp=0.05", "c1=x", "=", "iterations=8000",
    "0.1,0.1,0.3,0.2,0.3", "0.5,0.5", "OUT", "RUN", "WORLD", "--help", "-h", "--", "é"])


class _Planned(Exception):
    """plan() was reached: the arguments were accepted."""


@pytest.mark.slow
@settings(max_examples=examples(300))
@given(data=st.data())
def test_fuzz_cli_arguments(data, tmp_path_factory, monkeypatch, capsys):
    import agplan.api
    import agplan.world

    def planned(*a, **k):
        raise _Planned
    monkeypatch.setattr(agplan.api, "plan", planned)
    import agplan.report.plots as plots
    monkeypatch.setattr(plots, "plot_run", lambda d, world=None, **k: [_Run(d, world=world).dir])
    tiny = World.load(WORLDS[0])
    monkeypatch.setattr(agplan.world, "paper_world", lambda cell_size=2.0: tiny)
    tmp = tmp_path_factory.mktemp("cli")
    monkeypatch.chdir(tmp)   # a fuzzed --save or --out names a file relative to here
    run = _copy_result(tmp_path_factory)
    subst = {"OUT": str(tmp / "out"), "RUN": str(run), "WORLD": str(WORLDS[0])}
    if data.draw(st.booleans()):
        argv = list(data.draw(st.sampled_from(ARGV)))
        for _ in range(data.draw(st.integers(0, 3))):
            i = data.draw(st.integers(0, len(argv)))
            if data.draw(st.booleans()) and i < len(argv):
                argv[i] = data.draw(TOKENS)
            else:
                argv.insert(i, data.draw(TOKENS))
    else:
        argv = data.draw(st.lists(TOKENS, max_size=8))
    argv = [subst.get(a, a) for a in argv]
    try:
        code = main(argv)
    except _Planned:
        count("command line arguments", "accepted")
        return
    count("command line arguments", "refused" if code == 2 else "accepted")
    assert code in (0, 2, 3, 130), (argv, code)
    err = capsys.readouterr().err
    assert "Traceback" not in err
