"""Files other tools read: DIR/result.json and DIR/trajectory.csv (names are a contract)."""
from __future__ import annotations

import ctypes
import errno
import fcntl
import json
import math
import os
import re
import secrets
import shutil
import sys
import warnings
from contextlib import contextmanager
from dataclasses import asdict, fields
from pathlib import Path

import numpy as np

from ..model.fields import checked, reads_file
from ..model.scenario import Limits, Scenario, Weights

__all__ = ["save_result", "load_result", "TRAJECTORY_COLUMNS", "scenario_to_dict",
           "scenario_from_dict", "load_world_for", "check_out_dir", "result_dir",
           "write_result_files", "update_runtime", "folder_id", "json_ready", "load_document",
           "is_result_file", "kept_entries", "figure_folder", "RESULT_FILES", "VIEW_FILE",
           "VEHICLES_DIR", "FIGURES", "FLEET_FIGURES", "FIGURE_FORMATS", "SIMULATION_FIGURES",
           "PLANS_DIR", "save_simulation", "write_simulation_files"]

STATE_COLUMNS = ["t", "uav_x", "uav_y", "uav_z", "uav_v", "uav_roll", "uav_pitch", "uav_yaw",
                 "ugv_x", "ugv_y", "ugv_v", "ugv_heading", "ugv_steer"]
# The control applied from this row to the next (0 on the last row).
CONTROL_COLUMNS = ["uav_a", "uav_pitch_rate", "uav_yaw_rate", "ugv_a", "ugv_steer_rate"]
TRAJECTORY_COLUMNS = STATE_COLUMNS + CONTROL_COLUMNS


