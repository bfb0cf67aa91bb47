"""Cancelling a run: one request that every phase of plan() sees.

A `CancelToken` is set by a signal handler (SIGINT, and SIGTERM from the command line) or
by a caller; the core's planners poll the `_core.Progress` flags the token hands out once
per iteration, and the Python loops (guided seeding, smoothing) call `check()`, which
raises `Interrupted` once the token is set. Each phase then stops with the best plan it
has, and plan() returns it with status interrupted.

Signals are turned into a request instead of a KeyboardInterrupt because an exception
raised inside `threading.Thread.join` can leave the thread marked as finished while it is
still running (CPython 3.11), and an exception at the wrong moment would skip writing the
result; a flag can be set at any moment.
"""
from __future__ import annotations

import contextvars
import signal
import threading
from contextlib import contextmanager
from typing import Callable, Iterable, Optional

__all__ = ["CancelToken", "Interrupted", "active", "check", "current", "on_signals", "phase"]


class Interrupted(Exception):
    """Raised by check() in a Python loop of a run whose token was set."""


class CancelToken:
    """A cancel request shared by the phases of one run (thread-safe, set once)."""

    def __init__(self, on_phase: Optional[Callable[[str], None]] = None) -> None:
        # Re-entrant: the signal handler calls request() on the main thread, which may be
        # inside request() or progress() already (a second Ctrl-C) and would wait forever.
        self._lock = threading.RLock()
        self._event = threading.Event()
        self._signal: Optional[int] = None
        self._progress: list = []
        self.phase = ""              # the phase of the run now (see phase())
        self._phase_at_request = ""
        self.on_phase = on_phase     # called with each phase's name as it starts

    def request(self, signum: Optional[int] = None) -> None:
        with self._lock:
            if not self._event.is_set():
                self._signal = None if signum is None else int(signum)
                self._phase_at_request = self.phase
            self._event.set()
            progress = list(self._progress)
        for p in progress:
            p.cancel()

    def enter(self, name: str) -> None:
        self.phase = name
        if self.on_phase is not None:
            self.on_phase(name)

    @property
    def requested(self) -> bool:
        return self._event.is_set()

    @property
    def reason(self) -> str:
        """What cancelled the run, in words."""
        if not self.requested:
            return ""
        if self._signal is None:
            what = "cancelled"
        else:
            try:
                what = f"interrupted by {signal.Signals(self._signal).name}"
            except ValueError:
                what = f"interrupted by signal {self._signal}"
        return what + (f" during {self._phase_at_request}" if self._phase_at_request else "")

    def progress(self):
        """A new `_core.Progress` for one core call, cancelled with this token."""
        from . import _core
        p = _core.Progress()
        with self._lock:
            self._progress.append(p)
            if self._event.is_set():
                p.cancel()
        return p

    def check(self) -> None:
        if self._event.is_set():
            raise Interrupted(self.reason)


_CURRENT: contextvars.ContextVar = contextvars.ContextVar("agplan_cancel", default=None)


def current() -> Optional[CancelToken]:
    """The token of the run this code is part of (None outside plan())."""
    return _CURRENT.get()


def check() -> None:
    """Raise Interrupted if the current run was cancelled; cheap enough to call per step."""
    token = _CURRENT.get()
    if token is not None and token._event.is_set():
        raise Interrupted(token.reason)


def phase(name: str) -> None:
    """Mark the start of a phase of the current run (messages name it; the command
    line's --verbose prints it)."""
    token = _CURRENT.get()
    if token is not None:
        token.enter(name)


@contextmanager
def active(token: CancelToken):
    """Make `token` the current one for the code inside (and the threads it starts with
    contextvars.copy_context())."""
    reset = _CURRENT.set(token)
    try:
        yield token
    finally:
        _CURRENT.reset(reset)


@contextmanager
def on_signals(token: CancelToken, signals: Iterable[int] = (signal.SIGINT,)):
    """Within the block, the given signals set `token` instead of their usual action.
    Outside the main thread (where Python cannot install handlers) this does nothing and
    the caller's own handling stays in force."""
    if threading.current_thread() is not threading.main_thread():
        yield token
        return

    def handler(signum, frame):
        token.request(signum)

    old = {}
    try:
        for s in signals:
            old[s] = signal.signal(s, handler)
        yield token
    finally:
        for s, h in old.items():
            signal.signal(s, h)
