"""Ctrl-C and SIGTERM stop `agplan plan` promptly in every phase, exit 130 and leave the
best plan so far, with and without a terminal (a pseudo-terminal, where Ctrl-C is the
terminal's own ^C)."""
import fcntl
import json
import os
import pty
import re
import signal
import struct
import subprocess
import sys
import termios
import threading
import time

import numpy as np
import pytest

from agplan import planners
from conftest import validate_result_file

# How much work a stop may take, from the signal to the process's exit with its files
# written: CPU seconds of the whole process (all its threads) after the signal. A process
# that waits for a core on a busy machine spends no CPU time meanwhile, so the bound holds
# at any load, where a wall-clock bound (benchmarks/signal_stop.py measures the 0.5 s of an
# idle machine) fails on a loaded CI runner. The figure is for 2 cores busy at once; a stop
# that keeps computing (a phase that ignores the request) exceeds it at any load.
STOP_CPU_S = 1.0
# A stop that waits for something instead of computing: far beyond any machine's load.
HANG_S = 30.0


def _cpu_bound() -> float:
    # AGPLAN_TIME_SCALE: how much slower this build runs (the sanitizer build: make
    # test-sanitize sets 4). On a machine busier than its cores, the thread that handles
    # the signal waits for a core while the core's threads, already running, keep
    # computing until they next look at the request: that CPU time grows with the load
    # (missed twice at a load of 12 on 2 cores), so the bound does too.
    # At most 3x: a stop that ignores the request still exceeds it.
    busy = min(3.0, max(1.0, os.getloadavg()[0] / (os.cpu_count() or 1)))
    return float(os.environ.get("AGPLAN_TIME_SCALE", "1")) * STOP_CPU_S * busy


def _cpu_seconds(pid: int) -> float:
    """User + system CPU time of a running process (all threads), from /proc."""
    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


# Budgets that keep the core busy long after the phase under test has started.
LONG_CORE = ["--experiment", "1", "--particles", "40", "--iterations", "100000"]
PHASES = {
    # phase: (arguments, delay after the phase starts)
    # The per-step encoding's guided seeding is the long Python loop (the tracker's is short).
    "seeding": (LONG_CORE + ["--encoding", "controls"], 0.05),
    "optimising": (LONG_CORE, 0.3),
    # A short search, then the smoothing of Experiment 1 (several tries, ~0.5 s).
    "smoothing": (["--experiment", "1", "--particles", "40", "--iterations", "3"], 0.0),
    "rrtstar": (["--experiment", "1", "--planner", "rrtstar", "--time-limit", "60"], 0.3),
    "nlp": (["--experiment", "1", "--planner", "ipopt", "--time-limit", "60"], 0.5),
}


# Smoothing takes a few tenths of a second, so a signal sent once its phase is announced
# can arrive after it has ended. The child of the "smoothing" case loads this (a
# sitecustomize on PYTHONPATH): smoothing first waits, up to 10 s, for the stop to be
# asked for, then runs and meets the request at its first check, as a longer one would.
SLOW_SMOOTHING_HOOK = r'''
import time
import agplan.api as _api
from agplan import interrupts as _interrupts
_real = _api.smooth_plan
def _after_a_wait(*args, **kwargs):
    token, t0 = _interrupts.current(), time.monotonic()
    while token is not None and not token.requested and time.monotonic() - t0 < 10.0:
        time.sleep(0.005)
    return _real(*args, **kwargs)
_api.smooth_plan = _after_a_wait
'''


class _Child:
    """`agplan plan ...` in a subprocess whose output is collected as it comes, either
    through a pipe or on a pseudo-terminal that is the child's controlling terminal."""

    def __init__(self, argv, terminal: bool, columns: int = 80, hook_dir=None):
        cmd = [sys.executable, "-m", "agplan.cli", "plan", *argv]
        env = None
        if hook_dir is not None:
            env = dict(os.environ, PYTHONPATH=os.pathsep.join(
                [str(hook_dir), *filter(None, [os.environ.get("PYTHONPATH")])]))
        self.terminal = terminal
        self.out = b""
        self._lock = threading.Lock()
        if terminal:
            master, slave = pty.openpty()
            fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, columns, 0, 0))
            self.proc = subprocess.Popen(cmd, stdin=slave, stdout=slave, stderr=slave, env=env,
                                         start_new_session=True, preexec_fn=_take_terminal)
            os.close(slave)
            self._fd = master
        else:
            self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                         stderr=subprocess.STDOUT, env=env)
            self._fd = self.proc.stdout.fileno()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        while True:
            try:
                chunk = os.read(self._fd, 4096)
            except OSError:    # the terminal's other end closed
                break
            if not chunk:
                break
            with self._lock:
                self.out += chunk

    def text(self) -> str:
        with self._lock:
            return self.out.decode(errors="replace")

    def wait_for(self, pattern: str, timeout: float = 90.0) -> None:
        deadline = time.monotonic() + timeout
        while not re.search(pattern, self.text()):
            if self.proc.poll() is not None:
                raise AssertionError(f"agplan ended ({self.proc.returncode}) before "
                                     f"{pattern!r}:\n{self.text()}")
            if time.monotonic() > deadline:
                self.proc.kill()
                raise AssertionError(f"no {pattern!r} within {timeout} s:\n{self.text()}")
            time.sleep(0.005)

    def interrupt(self, sig):
        """Send `sig` (SIGINT as the terminal's ^C when there is one); (CPU seconds the
        process spent after it, wall seconds until it had exited)."""
        cpu0 = _cpu_seconds(self.proc.pid)
        t0 = time.monotonic()
        if sig == signal.SIGINT and self.terminal:
            os.write(self._fd, b"\x03")
        else:
            self.proc.send_signal(sig)
        usage = None
        try:
            while time.monotonic() - t0 < HANG_S:
                pid, status, usage = os.wait4(self.proc.pid, os.WNOHANG)
                if pid:
                    self.proc.returncode = os.waitstatus_to_exitcode(status)
                    break
                usage = None
                time.sleep(0.005)
        finally:
            if usage is None:
                self.proc.kill()
                self.proc.wait()
        elapsed = time.monotonic() - t0
        self._reader.join(5)
        if self.terminal:
            os.close(self._fd)
        else:
            self.proc.stdout.close()
        cpu = usage.ru_utime + usage.ru_stime - cpu0 if usage is not None else float("inf")
        return cpu, elapsed


