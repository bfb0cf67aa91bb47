"""view.html in a real browser: Debian's Chromium, headless, driven by playwright (the
browser `make deps` installs at /usr/bin/chromium; playwright's own downloads are never
used). The page must work from file:// alone, draw the paths, move the vehicles with the
time control and list a violation."""
import io
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from agplan.check.verify import verify
from agplan.report.page import view
from test_plots import fake_run
from test_view import break_band, fake_simulate, write_fleet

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
        """Until the page has drawn what the last change asked for (two animation frames)."""
        self.page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
        self.page.wait_for_timeout(300)

    def shot(self, selector="#view3d", tries=40):
        """A screenshot of the scene alone (the legend, which greys a hidden layer's row,
        hidden), once the picture has settled (two in a row agree)."""
        self.page.evaluate("document.getElementById('legend').style.visibility = 'hidden'")
        try:
            return self._shot(selector, tries)
        finally:
            self.page.evaluate("document.getElementById('legend').style.visibility = ''")

    def _shot(self, selector, tries):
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

    def layers(self, pattern=""):
        """{name: shown} of the scene's layers whose name matches `pattern` (a regex)."""
        return {l["name"]: l["shown"] for l in self.page.evaluate("window.agplanView.layers()")
                if re.search(pattern, l["name"])}

    def set_visible(self, name, on):
        self.page.evaluate("([n, on]) => window.agplanView.setVisible(n, on)", [name, on])

    def changed_without(self, name):
        """Pixels of the 3-D view that change when the layer `name` is hidden."""
        shown = self.shot()
        self.set_visible(name, False)
        try:
            hidden = self.shot()
        finally:
            self.set_visible(name, True)
        return int((np.abs(shown - hidden).sum(axis=-1) > 40).sum())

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


def test_hover_on_a_path_shows_its_point(demo):
    """The mouse over a vehicle's step 100: the tip names a vehicle and a step near it
    and shows that step's t, speed, height over ground and link from the data."""
    data = demo.page.evaluate("window.agplanView.data")
    by = {v["name"]: v for v in data["vehicles"]}
    for name in ("uav", "ugv"):
        x, y = demo.page.evaluate("([n, k]) => window.agplanView.project(n, k)", [name, 100])
        demo.page.mouse.move(x, y)
        demo.page.wait_for_timeout(100)
        tip = demo.page.locator("#tip").inner_text()
        m = re.match(r"(UAV|UGV) step (\d+)", tip)
        assert m, tip
        v, k = by[m.group(1).lower()], int(m.group(2))
        assert abs(k - 100) <= 5, tip
        for word, value in (("t = ", data["t"][k]), ("speed = ", v["v"][k]),
                            ("link = ", data["links"][0]["d"][k])):
            shown = float(re.search(re.escape(word) + r"(-?[\d.]+)", tip).group(1))
            assert shown == pytest.approx(value, abs=0.051), (word, tip)
        hog = by["uav"]["hog"][k]
        assert f"height over ground (under ugv) = {hog:.2f}" in tip or \
            f"uav height over ground = {hog:.2f}" in tip, tip
    demo.page.mouse.move(2, 2)


def test_the_screenshot_shows_the_paths(demo):
    pg = demo
    full = np.asarray(Image.open(io.BytesIO(pg.page.screenshot())).convert("L"), dtype=float)
    assert full.std() > 20, "the page looks blank"
    colours = dict(pg.page.evaluate("window.agplanView.data.vehicles.map(v => [v.name, v.color])"))
    with_paths = pg.shot()
    # The same view with the two paths hidden by their legend entries: the difference is
    # the paths.
    legend = pg.page.locator("#legend div")
    rows = [legend.nth(i) for i in range(legend.count()) if legend.nth(i).inner_text() in ("UAV", "UGV")]
    assert len(rows) == 2
    for row in rows:
        row.click()
    try:
        assert pg.layers("^U[AG]V$") == {"UAV": False, "UGV": False}
        without = pg.shot()
    finally:
        for row in rows:
            row.click()
    for name in ("uav", "ugv"):
        gained = near(with_paths, colours[name]) - near(without, colours[name])
        assert gained > 300, f"the {name}'s path is not drawn ({gained} pixels of its colour)"


