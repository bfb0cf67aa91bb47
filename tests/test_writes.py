"""Writes that fail or race: two runs into one --out, a write that fails half way, and
kill -9 while writing. In every case the folder holds one run's whole result (or the
earlier one), the loser is told so with exit 2, and no hidden folder stays behind."""
import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import agplan
from agplan.cli import main
from agplan.io import results

SMALL = ["--experiment", "1", "--particles", "30", "--iterations", "5", "--no-plots",
         "--no-view", "--quiet"]
PYTHON_DIR = str(Path(agplan.__file__).resolve().parent.parent)

# Loaded at start-up by the child `agplan plan` (a sitecustomize on PYTHONPATH): holds the
# writer at a point the test chooses, so the test can race two writers or kill one there.
#   AGPLAN_TEST_HOLD=before-publish: copy its trajectory.csv to MARK.csv, touch MARK, wait for every file named in
#     AGPLAN_TEST_WAIT to exist, then publish (two runs publish at once);
#   AGPLAN_TEST_HOLD=before-rename: the same, but the wait is at the rename that
#     publishes (both past the last check of the folder, where nothing serialises them);
#   AGPLAN_TEST_HOLD=csv: the CSV writer touches MARK and sleeps (killed while writing);
#   AGPLAN_TEST_HOLD=after-exchange: touch MARK and sleep once the new result and the
#     earlier one have swapped places (killed before the earlier one is removed).
# With AGPLAN_TEST_FIGURES the figures and the page are stand-ins holding MARK's name;
# the run that publishes first draws them after the other run has published and drawn.
HOOK = r'''
import os, time
from pathlib import Path
hold, mark = os.environ.get("AGPLAN_TEST_HOLD"), os.environ.get("AGPLAN_TEST_MARK")
if hold:
    from agplan.io import results

    def _ready(tmp):
        # What this run wrote, for the test to tell its result from the other's.
        Path(mark + ".csv").write_bytes((Path(tmp) / "trajectory.csv").read_bytes())
        Path(mark).touch()

    def _wait_for_all():
        others = [Path(p) for p in os.environ.get("AGPLAN_TEST_WAIT", "").split(os.pathsep) if p]
        t_end = time.monotonic() + 60
        while not all(p.exists() for p in others) and time.monotonic() < t_end:
            time.sleep(0.01)

    if hold in ("before-publish", "before-rename"):
        real_publish = results._publish
        def _publish(*a, **kw):
            _ready(a[0])
            if hold == "before-publish":
                _wait_for_all()
            real_publish(*a, **kw)
            Path(mark + ".published").touch()
        results._publish = _publish
    if hold == "before-rename":      # past the last check, at the rename itself
        import re
        ours = re.compile(r"\..+\.tmp-\d+-[0-9a-f]+")
        def _held(real):
            def call(a, b, *rest, **kw):
                if ours.fullmatch(Path(a).name):
                    _wait_for_all()
                return real(a, b, *rest, **kw)
            return call
        results.os.replace = _held(results.os.replace)
        results._exchange = _held(results._exchange)
    if os.environ.get("AGPLAN_TEST_FIGURES"):
        import agplan.report.page as page
        import agplan.report.plots as plots
        def _stand_in(names):
            def draw(run_dir, *a, **kw):
                # The first run to publish draws once the other has published too (and
                # has drawn), so that its figures come last.
                others = [Path(p + ".published") for p in
                          os.environ.get("AGPLAN_TEST_WAIT", "").split(os.pathsep)
                          if p and p != mark]
                if not all(p.exists() for p in others):
                    t_end = time.monotonic() + 60
                    while not all(p.exists() for p in others) and time.monotonic() < t_end:
                        time.sleep(0.01)
                    time.sleep(0.3)
                for n in names:
                    (Path(run_dir) / n).write_text(Path(mark).name)
                return [Path(run_dir) / n for n in names]
            return draw
        plots.plot_run = _stand_in([f + ".png" for f in results.FIGURES])
        page.view = _stand_in([results.VIEW_FILE])
    if hold == "csv":
        class _NP:
            def __getattr__(self, name):
                return getattr(results.np_real, name)
            def savetxt(self, fname, *a, **kw):
                with open(fname, "w") as fh:
                    fh.write("t,uav_x\n0,")          # half a table
                Path(mark).touch()
                time.sleep(120)
        results.np_real = results.np
        results.np = _NP()
    elif hold == "after-exchange":
        real_exchange = results._exchange
        def _exchange(a, b):
            swapped = real_exchange(a, b)
            Path(mark).touch()
            time.sleep(120)
            return swapped
        results._exchange = _exchange
'''


