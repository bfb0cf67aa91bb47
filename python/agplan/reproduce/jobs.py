"""The jobs of `agplan reproduce`: one planning run each, named from its configuration.

A job is plain data (picklable, hashable), so that any executor can run it: a local
process pool or a Dask cluster. `run_job` plans it and hands back the result folder's
files as bytes; the caller writes them under the job's name, so that a job whose folder
exists is done and an interrupted reproduce resumes where it stopped.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
import threading
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence

from ..model.fields import one_of

__all__ = ["Job", "Budget", "SELECTIONS", "DEFAULT_SELECTION", "check_parts", "jobs_for", "run_job",
           "PSO_FAMILY", "VARIANTS"]

PSO_FAMILY = ("aiwpso", "pso", "apso")
# (encoding, init) of every PSO-family run: agplan's default first, then the paper's
# per-step encoding and its uniform random initialisation, and the two mixed.
VARIANTS = (("tracker", "guided"), ("tracker", "random"), ("controls", "guided"),
            ("controls", "random"))
DEFAULT_GROUP = 4   # Table 3's Group 4: the weights of Experiments 1-5


@dataclass(frozen=True)
class Budget:
    """The run's size: swarm particles and iterations, IPOPT's iteration cap and RRT*'s
    samples per stage (0: the planner's default)."""
    particles: int = 600
    iterations: int = 1000
    ipopt_max_iter: int = 3000
    rrt_samples: int = 0

    @classmethod
    def quick(cls) -> "Budget":
        # RRT* keeps its default samples: with fewer its tree misses the goal.
        return cls(particles=40, iterations=30, ipopt_max_iter=25)


@dataclass(frozen=True)
class Job:
    experiment: int            # 1-4: the start and goal (Table 5); 5-7 are planners on 1
    planner: str
    seed: int
    encoding: str = "-"        # PSO family: tracker | controls
    init: str = "-"            # PSO family: guided | random
    group: int = DEFAULT_GROUP  # weight group of Table 3
    particles: int = 0
    iterations: int = 0
    cap: int = 0               # ipopt: max_iter; rrtstar: samples (0: its default)
    swarm_terms: bool = False  # also record the final swarm's terms (Pareto front)
    smooth: bool = True        # False: the raw plan (Experiment 6's ablation)

    @property
    def name(self) -> str:
        """The folder name: every field that changes the result, so that runs of other
        budgets or settings never stand in for each other."""
        parts = [f"e{self.experiment}", self.planner]
        if self.planner in PSO_FAMILY:
            parts += [self.encoding, self.init, f"p{self.particles}x{self.iterations}"]
        if self.group != DEFAULT_GROUP:
            parts.append(f"g{self.group}")
        if self.planner == "ipopt":
            parts.append(f"it{self.cap}")
        if self.planner == "rrtstar" and self.cap:
            parts.append(f"n{self.cap}")
        if self.swarm_terms:
            parts.append("swarm")
        if not self.smooth:
            parts.append("raw")
        parts.append(f"s{self.seed}")
        return "_".join(parts)

    def plan_kwargs(self, threads: int = 0) -> dict:
        kw: dict = {"planner": self.planner, "seed": self.seed, "progress": False,
                    "threads": threads}
        options: dict = {}
        if self.planner in PSO_FAMILY:
            kw.update(particles=self.particles, iterations=self.iterations, init=self.init)
            options["encoding"] = self.encoding
        if self.swarm_terms:
            options["swarm_terms"] = True
        if self.planner == "ipopt":
            options["max_iter"] = self.cap
        if self.planner == "rrtstar" and self.cap:
            options["iterations"] = self.cap
        from ..planners import RUN_SETTINGS, settings_of
        reads = settings_of(self.planner)
        kw = {k: v for k, v in kw.items() if k not in RUN_SETTINGS or k in reads}
        kw["options"] = options
        kw["smooth"] = self.smooth
        return kw

    def scenario(self):
        from ..model.scenario import WEIGHT_GROUPS, Weights, experiment
        return experiment(self.experiment, weights=Weights(*WEIGHT_GROUPS[self.group]))


# What each --only name runs. Experiments 5-7, 6's ablation (read from the raw and
# smoothed plans every result records), RRT*, the sensitivity study and the Pareto front
# are compared with Experiment 1, so they bring its runs along.
SELECTIONS = ("exp1", "exp2", "exp3", "exp4", "exp5", "exp6", "exp7", "rrtstar", "ipopt",
              "sensitivity", "pareto")
DEFAULT_SELECTION = SELECTIONS


def _swarm_jobs(exp, planner, seeds, budget, variants=VARIANTS, group=DEFAULT_GROUP,
                **kw) -> List[Job]:
    return [Job(exp, planner, s, enc, init, group, budget.particles, budget.iterations, **kw)
            for enc, init in variants for s in seeds]


def check_parts(parts: Sequence[str]) -> List[str]:
    """The parts of the report named (--only): at least one, each one of SELECTIONS."""
    if not parts:
        raise ValueError("--only must name at least one part, got none")
    return [one_of("--only", p, SELECTIONS) for p in parts]


def jobs_for(selection: Sequence[str], seeds: Sequence[int], budget: Budget) -> List[Job]:
    """Every job the selected parts of the report need, each once, in a stable order."""
    sel = set(check_parts(selection))
    jobs: List[Job] = []
    # Experiment 1's AIWPSO runs also record their final swarm: the Pareto front is theirs.
    exp1 = _swarm_jobs(1, "aiwpso", seeds, budget, swarm_terms=True)
    if sel & {"exp1", "exp5", "exp6", "exp7", "rrtstar", "sensitivity", "pareto"}:
        jobs += exp1
    for e in (2, 3, 4):
        if f"exp{e}" in sel:
            jobs += _swarm_jobs(e, "aiwpso", seeds, budget)
    if "exp6" in sel:
        jobs += _swarm_jobs(1, "aiwpso", seeds, budget, smooth=False)
    if "exp5" in sel:
        jobs += _swarm_jobs(1, "pso", seeds, budget)
    if "exp7" in sel:
        jobs += _swarm_jobs(1, "apso", seeds, budget)
    if "rrtstar" in sel:
        jobs += [Job(1, "rrtstar", s, cap=budget.rrt_samples) for s in seeds]
    if "sensitivity" in sel:
        for g in range(1, 8):
            if g != DEFAULT_GROUP:
                jobs += _swarm_jobs(1, "aiwpso", seeds, budget, VARIANTS[:2], group=g)
    if "ipopt" in sel:
        # Deterministic (warm start from the guided plan): one run per experiment.
        exps = [e for e in (1, 2, 3, 4) if f"exp{e}" in sel] or [1, 2, 3, 4]
        jobs += [Job(e, "ipopt", 0, cap=budget.ipopt_max_iter) for e in exps]
    seen, out = set(), []
    for j in jobs:
        if j.name not in seen:
            seen.add(j.name)
            out.append(j)
    return out


# ---------------------------------------------------------------- running one job

_WORLD = None
_STOP = None   # set by the executor's initializer: a cross-process stop event


def _world():
    global _WORLD
    if _WORLD is None:
        from ..world import paper_world
        _WORLD = paper_world()
        _WORLD.source = {"kind": "builtin", "name": "paper", "cell_size": float(_WORLD.cell_size)}
    return _WORLD


def worker_init(stop_event=None) -> None:
    """Initializer of a local worker process: Ctrl-C is the parent's to handle (it sets
    `stop_event`, which cancels the running plan); the world is built once."""
    import signal
    global _STOP
    _STOP = stop_event
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if stop_event is not None:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)