def test_the_time_control_moves_the_vehicles(demo):
    pg = demo
    pg.set_time(0)
    at0 = pg.shot()
    readout0 = pg.page.locator("#readout").inner_text()
    pg.set_time(120)
    at120 = pg.shot()
    assert pg.page.locator("#readout").inner_text() != readout0
    assert "t =   24.0 s" in pg.page.locator("#readout").inner_text()
    # The markers stand at step 120 of each vehicle.
    data = pg.page.evaluate("window.agplanView.data.vehicles")
    markers = pg.page.evaluate("window.agplanView.markers()")
    assert [(m["name"], m["x"], m["y"]) for m in markers] == \
        [(v["name"], v["x"][120], v["y"][120]) for v in data]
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
    changed = pg.changed_without("links now")
    assert changed > 30, f"the link is not drawn: {changed} pixels change without it"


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
        # ... and it is marked in the scene.
        assert pg.layers("^violation$") == {"violation": True}
        assert pg.changed_without("violation") > 20
        assert pg.errors() == []
    finally:
        pg.close()


def test_a_fleet_page_draws_every_vehicle(browser, tmp_path):
    run = fake_run(tmp_path)
    write_fleet(run)
    pg = Page(browser, view(run))
    try:
        assert pg.errors() == []
        legend = pg.page.locator("#legend").inner_text()
        for name in ("g0 (UGV)", "a0 (UAV)", "g1 (UGV)", "a1 (UAV)"):
            assert name in legend
        assert "separation" in pg.page.locator("#violations").inner_text()
        assert len(pg.page.evaluate("window.agplanView.markers()")) == 4
    finally:
        pg.close()


def test_a_simulate_runs_events_and_replans_appear_at_their_time(browser, tmp_path):
    """A zone from t = 6 s, a road block from t = 8 s, a delay, and the replan at 6 s:
    each is shown from its time on, and the replan's row is listed."""
    run = fake_simulate(fake_run(tmp_path))
    pg = Page(browser, view(run))
    try:
        pattern = " from t = "
        zone, block, plan = "nofly from t = 6.0 s", "block from t = 8.0 s", "plan 0 from t = 6.0 s (nofly)"
        pg.set_time(0)
        assert pg.layers(pattern) == {zone: False, block: False, plan: False}
        pg.set_time(35)   # t = 7 s
        assert pg.layers(pattern) == {zone: True, block: False, plan: True}
        pg.set_time(60)
        assert pg.layers(pattern) == {zone: True, block: True, plan: True}
        for name in (zone, block, plan):   # each is drawn, not only switched on
            assert pg.changed_without(name) > 30, name
        rows = pg.page.locator("#replans").inner_text()
        assert "plan 0" in rows and "solved" in rows and "ugv stands 1.0 s" in rows
        assert pg.page.locator("#verdict").inner_text() in ("FEASIBLE", "INFEASIBLE")
        assert pg.errors() == []
    finally:
        pg.close()


def test_a_baseline_runs_page(browser, tmp_path):
    """An RRT* run (a baseline: a path of its own, or none within its time) draws too."""
    from agplan.cli import main
    out = tmp_path / "rrt"
    assert main(["plan", "--experiment", "1", "--seed", "1", "--planner", "rrtstar",
                 "--time-limit", "0.5", "--no-plots", "--quiet", "--out", str(out)]) in (0, 3)
    pg = Page(browser, out / "view.html")
    try:
        assert pg.errors() == []
        assert "rrtstar" in pg.page.locator("#title").inner_text()
        assert pg.changed_without("terrain (roads grey)") > 10_000
    finally:
        pg.close()
