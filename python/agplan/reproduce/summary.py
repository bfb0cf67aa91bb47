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
from typing import Dict, List, Optional, Sequence

import numpy as np

from . import paper
from .jobs import DEFAULT_GROUP, VARIANTS, Job, read_result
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


def _path_smoothed(row: dict) -> bool:
    """Whether the row's smoothing ran the tracker encoding's path method (not PCHIP)."""
    return row.get("smoothing_method") == "path"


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


def build_report(rows: List[dict], out: Path, *, seeds: Sequence[int], budget, selection,
                 quick: bool, wall_s: Optional[float] = None, figures: bool = True,
                 failed: Sequence = (), skipped: Optional[Dict[str, str]] = None) -> Path:
    """Write out/report.md, out/*.csv and out/figures/*.png from the rows; return the
    report's path. `failed` (job name, error) and `skipped` (planner: why) are listed."""
    out.mkdir(parents=True, exist_ok=True)
    figdir = out / "figures"
    figdir.mkdir(exist_ok=True)
    R = Runs(rows)
    K = len(seeds)
    sections: List[str] = []
    claims: List[Claim] = []
    figs: List[tuple] = []
    ceiling = {e: (R.select(experiment=e, planner="ipopt", variant=None, ) or [None])[0]
               for e in (1, 2, 3, 4)}
    ceiling = {e: r for e, r in ceiling.items() if r is not None}

    def ipopt_F(e):
        # An infeasible IPOPT plan is no ceiling: its F holds constraint penalties.
        r = ceiling.get(e)
        return None if r is None or not r["feasible"] else r["F"]

    sel = set(selection)
    # ---- every planner, per experiment
    t = Table("planners", "Every run, per experiment, planner and variant (median [min–max] "
              "over the feasible seeds)",
              ["exp", "planner", "encoding/init", "feasible", "F", "F without terminal",
               "F / ipopt", "F plain sum", "F_UAV_H", "F_UAV_E", "F_UAV_D", "F_UGV_E",
               "F_UGV_D", "goal dev. UGV / UAV (m)", "runtime s"])
    groups = {}
    for r in rows:
        if r["group"] != DEFAULT_GROUP or not r["smooth"]:
            continue
        groups.setdefault((r["experiment"], r["planner"], r["encoding"], r["init"]), []).append(r)
    order = {"aiwpso": 0, "pso": 1, "apso": 2, "rrtstar": 3, "ipopt": 4}
    for key in sorted(groups, key=lambda k: (k[0], order.get(k[1], 9), k[2], k[3])):
        rs = groups[key]
        ok = Runs.judged(rs)
        s = {k: describe(r[k] for r in ok) for k in TERMS + METRICS + ("F_no_terminal",)}
        s["runtime_s"] = describe(r["runtime_s"] for r in rs)
        ratio = _ratio(s["F"]["median"] if s["F"] else None, ipopt_F(key[0]))
        var = "-" if key[2] == "-" else f"{key[2]}/{key[3]}"
        t.add([key[0], key[1], var, f"{sum(r['feasible'] for r in rs)}/{len(rs)}",
               fmt_stat(s["F"]), fmt_stat(s["F_no_terminal"]), _fmt_ratio(ratio),
               fmt_stat(s["F_plain_sum"]), fmt_stat(s["F_UAV_H"]), fmt_stat(s["F_UAV_E"]),
               fmt_stat(s["F_UAV_D"]), fmt_stat(s["F_UGV_E"]), fmt_stat(s["F_UGV_D"]),
               f"{fmt_stat(s['goal_deviation_ugv_m'], 2)} / {fmt_stat(s['goal_deviation_uav_m'], 2)}",
               fmt_stat(s["runtime_s"])],
              {"experiment": key[0], "planner": key[1], "encoding": key[2], "init": key[3],
               "runs": len(rs), "feasible": sum(r["feasible"] for r in rs),
               **{c: v for k in ("F", "F_no_terminal", "F_plain_sum", "F_UAV_H", "F_UAV_E",
                                 "F_UAV_D", "F_UGV_E", "F_UGV_D", "goal_deviation_ugv_m",
                                 "goal_deviation_uav_m", "runtime_s")
                  for c, v in _stat_cols(k, s[k]).items()},
               "F_over_ipopt": ratio})
    t.note = ("\"F without terminal\" is F less the terminal penalties of Eq. (9) and (14) "
              "(10⁷ per metre of goal miss): what F would be if both vehicles arrived. "
              "\"F / ipopt\" is the median F over the F of `--planner ipopt` on the same "
              "experiment (the gradient-based ceiling; n/a where IPOPT's plan is infeasible)"
              + (f"; in --quick, IPOPT stops after {budget.ipopt_max_iter} iterations, so "
                 "it is no ceiling and the ratio only shows the wiring." if quick else "."))
    sections.append(t.write(out))

    # ---- Table 6 (and Sec. 5.2's Experiment 1)
    exps = [e for e in (1, 2, 3, 4) if R.select(experiment=e)]
    if exps:
        t6 = Table("table6", "Table 6 (and Sec. 5.2 for Experiment 1): AIWPSO's objective "
                   "per experiment, ours beside the paper's",
                   ["exp", "term", "paper", "ours: tracker/guided", "ratio", "ours: controls/random",
                    "ratio", "ours: F plain sum (default)"])
        for e in exps:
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
        sections.append(t6.write(out))
        for e in exps:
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
            c.verdict = ("Supported: every seed feasible and on its goal." if feas and nf == len(feas)
                         else f"Partly supported: {nf}/{len(feas)} seeds feasible." if nf
                         else "Not supported: no feasible run." if feas else "Not measured.")
            claims.append(c)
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
            claims.append(c)

    # ---- Table 4: the sensitivity study
    if "sensitivity" in sel:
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
        sections.append(t4.write(out))
        # The variation factors of Sec. 5.2 and its two qualitative claims.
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
        sections.append(tf.write(out))
        c = Claim("5.2 (Table 4)", "Energy and height terms are more sensitive to the weights "
                  "than the length terms (variation factors 4.1-7.3 against 2.3)",
                  "F_UAV_H 7.33, F_UAV_E 6.52, F_UGV_E 4.14 vs F_UGV_D 2.34, F_UAV_D 2.29")
        c.ours[VARIANT_LABEL[DEFAULT]] = ", ".join(f"{k} {_fmt_ratio(v)}" for k, v in facs.items())
        c.verdict = _sensitivity_verdict(facs, {k: _seed_spread(spread[DEFAULT][k]) for k in facs})
        claims.append(c)
        c = Claim("5.2 (Table 4)", "Shifting weight from length to energy (Group 1 → 7) lowers "
                  "F_UGV.D and F_UAV.D and raises F_UGV.E and F_UAV.E",
                  "generally (Table 4)")
        from scipy.stats import spearmanr
        rhos = {}
        for term in ("F_UGV_D", "F_UAV_D", "F_UGV_E", "F_UAV_E"):
            gs = [g for g in range(1, 8) if med[DEFAULT][term].get(g) is not None]
            if len(gs) >= 3:
                rhos[term] = float(spearmanr(gs, [med[DEFAULT][term][g] for g in gs])[0])
        c.ours[VARIANT_LABEL[DEFAULT]] = ", ".join(f"ρ({k}) {v:+.2f}" for k, v in rhos.items())
        if len(rhos) == 4:
            right = [k for k, v in rhos.items() if (v < 0) == k.endswith("_D")]
            c.verdict = ("Supported: Spearman's ρ of each term's median against the group has "
                         "the claimed sign for all four terms." if len(right) == 4 else
                         f"Partly supported: the claimed sign holds for {', '.join(right)} only."
                         if right else "Not supported: none of the four terms moves the claimed way.")
        else:
            c.verdict = "Not measured."
        claims.append(c)
        if figures:
            figs.append(("Sec. 5.2, Table 4: sub-objectives per weight group",
                         _fig_sensitivity(R, figdir / "sec52_table4_sensitivity.png")))

    # ---- Figure 9: the Pareto front of the final swarm
    if "pareto" in sel:
        tp = Table("pareto", "Figure 9: the final swarm of Experiment 1 (personal bests) in "
                   "(F_UAV.E + F_UGV.E, F_UAV.D + F_UGV.D)",
                   ["encoding/init", "seed", "particles", "non-dominated",
                    "Spearman ρ (E, D) over the swarm", "p"])
        from scipy.stats import spearmanr
        rho_default = []
        for v in VARIANTS:
            for r in sorted(R.select(variant=v), key=lambda r: r["seed"]):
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
        sections.append(tp.write(out))
        c = Claim("5.2 (Fig. 9)", "The final swarm trades total energy against total length "
                  "(an inverse relation)", "clear inverse relationship")
        c.ours[VARIANT_LABEL[DEFAULT]] = (
            "ρ over the swarm " + fmt_stat(describe(x for x, _ in rho_default), 2)
            if rho_default else "n/a")
        if rho_default:
            neg = sum(x < 0 and p < 0.05 for x, p in rho_default)
            pos = sum(x > 0 and p < 0.05 for x, p in rho_default)
            n = len(rho_default)
            c.verdict = (
                f"Supported: energy and length fall against each other (ρ < 0, p < 0.05) on all {n} seeds."
                if neg == n else
                f"Partly supported: a significant inverse relation on {neg}/{n} seeds." if neg else
                f"Not supported: across the swarm energy and length rise together (ρ > 0, p < 0.05) "
                f"on {pos}/{n} seeds; only the few non-dominated particles trade them." if pos else
                f"Not supported: no significant relation across the swarm on any of {n} seeds.")
        else:
            c.verdict = "Not measured."
        claims.append(c)
        if figures:
            figs.append(("Figure 9: Pareto front of Experiment 1's final swarm (median-F seed per variant)",
                         _fig_pareto(R, figdir / "fig9_pareto.png")))

    # ---- Sec. 5.3: AIWPSO against standard PSO (Experiment 5)
    if "exp5" in sel:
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
        sections.append(t5.write(out))
        for term, words in (("F", "F"), ("F_UGV_E", "F_UGV.E"), ("F_UAV_E", "F_UAV.E")):
            c = Claim("5.3", f"AIWPSO's {words} is below standard PSO's", _fmt_pct(paper_pct[term]))
            res = {}
            for v in (DEFAULT, PAPER_SETUP):
                ch = pct_change(R.median(term, variant=v), R.median(term, planner="pso", variant=v))
                res[v] = ch
                c.ours[VARIANT_LABEL[v]] = _fmt_pct(ch)
            test, why = _compare(term, R.select(variant=DEFAULT),
                                 R.select(planner="pso", variant=DEFAULT), ("AIWPSO", "PSO"))
            c.ratio = _fmt_ratio(_ratio(res[DEFAULT], paper_pct[term]))
            c.verdict = _direction_verdict(f"AIWPSO's {words} relative to PSO's (default)",
                                           paper_pct[term], res[DEFAULT], test, why)
            claims.append(c)
        if figures:
            figs.append(("Sec. 5.3: convergence of AIWPSO and PSO on Experiment 1 (median and range over seeds)",
                         _fig_convergence(R, figdir / "sec53_convergence.png")))

    # ---- Sec. 5.4: PCHIP ablation (Experiment 6)
    if "exp6" in sel:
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
        sections.append(t6a.write(out))
        for key, words in (("heading_change_ugv_rad", "Δθ_UGV"), ("heading_change_uav_rad", "ΔΨ_UAV")):
            pp = pct_change(paper.EXP6["smoothed"][key], paper.EXP6["raw"][key])
            c = Claim("5.4", f"PCHIP smoothing lowers {words}", _fmt_pct(pp))
            res = {}
            # Smoothing is kept only when the verifier accepts it: judge the claim on the
            # first variant (default first) where a PCHIP-smoothed plan was returned (the
            # tracker encoding's plans get the path smoothing instead, README "Smoothing").
            applied = [v for v in VARIANTS if any(
                (r["smoothing"] or "").startswith("smoothed") and not _path_smoothed(r)
                for r in R.select(variant=v))]
            path_variants = [v for v in VARIANTS if any(
                (r["smoothing"] or "").startswith("smoothed") and _path_smoothed(r)
                for r in R.select(variant=v))]
            for v in (DEFAULT, PAPER_SETUP):
                res[v] = pct_change(R.median(key, variant=v), R.median(key, variant=v, smooth=False))
                # A variant whose every run returned the raw plan shows why it has no change.
                c.ours[VARIANT_LABEL[v]] = _fmt_pct(res[v]) + (
                    "" if v in applied else " (path smoothing)" if v in path_variants
                    else " (raw returned)")
            if not applied:
                outs = sorted({r["smoothing"] for r in R.select(variant=DEFAULT) if r["smoothing"]})
                c.verdict = ("Not testable: PCHIP smoothing returned the raw plan on every run of "
                             f"every variant it ran on (default: {', '.join(outs) or 'none'}); the "
                             "PCHIP curve through these plans breaks a limit the verifier checks.")
            else:
                v = applied[0]
                test, why = _compare(key, R.select(variant=v), R.select(variant=v, smooth=False),
                                     ("the smoothed plan", "the raw plan"))
                ch = pct_change(R.median(key, variant=v), R.median(key, variant=v, smooth=False))
                c.ratio = _fmt_ratio(_ratio(ch, pp))
                c.verdict = _direction_verdict(f"{words} after smoothing ({VARIANT_LABEL[v]})", pp,
                                               ch, test, why)
                if v != DEFAULT and DEFAULT in path_variants:
                    c.verdict += (" The default's plans are smoothed by the path method, not "
                                  f"PCHIP, so the claim is judged on {VARIANT_LABEL[v]}.")
                elif v != DEFAULT:
                    c.verdict += (" The default's smoothing returned the raw plan (fallback_raw), "
                                  f"so the claim is judged on {VARIANT_LABEL[v]}.")
            claims.append(c)
        if figures:
            # The variant where smoothing changed something, for a figure that can show it.
            shown = applied[0] if applied else DEFAULT
            rep = R.representative(variant=shown, smooth=False)
            figs += _figs_pair(R, rep, "raw", figdir, "fig12_13_pchip",
                               "Figures 12-13: smoothed against raw plan, Experiment 1")

    # ---- Sec. 5.5: APSO (Experiment 7) and RRT*
    if "exp7" in sel:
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
                pa = paper.EXP7.get(key)
                pb = paper.EXP7_AIWPSO_F_UAV_D if key == "F_UAV_D" else paper.TABLE6[1].get(key) \
                    if key.startswith("F") else paper.EXP6["smoothed"].get(key)
                pch = pct_change(pb, pa) if pa is not None and pb is not None else None
                t7.add([VARIANT_LABEL[v], key, fmt_stat(a, 2), fmt_stat(b, 2),
                        _fmt_pct(ch) if dm is None else f"{dm:+.3g} m",
                        fmt_num(pa, 2) if pa is not None else "-", _fmt_pct(pch)],
                       {"encoding": v[0], "init": v[1], "quantity": key, **_stat_cols("apso", a),
                        **_stat_cols("aiwpso", b), "change_pct": ch, "change_m": dm,
                        "paper_apso": pa, "paper_change_pct": pch})
        sections.append(t7.write(out))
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
        claims.append(c)
        for key, words in (("F_UGV_D", "F_UGV.D"), ("F_UAV_D", "F_UAV.D"), ("F_UGV_E", "F_UGV.E"),
                           ("F_UAV_E", "F_UAV.E"), ("heading_change_uav_rad", "ΔΨ_UAV")):
            pb = paper.EXP7_AIWPSO_F_UAV_D if key == "F_UAV_D" else (
                paper.TABLE6[1].get(key) if key.startswith("F") else paper.EXP6["smoothed"][key])
            pp = pct_change(pb, paper.EXP7[key])
            c = Claim("5.5", f"AIWPSO's {words} is below APSO's", _fmt_pct(pp))
            res = {}
            for v in (DEFAULT, PAPER_SETUP):
                res[v] = pct_change(R.median(key, variant=v), R.median(key, planner="apso", variant=v))
                c.ours[VARIANT_LABEL[v]] = _fmt_pct(res[v])
            test, why = _compare(key, R.select(variant=DEFAULT),
                                 R.select(planner="apso", variant=DEFAULT), ("AIWPSO", "APSO"))
            c.ratio = _fmt_ratio(_ratio(res[DEFAULT], pp))
            c.verdict = _direction_verdict(f"AIWPSO's {words} relative to APSO's (default)", pp,
                                           res[DEFAULT], test, why)
            claims.append(c)
        if figures:
            figs += _figs_pair(R, R.representative(planner="apso"), "apso", figdir, "fig14_apso",
                               "Figure 14: APSO against AIWPSO, Experiment 1")
    if "rrtstar" in sel:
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
        sections.append(tr.write(out))
        for key, words in (("F_UGV_D", "F_UGV.D"), ("F_UAV_H", "F_UAV.H"), ("F_UAV_D", "F_UAV.D")):
            pp = pct_change(paper.RRTSTAR[key], paper.TABLE6[1][key])
            c = Claim("5.5", f"RRT*'s {words} relative to AIWPSO's", _fmt_pct(pp))
            ch = pct_change(R.median(key, planner="rrtstar", variant=None), R.median(key))
            c.ours[VARIANT_LABEL[DEFAULT]] = _fmt_pct(ch)
            test, why = _compare(key, R.select(planner="rrtstar", variant=None),
                                 R.select(variant=DEFAULT), ("RRT*", "AIWPSO"))
            c.ratio = _fmt_ratio(_ratio(ch, pp))
            c.verdict = _direction_verdict(f"RRT*'s {words} relative to AIWPSO's", pp, ch, test, why)
            claims.append(c)
        if figures:
            figs += _figs_pair(R, R.representative(planner="rrtstar", variant=None), "rrtstar",
                               figdir, "fig15_rrtstar", "Figure 15: RRT* against AIWPSO, Experiment 1")
    if ceiling:
        c = Claim("-", "AIWPSO's F against the gradient-based ceiling (`--planner ipopt`), "
                  "Experiment 1", "not in the paper")
        for v in (DEFAULT, PAPER_SETUP):
            c.ours[VARIANT_LABEL[v]] = _fmt_ratio(_ratio(R.median("F", variant=v), ipopt_F(1)))
        c.verdict = ("Wiring only: IPOPT was capped for --quick." if quick else
                     "Not measured: IPOPT's plan of Experiment 1 is infeasible, so it is no "
                     "ceiling." if ipopt_F(1) is None else
                     "Measured: the ratio says how far the swarm is from a local optimum of the NLP.")
        claims.append(c)

    # ---- figures of Sec. 5.2 (Experiment 1, 2-4) and 5.3 (PSO), from representative runs
    if figures and exps:
        rep = R.representative()
        if rep is not None:
            figs += _figs_run(rep, figdir, "fig5_8_exp1",
                              "Figures 5-8: Experiment 1, AIWPSO (median-F seed, tracker/guided)")
        for e in exps[1:] if exps[0] == 1 else exps:
            r = R.representative(experiment=e)
            if r is not None:
                figs += _figs_run(r, figdir, f"fig10_exp{e}", f"Figure 10: Experiment {e}, AIWPSO",
                                  names=("terrain3d", "topview"))
        figs.append(("Sec. 5.2, Table 6: our terms over the paper's, per experiment",
                     _fig_table6(R, exps, figdir / "sec52_table6_ratios.png")))
    if figures and "exp5" in sel:
        figs += _figs_pair(R, R.representative(planner="pso"), "pso", figdir, "fig11_pso",
                           "Figure 11: standard PSO against AIWPSO, Experiment 1")
    if figures and (sel & {"exp7", "rrtstar", "exp5"}):
        figs.append(("Sec. 5.3-5.5: every planner's terms over AIWPSO's, ours beside the paper's",
                     _fig_baselines(R, figdir / "sec55_baselines.png")))

    # ---- the summary table of claims
    labels = [VARIANT_LABEL[DEFAULT], VARIANT_LABEL[PAPER_SETUP]]
    ts = Table("summary", "Summary: the paper's claims and our measurement",
               ["", "sec.", "claim", "paper", f"ours: {labels[0]} (default)",
                f"ours: {labels[1]} (paper's setup)", "verdict"])
    for k, c in enumerate(claims, 1):
        ts.add([str(k), c.section, c.claim, c.paper_value, c.ours.get(labels[0], "-"),
                c.ours.get(labels[1], "-"), _short_verdict(c.verdict)],
               {"section": c.section, "claim": c.claim, "paper": c.paper_value,
                "ours_default": c.ours.get(labels[0]), "ours_paper_setup": c.ours.get(labels[1]),
                "ratio": c.ratio, "verdict": c.verdict})
    # The table holds a word per verdict; the sentences, numbered as its rows, follow it.
    ts.note = "\n".join(f"{k}. {c.verdict}" for k, c in enumerate(claims, 1))
    summary = ts.write(out)

    # ---- runs.csv: every job, flat
    flat = [k for k in rows[0] if k not in ("history", "swarm_terms")] if rows else []
    _write_csv(out / "runs.csv", flat, [[r[k] for k in flat] for r in rows])

    head = [
        "# agplan reproduce: the paper's Section 5 on agplan's built-in world", "",
        f"Seeds: {', '.join(map(str, seeds))} ({K}); swarm budget {budget.particles} particles × "
        f"{budget.iterations} iterations" + (" (--quick: far below the paper's 600 × 1000; "
                                             "the numbers show the pipeline, not the method)"
                                             if quick else " (the paper's Table 2)")
        + f"; IPOPT at most {budget.ipopt_max_iter} iterations; parts: {', '.join(selection)}."
        + (f" Wall time {wall_s:.0f} s." if wall_s is not None else ""), "",
        "**Why absolute values differ from the paper's.** The paper's map is not published: "
        "agplan's built-in world is a deterministic generator with the features the paper "
        "describes, so every absolute F and sub-objective belongs to a different map. The "
        "paper's F is not the β-weighted sum of its own sub-objectives (for Experiment 1 that "
        "sum is 42,805, the plain sum 152,212), and its F_UGV.D of 50,988 is below what any "
        "UGV path of Experiment 1 can reach at 45 m/s and Δt = 0.2 s (about 64,000): its map "
        f"scale or its sum differs ({_model_doc(out)} §9, and the readings "
        "agplan makes in §3-§5 there). Compare planners with each other on the same world and "
        "with the paper by ratios between planners; the verdicts below judge directions and "
        "relative sizes, never absolute values.", "",
        "**Variants.** Every PSO-family run is made four ways: agplan's default (tracker "
        "encoding, guided initialisation), the paper's setup (per-step `--encoding controls`, "
        "uniform random initialisation) and the two mixed (`tracker/random`, "
        "`controls/guided`); the summary shows the first two side by side, the tables all. "
        "Medians and ranges are over the feasible seeds (over all seeds where none is).", "",
    ]
    if failed or skipped:
        head += ["## Not in this report", ""]
        head += [f"- planner `{n}` skipped: {why}" for n, why in sorted((skipped or {}).items())]
        head += [f"- job `{n}` failed: {err.splitlines()[0] if err else ''}" for n, err in failed]
        if failed:
            head += ["", f"{len(failed)} job(s) failed; the same command plans them again."]
        head += [""]
    body = head + ["## Summary", "", summary, ""]
    body += ["## Tables", ""] + [s + "\n" for s in sections]
    if figs:
        body += ["## Figures", ""]
        for title, path in figs:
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


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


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
    plt = _plt()
    reps = [(v, R.representative(variant=v)) for v in VARIANTS]
    reps = [(v, r) for v, r in reps if r is not None and r["swarm_terms"]]
    if not reps:
        return None
    fig, axes = plt.subplots(1, len(reps), figsize=(4.6 * len(reps), 4.4), squeeze=False)
    for ax, (v, r) in zip(axes[0], reps):
        E, D = _energy_length(r["swarm_terms"])
        m = pareto_mask(np.c_[E, D])
        ax.scatter(E, D, s=6, c="k", label=f"particles ({len(E)})")
        o = np.argsort(E[m])
        ax.plot(E[m][o], D[m][o], "r*-", ms=9, lw=0.8, label=f"non-dominated ({int(m.sum())})")
        ax.set_xlabel("F_UAV.E + F_UGV.E")
        ax.set_ylabel("F_UAV.D + F_UGV.D")
        ax.set_title(f"{VARIANT_LABEL[v]}, seed {r['seed']}")
        # A few far-off particles would squash the swarm into a corner: show the bulk.
        for data, setter in ((E, ax.set_xlim), (D, ax.set_ylim)):
            lo, hi = np.nanpercentile(data, [0, 95])
            lo = min(lo, data[m].min())
            hi = max(hi, data[m].max())
            pad = 0.05 * (hi - lo or 1.0)
            setter(lo - pad, hi + pad)
        ax.legend(fontsize=8)
    fig.suptitle("Final swarm of Experiment 1 (personal bests), AIWPSO")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _fig_convergence(R: Runs, path: Path) -> Optional[Path]:
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    drew = False
    for ax, v in zip(axes, (DEFAULT, PAPER_SETUP)):
        for planner, colour in (("aiwpso", "C0"), ("pso", "C1")):
            hs = [r["history"] for r in R.select(planner=planner, variant=v) if r["history"]]
            n = min((len(h) for h in hs), default=0)
            if not n:
                continue
            H = np.array([h[:n] for h in hs], dtype=float)
            it = np.arange(n)
            ax.fill_between(it, H.min(axis=0), H.max(axis=0), color=colour, alpha=0.2)
            ax.plot(it, np.median(H, axis=0), color=colour, label=f"{planner.upper()} ({len(H)} seeds)")
            drew = True
        ax.set_yscale("log")
        ax.set_xlabel("iteration")
        ax.set_ylabel("best F so far (optimiser's measure)")
        ax.set_title(VARIANT_LABEL[v])
        if ax.lines:
            ax.legend()
    if not drew:
        plt.close(fig)
        return None
    fig.suptitle("Experiment 1: AIWPSO against standard PSO")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _fig_sensitivity(R: Runs, path: Path) -> Path:
    plt = _plt()
    fig, axes = plt.subplots(1, 5, figsize=(18, 3.8))
    g = np.arange(1, 8)
    for i, (ax, term) in enumerate(zip(axes, paper.TERMS5)):
        ax.plot(g, [paper.TABLE4[k][i] for k in g], "ks--", label="paper")
        for v, colour in ((DEFAULT, "C0"), (VARIANTS[1], "C2")):
            st = [R.stat(term, variant=v, group=int(k)) for k in g]
            if not any(st):
                continue
            med = np.array([s["median"] if s else np.nan for s in st])
            lo = np.array([s["min"] if s else np.nan for s in st])
            hi = np.array([s["max"] if s else np.nan for s in st])
            ax.errorbar(g, med, yerr=[med - lo, hi - med], fmt="o-", color=colour, capsize=3,
                        label=f"ours {VARIANT_LABEL[v]}")
        ax.set_title(term)
        ax.set_xlabel("weight group (Table 3)")
        ax.set_xticks(g)
    axes[0].legend(fontsize=8)
    fig.suptitle("Sensitivity (Table 4): median and range over seeds")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _fig_table6(R: Runs, exps, path: Path) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 4))
    terms = ("F",) + paper.TERMS5
    w = 0.8 / max(1, len(exps))
    x = np.arange(len(terms))
    for k, e in enumerate(exps):
        vals = [(R.median(t, experiment=e) or np.nan) / paper.TABLE6[e][t] for t in terms]
        ax.bar(x + k * w - 0.4 + w / 2, vals, w, label=f"Experiment {e}")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xticks(x)
    ax.set_xticklabels(terms)
    ax.set_ylabel("ours (median, tracker/guided) / paper")
    ax.set_title("Table 6: our values over the paper's (different maps: ratios, not matches)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _fig_baselines(R: Runs, path: Path) -> Optional[Path]:
    plt = _plt()
    keys = ("F_UGV_D", "F_UAV_D", "F_UGV_E", "F_UAV_E", "F_UAV_H")
    paper_vals = {"pso": {"F_UGV_E": paper.EXP5["F_UGV_E"], "F_UAV_E": paper.EXP5["F_UAV_E"]},
                  "apso": {k: paper.EXP7[k] for k in keys if k in paper.EXP7},
                  "rrtstar": dict(paper.RRTSTAR)}
    present = [p for p in ("pso", "apso", "rrtstar")
               if R.select(planner=p, variant=None if p == "rrtstar" else DEFAULT)]
    if not present:
        return None
    fig, axes = plt.subplots(1, len(present), figsize=(5 * len(present), 4), sharey=True,
                             squeeze=False)
    axes = axes[0]
    for ax, planner in zip(axes, present):
        variant = None if planner == "rrtstar" else DEFAULT
        x = np.arange(len(keys))
        ours = [(R.median(k, planner=planner, variant=variant) or np.nan) / (R.median(k) or np.nan)
                for k in keys]
        base = {**paper.TABLE6[1], "F_UAV_D": paper.EXP7_AIWPSO_F_UAV_D if planner == "apso"
                else paper.TABLE6[1]["F_UAV_D"]}
        theirs = [paper_vals[planner].get(k, np.nan) / base[k] for k in keys]
        ax.bar(x - 0.2, ours, 0.4, label="ours (tracker/guided)")
        ax.bar(x + 0.2, theirs, 0.4, label="paper")
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set_xticks(x)
        ax.set_xticklabels(keys, rotation=20)
        ax.set_title(f"{PLANNER_LABEL[planner]} / AIWPSO")
    axes[0].set_ylabel("term over AIWPSO's (Experiment 1)")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
