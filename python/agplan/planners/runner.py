"""Running the core off the main thread: progress bar and cancelling for any planner."""
from __future__ import annotations

import atexit
import contextvars
import signal
import sys
import threading
from typing import Optional

from .. import interrupts

__all__ = ["run_interruptible"]


def run_interruptible(fn, total: int, show: Optional[bool], desc: str = "planning"):
    """Run fn(progress) on a worker thread (the core releases the GIL) so that the main
    thread can draw progress and pass a cancel request on. `progress` is a `_core.Progress`
    the core polls once per iteration, cancelled with the run's CancelToken (Ctrl-C within
    plan()); outside a run, a KeyboardInterrupt cancels it. Returns only once the worker
    has finished, so that no core thread outlives the call."""
    token = interrupts.current() or interrupts.CancelToken()
    prog = token.progress()
    box: dict = {}
    done = threading.Event()
    context = contextvars.copy_context()

    def work():
        try:
            box["out"] = context.run(fn, prog)
        except BaseException as e:  # handed back to the caller's thread
            box["err"] = e
        finally:
            done.set()
            _LIVE.pop(prog, None)

    th = threading.Thread(target=work, name="agplan-solve", daemon=True)
    bar = None
    if show is None:
        show = sys.stderr.isatty()
    if show:
        from tqdm import tqdm
        bar = tqdm(total=total, unit="it", desc=desc, leave=False)
    _LIVE[prog] = done
    th.start()
    try:
        # Waiting on our own Event, not on Thread.join: a KeyboardInterrupt raised inside
        # join() can leave the thread marked as finished while it still runs.
        while not done.is_set():
            try:
                done.wait(0.1)
                if bar is not None:
                    bar.n = int(prog.iteration)
                    bar.set_postfix_str(f"best {prog.best_cost:.4g}", refresh=False)
                    bar.refresh()
            except KeyboardInterrupt:
                token.request(signal.SIGINT)
    finally:
        if not done.is_set():   # an exception other than Ctrl-C: stop the core, then wait
            prog.cancel()
            done.wait()
        if bar is not None:
            bar.close()
    th.join()
    if "err" in box:
        raise box["err"]
    return box["out"]


# Progress of the core calls still running; at interpreter exit they are cancelled and
# waited for, because a core thread still running when the process exits aborts it.
_LIVE: dict = {}


@atexit.register
def _cancel_live() -> None:
    live = list(_LIVE.items())
    for prog, _ in live:
        prog.cancel()
    for _, done in live:
        done.wait(5.0)
