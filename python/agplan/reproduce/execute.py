"""Running the jobs of a reproduce: a local process pool (concurrent.futures) or a Dask
cluster, with a progress bar over jobs and one log line per finished job.

Every job's folder is written by this process as its result arrives, so a job is done
exactly when its folder exists, whatever the executor; Ctrl-C cancels the running plans
(their results are dropped, not written) and a rerun plans only what is missing.
"""
from __future__ import annotations

import asyncio
import logging
import multiprocessing as mp
import os
import sys
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path
from concurrent.futures.process import BrokenProcessPool
from typing import Callable, List, Optional, Sequence, Tuple

from .jobs import Job, JobOutput, read_result, run_job, worker_init, write_job

__all__ = ["pending", "run_local", "run_dask", "Interrupted", "Failures"]

log = logging.getLogger("agplan.reproduce")


class Interrupted(Exception):
    """Ctrl-C (or SIGTERM) stopped the run; the finished jobs are written."""


# (job name, error) of every job that raised: the run goes on without it.
Failures = List[Tuple[str, str]]


def pending(jobs: Sequence[Job], runs: Path) -> List[Job]:
    """The jobs without a complete result folder under `runs` (one whose result.json is
    missing or unreadable is planned again and replaced)."""
    return [j for j in jobs if read_result(runs / j.name) is None]


def _bar(total: int):
    from tqdm import tqdm
    # Silent when stderr is not a terminal (logs, CI): the per-job log lines say it all.
    return tqdm(total=total, unit="job", desc="reproduce", disable=not sys.stderr.isatty(),
                leave=False)


def _finish(name: str, result: Callable[[], JobOutput], runs: Path, bar, counter: list,
            total: int, failed: Failures) -> None:
    """Write one finished job; a job that raised (or whose files cannot be written) is
    logged and recorded in `failed`, and the others go on."""
    counter[0] += 1
    bar.update(1)
    try:
        output = result()
        write_job(runs, output)
    except Exception as e:
        failed.append((name, f"{type(e).__name__}: {e}"))
        log.error("[%d/%d] %s: FAILED (%s: %s)", counter[0], total, name, type(e).__name__, e)
        return
    log.info("[%d/%d] %s: %s", counter[0], total, output.name, output.summary)


def threads_per_job(workers: int) -> int:
    return max(1, (os.cpu_count() or 1) // max(1, workers))


def run_local(jobs: Sequence[Job], runs: Path, workers: int,
              stop_requested: Callable[[], bool]) -> Failures:
    """Run `jobs` in `workers` processes; `stop_requested` is polled (the caller's signal
    handler sets it) and stops the run promptly with Interrupted. Returns the jobs that
    failed (the others are written)."""
    failed: Failures = []
    if not jobs:
        return failed
    runs.mkdir(parents=True, exist_ok=True)
    ctx = mp.get_context("spawn")   # no fork of a process that may hold OpenMP threads
    stop = ctx.Event()
    threads = threads_per_job(workers)
    bar, counter = _bar(len(jobs)), [0]

    def new_pool():
        return ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=worker_init,
                                   initargs=(stop,))

    pool = new_pool()
    futures = {}
    try:
        todo = list(jobs)
        # Keep only `workers` jobs in flight: a stop then has little to cancel.
        while todo or futures:
            while todo and len(futures) < workers:
                j = todo.pop(0)
                futures[pool.submit(run_job, j, threads)] = j
            done, _ = wait(list(futures), timeout=0.2, return_when=FIRST_COMPLETED)
            for f in done:
                _finish(futures.pop(f).name, f.result, runs, bar, counter, len(jobs), failed)
            # A worker that died (a crash in the core, the OOM killer) breaks the pool and
            # fails the jobs in flight: a fresh one runs the rest.
            if any(isinstance(f.exception(), BrokenProcessPool) for f in done):
                pool.shutdown(wait=False, cancel_futures=True)
                pool = new_pool()
            if stop_requested():
                raise Interrupted()
    except BaseException:
        stop.set()
        for f in futures:
            f.cancel()
        # The running plans see the stop event within 0.1 s and return without files;
        # a finished one that arrives meanwhile is still written.
        for f in wait(list(futures), timeout=30).done:
            if not f.cancelled() and f.exception() is None:
                write_job(runs, f.result())
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    finally:
        bar.close()
    pool.shutdown(wait=True)
    return failed


def run_dask(jobs: Sequence[Job], runs: Path, scheduler, stop_requested: Callable[[], bool],
             threads: int = 0) -> Failures:
    """Run `jobs` on a Dask cluster: `scheduler` is an address (tcp://host:8786) or an
    existing distributed.Client. Results come back to this process, which writes them,
    so the workers need no shared file system. Returns the jobs that failed."""
    failed: Failures = []
    if not jobs:
        return failed
    try:
        import distributed
        from distributed import Client, wait as dask_wait
    except ImportError:
        raise ValueError("--scheduler needs the extra 'dask': pip install 'agplan[dask]'") from None
    # Before Python 3.11 the wait's timeout is asyncio's (distributed's) TimeoutError, not
    # the builtin one.
    timeouts = (TimeoutError, asyncio.TimeoutError, getattr(distributed, "TimeoutError", TimeoutError))
    runs.mkdir(parents=True, exist_ok=True)
    own = not isinstance(scheduler, Client)
    try:
        client = Client(scheduler, timeout=10) if own else scheduler
    except Exception as e:   # a bad address, nobody listening, a timeout: all the flag's
        raise ValueError(f"--scheduler {scheduler}: cannot connect ({type(e).__name__}: {e})") from None
    bar, counter = _bar(len(jobs)), [0]
    futures = [client.submit(run_job, j, threads, key=f"agplan-{j.name}", pure=False)
               for j in jobs]
    names = {f.key: j.name for f, j in zip(futures, jobs)}
    try:
        remaining = list(futures)
        while remaining:
            try:
                done, rest = dask_wait(remaining, timeout=0.2, return_when="FIRST_COMPLETED")
            except timeouts:
                done, rest = set(), remaining
            # The jobs of this poll are written before a stop: they are done.
            for f in done:
                _finish(names[f.key], f.result, runs, bar, counter, len(jobs), failed)
            remaining = list(rest)
            if stop_requested():
                raise Interrupted()
    except BaseException:
        client.cancel(futures)
        raise
    finally:
        bar.close()
        if own:
            client.close()
    return failed
