"""view.html in a real browser: Debian's Chromium, headless, driven by playwright (the
browser `make deps` installs at /usr/bin/chromium; playwright's own downloads are never
used). The page must work from file:// alone, draw the paths, move the vehicles with the
time control and list a violation."""
import io
import shutil
from pathlib import Path

import numpy as np
import pytest

from agplan.check.verify import verify
from agplan.report.page import view
from test_plots import fake_run
from test_view import break_band, write_fleet

CHROMIUM = next((p for p in (shutil.which("chromium"), "/usr/bin/chromium") if p and Path(p).is_file()),
                None)
if CHROMIUM is None:
    pytest.skip("Debian's chromium is not installed (`make deps` installs it; apt-get install "
                "chromium)", allow_module_level=True)
sync_api = pytest.importorskip("playwright.sync_api",
                               reason="playwright is not installed (pip install '.[test]')")
Image = pytest.importorskip("PIL.Image")

# Software WebGL (no GPU here): SwiftShader must be allowed explicitly.
ARGS = ["--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--disable-gpu-sandbox"]


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
        yield b
        b.close()


class Page:
    """A loaded page with every request and console message it caused."""

    def __init__(self, browser, path):
        self.requests, self.console = [], []
        self.context = browser.new_context(viewport={"width": 1400, "height": 850})

        def route(r):   # nothing may leave the machine: record it, serve only file://
            self.requests.append(r.request.url)
            if r.request.url.startswith(("file:", "data:", "blob:")):
                r.continue_()
            else:
                r.abort()
        self.context.route("**/*", route)
        self.page = self.context.new_page()
        self.page.on("console", lambda m: self.console.append((m.type, m.text)))
        self.page.on("pageerror", lambda e: self.console.append(("pageerror", str(e))))
        self.page.goto(Path(path).resolve().as_uri())
        self.page.wait_for_selector("body[data-ready='1']", timeout=90_000)

    def settle(self):
        """Until plotly has drawn what the last change asked for (two animation frames)."""
        self.page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
        self.page.wait_for_timeout(300)

    def shot(self, selector="#view3d", tries=40):
        """A screenshot once the picture has settled: WebGL in software can take seconds
        for its first frame, so wait until two screenshots in a row agree."""
        self.settle()
        last = None
        for _ in range(tries):
            img = np.asarray(Image.open(io.BytesIO(self.page.locator(selector).screenshot()))
                             .convert("RGB"), dtype=int)
            if last is not None and np.array_equal(img, last) and img.std() > 5:
                return img
            last = img
            self.page.wait_for_timeout(250)
        return last

    def set_time(self, step):
        self.page.eval_on_selector("#time", "(e, k) => { e.value = String(k); "
                                   "e.dispatchEvent(new Event('input')); }", step)

    def errors(self):
        return [(kind, text) for kind, text in self.console if kind in ("error", "pageerror")]

    def close(self):
        self.context.close()


def near(img, hex_colour, tol=60):
    rgb = np.array([int(hex_colour[i:i + 2], 16) for i in (1, 3, 5)])
    return int((np.abs(img - rgb).sum(axis=-1) < tol).sum())


@pytest.fixture(scope="module")
def demo(browser, tmp_path_factory):
    """Experiment 1 planned on a small budget, as `agplan plan` writes it, loaded once."""
    from agplan.cli import main
    out = tmp_path_factory.mktemp("browser") / "demo"
    assert main(["plan", "--experiment", "1", "--seed", "1", "--particles", "20",
                 "--iterations", "5", "--no-plots", "--quiet", "--out", str(out)]) == 0
    pg = Page(browser, out / "view.html")
    yield pg
    pg.close()


def test_the_page_needs_no_network_and_logs_no_error(demo):
    assert demo.requests and all(u.startswith("file:") for u in demo.requests), demo.requests
    assert demo.errors() == []
    assert demo.page.locator("#verdict").inner_text() == "FEASIBLE"
    assert demo.page.locator("#time").get_attribute("max") == "500"
    # Hover on a path: t, speed, height over ground and link, from each point's own data.
    hover = demo.page.evaluate("""() => document.getElementById('view3d').data
        .filter(t => t.mode === 'lines' && t.legendgroup).map(t => [t.name, t.hovertemplate,
                                                                   t.customdata[100]])""")
    data = demo.page.evaluate("window.agplanView.data")
    by = {v["name"]: v for v in data["vehicles"]}
    for name, template, row in hover:
        for word in ("t = ", "speed = ", "height over ground", "link = "):
            assert word in template, (name, template)
        v = by[name.lower()]
        assert row[0] == data["t"][100] and row[1] == v["v"][100]
        assert row[3] == data["links"][0]["d"][100]


def test_the_screenshot_shows_the_paths(demo):
    pg = demo
    try:
        full = np.asarray(Image.open(io.BytesIO(pg.page.screenshot())).convert("L"), dtype=float)
        assert full.std() > 20, "the page looks blank"
        data = pg.page.evaluate("window.agplanView.data.vehicles.map(v => [v.name, v.color])")
        colours = dict(data)
        with_paths = pg.shot()
        # The same view with the two path traces hidden: the difference is the paths.
        pg.page.evaluate("""() => { const d = document.getElementById('view3d');
            const idx = d.data.map((t, i) => t.mode === 'lines' && t.legendgroup ? i : -1).filter(i => i >= 0);
            window._paths = idx; return Plotly.restyle(d, {visible: false}, idx); }""")
        without = pg.shot()
        for name in ("uav", "ugv"):
            gained = near(with_paths, colours[name]) - near(without, colours[name])
            assert gained > 300, f"the {name}'s path is not drawn ({gained} pixels of its colour)"
    finally:
        pg.page.evaluate("Plotly.restyle(document.getElementById('view3d'), {visible: true}, window._paths)")


