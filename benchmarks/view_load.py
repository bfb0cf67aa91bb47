"""How long `agplan view`'s page takes to become interactive, in headless Chromium.

    python benchmarks/view_load.py                  # plans Experiment 1 (seed 1), loads its page
    python benchmarks/view_load.py --page DIR/view.html --loads 9

The browser is tests/test_view_browser.py's: Debian's /usr/bin/chromium through playwright,
WebGL in SwiftShader (software; this machine has no GPU), a 1400 x 850 window, a fresh
browser context (no cache) per load.

"Interactive" is the time from navigation start to the page's `agplan:ready` mark, which
view.js sets in the first animation frame after all of: the 3-D scene's first frame drawn
and rasterised (a pixel read back, which waits for it; gl.finish does not in SwiftShader),
the time series drawn, the #time control's listener attached.
To show that the control then responds, each load also times one step of it: from the
`input` event on #time to the second animation frame after it (the frame with the moved
markers and cursor handed to the compositor).

The page's own marks split the time: `agplan:script` (the HTML, its data element included,
parsed, our script starting), `agplan:data` (the data parsed), `agplan:built` (the scene's
buffers and shaders made), `agplan:3d` (first 3-D frame rasterised), `agplan:series`,
`agplan:ready`, and `frame`: one whole frame drawn and rasterised on its own after the load
(`agplanView.frameMs()`, the best of five). A page without these marks (the plotly.js page
agplan wrote before) is timed by its `window.agplanView.readyMs` alone.
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ARGS = ["--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--disable-gpu-sandbox"]
MARKS = ("agplan:script", "agplan:data", "agplan:built", "agplan:series", "agplan:3d", "agplan:ready")
STEP_JS = """k => new Promise(done => { const s = document.getElementById('time'), t0 = performance.now();
    s.value = String(k); s.dispatchEvent(new Event('input'));
    requestAnimationFrame(() => requestAnimationFrame(() => done(performance.now() - t0))); })"""


def make_page(folder: Path) -> Path:
    """Experiment 1, seed 1, as `agplan plan` writes it (its view.html)."""
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1] / "python"))
    subprocess.run([sys.executable, "-m", "agplan.cli", "plan", "--experiment", "1", "--seed", "1",
                    "--no-plots", "--quiet", "--out", str(folder)], check=True, env=env)
    return folder / "view.html"


def load_once(browser, page_path: Path, step: int) -> dict:
    ctx = browser.new_context(viewport={"width": 1400, "height": 850})
    try:
        page = ctx.new_page()
        errors = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(page_path.resolve().as_uri(), wait_until="commit")
        page.wait_for_selector("body[data-ready='1']", timeout=120_000)
        marks = dict(page.evaluate("() => performance.getEntriesByType('mark')"
                                   ".map(m => [m.name, m.startTime])"))
        if "agplan:ready" not in marks:
            marks["agplan:ready"] = page.evaluate("window.agplanView.readyMs")
        marks["step"] = page.evaluate(STEP_JS, step)
        if page.evaluate("typeof (window.agplanView || {}).frameMs === 'function'"):
            marks["frame"] = min(page.evaluate("window.agplanView.frameMs()") for _ in range(5))
        if errors:
            raise RuntimeError(f"the page reported errors: {errors}")
        return marks
    finally:
        ctx.close()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--page", type=Path, help="a written view.html (default: Experiment 1's, planned now)")
    ap.add_argument("--loads", type=int, default=7)
    ap.add_argument("--step", type=int, default=120, help="the step #time is set to after loading")
    a = ap.parse_args(argv)
    if a.loads < 1:
        ap.error(f"--loads: at least 1, got {a.loads}")
    from playwright.sync_api import sync_playwright
    with tempfile.TemporaryDirectory(prefix="view-load-") as tmp:
        page = a.page if a.page is not None else make_page(Path(tmp) / "exp1")
        if not page.is_file():
            ap.error(f"--page {page}: no such file")
        print(f"page {page}: {page.stat().st_size / 1e6:.2f} MB; load average "
              f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}")
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=ARGS, headless=True)
            try:
                load_once(browser, page, a.step)   # warm-up: the browser's own start, not the page's
                runs = [load_once(browser, page, a.step) for _ in range(a.loads)]
            finally:
                browser.close()
    cols = [m for m in MARKS + ("step", "frame") if all(m in r for r in runs)]
    print("ms since navigation start (step: one #time input to its frame)")
    print(f"{'':>8}" + "".join(f"{c.replace('agplan:', ''):>9}" for c in cols))
    for k, r in enumerate(runs):
        print(f"{'load ' + str(k + 1):>8}" + "".join(f"{r[c]:9.0f}" for c in cols))
    for name, f in (("median", statistics.median), ("max", max)):
        print(f"{name:>8}" + "".join(f"{f([r[c] for r in runs]):9.0f}" for c in cols))
    ready = [r["agplan:ready"] for r in runs]
    print(f"interactive: median {statistics.median(ready) / 1000:.2f} s, max {max(ready) / 1000:.2f} s "
          f"over {len(runs)} loads")
    return 0


if __name__ == "__main__":
    sys.exit(main())
