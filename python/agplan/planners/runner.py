"""Running the core off the main thread: progress bar and Ctrl-C for any planner."""
from __future__ import annotations

import sys
import threading
from typing import Optional

from .. import _core

__all__ = ["run_interruptible"]


def run_interruptible(fn, total: int, show: Optional[bool], desc: str = "planning"):
    """Run fn(progress) on a worker thread (the core releases the GIL) so that the main
    thread can draw progress and turn Ctrl-C into a cancel request. `progress` is a
    `_core.Progress` the core polls once per iteration."""
    prog = _core.Progress()
    box: dict = {}

    def work():
        try:
            box["out"] = fn(prog)
        except BaseException as e:  # handed back to the caller's thread
            box["err"] = e

    th = threading.Thread(target=work, name="agplan-solve", daemon=True)
    bar = None
    if show is None:
        show = sys.stderr.isatty()
    if show:
        from tqdm import tqdm
        bar = tqdm(total=total, unit="it", desc=desc, leave=False)
    th.start()
    try:
        while th.is_alive():
            try:
                th.join(0.1)
            except KeyboardInterrupt:
                prog.cancel()
            if bar is not None:
                bar.n = int(prog.iteration)
                bar.set_postfix_str(f"best {prog.best_cost:.4g}", refresh=False)
                bar.refresh()
    except KeyboardInterrupt:
        prog.cancel()
        th.join()
    finally:
        if bar is not None:
            bar.close()
    if "err" in box:
        raise box["err"]
    return box["out"]

