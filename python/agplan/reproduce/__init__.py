"""`agplan reproduce`: every experiment of the paper's Section 5 on the built-in world, as
independent jobs (local processes or a Dask cluster), gathered into one report.

    from agplan.reproduce import reproduce
    reproduce("out/reproduce", seeds=[1, 2, 3], quick=True, only=["exp1", "exp5"])

DIR/runs/<job>/ holds each job's result folder (result.json, trajectory.csv), named from
its configuration: a rerun into the same DIR plans only the jobs that are missing.
DIR/report.md, DIR/*.csv and DIR/figures/*.png are rebuilt from all of them.
"""
from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Callable, Optional, Sequence

from ..model.fields import checked
from .execute import Interrupted, pending, run_dask, run_local
from .jobs import SELECTIONS, Budget, Job, check_parts, clean_stale, jobs_for, run_job
from .summary import build_report, load_rows
from .stats import parse_seeds

__all__ = ["reproduce", "check_out", "Budget", "Job", "SELECTIONS", "Interrupted", "JobsFailed",
           "check_parts", "jobs_for", "run_job", "parse_seeds"]

log = logging.getLogger("agplan.reproduce")

RUNS = "runs"
# What may sit in a reproduce folder besides the runs (so that --out refuses a folder that
# holds something else, e.g. a result folder of agplan plan).
_OWN = {RUNS, "figures", "report.md"}


class JobsFailed(RuntimeError):
    """Some jobs raised: the report (`report`) is built from the others and lists them
    (`failed`: job name, error); a rerun plans them again."""

    def __init__(self, report: Path, failed):
        self.report, self.failed = report, list(failed)
        super().__init__(f"{len(self.failed)} job(s) failed: "
                         + "; ".join(f"{n} ({e})" for n, e in self.failed[:3])
                         + (" ..." if len(self.failed) > 3 else ""))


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
    `workers` local processes. Raises Interrupted when `stop_requested()` turns true, and
    JobsFailed (after writing the report of the rest) when some jobs raised."""
    seeds = list(seeds)
    if not seeds:
        raise ValueError("--seeds must name at least one seed, got none")
    for s in seeds:
        checked("--seeds", s, "integer", minimum=0)
    checked("--workers", workers, "integer", minimum=1)
    selection = list(only) if only else list(SELECTIONS)
    budget = Budget.quick() if quick else Budget()
    jobs = jobs_for(selection, seeds, budget)
    # A planner this build lacks (ipopt without the extra, rrtstar without OMPL): report
    # the rest and say why, rather than fail each of its jobs.
    from .. import planners
    skipped = {}
    for name in sorted({j.planner for j in jobs}):
        try:
            planners.get(name)
        except ValueError as e:
            skipped[name] = str(e)
            log.warning("skipping %s: %s", name, e)
    jobs = [j for j in jobs if j.planner not in skipped]
    out = check_out(out)
    runs = out / RUNS
    clean_stale(runs)
    # The longest jobs (IPOPT's minutes) first, so that no worker is left with one at the end.
    todo = sorted(pending(jobs, runs), key=lambda j: j.planner != "ipopt")
    log.info(
        "%d jobs, %d already done, %d to run (%s)", len(jobs), len(jobs) - len(todo), len(todo),
        f"Dask scheduler {scheduler}" if scheduler is not None else f"{workers} local worker(s)")
    t0 = time.perf_counter()
    if scheduler is not None:
        failed = run_dask(todo, runs, scheduler, stop_requested)
    else:
        failed = run_local(todo, runs, workers, stop_requested)
    wall = time.perf_counter() - t0
    rows = load_rows(runs, jobs)
    report = build_report(rows, out, seeds=seeds, budget=budget, selection=selection,
                          quick=quick, wall_s=wall if todo else None, figures=figures,
                          failed=failed, skipped=skipped)
    if failed:
        raise JobsFailed(report, failed)
    return report