@dataclass
class JobOutput:
    name: str
    files: Dict[str, bytes] = field(default_factory=dict)   # empty: cancelled, not done
    seconds: float = 0.0
    summary: str = ""


def run_job(job: Job, threads: int = 0, stop_event=None) -> JobOutput:
    """Plan `job` and return its result folder's files. A run cancelled through the stop
    event returns no files: it is not done and a rerun plans it again."""
    import time
    from ..api import plan
    from .. import interrupts
    stop = stop_event if stop_event is not None else _STOP
    token = interrupts.CancelToken()
    done = threading.Event()

    def watch():
        while not done.is_set():
            if stop.wait(0.1):
                token.request()
                return

    watcher = None
    if stop is not None:
        watcher = threading.Thread(target=watch, daemon=True)
        watcher.start()
    t0 = time.perf_counter()
    try:
        res = plan(job.scenario(), _world(), cancel=token, **job.plan_kwargs(threads))
    finally:
        done.set()
    seconds = time.perf_counter() - t0
    if token.requested:
        return JobOutput(job.name, seconds=seconds)
    res.extra["reproduce_job"] = asdict(job)
    with tempfile.TemporaryDirectory(prefix="agplan-job-") as tmp:
        d = Path(tmp) / "run"
        res.save(d)
        # By relative path: vehicles/uav.csv and vehicles/ugv.csv are a result's files too.
        files = {p.relative_to(d).as_posix(): p.read_bytes() for p in sorted(d.rglob("*"))
                 if p.is_file()}
    summary = (f"{res.status} feasible={res.feasible} F={res.objective['F']:,.1f} "
               f"({seconds:.1f} s)")
    return JobOutput(job.name, files=files, seconds=seconds, summary=summary)


def read_result(folder: Path) -> Optional[dict]:
    """The job folder's result.json, or None when it is missing or unreadable (a folder
    left half-written by a crash or by hand): such a job is not done."""
    try:
        doc = json.loads((folder / "result.json").read_text())
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) else None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:   # someone else's process
        return True
    return True


def clean_stale(out: Path) -> List[str]:
    """Remove the scratch folders (.NAME.tmp-PID, .NAME.old-PID) that a killed writer
    left in `out`; those of a running process stay. Returns the names removed."""
    removed = []
    if not out.is_dir():
        return removed
    for p in out.iterdir():
        m = _SCRATCH.fullmatch(p.name)
        if m and p.is_dir() and (int(m.group(1)) == os.getpid() or not _alive(int(m.group(1)))):
            shutil.rmtree(p, ignore_errors=True)
            removed.append(p.name)
    return removed


_SCRATCH = re.compile(r"\..+\.(?:tmp|old)-(\d+)")


def write_job(out: Path, output: JobOutput) -> Optional[Path]:
    """Write a finished job's files into out/<name>/ atomically (a folder with a readable
    result.json is a finished job), replacing an incomplete folder of that name; None for
    a cancelled job."""
    if not output.files:
        return None
    final = out / output.name
    tmp = out / f".{output.name}.tmp-{os.getpid()}"
    old = out / f".{output.name}.old-{os.getpid()}"
    for p in (tmp, old):
        if p.exists():
            shutil.rmtree(p)
    tmp.mkdir(parents=True)
    for name, data in output.files.items():
        (tmp / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp / name).write_bytes(data)
    # os.replace cannot put a folder onto a non-empty one: move the old one aside first.
    if final.exists():
        os.replace(final, old)
    os.replace(tmp, final)
    shutil.rmtree(old, ignore_errors=True)
    return final