def _num(x):
    """JSON has no inf/NaN: a switched-off limit (inf) is written as null."""
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def json_ready(obj):
    """`obj` with NumPy values as Python ones and inf/NaN as null, for json.dumps."""
    if isinstance(obj, dict):
        return {k: json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [json_ready(v) for v in obj.tolist()]
    return _num(obj)


def scenario_to_dict(sc: Scenario) -> dict:
    return {
        "name": sc.name,
        "start_uav": [float(v) for v in sc.start_uav],
        "goal_uav": [float(v) for v in sc.goal_uav],
        "start_ugv": [float(v) for v in sc.start_ugv],
        "goal_ugv": [float(v) for v in sc.goal_ugv],
        "heading_uav": sc.heading_uav, "heading_ugv": sc.heading_ugv,
        "speed_uav": sc.speed_uav, "pitch_uav": sc.pitch_uav,
        "speed_ugv": sc.speed_ugv, "steer_ugv": sc.steer_ugv,
        "N": sc.N, "dt": sc.dt,
        "limits": asdict(sc.limits),
        "weights": list(sc.weights.as_tuple()),
        "penalty_weight": sc.penalty_weight, "terminal_weight": sc.terminal_weight,
    }


def scenario_from_dict(d: dict) -> Scenario:
    """The Scenario a result.json records; ValueError naming what is missing or malformed
    (a damaged or hand-edited file), never another exception."""
    try:
        return _scenario_from_dict(d)
    except (KeyError, TypeError, ValueError, AttributeError, OverflowError) as e:
        what = f"missing key {e}" if isinstance(e, KeyError) else f"{type(e).__name__}: {e}"
        raise ValueError(f"result.json: the scenario cannot be read ({what})") from None


def _scenario_from_dict(d: dict) -> Scenario:
    if not isinstance(d, dict) or not isinstance(d.get("limits"), dict):
        raise ValueError("scenario and scenario.limits must be objects")

    def number(key, value, **bounds):
        return checked(f"scenario.{key}", value, "number", **bounds)

    lim = {f.name: (math.inf if d["limits"][f.name] is None
                    else number(f"limits.{f.name}", d["limits"][f.name]))
           for f in fields(Limits) if f.name in d["limits"]}
    for key in ("start_uav", "goal_uav", "start_ugv", "goal_ugv", "weights"):
        if not isinstance(d[key], list):
            raise ValueError(f"scenario.{key} must be a list of numbers, got {d[key]!r}")
        for i, v in enumerate(d[key]):
            number(f"{key}[{i}]", v)
    heading = {key: number(key, d.get(key), optional=True, note="or null")
               for key in ("heading_uav", "heading_ugv")}
    return Scenario(start_uav=tuple(d["start_uav"]), goal_uav=tuple(d["goal_uav"]),
                    start_ugv=tuple(d["start_ugv"]), goal_ugv=tuple(d["goal_ugv"]),
                    N=checked("scenario.N", d["N"], "integer", minimum=1), dt=number("dt", d["dt"]),
                    **heading, limits=Limits(**lim),
                    **{k: number(k, d.get(k, 0.0)) for k in ("speed_uav", "pitch_uav", "speed_ugv", "steer_ugv")},
                    weights=Weights.from_sequence(d["weights"]),
                    penalty_weight=number("penalty_weight", d.get("penalty_weight", 1e6)),
                    terminal_weight=number("terminal_weight", d.get("terminal_weight", 1e7)),
                    name=d.get("name", ""))


def _violation_dicts(violations) -> list:
    return [{"constraint": v.constraint, "step": v.step, "value": v.value,
             "limit": v.limit, "message": v.message} for v in violations]


def _raw_summary(raw: dict) -> dict:
    """The plan before smoothing, without its arrays (trajectory.csv holds the returned one)."""
    if not raw:
        return {}
    return {"feasible": bool(raw["feasible"]), "violations": _violation_dicts(raw["violations"]),
            "objective": raw["objective"], "metrics": raw["metrics"]}


RESULT_FILE = "result.json"
# Each vehicle's states (io.fleet_results writes VEHICLES_DIR/NAME.csv, a pair's run too).
VEHICLES_DIR = "vehicles"
# What agplan writes into a result folder, and so what --force replaces: the result, the
# vehicles' folder, the figures (report.plots draws FIGURES of a pair's run and
# FLEET_FIGURES of a fleet's, in any of FIGURE_FORMATS), the 3-D scene and the interactive
# page (report.page writes VIEW_FILE). Every other entry of the folder (exports, the
# user's notes) is kept.
VIEW_FILE = "view.html"
# A simulated mission's plans (agplan simulate): PLANS_DIR/K, each an ordinary result.
PLANS_DIR = "plans"
RESULT_FILES = (RESULT_FILE, "trajectory.csv", VEHICLES_DIR, PLANS_DIR, "scene.html", VIEW_FILE)
FIGURES = ("terrain3d", "topview", "speed", "acceleration", "distance", "convergence")
FLEET_FIGURES = ("topview", "speed", "separation")
FIGURE_FORMATS = ("png", "pdf", "svg")
# A simulated mission's figure (report.plots.plot_simulation): the plans round each event.
SIMULATION_FIGURES = ("replans",)


def is_result_file(name: str) -> bool:
    """Whether `name` in a result folder is one of agplan's own files (see RESULT_FILES)."""
    stem, _, ext = name.rpartition(".")
    return name in RESULT_FILES or ((stem in FIGURES or stem in FLEET_FIGURES
                                     or stem in SIMULATION_FIGURES) and ext in FIGURE_FORMATS)


def kept_entries(out_dir) -> list:
    """The names in `out_dir` that are not agplan's own files: what replacing the result
    in it keeps (sorted; none when the folder does not exist)."""
    out = Path(out_dir)
    if not out.is_dir():
        return []
    return sorted(e.name for e in out.iterdir() if not is_result_file(e.name))


def check_out_dir(out_dir, force: bool = False, name: str = "out_dir") -> Path:
    """Raise ValueError, naming `name` (the caller's word for the folder, e.g. "--out"),
    unless a result can be written to `out_dir`: it does not exist yet (its nearest
    existing parent being a writable folder), or it is an empty folder, or it holds an
    earlier agplan result (a result.json) and `force` is set (which replaces only
    agplan's own files; see RESULT_FILES). Returns the folder, resolved."""
    out = Path(out_dir).expanduser().resolve()
    if out.exists() or out.is_symlink():
        if not out.is_dir():
            raise ValueError(f"{name} {out_dir}: exists and is not a folder")
        entries = sorted(e.name for e in out.iterdir())
        if entries:
            if RESULT_FILE not in entries:
                raise ValueError(f"{name} {out_dir}: the folder is not empty and holds no agplan "
                                 f"result ({len(entries)} entries, e.g. {entries[0]!r}); "
                                 f"choose an empty or new folder")
            if not force:
                flag = "--force" if name.startswith("--") else "force=True"
                raise ValueError(f"{name} {out_dir}: holds an earlier result; pass {flag} to "
                                 f"replace it")
        parent = out.parent
    else:
        parent = out.parent
        while not parent.exists():
            parent = parent.parent
        if not parent.is_dir():
            raise ValueError(f"{name} {out_dir}: {parent} is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"{name} {out_dir}: cannot write in {parent}")
    return out


@contextmanager
def result_dir(out_dir, force: bool = False, name: str = "out_dir"):
    """Write a result atomically: the block writes into a new hidden folder beside
    `out_dir`, which is renamed to `out_dir` when the block ends without an exception
    (replacing an earlier result only with `force`, and keeping the entries of the earlier
    folder that are not agplan's own files); on an exception the folder is removed. A crash
    or a kill therefore leaves either the earlier state or the whole new result, never a
    half-written one. The hidden folder is made before the block runs, so a place that
    cannot be written to fails at once (ValueError naming `name`); its name holds the
    writer's process id, and a later write removes those whose process is gone."""
    _remove_stale(Path(out_dir).expanduser().resolve())
    out = check_out_dir(out_dir, force, name)
    made = _make_parents(out.parent, name, out_dir)
    tmp = out.parent / f".{out.name}.tmp-{os.getpid()}-{secrets.token_hex(4)}"
    try:
        tmp.mkdir()
    except OSError as e:
        _remove_made(made)
        raise ValueError(f"{name} {out_dir}: cannot write in {out.parent} "
                         f"({e.strerror or e})") from None
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_made(made)
        raise
    try:
        _publish(tmp, out, force, name, out_dir)
    except OSError as e:
        shutil.rmtree(tmp, ignore_errors=True)
        # Another run's result took the place between the check and the rename (or the
        # file system refused the rename): the folder holds that run's result, whole.
        taken = e.errno in (errno.ENOTEMPTY, errno.EEXIST, errno.ENOENT)
        raise ValueError(f"{name} {out_dir}: " + (
            "another run wrote its result there meanwhile; this run's result was not written"
            if taken else f"the result could not be put in place ({e.strerror or e})")) from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _make_parents(parent: Path, name: str, shown) -> list:
    """Create the missing folders up to `parent`; the ones made, deepest first."""
    made = []
    p = parent
    while not p.exists():
        made.append(p)
        p = p.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        _remove_made(made)
        raise ValueError(f"{name} {shown}: cannot create {parent} ({e.strerror or e})") from None
    return made


def _remove_made(made: list) -> None:
    for p in made:   # deepest first; only while they are still empty
        try:
            p.rmdir()
        except OSError:
            return


# The hidden siblings result_dir makes: .NAME.tmp-PID-HEX (the result being written) and
# .NAME.old-PID-HEX (the earlier result while the new one is renamed into place).
def _sibling_pattern(out: Path):
    return re.compile(rf"\.{re.escape(out.name)}\.(tmp|old)-(\d+)-[0-9a-f]+")


def _process_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:      # e.g. another user's process: it exists
        return True
    return True


def _remove_stale(out: Path) -> None:
    """Clear what a killed writer left beside `out`: its half-written folder is removed,
    and an earlier result it had moved aside goes back to `out` when nothing took its
    place (the writer died between the two renames of _publish)."""
    pattern = _sibling_pattern(out)
    try:
        entries = list(out.parent.iterdir())
    except OSError:
        return
    stale = []
    for e in entries:
        m = pattern.fullmatch(e.name)
        if m and int(m.group(2)) > 0 and not _process_alive(int(m.group(2))):
            stale.append((m.group(1) != "old", e))   # the moved-aside result first
    with _publishing(out.parent):
        for is_tmp, e in sorted(stale):
            if not is_tmp and not out.exists() and not out.is_symlink():
                try:
                    os.rename(e, out)
                    continue
                except OSError:
                    pass
            shutil.rmtree(e, ignore_errors=True)


_UNLOCKED: set = set()   # folders already warned about (see _publishing)


@contextmanager
def _publishing(parent: Path):
    """Hold the lock of the runs that publish into `parent` (flock on the folder itself,
    which leaves no file behind and is let go when a writer dies): what one run checks
    about the result folder, then does to it (swap it in, move its figures in, rewrite its
    runtime_s), no other run's publishing comes in between. A file system without locks
    publishes unserialised."""
    try:
        fd = os.open(parent, os.O_RDONLY | os.O_DIRECTORY)
    except OSError:
        fd = None
    try:
        if fd is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX)
            except OSError as e:
                # e.g. NFS, whose flock emulation refuses a read-only descriptor: said once,
                # not silently, since two runs into one --out there are not serialised.
                if str(parent) not in _UNLOCKED:
                    _UNLOCKED.add(str(parent))
                    print(f"agplan: warning: {parent} cannot be locked ({e.strerror or e}); "
                          f"runs that publish into it at once are not serialised",
                          file=sys.stderr)
        yield
    finally:
        if fd is not None:
            os.close(fd)


def _publish(tmp: Path, out: Path, force: bool, name: str, shown) -> None:
    with _publishing(out.parent):
        earlier = _swap_in(tmp, out, force, name)
        _fsync_dir(out.parent)
    if earlier is not None:
        # The earlier result, out of the way (or the next run removes it, should this one
        # be killed now).
        shutil.rmtree(earlier, ignore_errors=True)


def _swap_in(tmp: Path, out: Path, force: bool, name: str):
    """Put `tmp` in the place of `out`; the earlier result's folder (now hidden) or None."""
    check_out_dir(out, force, name)   # again: the folder may have changed meanwhile
    if not (out.is_dir() and any(out.iterdir())):
        os.replace(tmp, out)   # onto nothing, or onto an empty folder
        return None
    # The user's entries go into the new result as hard links (copies where the file
    # system has none): until the renames below, the earlier folder is whole.
    for entry in kept_entries(out):
        _link_tree(out / entry, tmp / entry)
    if _exchange(tmp, out):
        return tmp   # one atomic step: `out` is the new result, `tmp` the earlier one
    old = out.parent / f".{out.name}.old-{os.getpid()}-{secrets.token_hex(4)}"
    os.rename(out, old)
    try:
        os.rename(tmp, out)
    except OSError:
        _restore(old, out)
        raise
    return old


def _restore(old: Path, out: Path) -> None:
    """Put the earlier result moved aside to `old` back, unless another run's took `out`."""
    try:
        os.rename(old, out)
    except OSError:
        shutil.rmtree(old, ignore_errors=True)


_RENAME_EXCHANGE = 2   # linux/fs.h


def _exchange(a: Path, b: Path) -> bool:
    """Swap the folders `a` and `b` in one step (Linux renameat2 RENAME_EXCHANGE): a kill
    at any moment leaves `b` whole, the earlier or the new. False where the system or the
    file system cannot (then the caller renames twice)."""
    libc = _libc()
    fn = getattr(libc, "renameat2", None) if libc is not None else None
    if fn is None:
        return False
    at_fdcwd = -100
    if fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EPERM):
        return False
    raise OSError(err, os.strerror(err), os.fspath(b))