@pytest.fixture
def hook(tmp_path):
    d = tmp_path / "hook"
    d.mkdir()
    (d / "sitecustomize.py").write_text(HOOK)
    return d


def _start(out, seed, iterations, hook, hold=None, mark=None, wait=(), force=False,
           figures=False):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(hook), PYTHON_DIR]))
    if hold:
        env.update(AGPLAN_TEST_HOLD=hold, AGPLAN_TEST_MARK=str(mark),
                   AGPLAN_TEST_WAIT=os.pathsep.join(map(str, wait)))
    argv = [sys.executable, "-m", "agplan.cli", "plan", "--out", str(out), "--seed", str(seed)]
    argv += SMALL + ["--iterations", str(iterations)] + (["--force"] if force else [])
    if figures:
        env["AGPLAN_TEST_FIGURES"] = "1"
        argv = [a for a in argv if a not in ("--no-plots", "--no-view")]
    return subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def _wait_for(path, proc, limit_s=120):
    t_end = time.monotonic() + limit_s
    while not Path(path).exists():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < t_end, f"{path} never appeared"
        time.sleep(0.02)


def _verified(out) -> dict:
    assert main(["verify", str(out)]) == 0
    return json.loads((out / "result.json").read_text())


def _snapshot(out) -> dict:
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*"))
            if p.is_file()}


def _hidden(parent) -> list:
    return sorted(p.name for p in Path(parent).iterdir() if p.name.startswith("."))


RUNS = {11: 5, 12: 40}   # seed: iterations of the two racing runs


def _start_both(out, hook, tmp_path, hold="before-publish", force=False, order=(11, 12),
                figures=False):
    """Both runs at once; each records what it wrote in tmp_path/SEED.ready.csv."""
    marks = {seed: tmp_path / f"{seed}.ready" for seed in order}
    wait = list(marks.values()) if hold != "record" else []
    return [_start(out, seed, RUNS[seed], hook, "before-publish" if hold == "record" else hold,
                   marks[seed], wait, force, figures) for seed in order]


def _check_one_whole(out, tmp_path, seeds, figures=False):
    doc = _verified(out)
    assert doc["seed"] in seeds
    # The CSV is the same run's as result.json, not the other's.
    own = (tmp_path / f"{doc['seed']}.ready.csv").read_bytes()
    assert (out / "trajectory.csv").read_bytes() == own
    assert doc["settings"]["iterations"] == RUNS[doc["seed"]]
    if figures:   # the stand-in figures and page name the run that drew them
        drawn = {p.name: p.read_text() for p in out.iterdir()
                 if results.is_result_file(p.name) and p.suffix in (".png", ".html")}
        assert drawn == {n: f"{doc['seed']}.ready" for n in
                         [f + ".png" for f in results.FIGURES] + [results.VIEW_FILE]}
    return doc["seed"]


@pytest.mark.slow
@pytest.mark.parametrize("slow_first", [False, True])
def test_two_runs_started_together_one_wins_whole(tmp_path, hook, slow_first):
    out = tmp_path / "run"
    runs = (12, 11) if slow_first else (11, 12)
    procs = _start_both(out, hook, tmp_path, "record", order=runs)
    done = [p.communicate(timeout=300) + (p.returncode,) for p in procs]
    codes = sorted(rc for _, _, rc in done)
    assert codes == [0, 2], done
    loser_err = next(err for _, err, rc in done if rc == 2)
    assert "--out" in loser_err and "Traceback" not in loser_err
    winner = next(seed for seed, (_, _, rc) in zip(runs, done) if rc == 0)
    assert _check_one_whole(out, tmp_path, {winner}) == winner
    assert _hidden(tmp_path) == []