def _take_terminal():
    # In the child, after setsid(): the pseudo-terminal on fd 0 becomes the controlling
    # terminal, so ^C written to its master reaches the child as SIGINT.
    fcntl.ioctl(0, termios.TIOCSCTTY, 0)


@pytest.fixture(scope="module")
def world_file(world, tmp_path_factory):
    # Loading the built-in world from a file is faster than building it in every child.
    path = tmp_path_factory.mktemp("world") / "paper.npz"
    world.save(path)
    return path


CASES = [(phase, sig, terminal) for phase in PHASES
         for sig in (signal.SIGINT, signal.SIGTERM) for terminal in (False, True)]


@pytest.mark.slow
@pytest.mark.parametrize("phase, sig, terminal", CASES, ids=[
    f"{p}-{signal.Signals(s).name}-{'tty' if t else 'pipe'}" for p, s, t in CASES])
def test_signal_stops_every_phase(phase, sig, terminal, tmp_path, world_file):
    if phase == "rrtstar" and "rrtstar" not in planners.names():
        pytest.skip("this build has no OMPL")
    if phase == "nlp" and "ipopt" not in planners.names():
        pytest.skip("CasADi is not installed")
    args, delay = PHASES[phase]
    out = tmp_path / "run"
    # A terminal that reports 0 columns once (tqdm must cope), a normal one otherwise.
    columns = 0 if sig == signal.SIGTERM else 80
    argv = [*args, "--seed", "1", "--world", str(world_file), "--verbose", "--out", str(out)]
    hook_dir = None
    if phase == "smoothing":
        hook_dir = tmp_path / "hook"
        hook_dir.mkdir()
        (hook_dir / "sitecustomize.py").write_text(SLOW_SMOOTHING_HOOK)
    child = _Child(argv if terminal else argv + ["--quiet"], terminal, columns, hook_dir)
    child.wait_for(rf"\] {phase}\b")
    time.sleep(delay)
    cpu, elapsed = child.interrupt(sig)
    text = child.text()
    assert elapsed < HANG_S, f"no exit within {HANG_S:g} s of the signal:\n{text}"
    assert child.proc.returncode == 130, text
    assert "Traceback" not in text and "terminate called" not in text, text
    assert cpu < _cpu_bound(), (f"{cpu:.3f} CPU s after the signal ({elapsed:.3f} s wall) "
                                f"until the exit:\n{text}")
    doc = json.loads((out / "result.json").read_text())
    validate_result_file(out / "result.json")
    assert doc["status"] == "interrupted", doc["message"]
    table = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1, ndmin=2)
    assert table.shape[0] == doc["scenario"]["N"] + 1 and np.all(np.isfinite(table))
    # No temporary folder left.
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != "hook") == ["run"]
    if phase == "smoothing":
        assert doc["smoothing"]["outcome"] == "interrupted"
        assert doc["feasible"] is True        # the raw plan, verified, is what comes back
    if phase == "optimising":
        assert 0 < doc["settings"]["iterations_run"] < 100000
        assert doc["feasible"] is True        # the guided seeds are feasible already
    if phase in ("seeding", "optimising"):
        assert not any(v["constraint"] == "no_plan" for v in doc["violations"])


@pytest.mark.slow
def test_cancel_in_a_python_phase_of_any_planner_returns_a_result(world):
    """A cancel request raised inside a planner's Python preparation (the tracker's route,
    APSO's key points, the NLP's warm start) ends the run with status interrupted, not an
    exception out of plan()."""
    import agplan
    from agplan import interrupts
    for name in planners.names():
        token = interrupts.CancelToken()
        token.on_phase = lambda phase, token=token: token.request() if phase != "world" else None
        res = agplan.plan(agplan.experiment(1), world, planner=name, seed=1, progress=False,
                          cancel=token, **({} if name in ("rrtstar", "ipopt") else
                                           {"particles": 8, "iterations": 2}))
        assert res.status == "interrupted", (name, res.status, res.message)