_LIBC = []


def _libc():
    if not _LIBC:
        try:
            _LIBC.append(ctypes.CDLL(None, use_errno=True))
        except OSError:
            _LIBC.append(None)
    return _LIBC[0]


def _link_file(src, dst) -> None:
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def _link_tree(src: Path, dst: Path) -> None:
    if src.is_symlink():
        os.symlink(os.readlink(src), dst)
    elif src.is_dir():
        shutil.copytree(src, dst, symlinks=True, copy_function=_link_file)
    else:
        _link_file(src, dst)


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def save_result(res, out_dir, *, force: bool = False) -> None:
    """Write DIR/result.json and DIR/trajectory.csv atomically (see result_dir)."""
    with result_dir(out_dir, force) as tmp:
        write_result_files(res, tmp)


def write_simulation_files(sim, out: Path) -> None:
    """A simulated mission (agplan.simulate.SimulationResult) into the existing folder
    `out`: the executed trajectory as result.json and trajectory.csv, each plan made
    (the first, then one per event) as an ordinary result in PLANS_DIR/K."""
    out = Path(out)
    write_result_files(sim.executed, out)
    for k, p in enumerate(sim.plans):
        d = out / PLANS_DIR / str(k)
        d.mkdir(parents=True)
        write_result_files(p, d)


