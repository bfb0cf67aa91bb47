"""Statistics over seeds shared by `agplan reproduce` and the benchmarks: seed lists,
median and range, a rank test, the non-dominated front."""
from __future__ import annotations

import math
from typing import Iterable, List, Optional, Sequence

import numpy as np

__all__ = ["parse_seeds", "describe", "fmt_stat", "fmt_num", "rank_test", "untested", "pareto_mask",
           "pct_change"]


def parse_seeds(text: str, name: str = "--seeds") -> List[int]:
    """'1-3,7' -> [1, 2, 3, 7]; ValueError naming `name` for anything else."""
    seeds: List[int] = []
    try:
        for part in str(text).split(","):
            a, sep, b = part.strip().partition("-")
            lo, hi = int(a), int(b) if sep else int(a)
            if hi < lo:
                raise ValueError
            seeds.extend(range(lo, hi + 1))
    except ValueError:
        raise ValueError(f"{name} must be seeds like 1-5 or 1,3,9, got {text!r}") from None
    if not seeds:
        raise ValueError(f"{name} gives no seed: {text!r}")
    return seeds


def describe(values: Iterable) -> Optional[dict]:
    """Median, min, max and count of the finite values; None when there is none."""
    v = np.asarray([x for x in values if x is not None], dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return None
    return {"median": float(np.median(v)), "min": float(v.min()), "max": float(v.max()),
            "n": int(v.size)}


def fmt_num(x: Optional[float], digits: int = 1) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    if abs(x) >= 1e7:
        return f"{x:.3g}"
    return f"{x:,.{digits}f}"


def fmt_stat(stat: Optional[dict], digits: int = 1) -> str:
    """'median [min–max]', or the one value when they agree."""
    if stat is None:
        return "n/a"
    m, lo, hi = stat["median"], stat["min"], stat["max"]
    if lo == hi:
        return fmt_num(m, digits)
    return f"{fmt_num(m, digits)} [{fmt_num(lo, digits)}–{fmt_num(hi, digits)}]"


def pct_change(a: Optional[float], b: Optional[float]) -> Optional[float]:
    """100 (a / b - 1): how much a is above b, in percent."""
    if a is None or b is None or not b or not math.isfinite(a) or not math.isfinite(b):
        return None
    return 100.0 * (a / b - 1.0)


def _finite(xs: Sequence[float]) -> List[float]:
    return [x for x in xs if x is not None and math.isfinite(x)]


def rank_test(a: Sequence[float], b: Sequence[float]) -> Optional[dict]:
    """Two-sided Mann-Whitney U of a against b: {"U", "p"}; None (no test) below 2 values
    a side or when a side holds one value only (e.g. every seed landed on the same plan:
    its p would measure the tie correction, not a difference)."""
    a, b = _finite(a), _finite(b)
    if untested(a, b) is not None:
        return None
    from scipy.stats import mannwhitneyu
    r = mannwhitneyu(a, b, alternative="two-sided")
    return {"U": float(r.statistic), "p": float(r.pvalue)}


def untested(a: Sequence[float], b: Sequence[float],
             names: Sequence[str] = ("the first sample", "the second sample")) -> Optional[str]:
    """Why rank_test(a, b) makes no test, in words naming the samples; None when it does."""
    a, b = _finite(a), _finite(b)
    if len(a) < 2 or len(b) < 2:
        return "fewer than 2 seeds a side"
    same = [n for n, xs in zip(names, (a, b)) if len(set(xs)) == 1]
    if same:
        return f"{' and '.join(same)} identical on every seed"
    return None


def pareto_mask(points: np.ndarray) -> np.ndarray:
    """Boolean mask of the non-dominated rows of `points` (n, 2), both minimised: no
    other row is at most as large in both and smaller in one. Duplicates all stay."""
    p = np.asarray(points, dtype=float)
    keep = np.isfinite(p).all(axis=1)
    idx = np.flatnonzero(keep)
    order = idx[np.lexsort((p[idx, 1], p[idx, 0]))]
    mask = np.zeros(len(p), dtype=bool)
    best_y = math.inf
    last = None
    for i in order:
        x, y = p[i]
        if y < best_y:
            mask[i] = True
            best_y = y
            last = (x, y)
        elif last is not None and (x, y) == last:
            mask[i] = True
    return mask
