"""The report of `agplan reproduce`: the jobs' results gathered into the paper's tables
(every table also as CSV), the comparison figures of its Sections 5.2-5.5 (PNG), and one
plain sentence per claim on whether our measurement supports it.

Statistics are over seeds: the median and the range of the feasible runs (of all runs
when none is feasible), so that one run's constraint penalty does not swamp a median.
"""
from __future__ import annotations

import csv
import math
import os
import re
import shutil
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from . import paper
from .jobs import DEFAULT_GROUP, PSO_FAMILY, VARIANTS, Job, read_result
from .stats import describe, fmt_num, fmt_stat, pareto_mask, pct_change, rank_test, untested

__all__ = ["load_rows", "build_report", "TERMS"]

TERMS = ("F", "F_plain_sum", "F_UAV_H", "F_UAV_E", "F_UAV_D", "F_UGV_E", "F_UGV_D",
         "punish_uav", "punish_ugv", "punish_constraints")
METRICS = ("goal_deviation_uav_m", "goal_deviation_ugv_m", "heading_change_ugv_rad",
           "heading_change_uav_rad", "max_link_m")
DEFAULT = VARIANTS[0]          # agplan's default: tracker encoding, guided initialisation
PAPER_SETUP = VARIANTS[3]      # the paper's: per-step controls, uniform random init
VARIANT_LABEL = {v: f"{v[0]}/{v[1]}" for v in VARIANTS}
PLANNER_LABEL = {"aiwpso": "AIWPSO", "pso": "PSO", "apso": "APSO", "rrtstar": "RRT*",
                 "ipopt": "IPOPT", "raw": "AIWPSO raw (no smoothing)"}


# ----------------------------------------------------------------------- gathering

def load_rows(runs: Path, jobs: Sequence[Job]) -> List[dict]:
    """One row per finished job: its configuration, F with and without the terminal
    penalties, the terms, metrics (smoothed and raw), runtime, history, swarm terms."""
    rows = []
    for job in jobs:
        doc = read_result(runs / job.name)
        if doc is None:
            continue
        obj, met = doc.get("objective") or {}, doc.get("metrics") or {}
        raw = doc.get("raw") or {}
        row = {"job": job.name, "dir": str(runs / job.name), "experiment": job.experiment,
               "planner": job.planner, "encoding": job.encoding, "init": job.init,
               "group": job.group, "seed": job.seed, "smooth": job.smooth,
               "status": doc.get("status"), "feasible": bool(doc.get("feasible"))}
        for k in TERMS:
            row[k] = obj.get(k)
        row["F_no_terminal"] = (None if obj.get("F") is None else
                                obj["F"] - (obj.get("punish_uav") or 0.0) - (obj.get("punish_ugv") or 0.0))
        for k in METRICS:
            row[k] = met.get(k)
            row["raw_" + k] = (raw.get("metrics") or {}).get(k)
        row["raw_F"] = (raw.get("objective") or {}).get("F")
        row["smoothing"] = (doc.get("smoothing") or {}).get("outcome")
        # The method that ran (results written before there were two hold none: PCHIP).
        row["smoothing_method"] = (doc.get("smoothing") or {}).get("method")
        rt = doc.get("runtime_s") or {}
        row["runtime_s"] = rt.get("total")
        row["optimize_s"] = rt.get("optimize")
        row["history"] = doc.get("history") or []
        row["swarm_terms"] = doc.get("swarm_terms")   # the planner's extras sit at the top
        rows.append(row)
    return rows