def save_simulation(sim, out_dir, *, force: bool = False) -> None:
    """Write a simulated mission into out_dir atomically (see result_dir)."""
    with result_dir(out_dir, force) as tmp:
        write_simulation_files(sim, tmp)


def folder_id(path) -> tuple:
    """What tells a folder from another put in its place: its (device, inode), which a
    rename keeps."""
    st = os.stat(path)
    return st.st_dev, st.st_ino


def figure_folder(tmp: Path) -> Path:
    """A hidden folder beside the result being written in `tmp` (a result_dir block's
    folder), holding its files as hard links under the result's own name, for drawing the
    figures and the page of this run after it is published: update_runtime moves them into
    the result folder only while that is still this run's. The caller removes it (a killed
    run's is removed by the next run, as result_dir's own)."""
    tmp = Path(tmp)
    out_name = re.fullmatch(r"\.(.+)\.tmp-\d+-[0-9a-f]+", tmp.name).group(1)
    outer = tmp.parent / f".{out_name}.tmp-{os.getpid()}-{secrets.token_hex(4)}"
    outer.mkdir()
    inner = outer / out_name
    shutil.copytree(tmp, inner, symlinks=True, copy_function=_link_file)
    return inner


def update_runtime(out: Path, runtime_s: dict, written=None, figures=None) -> bool:
    """Replace result.json's runtime_s in the published folder `out` (atomically: a new
    file renamed over the old one), for the phases that come after the result is safely
    on disk (the figures) and the command's total (None: left as written); with `figures`
    (a figure_folder), the figures and pages drawn there are moved into `out` first. With `written` (the
    folder_id of the folder the result was written in), only while `out` is still that
    folder: False, and nothing changed, when another run's result has taken its place
    meanwhile. Runs that publish beside each other wait for each other here (see
    _publishing), so no other run swaps `out` between the check and the writes."""
    out = Path(out).expanduser().resolve()
    with _publishing(out.parent):
        try:
            fd = os.open(out, os.O_RDONLY | os.O_DIRECTORY)
        except OSError:
            return False   # gone or replaced by something that is not a folder
        try:
            st = os.fstat(fd)
            if written is not None and (st.st_dev, st.st_ino) != tuple(written):
                return False
            if figures is not None:
                for entry in sorted(os.listdir(figures)):
                    if is_result_file(entry) and entry not in (RESULT_FILE, "trajectory.csv",
                                                               VEHICLES_DIR, PLANS_DIR):
                        os.replace(Path(figures) / entry, entry, dst_dir_fd=fd)
            if runtime_s is not None:
                _rewrite_runtime(fd, runtime_s)
            return True
        finally:
            os.close(fd)


