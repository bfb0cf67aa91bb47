"""The result folder a user points --out at: --force replaces only agplan's own files, a
place that cannot be written to is found before planning, and what a killed writer left
beside the folder is cleared by the next run."""
import json
import os
import signal
import subprocess
import sys

import pytest

from agplan.cli import main
from agplan.report.results import is_result_file, kept_entries

TINY = ["--experiment", "1", "--particles", "20", "--iterations", "2", "--quiet", "--no-plots"]


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def _seed(out) -> int:
    return json.loads((out / "result.json").read_text())["seed"]


def test_force_replaces_only_agplans_own_files(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["plan", "--out", str(out), "--seed", "1"] + TINY) == 0
    # What a user adds: exports, notes, a folder of their own, a link; and a figure of the
    # earlier plan that the new one (--no-plots) does not draw again.
    (out / "notes.txt").write_text("flight at dawn\n")
    (out / "uav.plan").write_text("{}\n")
    (out / "rosbag").mkdir()
    (out / "rosbag" / "metadata.yaml").write_text("bag\n")
    (out / "link").symlink_to("notes.txt")
    (out / "topview.png").write_bytes(b"old figure")
    assert main(["plan", "--out", str(out), "--seed", "2", "--force"] + TINY[:-2]
                + ["--no-plots"]) == 0
    assert _seed(out) == 2
    assert (out / "notes.txt").read_text() == "flight at dawn\n"
    assert (out / "uav.plan").read_text() == "{}\n"
    assert (out / "rosbag" / "metadata.yaml").read_text() == "bag\n"
    assert os.readlink(out / "link") == "notes.txt"
    assert not (out / "topview.png").exists()        # agplan's own: replaced (here: gone)
    err = capsys.readouterr().err
    assert "kept" in err and "link, notes.txt, rosbag, uav.plan" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_force_replaces_the_vehicles_folder_whole(tmp_path, capsys):
    """vehicles/ is agplan's: an earlier fleet's CSVs and its separation figure go, and
    the folder is not listed as kept."""
    out = tmp_path / "run"
    assert main(["plan", "--out", str(out), "--seed", "1"] + TINY) == 0
    (out / "vehicles" / "g2.csv").write_text("t,x,y,z,v,heading,steer,a,steer_rate\n")
    (out / "separation.png").write_bytes(b"old figure")
    (out / "notes.txt").write_text("kept\n")
    capsys.readouterr()
    assert main(["plan", "--out", str(out), "--seed", "2", "--force"] + TINY[:-2]
                + ["--no-plots"]) == 0
    assert sorted(p.name for p in (out / "vehicles").iterdir()) == ["uav.csv", "ugv.csv"]
    assert not (out / "separation.png").exists()
    err = capsys.readouterr().err
    assert "kept what is not agplan's own" in err and "notes.txt" in err
    assert "vehicles" not in err.split("kept", 1)[1].split("(", 1)[0]


def test_own_files_are_the_result_and_its_figures():
    for name in ("result.json", "trajectory.csv", "vehicles", "scene.html", "view.html", "topview.png",
                 "speed.pdf", "convergence.svg", "separation.png"):
        assert is_result_file(name), name
    for name in ("uav.csv", "ugv.csv", "uav.plan", "trajectory.geojson", "rosbag",
                 "agplan.ompl.log", "notes.txt", "topview.jpg"):
        assert not is_result_file(name), name


def test_unwritable_out_is_refused_before_planning(tmp_path, capsys, no_planning):
    # /proc takes no new folders (even for root, who passes every access check).
    assert main(["plan", "--out", "/proc/agplan_out"] + TINY) == 2
    err = capsys.readouterr().err
    assert "--out /proc/agplan_out" in err and "Traceback" not in err


def test_failed_creation_leaves_no_folders_behind(tmp_path, monkeypatch, capsys, no_planning):
    from pathlib import Path
    real_mkdir = Path.mkdir

    def mkdir(self, *a, **k):
        if self.name.startswith(".run.tmp-"):
            raise PermissionError(13, "Permission denied")
        return real_mkdir(self, *a, **k)
    monkeypatch.setattr(Path, "mkdir", mkdir)
    assert main(["plan", "--out", str(tmp_path / "a" / "b" / "run")] + TINY) == 2
    assert "cannot write in" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_stale_folders_of_dead_writers_are_removed(tmp_path):
    out = tmp_path / "run"
    dead, alive = _dead_pid(), os.getppid()
    for name in (f".run.tmp-{dead}-0123abcd", f".run.tmp-{alive}-0123abcd",
                 f".other.tmp-{dead}-0123abcd"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "result.json").write_text("{")
    assert main(["plan", "--out", str(out)] + TINY) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        f".other.tmp-{dead}-0123abcd", f".run.tmp-{alive}-0123abcd", "run"]


def test_earlier_result_moved_aside_by_a_dead_writer_comes_back(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["plan", "--out", str(out), "--seed", "1"] + TINY) == 0
    dead = _dead_pid()
    os.rename(out, tmp_path / f".run.old-{dead}-0123abcd")     # killed between the renames
    (tmp_path / f".run.tmp-{dead}-4567cdef").mkdir()
    assert main(["plan", "--out", str(out), "--seed", "2"] + TINY) == 2
    assert "--force" in capsys.readouterr().err
    assert _seed(out) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


KILLED_WRITER = """
import os, signal, sys
from agplan.report import results
out, where = sys.argv[1], sys.argv[2]
from agplan.io import results as io_results
io_results._exchange = lambda a, b: False    # the two renames of systems without renameat2
real_rename = os.rename
def rename(a, b):
    real_rename(a, b)
    if where == "between-renames":
        os.kill(os.getpid(), signal.SIGKILL)
os.rename = rename
with results.result_dir(out, force=True) as tmp:
    (tmp / "result.json").write_text('{"half": ')
    if where == "writing":
        os.kill(os.getpid(), signal.SIGKILL)
"""


@pytest.mark.parametrize("where", ["writing", "between-renames"])
def test_kill_9_while_writing_leaves_the_earlier_result(tmp_path, where):
    out = tmp_path / "run"
    assert main(["plan", "--out", str(out), "--seed", "1"] + TINY) == 0
    (out / "notes.txt").write_text("mine\n")
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    p = subprocess.run([sys.executable, "-c", KILLED_WRITER, str(out), where])
    assert p.returncode == -signal.SIGKILL
    assert len(list(tmp_path.iterdir())) > 1              # its hidden folder(s) are left
    assert main(["plan", "--out", str(out), "--seed", "2", "--force"] + TINY) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]
    assert _seed(out) == 2 and (out / "notes.txt").read_bytes() == before["notes.txt"]


def test_kept_entries_of_a_missing_folder(tmp_path):
    assert kept_entries(tmp_path / "nothing") == []
