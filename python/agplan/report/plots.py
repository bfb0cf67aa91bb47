"""Figures of a saved run, redrawn from DIR/result.json and DIR/trajectory.csv alone.

`plot_run(DIR)` writes, next to result.json, the figures of the paper's Experiment 1
(Figures 5-8) plus the convergence curve:

* ``terrain3d``     3-D terrain, both trajectories, no-fly prisms, markers (Figure 5a)
* ``topview``       top view: roads black, mountains light, no-fly zones orange (Figure 5b)
* ``speed``         speed of the UAV (a) and the UGV (b) over time with v_max (Figure 6)
* ``acceleration``  dv/dt of the UAV (a) and the UGV (b) with +-a_max (Figure 7)
* ``distance``      3-D UAV-UGV distance with the C-V2X link bound (Figure 8)
* ``convergence``   best F per iteration (log scale); a baseline's own history (its
                    settings say what: RRT*'s path length in metres) where it has one
* ``view.html``     with ``html=True``: the interactive page of `agplan view` (page.py)

`plot_simulation(DIR)` draws a simulated mission's ``replans`` figure: a top view per event
with the plan before it, the plan after it, the path flown so far and the event itself.

`plot_comparison(DIRS, LABELS, OUT)` overlays several runs on one top view (ablation and
baseline figures). Colours are fixed across figures: UAV red, UGV blue.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import List, Optional, Sequence

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import patheffects  # noqa: E402
from matplotlib.colors import LightSource, LinearSegmentedColormap  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch, Polygon  # noqa: E402

__all__ = ["plot_run", "plot_comparison", "plot_simulation", "UAV_COLOR", "UGV_COLOR", "NOFLY_COLOR",
           "FIGURES", "downsample", "terrain_cmap"]

UAV_COLOR = "#d62728"      # red
UGV_COLOR = "#1f4fd6"      # blue
NOFLY_COLOR = "#ff8c00"    # orange
GOAL_COLOR = "#2ca02c"     # green
ROAD_GREY_3D = (0.42, 0.42, 0.44)
# The names are the result folder's (io.results.RESULT_FILES): `--force` replaces these.
from ..io.results import FIGURES, FLEET_FIGURES  # noqa: E402
from .terrain import downsample  # noqa: E402,F401  (the page's too; kept here by name)

_RC = {
    "font.size": 11, "axes.titlesize": 12, "axes.labelsize": 11, "legend.fontsize": 9.5,
    "xtick.labelsize": 10, "ytick.labelsize": 10, "axes.grid": False, "savefig.dpi": 150,
    # The figure at the dpi it is saved at: the text laid out for tight_layout is then
    # the text drawn (matplotlib caches its metrics per dpi and renderer).
    "figure.dpi": 150,
}


# --------------------------------------------------------------------------- loading
class _Run:
    """A saved run: its document, time axis, states, world and derived series."""

    def __init__(self, run_dir, world=None):
        from ..model.fields import naming_file
        with naming_file(run_dir):
            self._read(run_dir, world)

    def _read(self, run_dir, world):
        from ..io.results import load_result, load_world_for, scenario_from_dict
        from ..world import World
        self.dir = Path(run_dir)
        self.doc, self.uav, self.ugv = load_result(self.dir)
        if isinstance(world, (str, Path)):
            world = World.load(world)
        # What the figures read must be there and be numbers: a damaged result.json is
        # bad input (ValueError), not a failure half way through a figure.
        scenario_from_dict(self.doc.get("scenario"))
        bad = ~(np.isfinite(self.uav).all(axis=1) & np.isfinite(self.ugv).all(axis=1))
        if bad.any():
            raise ValueError(f"{self.dir / 'trajectory.csv'}: non-finite states in "
                             f"{int(bad.sum())} row(s), the first at step {int(np.argmax(bad))}")
        self.world = world if world is not None else load_world_for(self.doc)
        sc = self.doc.get("scenario", {})
        self.sc = sc
        self.lim = sc.get("limits", {}) or {}
        self.dt = float(sc.get("dt", 0.2) or 0.2)
        self.t = self._time()

    def _time(self) -> np.ndarray:
        path = self.dir / "trajectory.csv"
        with open(path) as fh:
            header = fh.readline().strip().split(",")
        n = self.uav.shape[0]
        if "t" in header:
            t = np.loadtxt(path, delimiter=",", skiprows=1, usecols=[header.index("t")],
                           ndmin=1)
            if t.shape == (n,) and np.all(np.isfinite(t)):
                return t
        return np.arange(n) * self.dt

    def limit(self, name) -> Optional[float]:
        v = self.lim.get(name)
        if v is None:
            return None
        v = float(v)
        return v if math.isfinite(v) else None

    @property
    def title(self) -> str:
        name = str(self.sc.get("name") or "").strip()
        name = (name[:1].upper() + name[1:]) if name else "Custom scenario"
        planner = str(self.doc.get("planner", "?")).upper()
        seed = self.doc.get("seed", "?")
        feas = self.doc.get("feasible")
        tag = "" if feas is None else ("  (feasible)" if feas else "  (INFEASIBLE)")
        return f"{name}, {planner}, seed {seed}{tag}"

    def ugv_ground(self) -> np.ndarray:
        return np.asarray(self.world.height(self.ugv[:, 0], self.ugv[:, 1]), dtype=float)

    def link_distance(self) -> np.ndarray:
        """3-D UAV-UGV distance with h_i = z - H(x_ugv, y_ugv), the UAV's height over the
        ground under the UGV, as the vertical part (the link term of docs/discretisation.md)."""
        dx = self.uav[:, 0] - self.ugv[:, 0]
        dy = self.uav[:, 1] - self.ugv[:, 1]
        dz = self.uav[:, 2] - self.ugv_ground()
        return np.sqrt(dx * dx + dy * dy + dz * dz)


def _finite_diff(v: np.ndarray, dt: float) -> np.ndarray:
    if len(v) < 2 or dt <= 0:
        return np.zeros(0)
    return np.diff(v) / dt


# --------------------------------------------------------------------------- backgrounds
def _topview_rgb(world) -> np.ndarray:
    """Grey image: roads near-black, mountains light (brighter with height, hill-shaded)."""
    elev = np.asarray(world.elevation, dtype=float)
    lo, hi = float(elev.min()), float(elev.max())
    norm = (elev - lo) / (hi - lo) if hi > lo else np.zeros_like(elev)
    if hi > lo:
        ls = LightSource(azdeg=315, altdeg=45)
        # hillshade expects rows top-to-bottom; our rows go south-to-north, so flip.
        shade = ls.hillshade(elev[::-1], vert_exag=2.0, dx=world.cell_size,
                             dy=world.cell_size)[::-1]
    else:
        shade = np.full_like(elev, 0.5)
    grey = 0.70 + 0.24 * norm + 0.16 * (shade - 0.5)
    grey = np.clip(grey, 0.5, 1.0)
    grey = np.where(world.drivable, 0.08, grey)
    return np.repeat(grey[:, :, None], 3, axis=2)


# The layers of a world the figures draw on, computed once per world (prepare() makes
# them ahead, in the process that waits for a plan to draw): {id(world): (world, layers)}.
_LAYERS: dict = {}


def _layers(world) -> dict:
    entry = _LAYERS.get(id(world))
    if entry is None or entry[0] is not world:
        _LAYERS.clear()   # one world at a time: a command draws on one
        grey = np.round(_topview_rgb(world)[:, :, 0] * 255).astype(np.uint8)
        rgba = np.empty(grey.shape + (4,), dtype=np.uint8)
        rgba[..., :3] = grey[..., None]
        rgba[..., 3] = 255
        entry = _LAYERS[id(world)] = (world, {"topview": rgba, "terrain3d": downsample(world)})
    return entry[1]


def prepare(world) -> None:
    """Compute the layers of `world` the figures draw on (the top view's image, the 3-D
    terrain's grid) now, and draw a small figure with what theirs use the first time
    (fonts, math text, a 3-D axes, the PNG writer), so that drawing a run's figures later,
    here or in a process forked from here, costs only the drawing."""
    import io
    _layers(world)
    with plt.rc_context(_RC):
        fig = plt.figure(figsize=(2.0, 1.5))
        ax = fig.add_subplot(121)
        ax.plot([0, 1], [0, 1], label="$v_{max}$ = 1 m/s$^2$")
        ax.set_title("(a) warm-up")
        ax.set_yscale("log")
        ax.legend()
        fig.add_subplot(122, projection="3d").plot([0, 1], [0, 1], [0, 1])
        fig.tight_layout()
        _save_tight_png(fig, io.BytesIO())
        plt.close(fig)


def _extent(world):
    xmin, xmax, ymin, ymax = world.bounds
    h = world.cell_size / 2
    return (xmin - h, xmax + h, ymin - h, ymax + h)


def _draw_topview_background(ax, world, nofly_label="no-fly zone"):
    # 8-bit RGBA, as matplotlib would turn the grey floats into for drawing anyway.
    ax.imshow(_layers(world)["topview"], origin="lower", extent=_extent(world),
              interpolation="bilinear", zorder=0)
    for j, p in enumerate(world.nofly):
        ax.add_patch(Polygon(np.asarray(p), closed=True, facecolor=NOFLY_COLOR, alpha=0.45,
                             edgecolor=NOFLY_COLOR, linewidth=1.5, zorder=2,
                             label=nofly_label if j == 0 else None))
    xmin, xmax, ymin, ymax = _extent(world)
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def _draw_markers_2d(ax, run: _Run, with_labels=True):
    sc = run.sc
    s = sc.get("start_ugv") or run.ugv[0, :2]
    g = sc.get("goal_ugv") or run.ugv[-1, :2]
    gu = sc.get("goal_uav") or run.uav[-1, :2]
    lab = (lambda s_: s_) if with_labels else (lambda s_: None)
    ax.plot(run.uav[-1, 0], run.uav[-1, 1], "s", ms=13, mfc="none", mec=UAV_COLOR, mew=2.0,
            zorder=6, label=lab("end (UAV)"))
    ax.plot(run.ugv[-1, 0], run.ugv[-1, 1], "s", ms=9, mfc="none", mec=UGV_COLOR, mew=2.0,
            zorder=6, label=lab("end (UGV)"))
    ax.plot(s[0], s[1], "o", ms=10, mfc="white", mec="black", mew=2.0, zorder=7,
            label=lab("start"))
    ax.plot(g[0], g[1], "*", ms=17, mfc=GOAL_COLOR, mec="black", mew=0.8, zorder=8,
            label=lab("goal"))
    if np.hypot(gu[0] - g[0], gu[1] - g[1]) > 1.0:
        ax.plot(gu[0], gu[1], "*", ms=17, mfc=GOAL_COLOR, mec=UAV_COLOR, mew=1.2, zorder=8)


# --------------------------------------------------------------------------- figures
_LEGEND_ORDER = ["UAV", "UGV", "start", "goal", "end (UAV)", "end (UGV)", "no-fly zone"]


def _ordered_handles(ax, extra=()):
    handles, labels = ax.get_legend_handles_labels()
    by = dict(zip(labels, handles))
    out = [by.pop(k) for k in _LEGEND_ORDER if k in by]
    out += list(by.values())
    return out + list(extra)


def _fig_topview(run: _Run):
    fig, ax = plt.subplots(figsize=(9.4, 8.2))
    _draw_topview_background(ax, run.world)
    ax.plot(run.ugv[:, 0], run.ugv[:, 1], color=UGV_COLOR, lw=3.2, zorder=4, label="UGV",
            solid_capstyle="round")
    ax.plot(run.uav[:, 0], run.uav[:, 1], color=UAV_COLOR, lw=1.8, zorder=5, label="UAV",
            solid_capstyle="round")
    _draw_markers_2d(ax, run)
    ax.set_title(f"Top view: {run.title}")
    handles = _ordered_handles(ax, [
        Patch(facecolor=(0.08, 0.08, 0.08), label="road (drivable)"),
        Patch(facecolor=(0.92, 0.92, 0.92), edgecolor="0.5", label="mountain")])
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0,
              framealpha=0.95)
    _fixed_margins(fig, right=2.3)
    return fig


def terrain_cmap():
    base = plt.get_cmap("terrain")
    # Skip the blue (sea) end: low ground is green, peaks brown to white.
    return LinearSegmentedColormap.from_list("terrain_land", base(np.linspace(0.25, 1.0, 256)))


def _zone_top(world, poly, z_ref):
    """Top of a no-fly prism: above the UAV's flying height and the terrain under it."""
    p = np.asarray(poly)
    xs = np.linspace(p[:, 0].min(), p[:, 0].max(), 12)
    ys = np.linspace(p[:, 1].min(), p[:, 1].max(), 12)
    X, Y = np.meshgrid(xs, ys)
    h = float(np.max(world.height(X, Y)))
    return max(h, z_ref) + 20.0, float(np.min(world.height(p[:, 0], p[:, 1])))


def _terrain_faces(X, Y, Z, colors, box, span, elev, azim):
    """The terrain as one Poly3DCollection of quads, without the faces turned away from
    the viewer: matplotlib paints by mean depth, and those hidden faces would otherwise
    show through as stripes. `box` is the axes' box aspect, `span` the x, y, z data
    ranges (to compute normals in the drawn, exaggerated space)."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection
    V = np.stack([X, Y, Z], axis=-1)
    quads = np.stack([V[:-1, :-1], V[:-1, 1:], V[1:, 1:], V[1:, :-1]], axis=2).reshape(-1, 4, 3)
    fc = colors[:-1, :-1].reshape(-1, colors.shape[-1])
    scale = np.asarray(box, dtype=float) / np.maximum(np.asarray(span, dtype=float), 1e-9)
    qs = quads * scale
    normal = np.cross(qs[:, 2] - qs[:, 0], qs[:, 3] - qs[:, 1])
    e, a = math.radians(elev), math.radians(azim)
    eye = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
    keep = normal @ eye > 0
    return Poly3DCollection(quads[keep], facecolors=fc[keep], shade=True,
                            lightsource=LightSource(azdeg=315, altdeg=45), linewidths=0,
                            antialiased=False, zorder=1)


def _fig_terrain3d(run: _Run):
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection
    world = run.world
    Xs, Ys, Zs, fr = _layers(world)["terrain3d"]
    zlo, zhi = float(np.min(world.elevation)), float(np.max(world.elevation))
    norm = (Zs - zlo) / (zhi - zlo) if zhi > zlo else np.zeros_like(Zs)
    cols = terrain_cmap()(norm)
    w = np.clip(fr * 1.6, 0.0, 1.0)[..., None]          # roads win at half-covered faces
    cols[..., :3] = (1 - w) * cols[..., :3] + w * np.array(ROAD_GREY_3D)

    xmin, xmax, ymin, ymax = _extent(world)
    xr, yr = xmax - xmin, ymax - ymin
    z_uav = run.uav[:, 2]
    zmin = min(zlo, float(np.nanmin(z_uav))) if z_uav.size else zlo
    ztop = max(zhi, float(np.nanmax(z_uav)) if z_uav.size else zhi) * 1.05 + 1.0
    # Vertical exaggeration: the z box is ~30 % of the longer side, so a UAV 15-35 m over
    # the road stands above the UGV while the relief stays readable.
    box = (xr, yr, 0.30 * max(xr, yr))
    elev, azim = 42.0, -120.0

    fig = plt.figure(figsize=(9.6, 8.0))
    ax = fig.add_subplot(111, projection="3d", computed_zorder=False)
    ax.add_collection3d(_terrain_faces(Xs, Ys, Zs, cols, box, (xr, yr, ztop - zmin),
                                       elev, azim))
    z_ref = float(np.nanmax(z_uav)) if z_uav.size else zhi
    for j, p in enumerate(world.nofly):
        p = np.asarray(p)
        top, bot = _zone_top(world, p, z_ref)
        q = np.vstack([p, p[:1]])
        sides = [[(q[i, 0], q[i, 1], bot), (q[i + 1, 0], q[i + 1, 1], bot),
                  (q[i + 1, 0], q[i + 1, 1], top), (q[i, 0], q[i, 1], top)]
                 for i in range(len(p))]
        cap = [[(x, y, top) for x, y in p]]
        ax.add_collection3d(Poly3DCollection(sides + cap, facecolors=NOFLY_COLOR, alpha=0.35,
                                             edgecolors="none", zorder=2))
        ax.plot(q[:, 0], q[:, 1], np.full(len(q), top), color=NOFLY_COLOR, lw=1.2, zorder=2)

    z_ugv = run.ugv_ground() + 1.0
    # Thin UAV-UGV links every ~5 s (about 20 along the run) make the altitude readable.
    n = len(z_ugv)
    every = max(1, int(round(5.0 / run.dt))) if run.dt > 0 else max(1, n // 20)
    every = max(every, int(math.ceil(n / 30.0)))
    idx = np.arange(0, n, every)
    if idx.size:   # one collection: a plot() per link costs as much as the terrain
        from mpl_toolkits.mplot3d.art3d import Line3DCollection
        segs = np.stack([np.column_stack([run.ugv[idx, 0], run.ugv[idx, 1], z_ugv[idx]]),
                         np.column_stack([run.uav[idx, 0], run.uav[idx, 1], z_uav[idx]])], axis=1)
        ax.add_collection3d(Line3DCollection(segs, colors="0.15", linewidths=0.9, alpha=0.7,
                                             zorder=3,
                                             label=f"UAV-UGV link every {every * run.dt:g} s"))
    ax.plot(run.ugv[:, 0], run.ugv[:, 1], z_ugv, color=UGV_COLOR, lw=2.6, zorder=4,
            label="UGV")
    ax.plot(run.uav[:, 0], run.uav[:, 1], z_uav, color=UAV_COLOR, lw=2.0, zorder=5,
            label="UAV")
    # Markers: start (circle), goal (green star), end (square) of each vehicle.
    sc = run.sc
    su = sc.get("start_uav") or run.uav[0, :3]
    sg = sc.get("start_ugv") or run.ugv[0, :2]
    gu = sc.get("goal_uav") or run.uav[-1, :3]
    gg = sc.get("goal_ugv") or run.ugv[-1, :2]
    hs = float(world.height(sg[0], sg[1])) + 1.0
    hg = float(world.height(gg[0], gg[1])) + 1.0
    kw = dict(zorder=7, depthshade=False)
    ax.scatter([su[0], sg[0]], [su[1], sg[1]], [su[2], hs], marker="o", s=70, c="white",
               edgecolors="black", linewidths=1.6, label="start", **kw)
    ax.scatter([run.uav[-1, 0]], [run.uav[-1, 1]], [z_uav[-1]], marker="s", s=110,
               facecolors="none", edgecolors=UAV_COLOR, linewidths=2.0, label="end (UAV)", **kw)
    ax.scatter([run.ugv[-1, 0]], [run.ugv[-1, 1]], [z_ugv[-1]], marker="s", s=70,
               facecolors="none", edgecolors=UGV_COLOR, linewidths=2.0, label="end (UGV)", **kw)
    ax.scatter([gu[0], gg[0]], [gu[1], gg[1]], [gu[2], hg], marker="*", s=220, c=GOAL_COLOR,
               edgecolors="black", linewidths=0.6, label="goal", zorder=8, depthshade=False)

    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_zlim(zmin, ztop)
    ax.set_box_aspect(box)
    ax.view_init(elev=elev, azim=azim)
    ax.set_xlabel("x (m)", labelpad=10)
    ax.set_ylabel("y (m)", labelpad=10)
    ax.zaxis.set_rotate_label(False)
    ax.set_zlabel("z (m)", labelpad=8, rotation=90)
    ax.set_title(f"3-D trajectories: {run.title}", pad=4)
    handles = _ordered_handles(ax, [Patch(facecolor=NOFLY_COLOR, alpha=0.5, label="no-fly zone"),
                                    Patch(facecolor=ROAD_GREY_3D, label="road")])
    ax.legend(handles=handles, loc="upper left", framealpha=0.92, ncol=2,
              bbox_to_anchor=(0.0, 0.97))
    fig.subplots_adjust(left=0.0, right=1.0, bottom=0.02, top=0.95)
    return fig


def _bound_lines(ax, lo, hi, label):
    for k, v in enumerate((lo, hi)):
        if v is not None:
            ax.axhline(v, color="black", ls="--", lw=1.2, label=label if k == 0 or lo is None
                       else None)


def _panel_ylim(ax, data, lo, hi, pad=0.08, headroom=0.0, floor=None):
    """y range holding the data and the bounds, plus `headroom` (fraction of the span)
    on top for a legend that then sits clear of the curves and the bound lines."""
    vals = [np.nanmin(data), np.nanmax(data)] if data.size else [0.0, 1.0]
    vals += [v for v in (lo, hi) if v is not None]
    a, b = min(vals), max(vals)
    span = b - a if b > a else 1.0
    bottom = a - pad * span if floor is None else max(floor, a - pad * span)
    ax.set_ylim(bottom, b + (pad + headroom) * span)


def _arrival_lines(ax, run: _Run, key):
    t_arr = (run.doc.get("metrics") or {}).get(key)
    if t_arr is not None and np.isfinite(t_arr) and run.t[0] < t_arr < run.t[-1]:
        ax.axvline(t_arr, color="0.45", ls=":", lw=1.2, label=f"arrival t = {t_arr:.1f} s")


def _vehicle_panels(run: _Run, limit: str):
    """Two stacked panels over time, UAV (a) above UGV (b), with each one's speed series
    and its bound `uav_<limit>` / `ugv_<limit>`."""
    fig, axes = plt.subplots(2, 1, figsize=(8.0, 6.4), sharex=True)
    series = [(axes[0], run.uav[:, 3], UAV_COLOR, "UAV", run.limit(f"uav_{limit}"), "(a)"),
              (axes[1], run.ugv[:, 2], UGV_COLOR, "UGV", run.limit(f"ugv_{limit}"), "(b)")]
    return fig, axes, series


def _finish_time_panels(fig, axes, run: _Run, title: str):
    axes[-1].set_xlabel("time (s)")
    axes[-1].set_xlim(run.t[0], run.t[-1] if run.t[-1] > run.t[0] else run.t[0] + 1)
    fig.suptitle(title)
    _fixed_margins(fig, top=0.75, hspace=0.32)
    return fig


def _fig_speed(run: _Run):
    fig, axes, series = _vehicle_panels(run, "v_max")
    for ax, v, color, name, vmax, tag in series:
        ax.plot(run.t, v, color=color, lw=1.8, label=f"{name} speed")
        if vmax is not None:
            ax.axhline(vmax, color="black", ls="--", lw=1.2, label=f"$v_{{max}}$ = {vmax:g} m/s")
        _arrival_lines(ax, run, f"arrival_time_{name.lower()}_s")
        _panel_ylim(ax, v, 0.0, vmax, headroom=0.22)
        ax.set_ylabel("speed (m/s)")
        ax.set_title(f"{tag} {name} speed, max {np.nanmax(v):.1f} m/s", loc="left")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", framealpha=0.92, ncol=3)
    return _finish_time_panels(fig, axes, run, f"Speed: {run.title}")


def _fig_acceleration(run: _Run):
    fig, axes, series = _vehicle_panels(run, "a_max")
    for ax, v, color, name, amax, tag in series:
        a = _finite_diff(v, run.dt)
        ta = run.t[:len(a)]
        ax.step(ta, a, where="post", color=color, lw=1.4, label=f"{name} acceleration")
        if amax is not None:
            ax.axhline(amax, color="black", ls="--", lw=1.2,
                       label=f"$\\pm a_{{max}}$ = $\\pm${amax:g} m/s$^2$")
            ax.axhline(-amax, color="black", ls="--", lw=1.2)
        ax.axhline(0.0, color="0.6", lw=0.8, zorder=0)
        _arrival_lines(ax, run, f"arrival_time_{name.lower()}_s")
        _panel_ylim(ax, a, -amax if amax else None, amax, headroom=0.16)
        peak = float(np.nanmax(np.abs(a))) if a.size else 0.0
        ax.set_ylabel("acceleration (m/s$^2$)")
        ax.set_title(f"{tag} {name} acceleration, max |a| {peak:.2f} m/s$^2$", loc="left")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", framealpha=0.92, ncol=3)
    return _finish_time_panels(fig, axes, run,
                               f"Acceleration (finite differences of v): {run.title}")


def _fig_distance(run: _Run):
    d = run.link_distance()
    dmax = run.limit("link_max_m")
    fig, ax = plt.subplots(figsize=(8.0, 4.4))
    ax.plot(run.t, d, color="#6a3d9a", lw=1.8, label="UAV-UGV distance")
    if dmax is not None:
        over = np.where(d > dmax, d, np.nan)
        if np.any(np.isfinite(over)):
            ax.plot(run.t, over, color=UAV_COLOR, lw=2.4,
                    label=f"above the bound ({int(np.sum(d > dmax))} steps)")
        ax.axhline(dmax, color="black", ls="--", lw=1.3,
                   label=f"link bound {dmax:g} m (C-V2X)")
    if d.size:
        k = int(np.nanargmax(d))
        ax.plot(run.t[k], d[k], "v", color="black", ms=7,
                label=f"max {d[k]:.1f} m at t = {run.t[k]:.1f} s")
    _panel_ylim(ax, d, 0.0, dmax, pad=0.06, floor=0.0, headroom=0.2)
    if dmax is not None:
        ax.axhspan(dmax, ax.get_ylim()[1], color=UAV_COLOR, alpha=0.06, lw=0)
    ax.set_xlim(run.t[0], run.t[-1] if run.t[-1] > run.t[0] else run.t[0] + 1)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("3-D distance (m)")
    ax.set_title(f"UAV-UGV distance: {run.title}")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", framealpha=0.92, ncol=2, fontsize=9)
    fig.text(0.5, 0.005, "distance = |(x, y)$_{UAV}$ - (x, y)$_{UGV}$, "
             "z$_{UAV}$ - H(x$_{UGV}$, y$_{UGV}$)|: the UAV's height over the ground "
             "under the UGV is the vertical part", ha="center", va="bottom", fontsize=8.5,
             color="0.3")
    _fixed_margins(fig, bottom=0.8)
    return fig


def _fmt_f(v: float) -> str:
    return f"{v:,.1f}" if abs(v) < 1e7 else f"{v:.4g}"


def _fig_convergence(run: _Run):
    hist = np.asarray(run.doc.get("history") or [], dtype=float)
    # A planner whose history is not the swarm's best F says what it is (settings.history):
    # RRT*'s is its tree's path length in metres, APSO's the sum of its segments' costs.
    what = (run.doc.get("settings") or {}).get("history")
    metres = bool(what) and "(m)" in what
    fig, ax = plt.subplots(figsize=(8.0, 4.6))
    ok = np.isfinite(hist) & (hist > 0)
    if ok.any():
        it = np.arange(len(hist))
        step = "improvement" if metres else "iteration"
        ax.plot(it[ok], hist[ok], color="black", lw=1.8, marker="o" if len(hist) < 30 else None,
                ms=3, label=f"{what or 'best F so far (exact)'}: {_fmt_f(hist[ok][0])} at {step} 0, "
                f"{_fmt_f(hist[ok][-1])} after {len(hist) - 1}")
        ax.set_yscale("log")
        f_final = None if metres else (run.doc.get("objective") or {}).get("F")
        if f_final is not None and np.isfinite(f_final) and f_final > 0:
            ax.axhline(f_final, color=GOAL_COLOR, ls=":", lw=1.6,
                       label=f"F of the saved trajectory = {_fmt_f(f_final)}")
        lo = min(hist[ok].min(), f_final if f_final and f_final > 0 else np.inf)
        hi = hist[ok].max()
        if hi / lo < 3.0:   # a flat curve: keep the axis from collapsing to a line
            ax.set_ylim(lo / 1.6, hi * 1.6)
        else:               # room on top for the legend
            ax.set_ylim(lo / (hi / lo) ** 0.05, hi * (hi / lo) ** 0.3)
        ax.set_xlim(0, max(1, len(hist) - 1))
        ax.legend(loc="upper right", framealpha=0.92)
    else:
        ax.text(0.5, 0.5, "no convergence history saved", transform=ax.transAxes,
                ha="center", va="center")
    if metres:
        ax.set_xlabel("improvement of the tree's best path (0 = first path found)")
        ax.set_ylabel("path length (m, log scale)")
    else:
        ax.set_xlabel("iteration (0 = after initialisation)")
        ax.set_ylabel(f"{what} (log scale)" if what
                      else "best F so far, re-simulated in double (log scale)")
    ax.set_title(f"Convergence: {run.title}")
    ax.grid(True, which="both", alpha=0.25)
    tw = run.sc.get("terminal_weight")
    pw = run.sc.get("penalty_weight")
    note = (f"the planner's own cost ({what}), not F" if metres
            else "F = Eq. (3) weighted sum + terminal penalties")
    if tw and not metres:
        note += f" ({tw:.0e} x goal deviation)"
    if pw and not metres:
        note += f" + constraint penalties ({pw:.0e} x violation)"
    fig.text(0.5, 0.005, note, ha="center", va="bottom", fontsize=8.5, color="0.3")
    _fixed_margins(fig, bottom=0.8)
    return fig


_BUILDERS = {
    "terrain3d": _fig_terrain3d, "topview": _fig_topview, "speed": _fig_speed,
    "acceleration": _fig_acceleration, "distance": _fig_distance,
    "convergence": _fig_convergence,
}


_PAD_INCHES = 0.15      # round the tight box of a figure
PNG_COMPRESS_LEVEL = 2  # zlib: as fast as its fastest, 2-3x faster than savefig's 6 on the top view


def _save(fig, base: Path, formats, tight=False) -> List[Path]:
    out = []
    kw = {"bbox_inches": "tight", "pad_inches": _PAD_INCHES} if tight else {}
    for fmt in formats:
        fmt = fmt.lstrip(".")
        p = base.with_suffix("." + fmt)
        if not (fmt == "png" and tight and _save_tight_png(fig, p)):
            fig.savefig(p, format=fmt, **kw)
        out.append(p)
    plt.close(fig)
    return out


def _fixed_margins(fig, left=1.0, right=0.35, bottom=0.75, top=0.7, hspace=None):
    """Margins in inches that hold any axis labels, titles and legends the run figures
    have, in place of tight_layout, which lays every text out once more only to place
    the axes. The whitespace this leaves is cut off when the figure is saved
    (_save_tight_png), so the picture is as tight as tight_layout's."""
    w, h = fig.get_size_inches()
    fig.subplots_adjust(left=left / w, right=1 - right / w, bottom=bottom / h,
                        top=1 - top / h, hspace=hspace)


def _save_tight_png(fig, path: Path) -> bool:
    """Write `fig` cut to what is drawn on it, padded, drawing it once: savefig with
    bbox_inches="tight" draws it twice and lays every text out a third time to find the
    box. The box is where the pixels differ from the figure's face colour. False, and
    nothing written, when something is drawn on the figure's edge, which may be cut
    (savefig would enlarge the canvas to hold it; the caller then lets savefig do that)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    dpi = matplotlib.rcParams["savefig.dpi"]
    dpi = fig.dpi if dpi == "figure" else float(dpi)
    fig.dpi = dpi
    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    pixels = np.asarray(renderer.buffer_rgba())
    height, width = pixels.shape[:2]
    # What may lie wholly outside the canvas, where no pixel shows it: legends and texts
    # (their boxes are known once drawn).
    placed = [*fig.legends, *fig.texts, *(a.get_legend() for a in fig.axes),
              *(t for a in fig.axes for t in (a.title, a._left_title, a._right_title,
                                              a.xaxis.label, a.yaxis.label,
                                              a.xaxis.offsetText, a.yaxis.offsetText))]
    for artist in placed:
        if artist is not None and artist.get_visible() and (artist.get_text() if hasattr(
                artist, "get_text") else True):
            box = artist.get_window_extent(renderer)
            if box.x0 < 0 or box.y0 < 0 or box.x1 > width or box.y1 > height:
                return False
    face = np.round(np.asarray(matplotlib.colors.to_rgba(fig.get_facecolor(), 1.0)) * 255)
    face = face.astype(np.uint8)
    ink = (pixels != face).any(axis=2)
    rows, cols = np.flatnonzero(ink.any(axis=1)), np.flatnonzero(ink.any(axis=0))
    if rows.size == 0:
        rows, cols = np.array([0, height - 1]), np.array([0, width - 1])
    elif rows[0] == 0 or cols[0] == 0 or rows[-1] == height - 1 or cols[-1] == width - 1:
        return False
    pad = int(round(_PAD_INCHES * dpi))
    top, bottom = int(rows[0]) - pad, int(rows[-1]) + 1 + pad
    left, right = int(cols[0]) - pad, int(cols[-1]) + 1 + pad
    cut = np.empty((bottom - top, right - left, 4), dtype=np.uint8)
    cut[...] = face    # the padding past the figure's edges
    r0, c0 = max(top, 0), max(left, 0)
    r1, c1 = min(bottom, height), min(right, width)
    cut[r0 - top:r1 - top, c0 - left:c1 - left] = pixels[r0:r1, c0:c1]
    from PIL import Image, PngImagePlugin
    info = PngImagePlugin.PngInfo()
    info.add_text("Software", f"Matplotlib version{matplotlib.__version__}, https://matplotlib.org/")
    # An opaque figure (every pixel's alpha 255) is written as RGB: a quarter less to
    # filter and compress than savefig's RGBA, the same picture.
    opaque = bool((cut[..., 3] == 255).all())
    Image.fromarray(cut[..., :3] if opaque else cut).save(
        path, format="png", dpi=(dpi, dpi), pnginfo=info, compress_level=PNG_COMPRESS_LEVEL)
    return True


# --------------------------------------------------------------------------- public
def plot_run(run_dir, formats: Sequence[str] = ("png",), html: bool = False,
             world=None, names: Optional[Sequence[str]] = None) -> List[Path]:
    """Draw every figure of a saved run next to its result.json; return the paths written.

    `formats` are matplotlib file formats ("png", "pdf", "svg"); with `html` the
    interactive page view.html (agplan.report.view) is written too. `world` (a World or the path of a
    world .npz) overrides the world named in result.json: a run planned on a world built
    in Python records none, and a world file may have moved. `names` draws only those of
    FIGURES (in FIGURES' order)."""
    if isinstance(formats, str):
        formats = (formats,)
    if names is not None:
        unknown = [n for n in names if n not in FIGURES]
        if unknown:
            raise ValueError(f"names: {unknown} are not figures of a run (FIGURES: "
                             f"{', '.join(FIGURES)})")
    run = _Run(run_dir, world=world)
    written: List[Path] = []
    with plt.rc_context(_RC):
        for name in FIGURES if names is None else [n for n in FIGURES if n in names]:
            fig = _BUILDERS[name](run)
            written += _save(fig, run.dir / name, formats, tight=True)
    if html:
        from .page import view
        written.append(view(run.dir, world=run.world))
    return written


# Bright colours that read on the black roads and differ from the no-fly orange and the
# goal green (in a comparison the colour is the run; solid/dashed is UAV/UGV).
_COMPARE_COLORS = ["#e6194b", "#00b8d9", "#ffd400", "#a05eff", "#7ed321", "#ff66cc",
                   "#8c564b", "#4363d8", "#ffffff", "#808000"]


def plot_comparison(run_dirs: Sequence, labels: Sequence[str], out_path, title: str = None,
                    world=None) -> Path:
    """Overlay several runs on one top view: one colour per run, UAV solid, UGV dashed.

    The background (terrain, roads, no-fly zones) is the first run's world. The file format
    follows `out_path`'s suffix (PNG when it has none)."""
    run_dirs = list(run_dirs)
    labels = list(labels)
    if not run_dirs:
        raise ValueError("plot_comparison needs at least one run directory")
    if len(labels) != len(run_dirs):
        raise ValueError(f"{len(run_dirs)} run directories but {len(labels)} labels")
    out = Path(out_path)
    if not out.suffix:
        out = out.with_suffix(".png")
    runs = []
    for k, d in enumerate(run_dirs):
        runs.append(_Run(d, world=world if world is not None else
                         (runs[0].world if runs and _same_world(runs[0].doc, d) else None)))
    with plt.rc_context(_RC):
        fig, ax = plt.subplots(figsize=(10.0, 8.2))
        _draw_topview_background(ax, runs[0].world)
        handles = []
        for k, (run, lab) in enumerate(zip(runs, labels)):
            c = _COMPARE_COLORS[k % len(_COMPARE_COLORS)]
            halo = [patheffects.withStroke(linewidth=4.0, foreground="0.55")]
            ax.plot(run.ugv[:, 0], run.ugv[:, 1], color=c, lw=2.4, ls=(0, (4, 2)), zorder=4,
                    path_effects=halo)
            ax.plot(run.uav[:, 0], run.uav[:, 1], color=c, lw=1.7, zorder=5,
                    path_effects=[patheffects.withStroke(linewidth=3.0, foreground="0.25")])
            ax.plot(run.uav[-1, 0], run.uav[-1, 1], "s", ms=10, mfc="none", mec=c, mew=1.8,
                    zorder=6)
            F = (run.doc.get("objective") or {}).get("F")
            extra = f", F = {_fmt_f(F)}" if F is not None else ""
            if run.doc.get("feasible") is False:
                extra += ", infeasible"
            handles.append(Line2D([], [], color=c, lw=2.2, label=f"{lab}{extra}"))
        _draw_markers_2d(ax, runs[0], with_labels=False)
        handles += [Line2D([], [], color="0.2", lw=1.7, label="UAV (solid)"),
                    Line2D([], [], color="0.2", lw=2.4, ls=(0, (4, 2)), label="UGV (dashed)"),
                    Patch(facecolor=NOFLY_COLOR, alpha=0.5, edgecolor=NOFLY_COLOR,
                          label="no-fly zone"),
                    Line2D([], [], ls="none", marker="o", ms=9, mfc="white", mec="black",
                           mew=2, label="start"),
                    Line2D([], [], ls="none", marker="*", ms=15, mfc=GOAL_COLOR, mec="black",
                           label="goal"),
                    Line2D([], [], ls="none", marker="s", ms=9, mfc="none", mec="0.2",
                           mew=1.8, label="end")]
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0),
                  borderaxespad=0, framealpha=0.95)
        ax.set_title(title or "Top view: " + " vs ".join(labels))
        fig.tight_layout()
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, bbox_inches="tight", pad_inches=0.15)
        plt.close(fig)
    return out


