"""plots.py redraws a run from its saved files alone: every figure is written and is a real,
reasonably sized PNG. A tiny fake run keeps this fast (no planner, no paper world)."""
import json
import math
import struct
import zlib
from types import SimpleNamespace

import numpy as np
import pytest

from agplan.report.results import save_result
from agplan.scenario import Limits, Scenario
from agplan.world import World, circle

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
FIGURES = ["terrain3d", "topview", "speed", "acceleration", "distance", "convergence"]


def png_info(path):
    """(width, height) of a PNG after checking its signature and its IHDR chunk's CRC."""
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE, f"{path.name} is not a PNG"
    length, kind = struct.unpack(">I4s", data[8:16])
    assert kind == b"IHDR" and length == 13
    ihdr = data[16:29]
    (crc,) = struct.unpack(">I", data[29:33])
    assert zlib.crc32(b"IHDR" + ihdr) & 0xFFFFFFFF == crc
    width, height = struct.unpack(">II", ihdr[:8])
    assert data.rstrip(b"\x00").endswith(b"IEND\xaeB`\x82"), f"{path.name} is truncated"
    return width, height


def fake_world(tmp_path):
    """40 x 50 cells of 5 m: a road along y = 100 m at elevation 0, a hill either side,
    one no-fly circle over the road."""
    rows, cols, cs = 40, 50, 5.0
    xs = np.arange(cols) * cs
    ys = np.arange(rows) * cs
    X, Y = np.meshgrid(xs, ys)
    drivable = np.abs(Y - 100.0) <= 12.0
    elev = 60.0 * np.exp(-((X - 80) ** 2 + (Y - 40) ** 2) / 900.0) \
        + 45.0 * np.exp(-((X - 180) ** 2 + (Y - 165) ** 2) / 700.0)
    elev = np.where(drivable, 0.0, elev + 4.0 * np.clip(np.abs(Y - 100.0) - 12.0, 0, 5) / 5)
    world = World(elev, drivable, cs, (0.0, 0.0), [circle(120.0, 100.0, 15.0, 16)])
    path = tmp_path / "world.npz"
    world.save(path)
    return world, path


def fake_run(tmp_path, name="run", feasible=True, history=None, wiggle=0.0, settings=None):
    """A straight 12 s drive along the road with the UAV 15-20 m above it, saved with the
    project's own writer (so the files are exactly what `agplan plan` writes)."""
    wpath = tmp_path / "world.npz"
    if not wpath.exists():
        fake_world(tmp_path)
    N, dt = 60, 0.2
    t = np.arange(N + 1) * dt
    s = np.clip(t / t[-1], 0, 1)
    v_profile = np.minimum(np.minimum(t, t[-1] - t) * 4.0, 20.0)
    x = 20.0 + 200.0 * (3 * s ** 2 - 2 * s ** 3)
    y_ugv = 100.0 + wiggle * np.sin(2 * math.pi * s)
    y_uav = y_ugv + 10.0 * np.sin(math.pi * s)
    z = 15.0 + 5.0 * np.sin(math.pi * s)
    uav = np.column_stack([x, y_uav, z, v_profile, np.zeros_like(t), np.zeros_like(t),
                           np.zeros_like(t)])
    ugv = np.column_stack([x, y_ugv, v_profile, np.zeros_like(t), np.zeros_like(t)])
    sc = Scenario(start_uav=(20.0, 100.0, 15.0), goal_uav=(220.0, 100.0, 15.0),
                  start_ugv=(20.0, 100.0), goal_ugv=(220.0, 100.0), N=N, dt=dt,
                  limits=Limits(ugv_lat_acc_max=math.inf), name="fake scenario")
    hist = [5e9, 2e9, 4e7, 3e6, 2.5e6, 2.5e6, 2.4e6] if history is None else history
    res = SimpleNamespace(
        planner="aiwpso", seed=7, status="solved", feasible=feasible, violations=[],
        settings={"particles": 10, "iterations": len(hist) - 1, **(settings or {})}, scenario=sc,
        objective={"F": 2.3e6, "F_UAV_D": 1e3}, metrics={"arrival_time_uav_s": 11.0,
                                                         "arrival_time_ugv_s": 11.0},
        runtime_s={"total": 0.1}, world_source={"kind": "npz", "path": str(wpath.resolve())},
        message="", history=np.asarray(hist), uav=uav, ugv=ugv, controls=np.zeros((N, 5)))
    out = tmp_path / name
    save_result(res, out)
    return out


@pytest.fixture(scope="module")
def plotted(tmp_path_factory):
    """One fake run, drawn once (PNG and SVG, plus the interactive view.html)."""
    from agplan.report.plots import plot_run
    run_dir = fake_run(tmp_path_factory.mktemp("plots"))
    return run_dir, plot_run(run_dir, formats=("png", "svg"), html=True)


