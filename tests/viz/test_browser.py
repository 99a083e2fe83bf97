"""The HTML views and reports in a real browser: Debian's headless Chromium, driven by
Playwright (never a browser that Playwright downloads).

These tests fail, loudly, when Chromium or Playwright is missing: ``make test`` installs both
(``apt-get install chromium`` and the ``browser`` extra). Set ``NANONAV_CHROMIUM`` to use
another binary. ``NANONAV_UPDATE_SCREENSHOT=1`` also writes the README's picture,
``docs/img/view.png``, from the view test.
"""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from nanonav.bench.report_html import cell_flights, render_html
from nanonav.bench.results import load_results
from nanonav.cli import main
from nanonav.viz.html import DIV_ID, Flight, build_view, write_view
from nanonav.world import ScenarioSpec, generate

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = os.environ.get("NANONAV_CHROMIUM", "/usr/bin/chromium")
#: Headless as root, nothing that talks to the network, no GPU (software WebGL).
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
#: The README's command, as the test runs it (scene 3 of the difficult mixed 100 mm family).
SCENE_ARGS = ["scene", "generate", "--size", "100", "--kind", "mixed", "--difficulty",
              "difficult", "--seed", "3"]
VIEW_PLANNERS = "astar,rrtstar,apf,greedy"


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    """One Chromium for the module, with a fresh profile folder (``--user-data-dir``)."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.fail("playwright is not installed: run `make install` (the 'browser' extra, "
                    "pip install -e '.[browser]')")
    if not (os.path.isfile(CHROMIUM) and os.access(CHROMIUM, os.X_OK)):
        pytest.fail(f"no Chromium at {CHROMIUM}: run `make test` (it installs Debian's "
                    "package) or `apt-get install -y chromium`, or set NANONAV_CHROMIUM")
    with sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(
            str(tmp_path_factory.mktemp("chromium-profile")), executable_path=CHROMIUM,
            headless=True, args=FLAGS, viewport={"width": 1200, "height": 800})
        try:
            yield ctx
        finally:
            ctx.close()


class Opened:
    """A page with its console errors, uncaught exceptions and any request it tried."""

    def __init__(self, browser, path: Path, ready: str) -> None:
        self.errors: list[str] = []
        self.requests: list[str] = []
        self.page = page = browser.new_page()
        page.on("console", lambda m: m.type == "error" and self.errors.append(m.text))
        page.on("pageerror", lambda e: self.errors.append(str(e)))
        page.route("**/*", self._route)
        t0 = time.perf_counter()
        page.goto(path.as_uri())
        page.wait_for_function(ready, timeout=30_000)
        self.load_s = time.perf_counter() - t0

    def _route(self, route) -> None:
        url = route.request.url
        if url.startswith("file://"):
            self.requests.append(url)
            route.continue_()
        else:  # nothing may leave the machine
            self.requests.append(url)
            route.abort()

    def js(self, expr: str, arg=None):
        return self.page.evaluate(expr, arg)


_VIEW_READY = (f"() => {{ const g = document.getElementById('{DIV_ID}'); return g && "
               "g._fullLayout && g._fullData && g.querySelector('canvas') !== null; }")
_ROLE = ("([role, nav]) => document.getElementById('" + DIV_ID + "')._fullData.filter(t => "
         "t.meta && t.meta.role === role && (!nav || t.meta.navigator === nav))"
         ".map(t => ({name: t.name, visible: t.visible, x: Array.from(t.x || []), "
         "y: Array.from(t.y || []), z: Array.from(t.z || []), "
         "cd: t.customdata ? Array.from(t.customdata, r => Array.from(r)) : null}))")


def _pixels_vary(png: bytes) -> tuple[float, float]:
    """(grey-level standard deviation, share of non-white pixels) of a PNG screenshot."""
    import io

    from PIL import Image

    grey = np.asarray(Image.open(io.BytesIO(png)).convert("L"), dtype=float)
    return float(grey.std()), float((grey < 240).mean())


@pytest.fixture(scope="module")
def flown_view(tmp_path_factory):
    """The README's commands: a generated scene flown by four planners, viewed."""
    d = tmp_path_factory.mktemp("view")
    scene, out = d / "scene.json", d / "view.html"
    assert main([*SCENE_ARGS, "-o", str(scene)]) == 0
    assert main(["view", str(scene), "--planner", VIEW_PLANNERS, "-o", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def view_page(browser, flown_view):
    """The view, loaded once for the tests below (each checks what it changes)."""
    o = Opened(browser, flown_view, _VIEW_READY)
    yield o
    o.page.close()


def test_view_loads_offline_without_errors_one_trace_per_navigator(view_page, flown_view):
    o = view_page
    assert o.errors == []
    assert o.requests == [flown_view.as_uri()]  # plotly.js is inside the file
    flown = o.js(_ROLE, ["flown", None])
    assert [t["name"].split(" ")[0] for t in flown] == VIEW_PLANNERS.split(",")
    legend = o.js("() => [...document.querySelectorAll('.legendtext')].map(e => "
                  "e.textContent)")
    assert all(t["name"] in legend for t in flown)
    png = o.page.screenshot()
    std, ink = _pixels_vary(png)
    assert std > 15 and ink > 0.05, (std, ink)


def test_slider_and_play_move_the_robot_marker(view_page):
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    o = view_page
    (before,) = o.js(_ROLE, ["robot", "astar"])
    o.js(f"() => {{ window.animated = 0; document.getElementById('{DIV_ID}')"
         ".on('plotly_animated', () => window.animated++); }")
    rail = o.page.locator(".slider-rail-rect").bounding_box()
    o.page.mouse.click(rail["x"] + 0.5 * rail["width"], rail["y"] + rail["height"] / 2)
    o.page.wait_for_function(f"() => document.getElementById('{DIV_ID}')"
                             ".layout.sliders[0].active > 0")
    o.page.wait_for_function("() => window.animated > 0", timeout=30_000)  # the jump is drawn
    (after,) = o.js(_ROLE, ["robot", "astar"])
    label = o.js(f"() => {{ const g = document.getElementById('{DIV_ID}'); "
                 "return g.layout.sliders[0].steps[g.layout.sliders[0].active].label; }")
    start = [before[a][0] for a in "xyz"]
    moved = [after[a][0] for a in "xyz"]
    assert np.linalg.norm(np.subtract(moved, start)) > 5.0  # mm
    assert after["cd"][0][1] <= float(label)  # the marker shows its own flight time
    assert before["cd"][0][1] == 0.0
    if os.environ.get("NANONAV_UPDATE_SCREENSHOT"):  # the README's picture: robots mid-flight
        target = ROOT / "docs" / "img" / "view.png"
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(o.page.screenshot())
    # Play runs on from there; pause stops it.
    active = o.js(f"() => document.getElementById('{DIV_ID}').layout.sliders[0].active")
    advanced = f"() => document.getElementById('{DIV_ID}').layout.sliders[0].active > {active}"
    for _ in range(3):  # on a loaded machine a click during a redraw can be dropped: click again
        o.page.get_by_text("play", exact=True).click()
        try:
            o.page.wait_for_function(advanced, timeout=10_000)
            break
        except PlaywrightTimeout:
            continue
    assert o.js(advanced), "play did not advance the slider"
    o.page.get_by_text("pause", exact=True).click()
    assert o.errors == []


def test_legend_click_hides_a_navigator(view_page):
    o = view_page
    (apf,) = o.js(_ROLE, ["flown", "apf"])
    # force: plotly lays a transparent toggle over each entry (a user clicks that)
    o.page.locator(".legendtext", has_text=apf["name"]).click(force=True)
    o.page.wait_for_timeout(700)  # plotly waits out the double-click delay
    (hidden,) = o.js(_ROLE, ["flown", "apf"])
    (marker,) = o.js(_ROLE, ["robot", "apf"])
    assert hidden["visible"] == "legendonly" and marker["visible"] == "legendonly"
    (plan,) = o.js(_ROLE, ["plan", "astar"])
    assert plan["visible"] == "legendonly"  # plans are drawn on demand
    o.page.locator(".legendtext", has_text="astar plan").click(force=True)
    o.page.wait_for_timeout(700)
    assert o.js(_ROLE, ["plan", "astar"])[0]["visible"] is True
    assert o.errors == []


def test_a_128_robot_view_opens_in_seconds(browser, tmp_path):
    rng = np.random.default_rng(5)
    scene = generate(ScenarioSpec(size=100, kind="sphere", difficulty="simple", seed=1))
    walks = np.clip(np.cumsum(rng.normal(0, 0.5, (128, 1201, 3)), axis=1) + 50, 1, 99)
    flights = [Flight("swarm", w, robot=i, outcome="goal") for i, w in enumerate(walks)]
    path = write_view(build_view(scene, flights), tmp_path / "swarm.html")
    assert path.stat().st_size < 20e6
    o = Opened(browser, path, _VIEW_READY)
    try:
        assert o.errors == []
        assert o.load_s < 30.0, f"{o.load_s:.1f} s to draw"  # about 3 s on a quiet machine
        (robots,) = o.js(_ROLE, ["robot", "swarm"])
        assert len(robots["x"]) == 128
    finally:
        o.page.close()


def test_html_report_sorts_tables_and_draws_path_figures(browser, tmp_path):
    out = tmp_path / "hard"
    shutil.copytree(ROOT / "results" / "hard", out)
    page_path = render_html(out)
    o = Opened(browser, page_path, "() => document.querySelector('table.sortable') !== null")
    try:
        first = o.page.locator("table.sortable").first
        column = ("() => [...document.querySelector('table.sortable').tBodies[0].rows]"
                  ".map(r => r.cells[2].dataset.sort === undefined ? null : "
                  "parseFloat(r.cells[2].dataset.sort))")
        first.locator("th").nth(2).click()
        up = o.js(column)
        assert up == sorted(up) and len(set(up)) > 1
        first.locator("th").nth(2).click()
        assert o.js(column) == sorted(up, reverse=True)
        assert first.locator("th").nth(2).get_attribute("aria-sort") == "descending"
        plot = o.page.locator("figure.view .plot").first
        plot.scroll_into_view_if_needed()
        o.page.wait_for_function("() => { const g = document.querySelector('figure.view .plot');"
                                 " return g._fullData && g.querySelector('canvas'); }",
                                 timeout=30_000)
        navigators = o.js("() => document.querySelector('figure.view .plot')._fullData"
                          ".filter(t => t.meta && t.meta.role === 'flown').length")
        res = load_results(out)
        per_cell = {len({f.navigator for f in flights})
                    for _, flights, _ in cell_flights(res).values()}
        assert navigators in per_cell and navigators > 1  # every planner that flew the scene
        assert o.errors == []
        assert all(u.startswith("file://") for u in o.requests)
    finally:
        o.page.close()