def _same_world(doc0: dict, run_dir) -> bool:
    try:
        doc = json.loads((Path(run_dir) / "result.json").read_text())
    except (OSError, ValueError):
        return False
    return (doc.get("world") or {}) == (doc0.get("world") or {})


# --------------------------------------------------------------------------- fleets


def plot_fleet(run_dir, formats: Sequence[str] = ("png",), world=None) -> List[Path]:
    """The figures of a saved fleet run (result.json with `fleet`, vehicles/*.csv): the top
    view with one colour per vehicle and the legend by name (a UGV thick, a UAV thin), each
    vehicle's speed, and the separation of each pair of one kind over time."""
    from ..io.fleet_results import load_fleet_result
    from ..io.results import load_world_for
    from ..model.fleet import closest_approach, vehicle_positions
    from ..world import World
    if isinstance(formats, str):
        formats = (formats,)
    run_dir = Path(run_dir)
    doc, fleet, states = load_fleet_result(run_dir)
    if world is None:
        world = load_world_for(doc)
    elif not isinstance(world, World):
        world = World.load(world)
    colour = {v.name: _COMPARE_COLORS[i % len(_COMPARE_COLORS)] for i, v in enumerate(fleet.vehicles)}
    t = np.arange(fleet.N + 1) * fleet.dt
    written: List[Path] = []
    with plt.rc_context(_RC):
        fig, ax = plt.subplots(figsize=(9.4, 8.2))
        _draw_topview_background(ax, world)
        for v in fleet.vehicles:
            s = states[v.name]
            ugv = v.kind == "ugv"
            ax.plot(s[:, 0], s[:, 1], color=colour[v.name], lw=3.2 if ugv else 1.6,
                    ls="-" if ugv else "--", zorder=4 if ugv else 5,
                    label=f"{v.name} ({v.kind}{', escorts ' + v.escorts if v.escorts else ''})")
            ax.plot(*v.start[:2], "o", ms=9, mfc="white", mec=colour[v.name], mew=2.0, zorder=7)
            ax.plot(*v.goal[:2], "*", ms=15, mfc=colour[v.name], mec="black", mew=0.8, zorder=8)
        ax.set_title(f"Top view: {fleet.name or 'fleet'} ({'feasible' if doc.get('feasible') else 'INFEASIBLE'})")
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0, framealpha=0.95)
        fig.tight_layout()
        written += _save(fig, run_dir / "topview", formats, tight=True)

        fig, ax = plt.subplots(figsize=(9.0, 4.2))
        for v in fleet.vehicles:
            s = states[v.name]
            ax.plot(t, s[:, 3] if v.kind == "uav" else s[:, 2], color=colour[v.name],
                    ls="--" if v.kind == "uav" else "-", label=v.name)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("speed (m/s)")
        ax.legend(loc="upper right", framealpha=0.95)
        ax.set_title("Speed of each vehicle")
        fig.tight_layout()
        written += _save(fig, run_dir / "speed", formats, tight=True)

        fig, ax = plt.subplots(figsize=(9.0, 4.2))
        pos = {v.name: vehicle_positions(world, v.kind, states[v.name]) for v in fleet.vehicles}
        for kind, d in (("uav", 3), ("ugv", 2)):
            vs = [v.name for v in fleet.of_kind(kind)]
            for i, a in enumerate(vs):
                for b in vs[i + 1:]:
                    dist = closest_approach(pos[a][:, :d], pos[b][:, :d])[0]
                    ax.plot(t[:-1], dist, ls="--" if kind == "uav" else "-", label=f"{a}-{b}")
            if len(vs) > 1:
                ax.axhline(fleet.separation.of(kind), color="black", lw=1.0,
                           ls="--" if kind == "uav" else "-", label=f"separation {kind}")
        ax.set_yscale("log")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("least distance within the step (m)")
        ax.set_title("Separation: UAV-UAV 3-D (dashed), UGV-UGV 2-D (solid)")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0, fontsize=8)
        fig.tight_layout()
        written += _save(fig, run_dir / "separation", formats, tight=True)
    return written