class Runs:
    """The rows, selectable by configuration."""

    def __init__(self, rows: List[dict]):
        self.rows = rows

    def select(self, experiment=1, planner="aiwpso", variant=DEFAULT, group=DEFAULT_GROUP,
               smooth=True) -> List[dict]:
        enc, init = variant if variant else ("-", "-")
        return [r for r in self.rows if r["experiment"] == experiment and r["planner"] == planner
                and r["encoding"] == enc and r["init"] == init and r["group"] == group
                and r["smooth"] == smooth]

    @staticmethod
    def judged(rows: List[dict]) -> List[dict]:
        """The feasible runs, or all of them when none is."""
        return [r for r in rows if r["feasible"]] or rows

    def stat(self, key: str, **sel) -> Optional[dict]:
        return describe(r[key] for r in self.judged(self.select(**sel)))

    def median(self, key: str, **sel) -> Optional[float]:
        s = self.stat(key, **sel)
        return None if s is None else s["median"]

    def experiments(self) -> List[int]:
        """Which of Experiments 1-4 have runs."""
        return [e for e in (1, 2, 3, 4) if self.select(experiment=e)]

    def representative(self, **sel) -> Optional[dict]:
        """The run whose F is the median of the judged runs (the lower middle)."""
        rs = sorted(self.judged(self.select(**sel)), key=lambda r: (r["F"] is None, r["F"] or 0.0))
        return rs[(len(rs) - 1) // 2] if rs else None


# ----------------------------------------------------------------------- tables

def _write_csv(path: Path, header: Sequence[str], rows: Sequence[Sequence]) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for r in rows:
            w.writerow(["" if v is None else v for v in r])


def _md_table(header: Sequence[str], rows: Sequence[Sequence]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    lines += ["| " + " | ".join("" if v is None else str(v) for v in r) + " |" for r in rows]
    return "\n".join(lines)


class Table:
    """A table for the report: markdown cells for reading, plain numbers for the CSV."""

    def __init__(self, name: str, title: str, header: Sequence[str]):
        self.name, self.title, self.header = name, title, list(header)
        self.md_rows: List[list] = []
        self.csv_header: List[str] = []
        self.csv_rows: List[list] = []
        self.note = ""

    def add(self, md_row: list, csv_row: dict) -> None:
        self.md_rows.append(md_row)
        if not self.csv_header:
            self.csv_header = list(csv_row)
        self.csv_rows.append([csv_row.get(k) for k in self.csv_header])

    def write(self, out: Path) -> str:
        _write_csv(out / f"{self.name}.csv", self.csv_header or self.header, self.csv_rows)
        text = f"### {self.title}\n\n"
        text += _md_table(self.header, self.md_rows) if self.md_rows else "(no runs)"
        text += f"\n\nCSV: [{self.name}.csv]({self.name}.csv)"
        if self.note:
            text += "\n\n" + self.note
        return text


def _stat_cols(prefix: str, stat: Optional[dict]) -> dict:
    stat = stat or {}
    return {f"{prefix}_median": stat.get("median"), f"{prefix}_min": stat.get("min"),
            f"{prefix}_max": stat.get("max")}


def _ratio(a: Optional[float], b: Optional[float]) -> Optional[float]:
    if a is None or b is None or not b:
        return None
    return a / b


def _fmt_ratio(r: Optional[float]) -> str:
    return "n/a" if r is None else f"{r:.3g}"


def _fmt_pct(p: Optional[float]) -> str:
    return "n/a" if p is None else f"{p:+.1f} %"


# ----------------------------------------------------------------------- claims

def _short_verdict(verdict: str) -> str:
    """The verdict's word(s) for a table cell: the sentence up to its colon, without
    its parenthesis ("Same direction, untested (why): ..." -> "Same direction, untested")."""
    head = verdict.split(": ", 1)[0].rstrip(".")
    return re.sub(r"\s*\([^)]*\)", "", head).strip() or verdict


class Claim:
    def __init__(self, section: str, claim: str, paper_value: str):
        self.section, self.claim, self.paper_value = section, claim, paper_value
        self.ours: Dict[str, str] = {}     # variant label -> our value in words
        self.ratio = ""                    # ours / paper of the default, where it means something
        self.verdict = ""


def _compare(key: str, a: List[dict], b: List[dict], names: Sequence[str]):
    """The rank test of `key` over the judged rows of a against b, and why there is none."""
    xa = [r[key] for r in Runs.judged(a)]
    xb = [r[key] for r in Runs.judged(b)]
    test = rank_test(xa, xb)
    if test is not None:   # the seeds tested: those left after the feasibility filter
        test["n"] = (len(xa), len(xb))
    return test, untested(xa, xb, names)


def _p_cell(test: Optional[dict], why: Optional[str]) -> str:
    if test is not None:
        return f"{test['p']:.3g}"
    return "n/a" if why is None or why.startswith("fewer") else why


def _direction_verdict(what: str, paper_pct: float, ours: Optional[float],
                       test: Optional[dict], why: Optional[str] = None) -> str:
    """A sentence on a relative claim (a percentage change of the paper's); `why` says
    why there is no test."""
    if ours is None:
        return f"Not measured: no runs for {what}."
    same = (ours < 0) == (paper_pct < 0) and ours != 0
    sig = test is not None and test["p"] < 0.05
    size = abs(ours) >= 0.5 * abs(paper_pct)
    why = why or "fewer than 2 seeds a side"
    if f"{ours:+.1f}" in ("+0.0", "-0.0"):
        same = False   # what prints as no change is judged as none
    if test is None:
        ptxt = f" (untested: {why})"
    else:
        na, nb = test["n"]  # _compare's seeds tested
        ptxt = (f" (Mann-Whitney p = {test['p']:.2g}, "
                + (f"{na} seeds each)" if na == nb else f"{na} / {nb} seeds)"))
    if f"{ours:+.1f}" in ("+0.0", "-0.0"):
        return (f"No measurable change: {what} changes by {ours:+.1f} % against the paper's "
                f"{paper_pct:+.1f} %{ptxt}.")
    if test is None:
        return (f"{'Same' if same else 'Opposite'} direction, untested ({why}): {what} changes "
                f"by {ours:+.1f} % against the paper's {paper_pct:+.1f} %.")
    if same and sig and size:
        return f"Supported: {what} changes by {ours:+.1f} % against the paper's {paper_pct:+.1f} %{ptxt}."
    if same and sig:
        return (f"Direction supported, size not: {what} changes by {ours:+.1f} % against the "
                f"paper's {paper_pct:+.1f} %{ptxt}.")
    if same:
        return (f"Same direction but not significant: {what} changes by {ours:+.1f} % against "
                f"the paper's {paper_pct:+.1f} %{ptxt}.")
    return f"Not supported: {what} changes by {ours:+.1f} % where the paper reports {paper_pct:+.1f} %{ptxt}."


def _goal_miss(R: "Runs", variant) -> Optional[float]:
    """AIWPSO's median goal miss on Experiment 1 (the larger of UGV and UAV per run)."""
    d = describe(max(r["goal_deviation_ugv_m"] or 0.0, r["goal_deviation_uav_m"] or 0.0)
                 for r in Runs.judged(R.select(variant=variant)))
    return None if d is None else d["median"]


def _goal_miss_verdict(apso: Dict, aiwpso: Dict, tol: float = 1.0) -> str:
    """Sec. 5.5's "APSO misses the goal, AIWPSO does not", per variant: a variant
    supports it only where APSO misses by more than `tol` and AIWPSO reaches its goal
    within `tol`; where AIWPSO misses too, the claim cannot be judged there."""
    if all(d is None for d in apso.values()):
        return "Not measured."
    support, unjudged, reasons = [], [], []
    for v, d in apso.items():
        lab, a = VARIANT_LABEL[v], aiwpso.get(v)
        if d is None:
            reasons.append(f"{lab} has no APSO runs")
        elif a is None:
            unjudged.append(lab)
            reasons.append(f"{lab} has no AIWPSO runs to compare with")
        elif a > tol:
            unjudged.append(lab)
            reasons.append(f"with {lab} AIWPSO itself misses its goal by {fmt_num(a, 2)} m, "
                           "so the claim cannot be judged there")
        elif d > tol:
            support.append(lab)
        else:
            reasons.append(f"with {lab} APSO's segments land on their key points "
                           f"({fmt_num(d, 2)} m), so it pays in F, not in goal deviation")
    why = "; ".join(reasons)
    if support and not reasons:
        return (f"Supported on {' and '.join(support)}: APSO misses the goal by more than "
                f"{tol:g} m, AIWPSO reaches it within {tol:g} m.")
    if support:
        return (f"Supported with {' and '.join(support)} only: there APSO misses the goal by "
                f"more than {tol:g} m and AIWPSO reaches it; {why}.")
    if unjudged and len(unjudged) == len([d for d in apso.values() if d is not None]):
        return f"Cannot be judged: {why}."
    return f"Not supported: {why}."


def _seed_spread(stats: Sequence[Optional[dict]]) -> Optional[float]:
    """A term's spread over seeds within one weight group, as a factor (max / min over
    the seeds), the median over the groups; None without two seeds in any group."""
    fs = [st["max"] / st["min"] for st in stats if st and st["n"] >= 2 and st["min"] > 0]
    return float(np.median(fs)) if fs else None


def _sensitivity_verdict(facs: Dict[str, Optional[float]], seed: Dict[str, Optional[float]]) -> str:
    """Sec. 5.2's "energy and height terms vary more with the weights than the length
    terms": the order of the variation factors, whether the deciding gap (the smallest
    energy/height factor over the largest length factor) exceeds the seed spread within a
    group, and whether the factors are of the paper's size."""
    e_k = [k for k in ("F_UAV_H", "F_UAV_E", "F_UGV_E") if facs.get(k)]
    d_k = [k for k in ("F_UGV_D", "F_UAV_D") if facs.get(k)]
    if not e_k or not d_k:
        return "Not measured."
    lo = min(e_k, key=lambda k: facs[k])
    hi = max(d_k, key=lambda k: facs[k])
    gap = f"{lo} {facs[lo]:.3g} against {hi} {facs[hi]:.3g}"
    if facs[lo] <= facs[hi]:
        return f"Not supported: an energy/height factor is not above a length factor ({gap})."
    noise = [x for x in (seed.get(lo), seed.get(hi)) if x is not None]
    if not noise:
        noise_txt = " (seed spread unknown: one seed per group)"
    elif facs[lo] / facs[hi] <= max(noise) or facs[lo] <= max(noise):
        return (f"Not distinguishable from seed noise: the deciding difference ({gap}) is "
                f"below the spread over seeds within a group (×{max(noise):.3g}).")
    else:
        noise_txt = f" (beyond the seed spread within a group, ×{max(noise):.3g})"
    small = [k for k in e_k + d_k if facs[k] < 0.5 * paper.SENSITIVITY_FACTORS[k]]
    if small:
        ours = [facs[k] for k in e_k + d_k]
        theirs = list(paper.SENSITIVITY_FACTORS.values())
        return (f"Order holds, size does not: every energy/height factor exceeds every length "
                f"factor ({gap}){noise_txt}, but ours span {min(ours):.3g}-{max(ours):.3g} "
                f"against the paper's {min(theirs):.3g}-{max(theirs):.3g}.")
    return (f"Supported: every energy/height factor exceeds every length factor "
            f"({gap}){noise_txt}.")


# ----------------------------------------------------------------------- the report

def _model_doc(out: Path) -> str:
    """docs/model.md as a link that works from `out` (relative to it), or its name where
    the sources are not beside the package (an installed agplan)."""
    doc = Path(__file__).resolve().parents[3] / "docs" / "model.md"
    if not doc.is_file():
        return "docs/model.md of the agplan sources"
    return f"[docs/model.md]({Path(os.path.relpath(doc, Path(out).resolve())).as_posix()})"


class _Report:
    """What the section builders share: the runs, the report's folder and arguments, and
    what each builder adds, in the page's order: tables (markdown), claims, figures
    (title, path or None)."""

    def __init__(self, rows: List[dict], out: Path, *, seeds: Sequence[int], budget, selection,
                 quick: bool, wall_s: Optional[float], figures: bool):
        self.rows, self.R, self.out, self.figdir = rows, Runs(rows), out, out / "figures"
        self.seeds, self.budget, self.selection = list(seeds), budget, list(selection)
        self.sel = set(selection)
        self.quick, self.wall_s, self.figures = quick, wall_s, figures
        self.sections: List[str] = []
        self.claims: List[Claim] = []
        self.figs: List[tuple] = []
        first = {e: (self.R.select(experiment=e, planner="ipopt", variant=None) or [None])[0]
                 for e in (1, 2, 3, 4)}
        self.ceiling = {e: r for e, r in first.items() if r is not None}
        self.exps = self.R.experiments()

    def ipopt_F(self, e: int) -> Optional[float]:
        # An infeasible IPOPT plan is no ceiling: its F holds constraint penalties.
        r = self.ceiling.get(e)
        return None if r is None or not r["feasible"] else r["F"]

    def table(self, t: Table) -> None:
        self.sections.append(t.write(self.out))

    def figure(self, title: str, draw, name: str) -> None:
        """With figures on: draw(R, figures/NAME) under `title` (None: nothing to draw)."""
        if self.figures:
            self.figs.append((title, draw(self.R, self.figdir / name)))


def _tally_verdict(hits: int, n: int, every: str, some: str, none: str) -> str:
    """A claim judged item by item (seeds, terms): `every` when all n items bear it out,
    `some` when a part does, `none` when none does; not measured without items."""
    if not n:
        return "Not measured."
    return every if hits == n else some if hits else none


def _change_claim(R: Runs, section: str, claim: str, key: str, paper_pct: float,
                  planners: Tuple[str, str], what: str,
                  variants: Sequence = (DEFAULT, PAPER_SETUP)) -> Claim:
    """The claim that `key` of planners[0] changes by about `paper_pct` % against
    planners[1] on Experiment 1: our change per variant, the verdict on the default's
    (with its rank test). A planner without variants (RRT*) has the one run per seed."""
    def sel(planner, v):
        return {"planner": planner, "variant": v if planner in PSO_FAMILY else None}

    c = Claim(section, claim, _fmt_pct(paper_pct))
    res = {}
    for v in variants:
        a, b = (sel(p, v) for p in planners)
        res[v] = pct_change(R.median(key, **a), R.median(key, **b))
        c.ours[VARIANT_LABEL[v]] = _fmt_pct(res[v])
    a, b = (sel(p, DEFAULT) for p in planners)
    test, why = _compare(key, R.select(**a), R.select(**b), tuple(PLANNER_LABEL[p] for p in planners))
    c.ratio = _fmt_ratio(_ratio(res[DEFAULT], paper_pct))
    c.verdict = _direction_verdict(what, paper_pct, res[DEFAULT], test, why)
    return c


def _paper_aiwpso(key: str) -> Optional[float]:
    """The paper's AIWPSO value of a term or metric that Sec. 5.5 compares APSO with."""
    if key == "F_UAV_D":
        return paper.EXP7_AIWPSO_F_UAV_D
    return paper.TABLE6[1].get(key) if key.startswith("F") else paper.EXP6["smoothed"].get(key)


# ---- the section builders, in the page's order (_SECTIONS)

def _planner_row(key: tuple, rs: List[dict], ceiling_F: Optional[float]):
    """The planners table's row of one (experiment, planner, encoding, init): markdown
    cells and CSV values."""
    ok = Runs.judged(rs)
    s = {k: describe(r[k] for r in ok) for k in TERMS + METRICS + ("F_no_terminal",)}
    s["runtime_s"] = describe(r["runtime_s"] for r in rs)
    ratio = _ratio(s["F"]["median"] if s["F"] else None, ceiling_F)
    var = "-" if key[2] == "-" else f"{key[2]}/{key[3]}"
    md = [key[0], key[1], var, f"{sum(r['feasible'] for r in rs)}/{len(rs)}",
          fmt_stat(s["F"]), fmt_stat(s["F_no_terminal"]), _fmt_ratio(ratio),
          fmt_stat(s["F_plain_sum"]), fmt_stat(s["F_UAV_H"]), fmt_stat(s["F_UAV_E"]),
          fmt_stat(s["F_UAV_D"]), fmt_stat(s["F_UGV_E"]), fmt_stat(s["F_UGV_D"]),
          f"{fmt_stat(s['goal_deviation_ugv_m'], 2)} / {fmt_stat(s['goal_deviation_uav_m'], 2)}",
          fmt_stat(s["runtime_s"])]
    flat = {"experiment": key[0], "planner": key[1], "encoding": key[2], "init": key[3],
            "runs": len(rs), "feasible": sum(r["feasible"] for r in rs),
            **{c: v for k in ("F", "F_no_terminal", "F_plain_sum", "F_UAV_H", "F_UAV_E",
                              "F_UAV_D", "F_UGV_E", "F_UGV_D", "goal_deviation_ugv_m",
                              "goal_deviation_uav_m", "runtime_s")
               for c, v in _stat_cols(k, s[k]).items()},
            "F_over_ipopt": ratio}
    return md, flat


def _planners(rep: _Report) -> None:
    """Every planner, per experiment and variant."""
    t = Table("planners", "Every run, per experiment, planner and variant (median [min–max] "
              "over the feasible seeds)",
              ["exp", "planner", "encoding/init", "feasible", "F", "F without terminal",
               "F / ipopt", "F plain sum", "F_UAV_H", "F_UAV_E", "F_UAV_D", "F_UGV_E",
               "F_UGV_D", "goal dev. UGV / UAV (m)", "runtime s"])
    groups = {}
    for r in rep.rows:
        if r["group"] != DEFAULT_GROUP or not r["smooth"]:
            continue
        groups.setdefault((r["experiment"], r["planner"], r["encoding"], r["init"]), []).append(r)
    order = {"aiwpso": 0, "pso": 1, "apso": 2, "rrtstar": 3, "ipopt": 4}
    for key in sorted(groups, key=lambda k: (k[0], order.get(k[1], 9), k[2], k[3])):
        t.add(*_planner_row(key, groups[key], rep.ipopt_F(key[0])))
    t.note = ("\"F without terminal\" is F less the terminal penalties of Eq. (9) and (14) "
              "(10⁷ per metre of goal miss): what F would be if both vehicles arrived. "
              "\"F / ipopt\" is the median F over the F of `--planner ipopt` on the same "
              "experiment (the gradient-based ceiling; n/a where IPOPT's plan is infeasible)"
              + (f"; in --quick, IPOPT stops after {rep.budget.ipopt_max_iter} iterations, so "
                 "it is no ceiling and the ratio only shows the wiring." if rep.quick else "."))
    rep.table(t)


def _table6(rep: _Report) -> None:
    """Table 6 (and Sec. 5.2's Experiment 1): AIWPSO's objective beside the paper's."""
    if not rep.exps:
        return
    R = rep.R
    t6 = Table("table6", "Table 6 (and Sec. 5.2 for Experiment 1): AIWPSO's objective "
               "per experiment, ours beside the paper's",
               ["exp", "term", "paper", "ours: tracker/guided", "ratio", "ours: controls/random",
                "ratio", "ours: F plain sum (default)"])
    for e in rep.exps:
        for term in ("F",) + paper.TERMS5:
            p = paper.TABLE6[e][term]
            a = R.stat(term, experiment=e, variant=DEFAULT)
            b = R.stat(term, experiment=e, variant=PAPER_SETUP)
            ra = _ratio(a and a["median"], p)
            rb = _ratio(b and b["median"], p)
            plain = R.stat("F_plain_sum", experiment=e, variant=DEFAULT) if term == "F" else None
            t6.add([e, term, fmt_num(p), fmt_stat(a), _fmt_ratio(ra), fmt_stat(b),
                    _fmt_ratio(rb), fmt_stat(plain) if plain else ""],
                   {"experiment": e, "term": term, "paper": p, **_stat_cols("default", a),
                    "default_ratio": ra, **_stat_cols("paper_setup", b), "paper_setup_ratio": rb})
    t6.note = ("The paper's F is neither the β-weighted sum of its own sub-objectives "
               "nor their plain sum for Experiment 1 (docs/model.md §9), so its F "
               "ratio is not a like-for-like comparison; the sub-objectives are.")
    rep.table(t6)


def _experiment_claims(rep: _Report) -> None:
    """Sec. 5.2 per experiment: a feasible plan that reaches the goal, and its F."""
    R = rep.R
    for e in rep.exps:
        feas = R.select(experiment=e, variant=DEFAULT)
        c = Claim("5.2" if e == 1 else "5.2 (Table 6)",
                  f"AIWPSO plans a feasible cooperative trajectory for Experiment {e} that "
                  f"reaches the goal", "yes (Fig. 5, 10)")
        for v in (DEFAULT, PAPER_SETUP):
            rs = R.select(experiment=e, variant=v)
            dev = describe(max(r["goal_deviation_ugv_m"] or 0, r["goal_deviation_uav_m"] or 0) for r in rs)
            c.ours[VARIANT_LABEL[v]] = (f"{sum(r['feasible'] for r in rs)}/{len(rs)} feasible, "
                                        f"goal miss {fmt_stat(dev, 2)} m" if rs else "n/a")
        nf = sum(r["feasible"] for r in feas)
        c.verdict = _tally_verdict(nf, len(feas), "Supported: every seed feasible and on its goal.",
                                   f"Partly supported: {nf}/{len(feas)} seeds feasible.",
                                   "Not supported: no feasible run.")
        rep.claims.append(c)
        pF = paper.TABLE6[e]["F"]
        c = Claim("5.2", f"Experiment {e}'s F", fmt_num(pF))
        for v in (DEFAULT, PAPER_SETUP):
            c.ours[VARIANT_LABEL[v]] = fmt_stat(R.stat("F", experiment=e, variant=v))
        rr = _ratio(R.median("F", experiment=e), pF)
        c.ratio = _fmt_ratio(rr)
        c.verdict = ("Not comparable in absolute terms: the paper's map is not published "
                     "and its F is not the sum of its terms (docs/model.md §9); "
                     f"ours is {_fmt_ratio(rr)}× the paper's."
                     if rr is not None else "Not measured.")
        rep.claims.append(c)


def _table4(rep: _Report):
    """Table 4 onto the page; each variant's median and statistics per term and group."""
    R = rep.R
    t4 = Table("table4", "Table 4: Experiment 1's sub-objectives per weight group of "
               "Table 3, ours (tracker/guided; tracker/random in the CSV) beside the paper's",
               ["group", "term", "paper", "ours", "ratio"])
    med = {v: {} for v in VARIANTS[:2]}
    spread = {v: {} for v in VARIANTS[:2]}
    for g in range(1, 8):
        for i, term in enumerate(paper.TERMS5):
            p = paper.TABLE4[g][i]
            stats = {v: R.stat(term, variant=v, group=g) for v in VARIANTS[:2]}
            for v in VARIANTS[:2]:
                med[v].setdefault(term, {})[g] = stats[v] and stats[v]["median"]
                spread[v].setdefault(term, []).append(stats[v])
            a = stats[DEFAULT]
            ra = _ratio(a and a["median"], p)
            t4.add([g, term, fmt_num(p), fmt_stat(a), _fmt_ratio(ra)],
                   {"group": g, "term": term, "paper": p, **_stat_cols("default", a),
                    "default_ratio": ra, **_stat_cols("tracker_random", stats[VARIANTS[1]])})
    rep.table(t4)
    return med, spread


def _variation_factors(rep: _Report, med: dict) -> Dict[str, Optional[float]]:
    """Sec. 5.2's variation factors onto the page; the default's per term."""
    tf = Table("sensitivity_factors", "Sec. 5.2: variation factor (max / min over the "
               "seven groups) of each term's median", ["term", "paper", "ours: tracker/guided",
                                                      "ours: tracker/random"])
    facs = {}
    for term in paper.TERMS5:
        vals = {}
        for v in VARIANTS[:2]:
            xs = [x for x in med[v][term].values() if x is not None and x > 0]
            vals[v] = max(xs) / min(xs) if len(xs) >= 2 else None
        facs[term] = vals[DEFAULT]
        tf.add([term, f"{paper.SENSITIVITY_FACTORS[term]:.2f}", _fmt_ratio(vals[DEFAULT]),
                _fmt_ratio(vals[VARIANTS[1]])],
               {"term": term, "paper": paper.SENSITIVITY_FACTORS[term],
                "default": vals[DEFAULT], "tracker_random": vals[VARIANTS[1]]})
    rep.table(tf)
    return facs


def _weight_shift_claim(med: Dict[str, Dict[int, Optional[float]]]) -> Claim:
    """Table 4's trend: from Group 1 to 7 the lengths fall and the energies rise."""
    from scipy.stats import spearmanr
    c = Claim("5.2 (Table 4)", "Shifting weight from length to energy (Group 1 → 7) lowers "
              "F_UGV.D and F_UAV.D and raises F_UGV.E and F_UAV.E",
              "generally (Table 4)")
    rhos = {}
    for term in ("F_UGV_D", "F_UAV_D", "F_UGV_E", "F_UAV_E"):
        gs = [g for g in range(1, 8) if med[term].get(g) is not None]
        if len(gs) >= 3:
            rhos[term] = float(spearmanr(gs, [med[term][g] for g in gs])[0])
    c.ours[VARIANT_LABEL[DEFAULT]] = ", ".join(f"ρ({k}) {v:+.2f}" for k, v in rhos.items())
    right = [k for k, v in rhos.items() if (v < 0) == k.endswith("_D")]
    c.verdict = _tally_verdict(
        len(right), 4 if len(rhos) == 4 else 0,
        "Supported: Spearman's ρ of each term's median against the group has "
        "the claimed sign for all four terms.",
        f"Partly supported: the claimed sign holds for {', '.join(right)} only.",
        "Not supported: none of the four terms moves the claimed way.")
    return c


def _sensitivity(rep: _Report) -> None:
    """Table 4, the sensitivity study, with Sec. 5.2's two claims on it."""
    if "sensitivity" not in rep.sel:
        return
    med, spread = _table4(rep)
    facs = _variation_factors(rep, med)
    c = Claim("5.2 (Table 4)", "Energy and height terms are more sensitive to the weights "
              "than the length terms (variation factors 4.1-7.3 against 2.3)",
              "F_UAV_H 7.33, F_UAV_E 6.52, F_UGV_E 4.14 vs F_UGV_D 2.34, F_UAV_D 2.29")
    c.ours[VARIANT_LABEL[DEFAULT]] = ", ".join(f"{k} {_fmt_ratio(v)}" for k, v in facs.items())
    c.verdict = _sensitivity_verdict(facs, {k: _seed_spread(spread[DEFAULT][k]) for k in facs})
    rep.claims.append(c)
    rep.claims.append(_weight_shift_claim(med[DEFAULT]))
    rep.figure("Sec. 5.2, Table 4: sub-objectives per weight group", _fig_sensitivity,
               "sec52_table4_sensitivity.png")


def _pareto(rep: _Report) -> None:
    """Figure 9: the final swarm of Experiment 1, and whether it trades energy for length."""
    if "pareto" not in rep.sel:
        return
    tp = Table("pareto", "Figure 9: the final swarm of Experiment 1 (personal bests) in "
               "(F_UAV.E + F_UGV.E, F_UAV.D + F_UGV.D)",
               ["encoding/init", "seed", "particles", "non-dominated",
                "Spearman ρ (E, D) over the swarm", "p"])
    from scipy.stats import spearmanr
    rho_default = []
    for v in VARIANTS:
        for r in sorted(rep.R.select(variant=v), key=lambda r: r["seed"]):
            st = r["swarm_terms"]
            if not st:
                continue
            E, D = _energy_length(st)
            m = pareto_mask(np.c_[E, D])
            ok = np.isfinite(E) & np.isfinite(D)
            rho, p = (spearmanr(E[ok], D[ok]) if ok.sum() >= 3 else (np.nan, np.nan))
            rho, p = float(rho), float(p)
            if v == DEFAULT and math.isfinite(rho):
                rho_default.append((rho, p))
            tp.add([VARIANT_LABEL[v], r["seed"], len(E), int(m.sum()),
                    "n/a" if not math.isfinite(rho) else f"{rho:+.2f}",
                    "n/a" if not math.isfinite(p) else f"{p:.2g}"],
                   {"encoding": v[0], "init": v[1], "seed": r["seed"], "particles": len(E),
                    "front": int(m.sum()), "spearman_rho": rho, "p": p})
    tp.note = ("On a non-dominated front of two minimised objectives the relation is "
               "inverse by definition; whether the swarm trades energy against length is "
               "the sign of Spearman's ρ over all its particles.")
    rep.table(tp)
    c = Claim("5.2 (Fig. 9)", "The final swarm trades total energy against total length "
              "(an inverse relation)", "clear inverse relationship")
    c.ours[VARIANT_LABEL[DEFAULT]] = (
        "ρ over the swarm " + fmt_stat(describe(x for x, _ in rho_default), 2)
        if rho_default else "n/a")
    neg = sum(x < 0 and p < 0.05 for x, p in rho_default)
    pos = sum(x > 0 and p < 0.05 for x, p in rho_default)
    n = len(rho_default)
    c.verdict = _tally_verdict(
        neg, n,
        f"Supported: energy and length fall against each other (ρ < 0, p < 0.05) on all {n} seeds.",
        f"Partly supported: a significant inverse relation on {neg}/{n} seeds.",
        f"Not supported: across the swarm energy and length rise together (ρ > 0, p < 0.05) "
        f"on {pos}/{n} seeds; only the few non-dominated particles trade them." if pos else
        f"Not supported: no significant relation across the swarm on any of {n} seeds.")
    rep.claims.append(c)
    rep.figure("Figure 9: Pareto front of Experiment 1's final swarm (median-F seed per variant)",
               _fig_pareto, "fig9_pareto.png")


def _exp5(rep: _Report) -> None:
    """Sec. 5.3 (Experiment 5): AIWPSO against standard PSO."""
    if "exp5" not in rep.sel:
        return
    R = rep.R
    t5 = Table("exp5", "Sec. 5.3 (Experiment 5): AIWPSO against standard PSO on Experiment 1",
               ["encoding/init", "term", "AIWPSO", "PSO", "change", "paper", "Mann-Whitney p"])
    paper_pct = {"F": pct_change(paper.TABLE6[1]["F"], paper.EXP5["F"]),
                 "F_UGV_E": pct_change(paper.TABLE6[1]["F_UGV_E"], paper.EXP5["F_UGV_E"]),
                 "F_UAV_E": pct_change(paper.TABLE6[1]["F_UAV_E"], paper.EXP5["F_UAV_E"])}
    for v in VARIANTS:
        for term in ("F", "F_UGV_E", "F_UAV_E"):
            a = R.stat(term, variant=v)
            b = R.stat(term, planner="pso", variant=v)
            ch = pct_change(a and a["median"], b and b["median"])
            test, why = _compare(term, R.select(variant=v), R.select(planner="pso", variant=v),
                                 ("AIWPSO", "PSO"))
            t5.add([VARIANT_LABEL[v], term, fmt_stat(a), fmt_stat(b), _fmt_pct(ch),
                    _fmt_pct(paper_pct[term]), _p_cell(test, why)],
                   {"encoding": v[0], "init": v[1], "term": term, **_stat_cols("aiwpso", a),
                    **_stat_cols("pso", b), "change_pct": ch, "paper_pct": paper_pct[term],
                    "p": test and test["p"]})
    rep.table(t5)
    for term, words in (("F", "F"), ("F_UGV_E", "F_UGV.E"), ("F_UAV_E", "F_UAV.E")):
        rep.claims.append(_change_claim(R, "5.3", f"AIWPSO's {words} is below standard PSO's",
                                        term, paper_pct[term], ("aiwpso", "pso"),
                                        f"AIWPSO's {words} relative to PSO's (default)"))
    rep.figure("Sec. 5.3: convergence of AIWPSO and PSO on Experiment 1 (median and range over seeds)",
               _fig_convergence, "sec53_convergence.png")


def _exp6_table(rep: _Report) -> None:
    R = rep.R
    t6a = Table("exp6", "Sec. 5.4 (Experiment 6): cumulative heading change (Eq. 24) "
                "without and with PCHIP smoothing, Experiment 1",
                ["encoding/init", "quantity", "raw (no smoothing)", "smoothed", "change",
                 "paper raw → smoothed", "paper change", "smoothing outcomes"])
    for v in VARIANTS:
        raw_rows = R.select(variant=v, smooth=False)
        sm_rows = R.select(variant=v)
        outcomes = sorted({r["smoothing"] + (" (path)" if _path_smoothed(r) else "")
                           for r in sm_rows if r["smoothing"]})
        for key, words in (("heading_change_ugv_rad", "Δθ_UGV (rad)"),
                           ("heading_change_uav_rad", "ΔΨ_UAV (rad)")):
            a = describe(r[key] for r in Runs.judged(raw_rows))
            b = describe(r[key] for r in Runs.judged(sm_rows))
            ch = pct_change(b and b["median"], a and a["median"])
            pr, ps = paper.EXP6["raw"][key], paper.EXP6["smoothed"][key]
            t6a.add([VARIANT_LABEL[v], words, fmt_stat(a, 2), fmt_stat(b, 2), _fmt_pct(ch),
                     f"{pr:.2f} → {ps:.2f}", _fmt_pct(pct_change(ps, pr)), ", ".join(outcomes)],
                    {"encoding": v[0], "init": v[1], "quantity": key, **_stat_cols("raw", a),
                     **_stat_cols("smoothed", b), "change_pct": ch, "paper_raw": pr,
                     "paper_smoothed": ps})
    t6a.note = ("A smoothed plan the verifier rejects is not returned (README, Smoothing): "
                "outcome `fallback_raw` means the returned plan is the raw one, so its "
                "heading change cannot fall.")
    rep.table(t6a)


def _path_smoothed(row: dict) -> bool:
    """Whether the row's smoothing ran the tracker encoding's path method (not PCHIP)."""
    return row.get("smoothing_method") == "path"


def _smoothed_variants(R: Runs, path: bool) -> list:
    """The variants (default first) where some run returned a plan smoothed by PCHIP
    (path False) or by the tracker encoding's path method (path True)."""
    return [v for v in VARIANTS if any((r["smoothing"] or "").startswith("smoothed")
                                       and _path_smoothed(r) == path
                                       for r in R.select(variant=v))]


def _smoothing_claim(R: Runs, key: str, words: str, applied: Sequence,
                     path_variants: Sequence = ()) -> Claim:
    """Sec. 5.4's "PCHIP smoothing lowers" `key`. Smoothing is kept only when the verifier
    accepts it: the claim is judged on the first variant of `applied` (the variants where
    a PCHIP-smoothed plan was returned, default first); the tracker encoding's plans,
    smoothed by the path method (`path_variants`), are not PCHIP's."""
    pp = pct_change(paper.EXP6["smoothed"][key], paper.EXP6["raw"][key])
    c = Claim("5.4", f"PCHIP smoothing lowers {words}", _fmt_pct(pp))
    for v in (DEFAULT, PAPER_SETUP):
        ch = pct_change(R.median(key, variant=v), R.median(key, variant=v, smooth=False))
        # A variant whose every run returned the raw plan shows why it has no change.
        c.ours[VARIANT_LABEL[v]] = _fmt_pct(ch) + (
            "" if v in applied else " (path smoothing)" if v in path_variants
            else " (raw returned)")
    if not applied:
        outs = sorted({r["smoothing"] for r in R.select(variant=DEFAULT) if r["smoothing"]})
        c.verdict = ("Not testable: PCHIP smoothing returned the raw plan on every run of "
                     f"every variant it ran on (default: {', '.join(outs) or 'none'}); the "
                     "PCHIP curve through these plans breaks a limit the verifier checks.")
        return c
    v = applied[0]
    test, why = _compare(key, R.select(variant=v), R.select(variant=v, smooth=False),
                         ("the smoothed plan", "the raw plan"))
    ch = pct_change(R.median(key, variant=v), R.median(key, variant=v, smooth=False))
    c.ratio = _fmt_ratio(_ratio(ch, pp))
    c.verdict = _direction_verdict(f"{words} after smoothing ({VARIANT_LABEL[v]})", pp,
                                   ch, test, why)
    if v != DEFAULT and DEFAULT in path_variants:
        c.verdict += (" The default's plans are smoothed by the path method, not PCHIP, "
                      f"so the claim is judged on {VARIANT_LABEL[v]}.")
    elif v != DEFAULT:
        c.verdict += (" The default's smoothing returned the raw plan (fallback_raw), "
                      f"so the claim is judged on {VARIANT_LABEL[v]}.")
    return c


def _exp6(rep: _Report) -> None:
    """Sec. 5.4 (Experiment 6): the PCHIP ablation."""
    if "exp6" not in rep.sel:
        return
    R = rep.R
    _exp6_table(rep)
    applied, by_path = _smoothed_variants(R, path=False), _smoothed_variants(R, path=True)
    for key, words in (("heading_change_ugv_rad", "Δθ_UGV"), ("heading_change_uav_rad", "ΔΨ_UAV")):
        rep.claims.append(_smoothing_claim(R, key, words, applied, by_path))
    if rep.figures:
        # The variant where smoothing changed something, for a figure that can show it.
        shown = applied[0] if applied else DEFAULT
        rep.figs += _figs_pair(R, R.representative(variant=shown, smooth=False), "raw",
                               rep.figdir, "fig12_13_pchip",
                               "Figures 12-13: smoothed against raw plan, Experiment 1")


def _exp7_table(rep: _Report) -> None:
    R = rep.R
    t7 = Table("exp7", "Sec. 5.5 (Experiment 7): APSO against AIWPSO on Experiment 1",
               ["encoding/init", "quantity", "APSO", "AIWPSO", "AIWPSO vs APSO", "paper APSO",
                "paper AIWPSO vs APSO"])
    keys = ("goal_deviation_ugv_m", "goal_deviation_uav_m", "F_UGV_D", "F_UAV_D", "F_UGV_E",
            "F_UAV_E", "heading_change_ugv_rad", "heading_change_uav_rad", "F")
    for v in VARIANTS:
        for key in keys:
            a = R.stat(key, planner="apso", variant=v)
            b = R.stat(key, variant=v)
            ch = pct_change(b and b["median"], a and a["median"])
            dm = None
            # Both on their goals within a millimetre: a percentage of a few tenths of
            # a millimetre is noise, so the change is the difference in metres.
            if key.startswith("goal_deviation") and a and b and \
                    max(abs(a["median"]), abs(b["median"])) < 1e-3:
                ch, dm = None, b["median"] - a["median"]
            pa, pb = paper.EXP7.get(key), _paper_aiwpso(key)
            pch = pct_change(pb, pa) if pa is not None and pb is not None else None
            t7.add([VARIANT_LABEL[v], key, fmt_stat(a, 2), fmt_stat(b, 2),
                    _fmt_pct(ch) if dm is None else f"{dm:+.3g} m",
                    fmt_num(pa, 2) if pa is not None else "-", _fmt_pct(pch)],
                   {"encoding": v[0], "init": v[1], "quantity": key, **_stat_cols("apso", a),
                    **_stat_cols("aiwpso", b), "change_pct": ch, "change_m": dm,
                    "paper_apso": pa, "paper_change_pct": pch})
    rep.table(t7)


def _exp7(rep: _Report) -> None:
    """Sec. 5.5 (Experiment 7): APSO against AIWPSO."""
    if "exp7" not in rep.sel:
        return
    R = rep.R
    _exp7_table(rep)
    c = Claim("5.5", "APSO misses the goal (UGV / UAV), AIWPSO does not",
              "19.38 m / 10.61 m")
    for v in (DEFAULT, PAPER_SETUP):
        c.ours[VARIANT_LABEL[v]] = (
            f"{fmt_stat(R.stat('goal_deviation_ugv_m', planner='apso', variant=v), 2)} / "
            f"{fmt_stat(R.stat('goal_deviation_uav_m', planner='apso', variant=v), 2)} m")
    devs = {v: R.median("goal_deviation_ugv_m", planner="apso", variant=v)
            for v in (DEFAULT, PAPER_SETUP)}
    # No ratio: a miss of ours over the paper's miss says nothing about the claim.
    c.verdict = _goal_miss_verdict(devs, {v: _goal_miss(R, v) for v in devs})
    rep.claims.append(c)
    for key, words in (("F_UGV_D", "F_UGV.D"), ("F_UAV_D", "F_UAV.D"), ("F_UGV_E", "F_UGV.E"),
                       ("F_UAV_E", "F_UAV.E"), ("heading_change_uav_rad", "ΔΨ_UAV")):
        rep.claims.append(_change_claim(R, "5.5", f"AIWPSO's {words} is below APSO's", key,
                                        pct_change(_paper_aiwpso(key), paper.EXP7[key]),
                                        ("aiwpso", "apso"),
                                        f"AIWPSO's {words} relative to APSO's (default)"))
    if rep.figures:
        rep.figs += _figs_pair(R, R.representative(planner="apso"), "apso", rep.figdir,
                               "fig14_apso", "Figure 14: APSO against AIWPSO, Experiment 1")


def _rrtstar(rep: _Report) -> None:
    """Sec. 5.5: RRT* against AIWPSO."""
    if "rrtstar" not in rep.sel:
        return
    R = rep.R
    tr = Table("rrtstar", "Sec. 5.5: RRT* against AIWPSO on Experiment 1",
               ["quantity", "RRT*", "AIWPSO (default)", "RRT* vs AIWPSO", "paper RRT*",
                "paper RRT* vs AIWPSO"])
    for key in ("F", "F_UGV_D", "F_UAV_H", "F_UAV_D", "F_UGV_E", "F_UAV_E"):
        a = R.stat(key, planner="rrtstar", variant=None)
        b = R.stat(key)
        ch = pct_change(a and a["median"], b and b["median"])
        pa = paper.RRTSTAR.get(key)
        pch = pct_change(pa, paper.TABLE6[1][key]) if pa is not None else None
        tr.add([key, fmt_stat(a), fmt_stat(b), _fmt_pct(ch),
                fmt_num(pa) if pa is not None else "-", _fmt_pct(pch)],
               {"quantity": key, **_stat_cols("rrtstar", a), **_stat_cols("aiwpso", b),
                "change_pct": ch, "paper_rrtstar": pa, "paper_change_pct": pch})
    rep.table(tr)
    for key, words in (("F_UGV_D", "F_UGV.D"), ("F_UAV_H", "F_UAV.H"), ("F_UAV_D", "F_UAV.D")):
        pp = pct_change(paper.RRTSTAR[key], paper.TABLE6[1][key])
        rep.claims.append(_change_claim(R, "5.5", f"RRT*'s {words} relative to AIWPSO's", key, pp,
                                        ("rrtstar", "aiwpso"), f"RRT*'s {words} relative to AIWPSO's",
                                        variants=(DEFAULT,)))
    if rep.figures:
        rep.figs += _figs_pair(R, R.representative(planner="rrtstar", variant=None), "rrtstar",
                               rep.figdir, "fig15_rrtstar", "Figure 15: RRT* against AIWPSO, Experiment 1")


def _ceiling(rep: _Report) -> None:
    """AIWPSO against IPOPT's plan of Experiment 1 (not a claim of the paper's)."""
    if not rep.ceiling:
        return
    c = Claim("-", "AIWPSO's F against the gradient-based ceiling (`--planner ipopt`), "
              "Experiment 1", "not in the paper")
    for v in (DEFAULT, PAPER_SETUP):
        c.ours[VARIANT_LABEL[v]] = _fmt_ratio(_ratio(rep.R.median("F", variant=v), rep.ipopt_F(1)))
    c.verdict = ("Wiring only: IPOPT was capped for --quick." if rep.quick else
                 "Not measured: IPOPT's plan of Experiment 1 is infeasible, so it is no "
                 "ceiling." if rep.ipopt_F(1) is None else
                 "Measured: the ratio says how far the swarm is from a local optimum of the NLP.")
    rep.claims.append(c)


def _run_figures(rep: _Report) -> None:
    """The figures of Sec. 5.2 (Experiment 1, 2-4) and 5.3 (PSO) from representative runs,
    and every planner's terms over AIWPSO's."""
    if not rep.figures:
        return
    R, exps = rep.R, rep.exps
    if exps:
        run = R.representative()
        if run is not None:
            rep.figs += _figs_run(run, rep.figdir, "fig5_8_exp1",
                                  "Figures 5-8: Experiment 1, AIWPSO (median-F seed, tracker/guided)")
        for e in exps[1:] if exps[0] == 1 else exps:
            run = R.representative(experiment=e)
            if run is not None:
                rep.figs += _figs_run(run, rep.figdir, f"fig10_exp{e}",
                                      f"Figure 10: Experiment {e}, AIWPSO", names=("terrain3d", "topview"))
        rep.figure("Sec. 5.2, Table 6: our terms over the paper's, per experiment", _fig_table6,
                   "sec52_table6_ratios.png")
    if "exp5" in rep.sel:
        rep.figs += _figs_pair(R, R.representative(planner="pso"), "pso", rep.figdir, "fig11_pso",
                               "Figure 11: standard PSO against AIWPSO, Experiment 1")
    if rep.sel & {"exp7", "rrtstar", "exp5"}:
        rep.figure("Sec. 5.3-5.5: every planner's terms over AIWPSO's, ours beside the paper's",
                   _fig_baselines, "sec55_baselines.png")


# What report.md is made of, in its order: each builder adds its tables, claims and figures
# to the _Report (and leaves out what the selection has no runs for).
_SECTIONS = (_planners, _table6, _experiment_claims, _sensitivity, _pareto, _exp5, _exp6, _exp7,
             _rrtstar, _ceiling, _run_figures)


def _summary_table(rep: _Report) -> str:
    """The table of every claim, our measurement and the verdict's word(s)."""
    labels = [VARIANT_LABEL[DEFAULT], VARIANT_LABEL[PAPER_SETUP]]
    ts = Table("summary", "Summary: the paper's claims and our measurement",
               ["", "sec.", "claim", "paper", f"ours: {labels[0]} (default)",
                f"ours: {labels[1]} (paper's setup)", "verdict"])
    for k, c in enumerate(rep.claims, 1):
        ts.add([str(k), c.section, c.claim, c.paper_value, c.ours.get(labels[0], "-"),
                c.ours.get(labels[1], "-"), _short_verdict(c.verdict)],
               {"section": c.section, "claim": c.claim, "paper": c.paper_value,
                "ours_default": c.ours.get(labels[0]), "ours_paper_setup": c.ours.get(labels[1]),
                "ratio": c.ratio, "verdict": c.verdict})
    # The table holds a word per verdict; the sentences, numbered as its rows, follow it.
    ts.note = "\n".join(f"{k}. {c.verdict}" for k, c in enumerate(rep.claims, 1))
    return ts.write(rep.out)


def _head(rep: _Report) -> List[str]:
    """The title, the run's budget and why absolute values differ from the paper's."""
    budget = rep.budget
    return [
        "# agplan reproduce: the paper's Section 5 on agplan's built-in world", "",
        f"Seeds: {', '.join(map(str, rep.seeds))} ({len(rep.seeds)}); swarm budget "
        f"{budget.particles} particles × {budget.iterations} iterations"
        + (" (--quick: far below the paper's 600 × 1000; the numbers show the pipeline, not "
           "the method)" if rep.quick else " (the paper's Table 2)")
        + f"; IPOPT at most {budget.ipopt_max_iter} iterations; parts: {', '.join(rep.selection)}."
        + (f" Wall time {rep.wall_s:.0f} s." if rep.wall_s is not None else ""), "",
        "**Why absolute values differ from the paper's.** The paper's map is not published: "
        "agplan's built-in world is a deterministic generator with the features the paper "
        "describes, so every absolute F and sub-objective belongs to a different map. The "
        "paper's F is not the β-weighted sum of its own sub-objectives (for Experiment 1 that "
        "sum is 42,805, the plain sum 152,212), and its F_UGV.D of 50,988 is below what any "
        "UGV path of Experiment 1 can reach at 45 m/s and Δt = 0.2 s (about 64,000): its map "
        f"scale or its sum differs ({_model_doc(rep.out)} §9, and the readings "
        "agplan makes in §3-§5 there). Compare planners with each other on the same world and "
        "with the paper by ratios between planners; the verdicts below judge directions and "
        "relative sizes, never absolute values.", "",
        "**Variants.** Every PSO-family run is made four ways: agplan's default (tracker "
        "encoding, guided initialisation), the paper's setup (per-step `--encoding controls`, "
        "uniform random initialisation) and the two mixed (`tracker/random`, "
        "`controls/guided`); the summary shows the first two side by side, the tables all. "
        "Medians and ranges are over the feasible seeds (over all seeds where none is).", "",
    ]


def _left_out(failed: Sequence, skipped: Optional[Dict[str, str]]) -> List[str]:
    """The planners this build lacks and the jobs that failed, if any."""
    if not (failed or skipped):
        return []
    lines = ["## Not in this report", ""]
    lines += [f"- planner `{n}` skipped: {why}" for n, why in sorted((skipped or {}).items())]
    lines += [f"- job `{n}` failed: {err.splitlines()[0] if err else ''}" for n, err in failed]
    if failed:
        lines += ["", f"{len(failed)} job(s) failed; the same command plans them again."]
    return lines + [""]


def build_report(rows: List[dict], out: Path, *, seeds: Sequence[int], budget, selection,
                 quick: bool, wall_s: Optional[float] = None, figures: bool = True,
                 failed: Sequence = (), skipped: Optional[Dict[str, str]] = None) -> Path:
    """Write out/report.md, out/*.csv and out/figures/*.png from the rows; return the
    report's path. `failed` (job name, error) and `skipped` (planner: why) are listed."""
    out.mkdir(parents=True, exist_ok=True)
    rep = _Report(rows, out, seeds=seeds, budget=budget, selection=selection, quick=quick,
                  wall_s=wall_s, figures=figures)
    rep.figdir.mkdir(exist_ok=True)
    for section in _SECTIONS:
        section(rep)
    summary = _summary_table(rep)
    # runs.csv: every job, flat
    flat = [k for k in rows[0] if k not in ("history", "swarm_terms")] if rows else []
    _write_csv(out / "runs.csv", flat, [[r[k] for k in flat] for r in rows])
    body = _head(rep) + _left_out(failed, skipped) + ["## Summary", "", summary, ""]
    body += ["## Tables", ""] + [s + "\n" for s in rep.sections]
    if rep.figs:
        body += ["## Figures", ""]
        for title, path in rep.figs:
            if path is not None:
                rel = path.relative_to(out)
                body += [f"**{title}**", "", f"![{title}]({rel.as_posix()})", ""]
    report = out / "report.md"
    report.write_text("\n".join(body) + "\n")
    return report


# ----------------------------------------------------------------------- figures

def _energy_length(st: dict):
    E = np.asarray(st["F_UAV_E"], dtype=float) + np.asarray(st["F_UGV_E"], dtype=float)
    D = np.asarray(st["F_UAV_D"], dtype=float) + np.asarray(st["F_UGV_D"], dtype=float)
    return E, D


def _figs_run(row: dict, figdir: Path, prefix: str, title: str,
              names=("terrain3d", "topview", "speed", "acceleration", "distance")) -> List[tuple]:
    """The run figures of `row` (agplan plot's), copied into figdir under `prefix`."""
    from ..report.plots import plot_run
    d = Path(row["dir"])
    if not all((d / f"{n}.png").is_file() for n in names):
        plot_run(d, html=False)
    out = []
    for n in names:
        dst = figdir / f"{prefix}_{n}.png"
        shutil.copyfile(d / f"{n}.png", dst)
        out.append((f"{title}: {n} (seed {row['seed']})", dst))
    return out


def _figs_pair(R: Runs, other: Optional[dict], label: str, figdir: Path, prefix: str,
               title: str) -> List[tuple]:
    """Figures (a) 3-D of `other` and (b) the top view of `other` over AIWPSO's run of
    the same variant and seed."""
    if other is None:
        return []
    from ..report.plots import plot_comparison
    variant = (other["encoding"], other["init"]) if other["encoding"] != "-" else DEFAULT
    base = [r for r in R.select(variant=variant) if r["seed"] == other["seed"]] or \
        [R.representative(variant=variant)]
    out = _figs_run(other, figdir, prefix, title, names=("terrain3d",))
    if base and base[0] is not None:
        b = base[0]
        vlab = "" if other["encoding"] == "-" else f" ({other['encoding']}/{other['init']})"
        path = plot_comparison([b["dir"], other["dir"]],
                               [f"AIWPSO{vlab}, smoothed" if label == "raw" else f"AIWPSO{vlab}",
                                PLANNER_LABEL[label] + ("" if label == "raw" else vlab)],
                               figdir / f"{prefix}_topview.png",
                               title=f"{title} (seed {other['seed']})")
        out.append((f"{title}: top view", path))
    return out


def _fig_pareto(R: Runs, path: Path) -> Optional[Path]:
    """The final swarm of each variant's median-F run of Experiment 1."""
    reps = [(v, R.representative(variant=v)) for v in VARIANTS]
    reps = [(v, r) for v, r in reps if r is not None and r["swarm_terms"]]
    if not reps:
        return None
    from ..report.plots_reproduce import plot_fronts
    panels = []
    for v, r in reps:
        E, D = _energy_length(r["swarm_terms"])
        panels.append((f"{VARIANT_LABEL[v]}, seed {r['seed']}", E, D, pareto_mask(np.c_[E, D])))
    return plot_fronts(panels, path, xlabel="F_UAV.E + F_UGV.E", ylabel="F_UAV.D + F_UGV.D",
                       title="Final swarm of Experiment 1 (personal bests), AIWPSO")


def _fig_convergence(R: Runs, path: Path) -> Optional[Path]:
    """AIWPSO's and PSO's best F per iteration over the seeds, default and paper's setup."""
    panels = []
    for v in (DEFAULT, PAPER_SETUP):
        series = []
        for planner, colour in (("aiwpso", "C0"), ("pso", "C1")):
            hs = [r["history"] for r in R.select(planner=planner, variant=v) if r["history"]]
            n = min((len(h) for h in hs), default=0)
            if n:
                H = np.array([h[:n] for h in hs], dtype=float)
                series.append((f"{planner.upper()} ({len(H)} seeds)", colour, H))
        panels.append((VARIANT_LABEL[v], series))
    if not any(series for _, series in panels):
        return None
    from ..report.plots_reproduce import plot_bands
    return plot_bands(panels, path, xlabel="iteration",
                      ylabel="best F so far (optimiser's measure)",
                      title="Experiment 1: AIWPSO against standard PSO")


def _fig_sensitivity(R: Runs, path: Path) -> Path:
    """Table 4's terms per weight group: the paper's, and ours over the seeds."""
    from ..report.plots_reproduce import plot_by_group
    g = np.arange(1, 8)
    panels = []
    for i, term in enumerate(paper.TERMS5):
        series = []
        for v, colour in ((DEFAULT, "C0"), (VARIANTS[1], "C2")):
            st = [R.stat(term, variant=v, group=int(k)) for k in g]
            if not any(st):
                continue
            med = np.array([s["median"] if s else np.nan for s in st])
            lo = np.array([s["min"] if s else np.nan for s in st])
            hi = np.array([s["max"] if s else np.nan for s in st])
            series.append((f"ours {VARIANT_LABEL[v]}", colour, med, lo, hi))
        panels.append((term, [paper.TABLE4[k][i] for k in g], series))
    return plot_by_group(g, panels, path, xlabel="weight group (Table 3)",
                         title="Sensitivity (Table 4): median and range over seeds")


def _fig_table6(R: Runs, path: Path) -> Path:
    """Table 6: our median terms over the paper's, per experiment."""
    from ..report.plots_reproduce import plot_ratio_bars
    terms = ("F",) + paper.TERMS5
    bars = [(f"Experiment {e}", [(R.median(t, experiment=e) or np.nan) / paper.TABLE6[e][t]
                                 for t in terms]) for e in R.experiments()]
    return plot_ratio_bars(terms, bars, path, ylabel="ours (median, tracker/guided) / paper",
                           title="Table 6: our values over the paper's (different maps: ratios, "
                                 "not matches)")


def _fig_baselines(R: Runs, path: Path) -> Optional[Path]:
    """Each compared planner's terms over AIWPSO's, ours beside the paper's."""
    keys = ("F_UGV_D", "F_UAV_D", "F_UGV_E", "F_UAV_E", "F_UAV_H")
    paper_vals = {"pso": {"F_UGV_E": paper.EXP5["F_UGV_E"], "F_UAV_E": paper.EXP5["F_UAV_E"]},
                  "apso": {k: paper.EXP7[k] for k in keys if k in paper.EXP7},
                  "rrtstar": dict(paper.RRTSTAR)}
    present = [p for p in ("pso", "apso", "rrtstar")
               if R.select(planner=p, variant=None if p == "rrtstar" else DEFAULT)]
    if not present:
        return None
    from ..report.plots_reproduce import plot_paired_bars
    panels = []
    for planner in present:
        variant = None if planner == "rrtstar" else DEFAULT
        ours = [(R.median(k, planner=planner, variant=variant) or np.nan) / (R.median(k) or np.nan)
                for k in keys]
        base = {**paper.TABLE6[1], "F_UAV_D": paper.EXP7_AIWPSO_F_UAV_D if planner == "apso"
                else paper.TABLE6[1]["F_UAV_D"]}
        theirs = [paper_vals[planner].get(k, np.nan) / base[k] for k in keys]
        panels.append((f"{PLANNER_LABEL[planner]} / AIWPSO", ours, theirs))
    return plot_paired_bars(keys, panels, path, labels=("ours (tracker/guided)", "paper"),
                            ylabel="term over AIWPSO's (Experiment 1)")