@pytest.mark.slow
def test_plot_run_writes_every_figure_as_a_valid_png(plotted):
    run_dir, paths = plotted
    pngs = [p for p in paths if p.suffix == ".png"]
    assert [p.name for p in pngs] == [f + ".png" for f in FIGURES]
    for p in pngs:
        assert p.parent == run_dir and p.is_file()
        assert p.stat().st_size > 10_000, f"{p.name} is suspiciously small"
        w, h = png_info(p)
        assert 500 <= w <= 4000 and 300 <= h <= 4000, (p.name, w, h)


@pytest.mark.slow
def test_pngs_are_not_blank(plotted):
    import matplotlib.image as mimg
    for p in plotted[1]:
        if p.suffix == ".png":
            img = mimg.imread(p)
            assert img.ndim == 3 and img[..., :3].std() > 0.05, f"{p.name} looks blank"


def test_other_formats_and_html(plotted):
    run_dir, paths = plotted
    svgs = [p for p in paths if p.suffix == ".svg"]
    assert sorted(p.stem for p in svgs) == sorted(FIGURES)
    assert all(p.read_text()[:200].lstrip().startswith("<?xml") for p in svgs)
    html = run_dir / "view.html"
    assert html in paths
    text = html.read_text()
    assert "<html" in text and '<canvas id="gl">' in text and len(text) > 10_000
    assert "<script src" not in text   # the page's script is inlined


@pytest.mark.slow
def test_degenerate_history_and_infeasible_run(tmp_path):
    """An empty history and an infeasible run still draw; so does a flat history."""
    import matplotlib.pyplot as plt
    from agplan.report.plots import _fig_convergence, _Run, plot_run
    out = fake_run(tmp_path, name="empty", feasible=False, history=[])
    paths = plot_run(out, html=False)
    assert len(paths) == len(FIGURES) and all(p.stat().st_size > 10_000 for p in paths)
    assert "INFEASIBLE" in _Run(out).title
    flat = fake_run(tmp_path, name="flat", history=[3e6] * 4)
    fig = _fig_convergence(_Run(flat))
    lo, hi = fig.axes[0].get_ylim()
    assert lo < 3e6 < hi and hi / lo > 1.5
    plt.close(fig)


def test_baseline_history_says_what_it_is(tmp_path):
    """A history in metres (RRT*'s path length) is labelled as such, with no F line."""
    import matplotlib.pyplot as plt
    from agplan.report.plots import _fig_convergence, _Run
    what = "the UGV tree's best path length (m) after each improvement"
    out = fake_run(tmp_path, name="rrt", history=[1310.0, 1290.5, 1283.2],
                   settings={"history": what})
    fig = _fig_convergence(_Run(out))
    ax = fig.axes[0]
    assert "path length (m" in ax.get_ylabel() and "F" not in ax.get_ylabel()
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert len(labels) == 1 and labels[0].startswith(what)
    plt.close(fig)
    # APSO's history is in its segments' measure, not F; the saved plan's F is drawn beside.
    what = "sum over segments of each segment's best cost"
    fig = _fig_convergence(_Run(fake_run(tmp_path, name="apso", settings={"history": what})))
    ax = fig.axes[0]
    assert ax.get_ylabel().startswith(what) and "best F" not in ax.get_ylabel()
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels[0].startswith(what) and labels[1].startswith("F of the saved trajectory")
    plt.close(fig)
    fig = _fig_convergence(_Run(fake_run(tmp_path, name="swarm")))
    assert fig.axes[0].get_ylabel().startswith("best F")
    plt.close(fig)


def test_world_override_and_saved_world_key(plotted):
    from agplan.report.plots import _Run
    run_dir = plotted[0]
    doc = json.loads((run_dir / "result.json").read_text())
    assert doc["world"]["kind"] == "npz"
    world = World.load(doc["world"]["path"])
    assert _Run(run_dir, world=world).world is world
    assert _Run(run_dir).world.shape == world.shape


def test_plot_comparison(tmp_path):
    from agplan.report.plots import plot_comparison
    a = fake_run(tmp_path, "a")
    b = fake_run(tmp_path, "b", wiggle=8.0, feasible=False)
    out = plot_comparison([a, b], ["AIWPSO", "PSO"], tmp_path / "figs" / "compare.png")
    assert out == tmp_path / "figs" / "compare.png"
    w, h = png_info(out)
    assert w >= 600 and h >= 500 and out.stat().st_size > 10_000
    # No suffix: PNG is added.
    assert plot_comparison([a], ["one"], tmp_path / "single").suffix == ".png"
    with pytest.raises(ValueError):
        plot_comparison([a, b], ["only one label"], tmp_path / "bad.png")
    with pytest.raises(ValueError):
        plot_comparison([], [], tmp_path / "none.png")


