"""Machinery for tests/test_browser.py: servers on loopback ports, a latency probe, a baseline notebook.

Everything here starts processes of its own and stops them by PID; nothing
touches the repository's files (the notebooks are served from a temporary
copy).
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from urllib.parse import urlparse

import nbformat
from nbformat.v4 import new_code_cell, new_notebook

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--no-first-run"]
BIN = Path(sys.executable).parent
# The course's own Voila template (share/jupyter/voila/templates/twolink) is found through JUPYTER_PATH.
JUPYTER_PATH = Path(__file__).resolve().parent.parent / "share" / "jupyter"

# Installed before any page script runs: remember when each on-screen canvas is painted, so the
# time from a key press to the redraw can be read in the page's own clock. ipympl paints a view by
# drawImage from its offscreen canvas when an image arrives from the kernel.
REDRAW_PROBE = """
window.__redraws = [];
const paint = CanvasRenderingContext2D.prototype.drawImage;
CanvasRenderingContext2D.prototype.drawImage = function (...args) {
    const result = paint.apply(this, args);
    if (this.canvas.isConnected) window.__redraws.push({time: performance.now(), canvas: this.canvas});
    return result;
};
"""

FIRST_REDRAW_AFTER = """([canvasSelector, since]) => {
    const canvas = document.querySelector(canvasSelector);
    const draw = window.__redraws.find(d => d.canvas === canvas && d.time > since);
    return draw ? draw.time : null;
}"""


def browser_or_skip(needed_for: str):
    """``(sync_playwright, Axe)`` for a browser test module, or a skip of the whole module saying what is missing.

    Called at a module's top: ``needed_for`` ends the line shown when chromium is absent.
    """
    import pytest

    if not CHROMIUM.exists():
        pytest.skip("Debian's chromium is not installed at /usr/bin/chromium (apt-get install -y chromium; "
                    f".ci/run installs it in CI); {needed_for}", allow_module_level=True)
    playwright = pytest.importorskip("playwright.sync_api").sync_playwright
    axe = pytest.importorskip("axe_playwright_python.sync_playwright",
                              reason="axe-playwright-python (environment-test.txt) runs axe-core in the page").Axe
    return playwright, axe


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class Server:
    """A server process of our own, stopped by its PID."""

    def __init__(self, command: list[str], port: int, folder: Path, log: Path):
        self.port = port
        self.log = log
        environment = {**os.environ, "JUPYTER_RUNTIME_DIR": str(folder / "runtime"),
                       "JUPYTER_CONFIG_DIR": str(folder / "config"), "PYTHONHASHSEED": "0",
                       "JUPYTER_PATH": str(JUPYTER_PATH)}
        with open(log, "w") as output:
            self.process = subprocess.Popen(command, cwd=folder, env=environment, stdout=output,
                                            stderr=subprocess.STDOUT)

    def wait_until_listening(self, timeout: float = 90.0) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(f"server exited with status {self.process.returncode}:\n{self.log.read_text()}")
            with socket.socket() as client:
                if client.connect_ex(("127.0.0.1", self.port)) == 0:
                    return
            time.sleep(0.25)
        raise TimeoutError(f"no server on port {self.port} after {timeout:.0f} s:\n{self.log.read_text()}")

    def stop(self) -> None:
        """SIGTERM (the server then shuts its kernels down), SIGKILL if it does not exit."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout=10)


def start_lab(folder: Path, token: str) -> Server:
    """JupyterLab on a free loopback port, settings and workspaces in ``folder``, no news, no windowing."""
    settings = folder / "lab-settings"
    # Windowing off: every cell stays in the page, so off-screen widgets can be found and read.
    for name, values in {"@jupyterlab/notebook-extension/tracker": {"windowingMode": "none"},
                         "@jupyterlab/apputils-extension/notification": {"fetchNews": "false",
                                                                         "checkForUpdates": False}}.items():
        path = settings / f"{name}.jupyterlab-settings"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(values))
    port = free_port()
    command = [str(BIN / "jupyter"), "lab", "--no-browser", "--allow-root", "--ServerApp.ip=127.0.0.1",
               f"--ServerApp.port={port}", f"--IdentityProvider.token={token}", "--LabApp.news_url=None",
               f"--ServerApp.root_dir={folder}", f"--LabApp.user_settings_dir={settings}",
               f"--LabApp.workspaces_dir={folder / 'workspaces'}"]
    return Server(command, port, folder, folder / "lab.log")