@pytest.mark.slow
@pytest.mark.parametrize("hold", ["before-publish", "before-rename"])
@pytest.mark.parametrize("force", [False, True])
def test_two_runs_publishing_at_once(tmp_path, hook, force, hold):
    """Both have planned and written before either publishes: they publish at once (with
    "before-rename", both are at the rename together, unless publishing is serialised).
    With --force both replace the earlier result in turn; the folder ends with the last
    one's result and its figures and page (drawn, in either run, while the other
    publishes), never the other's."""
    out = tmp_path / "run"
    if force:      # an earlier result and a file of the user's, both kept
        assert main(["plan", "--out", str(out), "--seed", "3"] + SMALL) == 0
        (out / "notes.txt").write_text("mine\n")
    procs = _start_both(out, hook, tmp_path, hold, force, figures=force)
    done = [p.communicate(timeout=300) + (p.returncode,) for p in procs]
    for _, err, _ in done:
        assert "Traceback" not in err, err
    codes = sorted(rc for _, _, rc in done)
    assert codes == ([0, 0] if force else [0, 2]), done
    if not force:
        assert "--out" in next(err for _, err, rc in done if rc == 2)
    _check_one_whole(out, tmp_path, set(RUNS), figures=force)
    if force:
        assert (out / "notes.txt").read_text() == "mine\n"
    assert _hidden(tmp_path) == []


def _fail_half_way(monkeypatch, err):
    """The CSV writer writes half a table, then the disk is full."""
    def savetxt(fname, *a, **kw):
        with open(fname, "w") as fh:
            fh.write("t,uav_x\n0,")
        raise OSError(err, os.strerror(err), str(fname))
    monkeypatch.setattr(results.np, "savetxt", savetxt)


@pytest.mark.parametrize("err", [errno.ENOSPC, errno.EROFS, errno.EIO])
def test_failed_write_keeps_the_earlier_result(tmp_path, monkeypatch, capsys, err):
    out = tmp_path / "run"
    assert main(["plan", "--out", str(out), "--seed", "1"] + SMALL) == 0
    (out / "notes.txt").write_text("mine\n")
    before = _snapshot(out)
    capsys.readouterr()
    with monkeypatch.context() as m:
        _fail_half_way(m, err)
        code = main(["plan", "--out", str(out), "--seed", "2", "--force"] + SMALL)
    msg = capsys.readouterr().err
    assert code in (2, 3)
    assert "--out" in msg and os.strerror(err) in msg and "Traceback" not in msg, msg
    assert _snapshot(out) == before
    assert _verified(out)["seed"] == 1
    assert _hidden(tmp_path) == []


def test_failed_write_into_a_new_folder_leaves_nothing(tmp_path, monkeypatch, capsys):
    out = tmp_path / "new" / "run"
    _fail_half_way(monkeypatch, errno.ENOSPC)
    assert main(["plan", "--out", str(out), "--seed", "2"] + SMALL) == 2
    assert "No space left on device" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
@pytest.mark.parametrize("where", ["csv", "after-exchange"])
def test_kill_9_while_writing(tmp_path, hook, where):
    out = tmp_path / "run"
    assert main(["plan", "--out", str(out), "--seed", "1"] + SMALL) == 0
    (out / "notes.txt").write_text("mine\n")
    before = _snapshot(out)
    mark = tmp_path / "writing"
    proc = _start(out, 2, 5, hook, where, mark, force=True)
    _wait_for(mark, proc)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    # Right after the kill: the earlier result or the new one, whole, with the user's file.
    if where == "csv":
        assert _snapshot(out) == before and _verified(out)["seed"] == 1
    else:
        assert _verified(out)["seed"] == 2
    assert (out / "notes.txt").read_text() == "mine\n"
    assert _hidden(tmp_path) != []                 # the killed writer's hidden folder
    # The next run clears it.
    assert main(["plan", "--out", str(out), "--seed", "3", "--force"] + SMALL) == 0
    assert _verified(out)["seed"] == 3 and (out / "notes.txt").read_text() == "mine\n"
    assert _hidden(tmp_path) == []


def test_a_folder_that_cannot_be_locked_is_said_once(tmp_path, monkeypatch, capsys):
    # NFS's flock emulation refuses a read-only descriptor: the runs there are not
    # serialised, and the user is told so (once per folder), not left to find out.
    import errno
    import fcntl
    from agplan.io import results

    def refuse(fd, op):
        raise OSError(errno.EBADF, "Bad file descriptor")

    monkeypatch.setattr(fcntl, "flock", refuse)
    monkeypatch.setattr(results, "_UNLOCKED", set())
    for _ in range(2):
        with results._publishing(tmp_path):
            pass
    err = capsys.readouterr().err
    assert err.count("cannot be locked") == 1 and str(tmp_path) in err
