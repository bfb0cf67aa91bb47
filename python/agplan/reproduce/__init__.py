"""`agplan reproduce`: every experiment of the paper's Section 5 on the built-in world, as
independent jobs (local processes or a Dask cluster), gathered into one report.

    from agplan.reproduce import reproduce
    reproduce("out/reproduce", seeds=[1, 2, 3], quick=True, only=["exp1", "exp5"])

DIR/runs/<job>/ holds each job's result folder (result.json, trajectory.csv), named from
its configuration: a rerun into the same DIR plans only the jobs that are missing.
DIR/report.md, DIR/*.csv and DIR/figures/*.png are rebuilt from all of them.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Callable, Optional, Sequence

from .execute import Interrupted, pending, run_dask, run_local
from .jobs import SELECTIONS, Budget, Job, clean_stale, jobs_for, run_job
from .report import build_report, load_rows
from .stats import parse_seeds

__all__ = ["reproduce", "check_out", "Budget", "Job", "SELECTIONS", "Interrupted", "jobs_for",
           "run_job", "parse_seeds"]

RUNS = "runs"
# What may sit in a reproduce folder besides the runs (so that --out refuses a folder that
# holds something else, e.g. a result folder of agplan plan).
_OWN = {RUNS, "figures", "report.md"}


def check_out(out) -> Path:
    """DIR must be new, empty, or an earlier reproduce's folder (which is resumed)."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out}: exists and is not a folder")
    if out.is_dir():
        other = [p.name for p in out.iterdir()
                 if p.name not in _OWN and not (p.is_file() and p.suffix == ".csv")]
        if other:
            raise ValueError(f"--out {out}: holds files that are not a reproduce's "
                             f"({', '.join(sorted(other)[:3])}); give a new or empty folder "
                             f"or an earlier reproduce's")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".agplan-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        raise ValueError(f"--out {out}: cannot write there ({e.strerror or e})") from None
    return out


def reproduce(out, *, seeds: Sequence[int] = (1, 2, 3, 4, 5), quick: bool = False,
              only: Optional[Sequence[str]] = None, workers: int = 1, scheduler=None,
              stop_requested: Callable[[], bool] = lambda: False, figures: bool = True) -> Path:
    """Run (or resume) the jobs and write DIR/report.md; return its path. `scheduler` is
    a Dask scheduler address or a distributed.Client; without it the jobs run in
    `workers` local processes. Raises Interrupted when `stop_requested()` turns true."""
    seeds = list(seeds)
    if not seeds or any(not isinstance(s, int) or isinstance(s, bool) or s < 0 for s in seeds):
        raise ValueError(f"--seeds must be non-negative integers, got {seeds!r}")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"--workers must be an integer >= 1, got {workers!r}")
    selection = list(only) if only else list(SELECTIONS)
    budget = Budget.quick() if quick else Budget()
    jobs = jobs_for(selection, seeds, budget)
    if "ipopt" in selection:
        from .. import planners
        try:
            planners.get("ipopt")
        except ValueError as e:   # without the extra: report the rest, say why
            jobs = [j for j in jobs if j.planner != "ipopt"]
            import logging
            logging.getLogger("agplan.reproduce").warning("skipping the ipopt ceiling: %s", e)
    out = check_out(out)
    runs = out / RUNS
    clean_stale(runs)
    # The longest jobs (IPOPT's minutes) first, so that no worker is left with one at the end.
    todo = sorted(pending(jobs, runs), key=lambda j: j.planner != "ipopt")
    import logging
    logging.getLogger("agplan.reproduce").info(
        "%d jobs, %d already done, %d to run (%s)", len(jobs), len(jobs) - len(todo), len(todo),
        f"Dask scheduler {scheduler}" if scheduler is not None else f"{workers} local worker(s)")
    t0 = time.perf_counter()
    if scheduler is not None:
        run_dask(todo, runs, scheduler, stop_requested)
    else:
        run_local(todo, runs, workers, stop_requested)
    wall = time.perf_counter() - t0
    rows = load_rows(runs, jobs)
    return build_report(rows, out, seeds=seeds, budget=budget, selection=selection, quick=quick,
                        wall_s=wall if todo else None, figures=figures)