def start_voila(folder: Path, notebook: str) -> Server:
    """Voila as `make dashboard` starts it, on a free loopback port, serving ``folder / notebook``."""
    port = free_port()
    command = [str(BIN / "voila"), "--no-browser", "--Voila.ip=127.0.0.1", f"--port={port}", "--template=twolink",
               notebook]
    return Server(command, port, folder, folder / "voila.log")


def baseline_notebook(path: Path) -> None:
    """The trivial ipympl slider: the dashboard's figure layout, three lines, a full redraw per move."""
    source = '''
%matplotlib widget
import ipywidgets as widgets
import matplotlib.pyplot as plt
import numpy as np
from twolink_lib.dashboard import make_axes

with plt.ioff():
    figure = plt.figure()
axes = make_axes(figure)
t = np.linspace(0.0, 10.0, 1001)
lines = [ax.plot(t, np.sin(t))[0] for ax in axes]
for ax in axes:
    ax.set(title="baseline", xlabel="time (s)", ylabel="value")
    ax.grid(True, alpha=0.3)
figure.canvas.header_visible = False
figure.canvas.footer_visible = False
figure.canvas.resizable = False
figure.canvas.add_class("baseline-figure")
slider = widgets.FloatSlider(value=1.0, min=0.5, max=3.0, step=0.05, continuous_update=False)
slider.add_class("baseline-slider")

def redraw(change):
    for line in lines:
        line.set_ydata(np.sin(change["new"] * t))
    figure.canvas.draw_idle()

slider.observe(redraw, names="value")
widgets.VBox([slider, figure.canvas])
'''
    notebook = new_notebook(cells=[new_code_cell(source.strip())], metadata={
        "kernelspec": {"display_name": "Python 3 (ipykernel)", "language": "python", "name": "python3"}})
    nbformat.write(notebook, path)


def block_other_hosts(page, blocked: list[str]) -> None:
    """Abort every request that does not go to this machine's loopback address; list them in ``blocked``."""
    def route(request_route):
        url = request_route.request.url
        if urlparse(url).hostname in ("127.0.0.1", "localhost"):
            request_route.continue_()
        else:
            blocked.append(url)
            request_route.abort()

    page.route("**/*", route)


def run_all_cells(page, timeout_ms: float = 90_000) -> None:
    """Lab's Edit > Clear Outputs of All Cells, then Run > Run All Cells, once the kernel is idle.

    Clearing first means that any output found afterwards comes from this run,
    not from the saved notebook. Asked too early, Lab answers "Run All" with its
    "Select Kernel" dialog; the status bar's "| Idle" says the kernel is up.
    """
    page.wait_for_function("() => document.querySelector('.jp-StatusBar-Widget') && "
                           "document.querySelector('.jp-StatusBar-Widget').innerText.includes('| Idle')",
                           timeout=timeout_ms)
    for menu, item in (("Edit", "Clear Outputs of All Cells"), ("Run", "Run All Cells")):
        page.get_by_role("menuitem", name=menu, exact=True).click()
        page.get_by_role("menuitem", name=item, exact=True).click()


def canvas_picture(page, canvas_selector: str) -> str:
    return page.eval_on_selector(canvas_selector, "canvas => canvas.toDataURL()")


def wait_for_new_picture(page, canvas_selector: str, old: str, timeout_ms: float = 60_000) -> None:
    """Until the canvas shows a picture other than ``old`` (a :func:`canvas_picture`).

    A repaint is not a new picture: the first paint after a key press can be the old one again, and
    under load the kernel may take seconds to send the new one.
    """
    page.wait_for_function("([selector, old]) => document.querySelector(selector).toDataURL() !== old",
                           arg=[canvas_selector, old], timeout=timeout_ms)


def press_and_time_redraw(page, handle_selector: str, canvas_selector: str, key: str,
                          timeout_ms: float = 30_000) -> float:
    """Press ``key`` on a slider handle; return the ms until its figure's canvas is next painted.

    The handle is focused until it keeps the focus: just after running its cells, JupyterLab moves
    the focus to the active cell a moment later, and a key pressed then would go to the notebook.
    """
    for _ in range(20):
        page.focus(handle_selector)
        page.wait_for_timeout(100)
        if page.evaluate("s => document.activeElement === document.querySelector(s)", handle_selector):
            break
    since = page.evaluate("performance.now()")
    page.keyboard.press(key)
    page.wait_for_function(f"args => ({FIRST_REDRAW_AFTER})(args) !== null", arg=[canvas_selector, since],
                           timeout=timeout_ms)
    painted = page.evaluate(FIRST_REDRAW_AFTER, [canvas_selector, since])
    # Let any further frames of this update arrive before the next press is timed.
    page.wait_for_timeout(400)
    return painted - since
