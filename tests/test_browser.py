"""The dashboard in a real browser: JupyterLab and Voila on loopback, Debian's chromium through playwright.

Opens a temporary copy of notebooks/05_pid_tuning.ipynb (the committed file is
never opened, so it cannot be saved over), runs all its cells, moves a slider
with the keyboard and checks that the figure and the metrics line change; then
the same in the Voila app. It also times key press to repainted canvas, for the
dashboard and for a trivial ipympl slider with the same figure layout in the
same browser session, and prints both: the goal is within 1.3x of the trivial
one; the test only fails beyond 3x, so a busy machine does not make it flaky.
Every request to a host other than 127.0.0.1 is blocked.
"""

import secrets
import shutil
import statistics
from pathlib import Path

import pytest
from browser_support import (
    CHROMIUM,
    CHROMIUM_FLAGS,
    REDRAW_PROBE,
    baseline_notebook,
    block_other_hosts,
    canvas_picture,
    press_and_time_redraw,
    run_all_cells,
    start_lab,
    start_voila,
)

pytestmark = [pytest.mark.browser, pytest.mark.slow]

if not CHROMIUM.exists():
    pytest.skip("Debian's chromium is not installed at /usr/bin/chromium (apt-get install -y chromium; "
                ".ci/run installs it in CI); the browser tests need it", allow_module_level=True)
sync_playwright = pytest.importorskip("playwright.sync_api").sync_playwright

NOTEBOOK = Path(__file__).resolve().parent.parent / "notebooks" / "05_pid_tuning.ipynb"
DASHBOARD_CANVAS = ".twolink-figure .jupyter-matplotlib-canvas-div > canvas:first-of-type"
DASHBOARD_HANDLE = ".twolink-kp1 .noUi-handle"
BASELINE_CANVAS = ".baseline-figure .jupyter-matplotlib-canvas-div > canvas:first-of-type"
BASELINE_HANDLE = ".baseline-slider .noUi-handle"
SAMPLES = 7            # key presses timed per slider
GOAL_RATIO = 1.3       # reported
FAIL_RATIO = 3.0       # asserted
TIMEOUT_MS = 90_000    # for a whole notebook to run on a loaded machine


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("browser")
    shutil.copy(NOTEBOOK, folder / NOTEBOOK.name)
    baseline_notebook(folder / "baseline.ipynb")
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


def new_page(browser, blocked):
    page = browser.new_page(viewport={"width": 1500, "height": 1000})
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


def test_lab_dashboard_reacts_to_the_keyboard_as_fast_as_a_trivial_slider(browser, blocked, lab, capsys):
    # The last cell's output: with the saved outputs cleared first, it means the whole notebook has run.
    dashboard = open_and_run(browser, blocked, lab, NOTEBOOK.name, "body", "well damped: circle RMS")
    dashboard.locator(".twolink-metrics").scroll_into_view_if_needed()
    before_text = metrics(dashboard)
    assert before_text.startswith("circle error RMS 2.76 mm, max 4.70 mm")
    before_picture = canvas_picture(dashboard, DASHBOARD_CANVAS)

    latency = [press_and_time_redraw(dashboard, DASHBOARD_HANDLE, DASHBOARD_CANVAS, "ArrowRight")]
    after_text = wait_for_new_metrics(dashboard, before_text)
    assert after_text.startswith("circle error RMS") and after_text != before_text   # Kp1 20 -> 20.5
    assert canvas_picture(dashboard, DASHBOARD_CANVAS) != before_picture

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


def test_voila_app_reacts_to_the_keyboard(browser, blocked, folder, capsys):
    server = start_voila(folder, NOTEBOOK.name)
    try:
        server.wait_until_listening()
        page = new_page(browser, blocked)
        page.goto(f"http://127.0.0.1:{server.port}/", timeout=TIMEOUT_MS)
        page.wait_for_function(
            "() => { const e = document.querySelector('.twolink-metrics'); return e && e.innerText.includes('RMS'); }",
            timeout=TIMEOUT_MS)
        assert "TuningDashboard()" not in page.inner_text("body"), "Voila should show no code"
        page.locator(".twolink-metrics").scroll_into_view_if_needed()
        before_text = metrics(page)
        before_picture = canvas_picture(page, DASHBOARD_CANVAS)
        latency = press_and_time_redraw(page, DASHBOARD_HANDLE, DASHBOARD_CANVAS, "ArrowRight")
        after_text = wait_for_new_metrics(page, before_text)
        assert after_text.startswith("circle error RMS") and after_text != before_text
        assert canvas_picture(page, DASHBOARD_CANVAS) != before_picture
        report(capsys, f"Voila slider -> redraw {latency:.0f} ms; requests blocked (not loopback) so far: "
                       f"{len(blocked)} {sorted({url.split('/')[2] for url in blocked})}")
        page.close()
    finally:
        server.stop()
