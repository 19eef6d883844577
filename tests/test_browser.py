"""The dashboard in a real browser: JupyterLab and Voila on loopback, Debian's chromium through playwright.

Opens a temporary copy of the app notebook, notebooks/dashboard.ipynb (the
committed file is never opened, so it cannot be saved over), in JupyterLab:
runs all its cells, moves a slider with the keyboard and checks that the
figure and the metrics line change, and times key press to repainted canvas
against a trivial ipympl slider with the same figure layout in the same
browser session (the goal is within 1.3x of the trivial one; the test only
fails beyond 3x, so a busy machine does not make it flaky). Then serves the
app with Voila as `make dashboard` does and, at the projector sizes 1024 x 768
and 1280 x 720, measures with bounding boxes that the figure and every
read-out lie inside the window and that no read-out's text is clipped; times
the first paint (against a trivial widget notebook's, which is mostly the
kernel's start); plays the arm; opens the heat map and times its update.
Every request to a host other than 127.0.0.1 is blocked, and the Voila app must make none.

WCAG 2.1 AA in the Voila app: axe-core (as axe-playwright-python bundles it) finds no serious or
critical violation at 1024 x 768, 1280 x 720 and 1920 x 1080, nor with every panel open; at
1920 x 1080 the figure uses the width and still fits the height; and one tuning change, the play
button and a panel are driven by the keyboard alone, with the focus visible.
"""

import secrets
import shutil
import statistics
from pathlib import Path

import nbformat
import pytest
from browser_support import (
    CHROMIUM,
    CHROMIUM_FLAGS,
    REDRAW_PROBE,
    baseline_notebook,
    block_other_hosts,
    browser_or_skip,
    canvas_picture,
    press_and_time_redraw,
    run_all_cells,
    start_lab,
    start_voila,
    wait_for_new_picture,
)
from nbformat.v4 import new_code_cell, new_notebook

pytestmark = [pytest.mark.browser, pytest.mark.slow]

sync_playwright, Axe = browser_or_skip("the browser tests need it")

NOTEBOOK = Path(__file__).resolve().parent.parent / "notebooks" / "dashboard.ipynb"
DASHBOARD_CANVAS = ".twolink-figure .jupyter-matplotlib-canvas-div > canvas:first-of-type"
HEAT_MAP_CANVAS = ".twolink-heat-map .jupyter-matplotlib-canvas-div > canvas:first-of-type"
DASHBOARD_HANDLE = ".twolink-kp1 .noUi-handle"
BASELINE_CANVAS = ".baseline-figure .jupyter-matplotlib-canvas-div > canvas:first-of-type"
BASELINE_HANDLE = ".baseline-slider .noUi-handle"
PROJECTORS = [(1024, 768), (1280, 720)]
WIDE = (1920, 1080)    # a common projector: there the figure uses the width
BLOCKING = ("serious", "critical")   # axe-core's impacts that fail the test
SAMPLES = 7            # key presses timed per slider
GOAL_RATIO = 1.3       # reported
FAIL_RATIO = 3.0       # asserted
TIMEOUT_MS = 90_000    # for a whole notebook to run on a loaded machine


def trivial_widget_notebook(path: Path) -> None:
    """One small widget and nothing else: its first paint in Voila is the kernel's start and the page's."""
    source = 'import ipywidgets\nlabel = ipywidgets.Label("ready")\nlabel.add_class("trivial-ready")\nlabel'
    notebook = new_notebook(cells=[new_code_cell(source)], metadata={
        "kernelspec": {"display_name": "Python 3 (ipykernel)", "language": "python", "name": "python3"}})
    nbformat.write(notebook, path)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("browser")
    shutil.copy(NOTEBOOK, folder / NOTEBOOK.name)
    baseline_notebook(folder / "baseline.ipynb")
    trivial_widget_notebook(folder / "trivial.ipynb")
    return folder


@pytest.fixture(scope="module")
def browser():
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_FLAGS, headless=True)
        yield browser
        browser.close()


@pytest.fixture(scope="module")
def blocked():
    return []


def new_page(browser, blocked, width=1500, height=1000):
    page = browser.new_page(viewport={"width": width, "height": height})
    page.add_init_script(REDRAW_PROBE)
    block_other_hosts(page, blocked)
    return page


def report(capsys, text):
    with capsys.disabled():
        print(f"\n[browser] {text}")


@pytest.fixture(scope="module")
def lab(folder):
    token = secrets.token_hex(16)
    server = start_lab(folder, token)
    try:
        server.wait_until_listening()
        yield f"http://127.0.0.1:{server.port}", token
    finally:
        server.stop()