def _rewrite_runtime(fd: int, runtime_s: dict) -> None:
    """result.json's runtime_s in the folder open as `fd`, by a new file renamed over it."""
    with open(RESULT_FILE, opener=lambda p, fl: os.open(p, fl, dir_fd=fd)) as fh:
        doc = json.loads(fh.read())
    doc["runtime_s"] = runtime_s
    tmp = f".{RESULT_FILE}.tmp-{secrets.token_hex(4)}"
    try:
        with open(tmp, "w", opener=lambda p, fl: os.open(p, fl, 0o666, dir_fd=fd)) as fh:
            fh.write(json.dumps(json_ready(doc), indent=2) + "\n")
        os.replace(tmp, RESULT_FILE, src_dir_fd=fd, dst_dir_fd=fd)
    finally:
        try:
            os.unlink(tmp, dir_fd=fd)
        except FileNotFoundError:
            pass


def write_result_files(res, out: Path) -> None:
    """result.json and trajectory.csv of `res` into the existing folder `out`."""
    out = Path(out)
    doc = {
        "planner": res.planner,
        "seed": res.seed,
        "status": res.status,
        "feasible": bool(res.feasible),
        "violations": _violation_dicts(res.violations),
        "settings": res.settings,
        "scenario": scenario_to_dict(res.scenario),
        "objective": res.objective,
        "metrics": res.metrics,
        "runtime_s": res.runtime_s,
        "world": res.world_source,
        "message": res.message,
        "history": res.history,
        "raw": _raw_summary(getattr(res, "raw", None) or {}),
        "smoothing": getattr(res, "smoothing", None) or {},
    }
    for key, value in getattr(res, "extra", {}).items():
        doc[key] = value
    # The same run as a 1 + 1 fleet: vehicles/uav.csv, vehicles/ugv.csv and their entries.
    from .fleet_results import pair_vehicle_entries
    world = getattr(res, "world", None)
    doc["vehicles"] = pair_vehicle_entries(res, out, world if world is not None
                                           else load_world_for({"world": res.world_source}))
    (out / RESULT_FILE).write_text(json.dumps(json_ready(doc), indent=2) + "\n")
    n = res.uav.shape[0]
    ctl = np.zeros((n, 5))
    ctl[:-1] = res.controls
    table = np.column_stack([np.arange(n) * res.scenario.dt, res.uav, res.ugv, ctl])
    # %.17g round-trips doubles, so `agplan verify DIR` sees exactly the planned states.
    np.savetxt(out / "trajectory.csv", table, delimiter=",", fmt="%.17g",
               header=",".join(TRAJECTORY_COLUMNS), comments="")