def test_link_distance_uses_height_over_the_ground_under_the_ugv(plotted):
    from agplan.report.plots import _Run
    run = _Run(plotted[0])
    d = run.link_distance()
    ground = run.world.height(run.ugv[:, 0], run.ugv[:, 1])
    expect = np.sqrt((run.uav[:, 0] - run.ugv[:, 0]) ** 2 + (run.uav[:, 1] - run.ugv[:, 1]) ** 2
                     + (run.uav[:, 2] - ground) ** 2)
    np.testing.assert_allclose(d, expect)
    np.testing.assert_allclose(run.t, np.arange(len(d)) * 0.2, atol=1e-12)
    assert "Fake scenario" in run.title and "AIWPSO" in run.title and "seed 7" in run.title


def test_a_tight_png_cut_from_one_drawing_is_the_one_savefig_draws_twice(tmp_path):
    # _save_tight_png draws once and cuts the box of what is drawn out of the pixels;
    # savefig with bbox_inches="tight" draws twice and boxes the texts' full heights. The
    # same size to a few pixels (a text's box is a little taller than its ink), the same
    # picture.
    import matplotlib.image as mimg
    import matplotlib.pyplot as plt
    from agplan.report import plots
    run = plots._Run(fake_run(tmp_path))
    with plt.rc_context(plots._RC):
        fig = plots._fig_speed(run)
        fig.savefig(tmp_path / "twice.png", bbox_inches="tight", pad_inches=plots._PAD_INCHES)
        assert plots._save_tight_png(fig, tmp_path / "once.png")
        plt.close(fig)
    a, b = mimg.imread(tmp_path / "twice.png"), mimg.imread(tmp_path / "once.png")
    from PIL import Image
    with Image.open(tmp_path / "once.png") as im:   # opaque: RGB, at the dpi it was drawn at
        assert im.mode == "RGB" and round(im.info["dpi"][0]) == 150
    assert abs(a.shape[0] - b.shape[0]) <= 12 and abs(a.shape[1] - b.shape[1]) <= 12, \
        (a.shape, b.shape)

    def inked(img):   # the picture cut to its ink (what differs from white)
        ink = (img[..., :3] < 0.999).any(axis=2)
        r, c = np.flatnonzero(ink.any(axis=1)), np.flatnonzero(ink.any(axis=0))
        return img[r[0]:r[-1] + 1, c[0]:c[-1] + 1, :3]
    a, b = inked(a), inked(b)
    assert abs(a.shape[0] - b.shape[0]) <= 1 and abs(a.shape[1] - b.shape[1]) <= 1
    # Padded by _PAD_INCHES on every side: the ink starts that far in.
    assert abs(mimg.imread(tmp_path / "once.png").shape[0] - b.shape[0]
               - 2 * plots._PAD_INCHES * 150) <= 2
    # A sub-pixel shift at most: in blocks of 8 x 8 pixels the ink is where it was.
    h, w = min(a.shape[0], b.shape[0]) // 8 * 8, min(a.shape[1], b.shape[1]) // 8 * 8

    def blocks(img):
        ink = 1.0 - img[:h, :w, :3].mean(axis=2)
        return ink.reshape(h // 8, 8, w // 8, 8).mean(axis=(1, 3))
    diff = np.abs(blocks(a) - blocks(b)).mean()
    assert diff < 0.1 * blocks(a).mean(), (diff, blocks(a).mean())


def test_what_sticks_out_of_the_figure_is_left_to_savefig(tmp_path):
    # A legend placed past the right edge: cutting the pixels would lose it, so
    # _save_tight_png declines and _save's savefig enlarges the canvas to hold it.
    import matplotlib.pyplot as plt
    from agplan.report import plots
    fig, ax = plt.subplots(figsize=(4, 3))
    ax.plot([0, 1], [0, 1], label="a line with a long name")
    ax.legend(loc="upper left", bbox_to_anchor=(1.3, 1.0))
    assert not plots._save_tight_png(fig, tmp_path / "out.png")
    assert not (tmp_path / "out.png").exists()
    (path,) = plots._save(fig, tmp_path / "out", ("png",), tight=True)
    assert png_info(path)[0] > 4 * 100   # wider than the 4-inch figure at 100 dpi


def test_plot_run_draws_the_figures_asked_for(tmp_path):
    from agplan.report.plots import plot_run, prepare
    run_dir = fake_run(tmp_path)
    world = World.load(tmp_path / "world.npz")
    prepare(world)
    paths = plot_run(run_dir, world=world, names=["distance", "topview"])
    assert [p.name for p in paths] == ["topview.png", "distance.png"]   # FIGURES' order
    assert not (run_dir / "speed.png").exists()
    with pytest.raises(ValueError, match="names.*'speeds'"):
        plot_run(run_dir, world=world, names=["speeds"])
