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

# How long a stop may take, from the signal to the process's exit with its files written,
# on an idle machine. With a load average L on C cores a runnable process gets about C/L of
# a core, so the allowance stretches by L/C when others are busy (a shared machine).
DEADLINE_S = 0.5


def _deadline() -> float:
    # AGPLAN_TIME_SCALE: how much slower this build runs (the sanitizer build: make
    # test-sanitize sets 4).
    scale = float(os.environ.get("AGPLAN_TIME_SCALE", "1"))
    return scale * DEADLINE_S * max(1.0, os.getloadavg()[0] / (os.cpu_count() or 1))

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


class _Child:
    """`agplan plan ...` in a subprocess whose output is collected as it comes, either
    through a pipe or on a pseudo-terminal that is the child's controlling terminal."""

    def __init__(self, argv, terminal: bool, columns: int = 80):
        cmd = [sys.executable, "-m", "agplan.cli", "plan", *argv]
        self.terminal = terminal
        self.out = b""
        self._lock = threading.Lock()
        if terminal:
            master, slave = pty.openpty()
            fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, columns, 0, 0))
            self.proc = subprocess.Popen(cmd, stdin=slave, stdout=slave, stderr=slave,
                                         start_new_session=True, preexec_fn=_take_terminal)
            os.close(slave)
            self._fd = master
        else:
            self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                         stderr=subprocess.STDOUT)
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

    def interrupt(self, sig) -> float:
        """Send `sig` (SIGINT as the terminal's ^C when there is one); the seconds until
        the process has exited."""
        t0 = time.monotonic()
        if sig == signal.SIGINT and self.terminal:
            os.write(self._fd, b"\x03")
        else:
            self.proc.send_signal(sig)
        try:
            self.proc.wait(timeout=30)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
        elapsed = time.monotonic() - t0
        self._reader.join(5)
        if self.terminal:
            os.close(self._fd)
        else:
            self.proc.stdout.close()
        return elapsed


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
    child = _Child(argv if terminal else argv + ["--quiet"], terminal, columns)
    child.wait_for(rf"\] {phase}\b")
    time.sleep(delay)
    elapsed = child.interrupt(sig)
    text = child.text()
    assert child.proc.returncode == 130, text
    assert "Traceback" not in text and "terminate called" not in text, text
    assert elapsed < _deadline(), f"{elapsed:.3f} s from the signal to the exit:\n{text}"
    doc = json.loads((out / "result.json").read_text())
    assert doc["status"] == "interrupted", doc["message"]
    table = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1, ndmin=2)
    assert table.shape[0] == doc["scenario"]["N"] + 1 and np.all(np.isfinite(table))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]   # no temporary folder left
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