def open_and_run(browser, blocked, lab, notebook, ready_selector, ready_text):
    url, token = lab
    page = new_page(browser, blocked)
    page.goto(f"{url}/lab/tree/{notebook}?reset&token={token}")
    page.wait_for_selector(".jp-Notebook", timeout=TIMEOUT_MS)
    run_all_cells(page)
    page.wait_for_function(
        "([selector, text]) => { const e = document.querySelector(selector); return e && e.innerText.includes(text); }",
        arg=[ready_selector, ready_text], timeout=TIMEOUT_MS)
    return page


def metrics(page):
    return page.inner_text(".twolink-metrics")


def wait_for_new_metrics(page, old):
    page.wait_for_function("old => document.querySelector('.twolink-metrics').innerText !== old", arg=old,
                           timeout=30_000)
    return metrics(page)


def first_paint_ms(page, selector):
    """Wait for the first paint of the canvas under ``selector``; ms since the navigation started."""
    page.wait_for_function(f"() => window.__redraws.some(d => d.canvas.closest('{selector}'))", timeout=TIMEOUT_MS)
    return page.evaluate(f"() => window.__redraws.find(d => d.canvas.closest('{selector}')).time")


def test_lab_dashboard_reacts_to_the_keyboard_as_fast_as_a_trivial_slider(browser, blocked, lab, capsys):
    # The last cell's output: with the saved outputs cleared first, it means the whole notebook has run.
    dashboard = open_and_run(browser, blocked, lab, NOTEBOOK.name, "body", "Kd2 slider: 0 to 0.4")
    dashboard.locator(".twolink-metrics").scroll_into_view_if_needed()
    before_text = metrics(dashboard)
    assert before_text.startswith("circle error RMS 2.76 mm, max 4.70 mm")
    before_picture = canvas_picture(dashboard, DASHBOARD_CANVAS)

    latency = [press_and_time_redraw(dashboard, DASHBOARD_HANDLE, DASHBOARD_CANVAS, "ArrowRight")]
    after_text = wait_for_new_metrics(dashboard, before_text)
    assert after_text.startswith("circle error RMS") and after_text != before_text   # Kp1 20 -> 20.5
    wait_for_new_picture(dashboard, DASHBOARD_CANVAS, before_picture)

    baseline = open_and_run(browser, blocked, lab, "baseline.ipynb", ".baseline-slider", "1.00")
    baseline.locator(BASELINE_CANVAS).scroll_into_view_if_needed()
    trivial = []
    for sample in range(SAMPLES):   # interleaved, so a load spike hits both alike
        key = "ArrowLeft" if sample % 2 == 0 else "ArrowRight"
        latency.append(press_and_time_redraw(dashboard, DASHBOARD_HANDLE, DASHBOARD_CANVAS, key))
        trivial.append(press_and_time_redraw(baseline, BASELINE_HANDLE, BASELINE_CANVAS, key))
    ratio = statistics.median(latency) / statistics.median(trivial)
    report(capsys, f"JupyterLab slider -> redraw, median of {len(latency)} / {len(trivial)} key presses: "
                   f"dashboard {statistics.median(latency):.0f} ms, trivial ipympl slider "
                   f"{statistics.median(trivial):.0f} ms, ratio {ratio:.2f} (goal <= {GOAL_RATIO}); "
                   f"dashboard samples {[round(v) for v in latency]}, trivial {[round(v) for v in trivial]}")
    assert ratio < FAIL_RATIO
    dashboard.close()
    baseline.close()


def inside(box, width, height, slack=0.5):
    return (box is not None and box["x"] >= -slack and box["y"] >= -slack
            and box["x"] + box["width"] <= width + slack and box["y"] + box["height"] <= height + slack)


def check_fits(page, width, height):
    """The figure, the metrics line and every read-out inside the window; no read-out clipped."""
    page.set_viewport_size({"width": width, "height": height})
    page.evaluate("() => window.scrollTo(0, 0)")
    page.wait_for_timeout(300)   # the page's layout follows the new size
    canvas = page.locator(DASHBOARD_CANVAS).bounding_box()
    assert inside(canvas, width, height), f"figure {canvas} outside {width} x {height}"
    assert inside(page.locator(".twolink-metrics").bounding_box(), width, height)
    readouts = page.locator(".twolink-app .widget-readout:visible").all()
    assert len(readouts) == 9   # six gains, the sample time, the limit, the arm time
    for readout in readouts:
        text = readout.inner_text()
        assert inside(readout.bounding_box(), width, height), f"read-out {text!r} outside {width} x {height}"
        clipped = readout.evaluate("e => e.scrollWidth > e.clientWidth")
        assert not clipped, f"read-out {text!r} is clipped at {width} x {height}"
    # Each stability bar spans its slider's track (within the handle's half width).
    for name in ("kp1", "ki2", "kd2"):
        bar = page.locator(f".twolink-band-{name} .twolink-band-bar").bounding_box()
        track = page.locator(f".twolink-{name} .noUi-target").bounding_box()
        assert abs(bar["x"] - track["x"]) <= 8 and abs(bar["x"] + bar["width"] - track["x"] - track["width"]) <= 8
    return canvas