def test_the_time_control_moves_the_vehicles(demo):
    pg = demo
    pg.set_time(0)
    at0 = pg.shot()
    readout0 = pg.page.locator("#readout").inner_text()
    pg.set_time(120)
    at120 = pg.shot()
    assert pg.page.locator("#readout").inner_text() != readout0
    assert "t =   24.0 s" in pg.page.locator("#readout").inner_text()
    # The markers (the traces after the paths) now stand at step 120 of each vehicle.
    moved = pg.page.evaluate("""() => { const v = window.agplanView.data.vehicles;
        const d = document.getElementById('view3d').data;
        return v.map(x => d.some(t => t.name === (x.name.toUpperCase()) + ' now'
                                    && t.x[0] === x.x[120] && t.y[0] === x.y[120])); }""")
    assert moved == [True, True]
    diff = np.abs(at0 - at120).sum(axis=-1) > 40
    assert diff.sum() > 100, "the two screenshots do not differ"
    # Where they differ is where the vehicles were and are: two small regions, not the
    # whole scene (the camera and the terrain stayed).
    assert diff.mean() < 0.05
    assert pg.errors() == []


def test_the_link_is_drawn(demo):
    """At the step of the longest link, hiding the link's line changes the picture."""
    pg = demo
    k = pg.page.evaluate("(() => { const d = window.agplanView.data.links[0].d; "
                         "return d.indexOf(Math.max(...d)); })()")
    pg.set_time(k)
    colour, index = pg.page.evaluate("""() => { const d = document.getElementById('view3d').data;
        const i = d.findIndex(t => t.name.startsWith('link ')); return [d[i].line.color, i]; }""")
    assert colour.startswith("rgb(")   # what plotly's WebGL lines can read
    with_link = pg.shot()
    pg.page.evaluate(f"Plotly.restyle(document.getElementById('view3d'), {{visible: false}}, [{index}])")
    without = pg.shot()
    pg.page.evaluate(f"Plotly.restyle(document.getElementById('view3d'), {{visible: true}}, [{index}])")
    changed = int((np.abs(with_link - without).sum(axis=-1) > 40).sum())
    assert changed > 30, f"the link ({colour}) is not drawn: {changed} pixels change without it"


def test_a_violation_is_listed_with_its_constraint(browser, tmp_path):
    run = fake_run(tmp_path)
    break_band(run)
    pg = Page(browser, view(run, verifier=verify))
    try:
        assert pg.page.locator("#verdict").inner_text() == "INFEASIBLE"
        rows = pg.page.locator("#violations tr.violation")
        texts = [rows.nth(i).inner_text() for i in range(rows.count())]
        band = [t for t in texts if t.startswith("band")]
        assert band and "uav" in band[0]
        # Clicking it moves the time control to its step.
        step = int(band[0].split("\t")[3])
        rows.nth(texts.index(band[0])).click()
        assert pg.page.locator("#time").input_value() == str(step)
        assert pg.errors() == []
    finally:
        pg.close()


def test_a_fleet_page_draws_every_vehicle(browser, tmp_path):
    run = fake_run(tmp_path)
    write_fleet(run)
    pg = Page(browser, view(run))
    try:
        assert pg.errors() == []
        legend = pg.page.locator("#view3d .legend").text_content()
        for name in ("g0 (UGV)", "a0 (UAV)", "g1 (UGV)", "a1 (UAV)"):
            assert name in legend
        assert "separation" in pg.page.locator("#violations").inner_text()
    finally:
        pg.close()


def test_a_simulate_runs_events_appear_at_their_time(browser, tmp_path):
    """Issue 20's events as result.json would record them: a zone from t = 6 s, a road
    block from t = 8 s, a delay; each column is shown from its time on."""
    import json
    run = fake_run(tmp_path)
    doc = json.loads((run / "result.json").read_text())
    doc["events"] = [{"t": 6.0, "nofly": [[150, 110], [170, 110], [170, 130], [150, 130]]},
                     {"t": 8.0, "block": [[200, 90], [210, 90], [210, 110], [200, 110]]},
                     {"t": 2.0, "delay": {"vehicle": "ugv", "s": 1.0}}]
    doc["replans"] = []
    (run / "result.json").write_text(json.dumps(doc))
    pg = Page(browser, view(run))
    try:
        shown = ("() => document.getElementById('view3d').data.filter(t => / from t = /.test(t.name))"
                 ".map(t => t.visible !== false)")
        pg.set_time(0)
        assert pg.page.evaluate(shown) == [False, False]
        pg.set_time(35)   # t = 7 s
        assert pg.page.evaluate(shown) == [True, False]
        pg.set_time(60)
        assert pg.page.evaluate(shown) == [True, True]
        assert pg.page.locator("#verdict").inner_text() in ("FEASIBLE", "INFEASIBLE")
        assert pg.errors() == []
    finally:
        pg.close()
