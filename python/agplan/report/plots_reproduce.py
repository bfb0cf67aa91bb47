"""The comparison figures of `agplan reproduce`, drawn from plain numbers: which runs and
which of the paper's values go into them is decided by agplan.reproduce.summary; this
module only draws (PNG, matplotlib's default style).

* ``plot_fronts``       a swarm per panel in two objectives, its non-dominated points joined
* ``plot_bands``        per panel, series of curves as their median and min-max band (log y)
* ``plot_by_group``     per panel, a reference line and error bars of ours over groups
* ``plot_ratio_bars``   grouped bars of ratios around 1
* ``plot_paired_bars``  per panel, two bars per name (ours beside the paper's) around 1

Each writes `path` and returns it.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence, Tuple

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["plot_fronts", "plot_bands", "plot_by_group", "plot_ratio_bars", "plot_paired_bars"]


def _save(fig, path: Path, dpi: int) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def _bulk_limits(ax, x: np.ndarray, y: np.ndarray, keep: np.ndarray) -> None:
    """Axis limits around the bulk (up to the 95th percentile) and every `keep` point: a
    few far-off points would squash the rest into a corner."""
    for data, setter in ((x, ax.set_xlim), (y, ax.set_ylim)):
        lo, hi = np.nanpercentile(data, [0, 95])
        lo = min(lo, data[keep].min())
        hi = max(hi, data[keep].max())
        pad = 0.05 * (hi - lo or 1.0)
        setter(lo - pad, hi + pad)


def plot_fronts(panels: Sequence[Tuple[str, np.ndarray, np.ndarray, np.ndarray]], path: Path,
                *, xlabel: str, ylabel: str, title: str) -> Path:
    """panels: (title, x, y, non-dominated mask) of each swarm."""
    fig, axes = plt.subplots(1, len(panels), figsize=(4.6 * len(panels), 4.4), squeeze=False)
    for ax, (name, x, y, m) in zip(axes[0], panels):
        ax.scatter(x, y, s=6, c="k", label=f"particles ({len(x)})")
        o = np.argsort(x[m])
        ax.plot(x[m][o], y[m][o], "r*-", ms=9, lw=0.8, label=f"non-dominated ({int(m.sum())})")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(name)
        _bulk_limits(ax, x, y, m)
        ax.legend(fontsize=8)
    fig.suptitle(title)
    return _save(fig, path, 120)


def plot_bands(panels: Sequence[Tuple[str, Sequence[Tuple[str, str, np.ndarray]]]], path: Path,
               *, xlabel: str, ylabel: str, title: str) -> Path:
    """panels: (title, series); a series is (label, colour, H) with one curve per row of
    H, drawn as their median over the band from their minimum to their maximum."""
    fig, axes = plt.subplots(1, len(panels), figsize=(11, 4.2), squeeze=False)
    for ax, (name, series) in zip(axes[0], panels):
        for label, colour, H in series:
            it = np.arange(H.shape[1])
            ax.fill_between(it, H.min(axis=0), H.max(axis=0), color=colour, alpha=0.2)
            ax.plot(it, np.median(H, axis=0), color=colour, label=label)
        ax.set_yscale("log")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(name)
        if ax.lines:
            ax.legend()
    fig.suptitle(title)
    return _save(fig, path, 120)


def plot_by_group(groups: np.ndarray, panels: Sequence[tuple], path: Path, *, xlabel: str,
                  title: str) -> Path:
    """panels: (title, the paper's value per group, series); a series is (label, colour,
    median, min, max) per group, drawn as error bars."""
    fig, axes = plt.subplots(1, len(panels), figsize=(18, 3.8))
    for ax, (name, reference, series) in zip(axes, panels):
        ax.plot(groups, reference, "ks--", label="paper")
        for label, colour, med, lo, hi in series:
            ax.errorbar(groups, med, yerr=[med - lo, hi - med], fmt="o-", color=colour,
                        capsize=3, label=label)
        ax.set_title(name)
        ax.set_xlabel(xlabel)
        ax.set_xticks(groups)
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    return _save(fig, path, 110)


def plot_ratio_bars(names: Sequence[str], bars: Sequence[Tuple[str, Sequence[float]]],
                    path: Path, *, ylabel: str, title: str) -> Path:
    """bars: (label, one ratio per name), side by side per name, with the line at 1."""
    fig, ax = plt.subplots(figsize=(9, 4))
    w = 0.8 / max(1, len(bars))
    x = np.arange(len(names))
    for k, (label, vals) in enumerate(bars):
        ax.bar(x + k * w - 0.4 + w / 2, vals, w, label=label)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xticks(x)
    ax.set_xticklabels(names)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=8)
    return _save(fig, path, 120)


def plot_paired_bars(names: Sequence[str], panels: Sequence[Tuple[str, list, list]], path: Path,
                     *, labels: Tuple[str, str], ylabel: str) -> Path:
    """panels: (title, ours, theirs), one value per name each, with the line at 1."""
    fig, axes = plt.subplots(1, len(panels), figsize=(5 * len(panels), 4), sharey=True,
                             squeeze=False)
    axes = axes[0]
    for ax, (name, ours, theirs) in zip(axes, panels):
        x = np.arange(len(names))
        ax.bar(x - 0.2, ours, 0.4, label=labels[0])
        ax.bar(x + 0.2, theirs, 0.4, label=labels[1])
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set_xticks(x)
        ax.set_xticklabels(names, rotation=20)
        ax.set_title(name)
    axes[0].set_ylabel(ylabel)
    axes[0].legend(fontsize=8)
    return _save(fig, path, 120)