def test_voila_app_fits_projectors_paints_fast_plays_and_maps(browser, blocked, folder, capsys):
    blocked_before = len(blocked)
    trivial_server = start_voila(folder, "trivial.ipynb")
    try:
        trivial_server.wait_until_listening()
        page = new_page(browser, blocked, *PROJECTORS[0])
        page.goto(f"http://127.0.0.1:{trivial_server.port}/", timeout=TIMEOUT_MS)
        page.wait_for_selector(".trivial-ready", timeout=TIMEOUT_MS)
        trivial_ms = page.evaluate("performance.now()")
        page.close()
    finally:
        trivial_server.stop()

    server = start_voila(folder, NOTEBOOK.name)   # as `make dashboard` serves it
    try:
        server.wait_until_listening()
        page = new_page(browser, blocked, *PROJECTORS[0])
        page.goto(f"http://127.0.0.1:{server.port}/", timeout=TIMEOUT_MS)
        paint_ms = first_paint_ms(page, ".twolink-figure")
        page.wait_for_function(
            "() => { const e = document.querySelector('.twolink-metrics'); return e && e.innerText.includes('RMS'); }",
            timeout=TIMEOUT_MS)
        assert "TuningDashboard()" not in page.inner_text("body"), "Voila should show no code"
        report(capsys, f"Voila first paint of the app {paint_ms / 1e3:.1f} s after navigation; a trivial widget "
                       f"notebook {trivial_ms / 1e3:.1f} s (kernel start and page): the app's own share about "
                       f"{(paint_ms - trivial_ms) / 1e3:.1f} s")
        for width, height in PROJECTORS:
            canvas = check_fits(page, width, height)
            report(capsys, f"{width} x {height}: figure at x {canvas['x']:.0f}-{canvas['x'] + canvas['width']:.0f}, "
                           f"y {canvas['y']:.0f}-{canvas['y'] + canvas['height']:.0f}; 9 read-outs inside, none clipped")

        # A key press changes the run: new metrics, new picture.
        before_text = metrics(page)
        before_picture = canvas_picture(page, DASHBOARD_CANVAS)
        latency = press_and_time_redraw(page, DASHBOARD_HANDLE, DASHBOARD_CANVAS, "ArrowRight")
        after_text = wait_for_new_metrics(page, before_text)
        assert after_text.startswith("circle error RMS") and after_text != before_text
        wait_for_new_picture(page, DASHBOARD_CANVAS, before_picture)

        # Play: the arm-time read-out runs and the figure is repainted frame after frame.
        arm_time = page.locator(".twolink-arm-time .widget-readout")
        start_time = arm_time.inner_text()
        since = page.evaluate("performance.now()")
        page.locator(".twolink-play button").first.click()
        page.wait_for_timeout(1500)
        page.locator(".twolink-play button").nth(1).click()   # pause
        frames = page.evaluate("since => window.__redraws.filter(d => d.time > since && "
                               "d.canvas.closest('.twolink-figure')).length", since)
        assert arm_time.inner_text() != start_time and frames >= 3, (start_time, frames)

        # The heat map: opened, then a gain outside its plane recomputes it.
        page.get_by_text("Live heat map: circle RMS").click()
        first_paint_ms(page, ".twolink-heat-map")
        page.locator(HEAT_MAP_CANVAS).scroll_into_view_if_needed()
        page.wait_for_timeout(500)
        heat_before = canvas_picture(page, HEAT_MAP_CANVAS)
        heat_ms = press_and_time_redraw(page, ".twolink-ki1 .noUi-handle", HEAT_MAP_CANVAS, "ArrowRight",
                                        timeout_ms=60_000)
        wait_for_new_picture(page, HEAT_MAP_CANVAS, heat_before)   # a fixed 300 ms once saw the old map again
        report(capsys, f"Voila slider -> redraw {latency:.0f} ms; {frames} frames in 1.5 s of play; heat map "
                       f"key press -> repainted map {heat_ms:.0f} ms; requests off the machine from the app: "
                       f"{len(blocked) - blocked_before}")
        page.close()
        # The course's template drops the Font Awesome CDN links of Voila's: an offline classroom loses nothing.
        assert blocked[blocked_before:] == [], blocked[blocked_before:]
    finally:
        server.stop()