def load_document(out_dir) -> dict:
    """DIR/result.json as a dict; ValueError saying what is wrong with it."""
    out = Path(out_dir)
    if not (out / RESULT_FILE).is_file():
        raise ValueError(f"{out_dir}: no {RESULT_FILE}; not an agplan result folder")
    try:
        doc = json.loads((out / RESULT_FILE).read_text())
    except (UnicodeDecodeError, ValueError, RecursionError) as e:
        raise ValueError(f"{out / RESULT_FILE}: not valid JSON ({type(e).__name__})") from None
    if not isinstance(doc, dict):
        raise ValueError(f"{out / RESULT_FILE}: must hold a JSON object, got {type(doc).__name__}")
    return doc


@reads_file
def load_result(out_dir):
    """(result.json as a dict, UAV states (N+1, 7), UGV states (N+1, 5)). A folder that is
    not a readable result raises ValueError saying which file and what is wrong with it."""
    out = Path(out_dir)
    if not out.is_dir():
        raise ValueError(f"{out_dir}: no such folder" if not out.exists()
                         else f"{out_dir}: not a folder")
    for name in (RESULT_FILE, "trajectory.csv"):
        if not (out / name).is_file():
            raise ValueError(f"{out_dir}: no {name}; not an agplan result folder")
    doc = load_document(out)
    path = out / "trajectory.csv"
    try:
        with open(path) as fh:
            header = fh.readline().strip().split(",")
        with warnings.catch_warnings():   # no rows is reported below, as an error
            warnings.simplefilter("ignore", UserWarning)
            table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except (UnicodeDecodeError, ValueError) as e:
        raise ValueError(f"{path}: not a table of numbers ({type(e).__name__}: "
                         f"{str(e)[:120]})") from None
    col = {name: i for i, name in enumerate(header)}
    missing = [c for c in STATE_COLUMNS if c not in col]
    if missing:
        raise ValueError(f"{path} lacks the columns {missing}")
    if table.size == 0 or table.shape[1] != len(header):
        raise ValueError(f"{path}: {table.shape[0]} rows of {table.shape[1] if table.ndim == 2 else 0} "
                         f"values under a header of {len(header)} columns")
    uav = table[:, [col[c] for c in STATE_COLUMNS[1:8]]]
    ugv = table[:, [col[c] for c in STATE_COLUMNS[8:]]]
    return doc, uav, ugv


def load_world_for(doc: dict):
    """The world a saved result was planned on."""
    from ..world import World
    from ..world import paper_world
    src = doc.get("world") or {}
    if not isinstance(src, dict):
        raise ValueError(f"result.json: world must be an object, got {src!r}")
    kind = src.get("kind", "builtin")
    if kind == "npz" and isinstance(src.get("path"), str):
        try:
            return World.load(src["path"])
        except FileNotFoundError:
            raise ValueError(f"the result was planned on the world file {src['path']}, which "
                             f"is no longer there; pass the world with --world FILE.npz "
                             f"(Python: world=)") from None
    if kind == "dem":
        from .terrain import load_source
        return load_source(src)
    if kind == "builtin" and src.get("name", "paper") == "paper":
        cell = src.get("cell_size", 2.0)
        return paper_world(cell_size=checked("result.json: world.cell_size", cell, "number"))
    raise ValueError(f"the result was planned on a world it does not record (world = {src!r}); "
                     f"save that world (World.save) and pass it with --world FILE.npz "
                     f"(Python: world=)")