_EVENT_COLORS = {"nofly": NOFLY_COLOR, "block": "#e6194b"}


def plot_simulation(run_dir, formats: Sequence[str] = ("png",), world=None) -> List[Path]:
    """The figure `replans` of a simulated mission (agplan simulate): one top view per
    event, zoomed on where the pair was, with the plan before the event (thin, dashed),
    the plan after it (thick), the path flown until the replan (grey) and the event (a
    new no-fly zone orange, a road block red, a delay a ring where the pair waited)."""
    if isinstance(formats, str):
        formats = (formats,)
    run = _Run(run_dir, world=world)
    replans = run.doc.get("replans") or []
    if not replans:
        return []
    plans = [_Run(run.dir / "plans" / str(k), world=run.world) for k in range(len(replans) + 1)]
    cols = min(3, len(replans))
    rows = int(math.ceil(len(replans) / cols))
    dt = float(run.sc.get("dt", 0.2))
    with plt.rc_context(_RC):
        fig, axes = plt.subplots(rows, cols, figsize=(5.6 * cols, 5.4 * rows), squeeze=False)
        for j, entry in enumerate(replans):
            ax = axes[j // cols][j % cols]
            _draw_topview_background(ax, run.world)
            k = int(round(float(entry.get("t_replan", entry["t"])) / dt))
            before, after = plans[j], plans[j + 1]
            t0 = float(before.doc.get("t0_s", 0.0))
            ahead = slice(max(0, k - int(round(t0 / dt))), None)
            ax.plot(run.ugv[:k + 1, 0], run.ugv[:k + 1, 1], color="0.55", lw=3.0, zorder=3,
                    label="flown (UGV)")
            for r, ls, lw, tag in ((before, (0, (3, 2)), 1.4, "before"), (after, "-", 2.6, "after")):
                part = ahead if r is before else slice(None)
                ax.plot(r.ugv[part, 0], r.ugv[part, 1], color=UGV_COLOR, ls=ls, lw=lw, zorder=4,
                        label=f"UGV {tag}")
                ax.plot(r.uav[part, 0], r.uav[part, 1], color=UAV_COLOR, ls=ls, lw=lw * 0.8,
                        zorder=5, label=f"UAV {tag}")
            ev = entry["event"]
            here = run.ugv[k, :2]
            if ev["kind"] in _EVENT_COLORS:
                poly = np.asarray(ev["polygon"], float)
                c = _EVENT_COLORS[ev["kind"]]
                ax.add_patch(Polygon(poly, closed=True, facecolor=c, alpha=0.55, edgecolor="black",
                                     linewidth=1.8, hatch="//", zorder=6,
                                     label="new no-fly zone" if ev["kind"] == "nofly" else "road block"))
                focus = np.vstack([poly, here[None]])
            else:
                ax.plot(here[0], here[1], "o", ms=16, mfc="none", mec="#a05eff", mew=2.5,
                        zorder=7, label=f"delay {ev.get('s', 0):g} s")
                focus = here[None]
            ax.plot(here[0], here[1], "X", ms=11, mfc="white", mec="black", zorder=8,
                    label="replan")
            lo, hi = focus.min(axis=0) - 150.0, focus.max(axis=0) + 150.0
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
            stop = " (safe stop)" if entry.get("safe_stop") else ""
            ax.set_title(f"{j + 1}: {ev['kind']} at t = {float(entry['t']):g} s: "
                         f"{entry['status']}{stop}, F {_fmt_f(entry['F_before'] or math.nan)} -> "
                         f"{_fmt_f(entry['F_after'] or math.nan)}", fontsize=9.5)
            ax.legend(loc="upper left", fontsize=7.5, framealpha=0.9)
        for j in range(len(replans), rows * cols):
            axes[j // cols][j % cols].axis("off")
        fig.suptitle("Plans before and after each event")
        written = _save(fig, run.dir / "replans", formats, tight=True)
    return written