def axe_violations(page):
    """axe-core's violations on the page as ``{rule (impact): nodes}``, and the serious or critical ones."""
    found = Axe().run(page).response["violations"]
    counts = {f"{v['id']} ({v['impact']})": len(v["nodes"]) for v in found}
    blocking = {f"{v['id']} ({v['impact']})": [node["target"] for node in v["nodes"]]
                for v in found if v["impact"] in BLOCKING}
    return counts, blocking


def focused(page):
    """What has the keyboard's focus: its accessible name (or text), and the outline it is drawn with."""
    return page.evaluate("""() => { const e = document.activeElement, s = getComputedStyle(e);
        return {name: e.getAttribute('aria-label') || e.innerText.trim().slice(0, 60), tag: e.tagName,
                outline: s.outlineStyle === 'none' ? 0 : parseFloat(s.outlineWidth)}; }""")


def tab_to(page, name, most=40):
    """Press Tab until the focus is on the control named ``name``; the presses it took."""
    for presses in range(1, most + 1):
        page.keyboard.press("Tab")
        if focused(page)["name"] == name:
            return presses
    raise AssertionError(f"Tab never reached {name!r} in {most} presses (last: {focused(page)})")


def test_voila_app_meets_wcag_aa_and_works_from_the_keyboard(browser, blocked, folder, capsys):
    server = start_voila(folder, NOTEBOOK.name)
    try:
        server.wait_until_listening()
        page = new_page(browser, blocked, *PROJECTORS[1])
        page.goto(f"http://127.0.0.1:{server.port}/", timeout=TIMEOUT_MS)
        page.wait_for_function(
            "() => { const e = document.querySelector('.twolink-metrics'); return e && e.innerText.includes('RMS'); }",
            timeout=TIMEOUT_MS)
        page.wait_for_timeout(500)
        for width, height in (*PROJECTORS, WIDE):
            page.set_viewport_size({"width": width, "height": height})
            page.evaluate("() => window.scrollTo(0, 0)")
            page.wait_for_timeout(300)
            counts, blocking = axe_violations(page)
            report(capsys, f"axe-core at {width} x {height}: {sum(counts.values())} nodes in {len(counts)} "
                           f"violations {counts or ''}")
            assert not blocking, f"{width} x {height}: {blocking}"
        # At 1920 x 1080 the figure spans most of the width, and still fits the height below the controls.
        canvas = page.locator(DASHBOARD_CANVAS).bounding_box()
        assert inside(canvas, *WIDE) and canvas["width"] > 0.85 * WIDE[0], canvas
        report(capsys, f"{WIDE[0]} x {WIDE[1]}: figure {canvas['width']:.0f} x {canvas['height']:.0f} px")

        # The keyboard alone: Tab from the top to Kp1, an arrow key changes the run.
        page.set_viewport_size({"width": PROJECTORS[1][0], "height": PROJECTORS[1][1]})
        page.evaluate("() => { document.activeElement.blur(); window.scrollTo(0, 0); }")
        presses = tab_to(page, "Kp1 (N m/rad)", most=5)
        assert focused(page)["outline"] >= 2, "the focus must be visible"
        before = metrics(page)
        page.keyboard.press("ArrowRight")
        after = wait_for_new_metrics(page, before)
        assert after != before and page.inner_text(".twolink-kp1 .widget-readout") == "20.5"
        # On to the play button (every control on the way has a name: axe says so), Enter plays the arm.
        arm_time = page.inner_text(".twolink-arm-time .widget-readout")
        more = tab_to(page, "play the arm")
        page.keyboard.press("Enter")
        page.wait_for_timeout(1000)
        tab_to(page, "stop and rewind the arm", most=1)
        page.keyboard.press(" ")
        assert page.inner_text(".twolink-arm-time .widget-readout") != arm_time
        # A panel opens from the keyboard too; and with every panel open, still no serious violation.
        tab_to(page, "Real joint: motor, gearbox, encoder", most=4)
        page.keyboard.press("Enter")
        page.wait_for_function("() => document.activeElement.getAttribute('aria-expanded') === 'true'", timeout=10_000)
        # The panels are an accordion: opening the next closes the heat map, so its first paint is awaited
        # before that click (clicked one after the other, on an overloaded machine, the paint once did not
        # come within the time-out).
        page.get_by_text("Live heat map: circle RMS").first.click()
        first_paint_ms(page, ".twolink-heat-map")
        page.get_by_text("Controller and reference").first.click()
        page.wait_for_timeout(500)
        counts, blocking = axe_violations(page)
        report(capsys, f"keyboard: Tab x {presses} to Kp1, ArrowRight changed the run; Tab x {more} on to play, "
                       f"Enter played, Space stopped; Enter opened a panel. axe-core with the panels open: "
                       f"{sum(counts.values())} nodes in {len(counts)} violations {counts or ''}")
        assert not blocking, blocking
        page.close()
    finally:
        server.stop()
