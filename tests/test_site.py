"""The course as a website (`make site`, issue 23): built, complete, offline, and accessible.

Builds the site once with .venv-site's Python (tools/build_site.py, Sphinx with warnings as
errors) into a temporary folder, serves it on a loopback port, and checks:

* every lesson, exercise and solution has its page, with as many figures as its notebook has
  image outputs, and the dashboard's page has its picture and animation;
* every ``<img>`` has alt text, and a figure's is a sentence, not a number; the tuning app that
  lesson 05 embeds is shown by its picture, not by the widget's text;
* every internal link resolves (the file, and the anchor in it);
* no page asks anything of another machine: the ``src``/``href`` of every img, script, link,
  iframe, source, video, audio and object point into the site, and each page loaded in Debian's
  chromium requests nothing but loopback;
* each page has one h1, headings that go down one level at a time, a main landmark, and real
  tables (a header row);
* axe-core (as axe-playwright-python 0.1.8 bundles it) finds no serious or critical violation on
  any page, and the page is not wider than the window at 1280 px and at a phone's 390 px;
* Sphinx's own search finds a lesson offline; the notebooks' pages have the Binder, Colab and
  JupyterHub (nbgitpuller) launch buttons at the course's one address; MATLAB and Python are
  highlighted as code; every ``plotting.animate`` player carries its script inline and plays.

Skipped, with the command that fixes it, without chromium or without .venv-site. About 2 minutes
(the build about one, the browser the rest).
"""

from __future__ import annotations

import functools
import http.server
import re
import subprocess
import sys
import threading
from collections import Counter
from pathlib import Path
from urllib.parse import unquote, urlparse

import nbformat
import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))
from browser_support import CHROMIUM, CHROMIUM_FLAGS, browser_or_skip  # noqa: E402
from test_alt_text import says_what_it_shows  # noqa: E402

SITE_PYTHON = ROOT / ".venv-site" / "bin" / "python"
pytestmark = [pytest.mark.browser, pytest.mark.slow]

sync_playwright, Axe = browser_or_skip("the site's test loads every page in it")
if not SITE_PYTHON.exists():
    pytest.skip("the site's builder is not installed: run `make site` once (it creates .venv-site from "
                "site/requirements.txt)", allow_module_level=True)
BeautifulSoup = pytest.importorskip("bs4").BeautifulSoup

from tools.colab_cell import repository, slug  # noqa: E402

BLOCKING = ("serious", "critical")    # axe-core's impacts that fail the test
WIDTHS = (1280, 390)                  # a laptop or projector, a phone
FOLDERS = ("notebooks", "exercises", "solutions")
DASHBOARD = ROOT / "notebooks" / "dashboard.ipynb"
#: Attributes by which a page asks the browser to fetch something.
FETCHING = {"img": ("src", "srcset"), "script": ("src",), "link": ("href",), "iframe": ("src",),
            "source": ("src", "srcset"), "video": ("src", "poster"), "audio": ("src",), "object": ("data",),
            "embed": ("src",)}
IMAGE_TYPES = ("image/png", "image/jpeg", "image/svg+xml", "image/gif")
#: Before axe runs: in highlighted code, keep one token of each kind (its class, its code block's class
#: and its colour) as an element and turn the others into plain text of their block. Each kept token
#: stands for the others, whose colours and background are the same; axe's colour-contrast rule then
#: checks a lesson in seconds instead of half a minute (7,900 tokens in lesson 07). Only the page in
#: the browser changes, not the site's files.
ONE_TOKEN_OF_EACH_COLOUR = """() => {
    const tokens = [...document.querySelectorAll('div.highlight pre span')];
    // Every colour read before any token is unwrapped: a read after a change to the page makes the
    // browser work out the styles again, once per token (6 s for lesson 07's 7,900).
    const kinds = tokens.map(token => {
        const block = token.closest('div[class*="highlight"]');
        return [token.className, block ? block.className : '', getComputedStyle(token).color].join('|');
    });
    const kept = new Set();
    tokens.forEach((token, index) => {
        if (kept.has(kinds[index])) token.replaceWith(...token.childNodes); else kept.add(kinds[index]);
    });
}"""


def notebooks() -> list[Path]:
    return [path for folder in FOLDERS for path in sorted((ROOT / folder).glob("*.ipynb")) if path != DASHBOARD]


def figures_in(path: Path) -> int:
    """How many image outputs the saved notebook has (each becomes one ``<img>`` on its page)."""
    notebook = nbformat.read(path, as_version=4)
    return sum(any(kind in output.get("data", {}) for kind in IMAGE_TYPES)
               for cell in notebook.cells if cell.cell_type == "code" for output in cell.get("outputs", []))


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The built site's folder (tools/build_site.py with .venv-site's Python, -W)."""
    out = tmp_path_factory.mktemp("site") / "html"
    built = subprocess.run([str(SITE_PYTHON), str(ROOT / "tools" / "build_site.py"), "--out", str(out)], cwd=ROOT,
                           capture_output=True, text=True, timeout=900)
    assert built.returncode == 0, f"make site failed:\n{built.stdout}\n{built.stderr}"
    return out


@pytest.fixture(scope="module")
def pages(site) -> dict[str, BeautifulSoup]:
    """Every HTML page of the site by its path (``notebooks/04_closed_loop_pid.html``), parsed."""
    return {path.relative_to(site).as_posix(): BeautifulSoup(path.read_text(encoding="utf-8"), "html.parser")
            for path in sorted(site.rglob("*.html")) if "_static" not in path.parts}


def articles(pages):
    """The pages with content of the course (not Sphinx's search and index pages)."""
    return {name: soup for name, soup in pages.items() if name not in ("search.html", "genindex.html")}


class QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *arguments):
        pass


@pytest.fixture(scope="module")
def server(site):
    """The site on a loopback port, as a reader's browser gets it from a web server."""
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(QuietHandler, directory=site))
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}"
    httpd.shutdown()
    httpd.server_close()
    thread.join(timeout=10)


@pytest.fixture(scope="module")
def browser():
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_FLAGS, headless=True)
        yield browser
        browser.close()


def new_page(browser, width, off_machine):
    """A chromium page that records (and refuses) every request that is not to the loopback address."""
    page = browser.new_page(viewport={"width": width, "height": 900})

    def route(request_route):
        url = request_route.request.url
        if urlparse(url).scheme in ("data", "blob") or urlparse(url).hostname in ("127.0.0.1", "localhost"):
            request_route.continue_()
        else:
            off_machine.append(url)
            request_route.abort()

    page.route("**/*", route)
    return page


@pytest.fixture(scope="module")
def audit(browser, server, pages):
    """Each page loaded in chromium: axe-core's violations, requests off the machine, width at 1280 and 390 px."""
    results = {}
    axe = Axe()
    off_machine: list[str] = []
    page = new_page(browser, WIDTHS[0], off_machine)
    for name in pages:
        before = len(off_machine)
        page.set_viewport_size({"width": WIDTHS[0], "height": 900})
        page.goto(f"{server}/{name}", wait_until="load")
        # MathJax typesets after the load event; axe should see the formulas as readers do.
        page.evaluate("() => window.MathJax && MathJax.startup && MathJax.startup.promise")
        page.evaluate(ONE_TOKEN_OF_EACH_COLOUR)
        violations = axe.run(page).response["violations"]
        widths = {}
        for width in WIDTHS:
            page.set_viewport_size({"width": width, "height": 900})
            page.wait_for_timeout(150)
            widths[width] = page.evaluate("() => [document.documentElement.scrollWidth, "
                                          "document.documentElement.clientWidth]")
        results[name] = {"violations": violations, "off_machine": off_machine[before:], "widths": widths}
    page.close()
    return results


def test_every_lesson_exercise_and_solution_has_its_page_with_its_figures(pages):
    missing, short = [], []
    for path in notebooks():
        name = path.relative_to(ROOT).with_suffix(".html").as_posix()
        if name not in pages:
            missing.append(name)
            continue
        shown = len(pages[name].select("article img"))
        if shown < figures_in(path):
            short.append(f"{name}: {shown} images for the notebook's {figures_in(path)} figures")
    assert not missing and not short, f"pages missing: {missing}; figures missing: {short}"
    dashboard = pages["notebooks/dashboard.html"]
    assert {Path(img["src"]).suffix for img in dashboard.select("article img")} >= {".png", ".webp"}


def test_a_saved_widget_is_shown_by_a_picture_not_its_text(pages):
    """Lesson 05 embeds the tuning app: its page shows the app's picture, not the widget's ``VBox(...)`` repr."""
    printed = [name for name, soup in pages.items()
               if any("VBox(children=" in output.get_text() for output in soup.select(".cell_output"))]
    assert not printed, f"widget reprs printed on {printed}"
    lesson = pages["notebooks/05_pid_tuning.html"]
    assert any(img.get("alt", "").startswith("The tuning dashboard as it opens") for img in lesson.select("article img"))


def test_every_image_has_alt_text_that_says_what_it_shows(pages):
    bad = []
    for name, soup in pages.items():
        for img in soup.find_all("img"):
            alt = (img.get("alt") or "").strip()
            decorative = img.get("role") == "presentation" or img.get("aria-hidden") == "true"
            figure = img.find_parent(class_="cell_output") is not None or "_images/" in img.get("src", "")
            if decorative and not figure:
                continue
            # A figure's alt is a sentence, by the rule tests/test_alt_text.py holds the notebooks to (myst-nb's
            # default would be the image's path). An icon (the theme's launch buttons' logos) needs a name only.
            if not alt or figure and not says_what_it_shows(alt):
                bad.append(f"{name}: {img.get('src', '')[:60]!r} alt={alt!r}")
    assert not bad, f"{len(bad)} images without alt text that says what they show:\n" + "\n".join(bad)


def test_every_internal_link_resolves(site, pages):
    ids = {name: {tag["id"] for tag in soup.find_all(id=True)} for name, soup in pages.items()}
    broken = []
    for name, soup in pages.items():
        for anchor in soup.find_all("a", href=True):
            href = anchor["href"]
            parsed = urlparse(href)
            if parsed.scheme or href.startswith("//") or href.startswith("mailto:"):
                continue
            target = (Path(name).parent / unquote(parsed.path)).as_posix() if parsed.path else name
            target = Path(target).as_posix()
            resolved = (site / target).resolve()
            if resolved.is_dir():
                resolved = resolved / "index.html"
            if not resolved.exists():
                broken.append(f"{name}: {href}")
                continue
            relative = resolved.relative_to(site.resolve()).as_posix()
            if parsed.fragment and relative in ids and parsed.fragment not in ids[relative]:
                broken.append(f"{name}: {href} (no id {parsed.fragment!r} in {relative})")
    assert not broken, f"{len(broken)} broken links:\n" + "\n".join(broken[:40])


def test_no_page_names_anything_to_fetch_from_another_machine(pages):
    remote = []
    for name, soup in pages.items():
        for tag, attributes in FETCHING.items():
            for element in soup.find_all(tag):
                for attribute in attributes:
                    for value in re.split(r",\s*", element.get(attribute) or ""):
                        url = value.split()[0] if value.split() else ""
                        if urlparse(url).scheme in ("http", "https") or url.startswith("//"):
                            remote.append(f"{name}: <{tag} {attribute}={url!r}>")
    assert not remote, f"{len(remote)} references off the machine:\n" + "\n".join(remote[:40])


def test_no_page_asks_anything_off_the_machine_in_chromium(audit):
    asked = {name: result["off_machine"] for name, result in audit.items() if result["off_machine"]}
    assert not asked, f"requests to other hosts: {asked}"


def test_one_h1_headings_in_order_a_main_landmark_and_real_tables(pages):
    problems = []
    for name, soup in articles(pages).items():
        article = soup.select_one("main") or soup
        # The theme repeats the title in a block shown only in print (display: none on screen).
        levels = [int(tag.name[1]) for tag in article.find_all(re.compile(r"^h[1-6]$"))
                  if tag.find_parent(class_="onlyprint") is None]
        if levels.count(1) != 1:
            problems.append(f"{name}: {levels.count(1)} h1")
        skips = [(a, b) for a, b in zip(levels, levels[1:]) if b > a + 1]
        if skips:
            problems.append(f"{name}: headings skip a level {skips[:3]}")
        if soup.find("main") is None:
            problems.append(f"{name}: no <main> landmark")
        for table in article.find_all("table"):
            if not table.find("th"):
                problems.append(f"{name}: a table without a header cell")
    assert not problems, "\n".join(problems)


def test_axe_finds_no_serious_or_critical_violation_on_any_page(audit, capsys):
    counts = {name: Counter({f"{v['id']} ({v['impact']})": len(v["nodes"]) for v in result["violations"]})
              for name, result in audit.items()}
    with capsys.disabled():
        total = sum(counts.values(), Counter())
        print(f"\n[site] axe-core on {len(audit)} pages: {sum(total.values())} nodes in violation "
              f"{dict(total) or '(none)'}")
    blocking = {name: [f"{v['id']} ({v['impact']}): {[node['target'] for node in v['nodes']][:3]}"
                       for v in result["violations"] if v["impact"] in BLOCKING]
                for name, result in audit.items()}
    blocking = {name: found for name, found in blocking.items() if found}
    assert not blocking, "\n".join(f"{name}: {found}" for name, found in blocking.items())


@pytest.mark.parametrize("width", WIDTHS)
def test_no_page_is_wider_than_the_window(audit, width):
    wide = {name: result["widths"][width] for name, result in audit.items()
            if result["widths"][width][0] > result["widths"][width][1]}
    assert not wide, f"pages wider than {width} px (scrollWidth, clientWidth): {wide}"


def test_search_works_offline(browser, server):
    off_machine: list[str] = []
    page = new_page(browser, WIDTHS[0], off_machine)
    page.goto(f"{server}/search.html?q=anti-windup", wait_until="load")
    page.wait_for_selector("#search-results ul.search li", timeout=30_000)
    found = page.locator("#search-results ul.search li a").all_inner_texts()
    page.close()
    assert any("PID" in title or "practicalities" in title.lower() for title in found), found
    assert off_machine == []


def test_notebook_pages_have_the_three_launch_buttons_at_the_one_address(pages):
    address = slug(repository())
    expected = {"Binder": f"mybinder.org/v2/gh/{address}/", "Colab": f"colab.research.google.com/github/{address}/",
                "JupyterHub": "/hub/user-redirect/git-pull?repo="}
    for path in notebooks():
        name = path.relative_to(ROOT).with_suffix(".html").as_posix()
        links = [anchor["href"] for anchor in pages[name].find_all("a", href=True)]
        notebook = path.relative_to(ROOT).as_posix()
        for button, prefix in expected.items():
            assert any(prefix in link and notebook in link for link in links), (name, button)


def test_matlab_and_python_are_highlighted_as_code(pages):
    assert len(pages["matlab.html"].select("div.highlight-matlab")) == len(list((ROOT / "matlab").glob("*.m")))
    lesson = pages["notebooks/06_matlab_vs_python.html"]
    assert lesson.select("div.highlight-matlab") and lesson.select("div.cell_input div.highlight")
    assert lesson.select("div.highlight-matlab span.k")   # keywords marked up, not plain text


def test_every_animation_player_has_its_script_inline_and_plays(pages, browser, server):
    players = {name: len(soup.select("div.animation")) for name, soup in pages.items() if soup.select("div.animation")}
    assert players, "no plotting.animate player on any page"
    for name in players:
        for script in pages[name].find_all("script"):
            if "Animation" in script.text:
                assert not script.get("src"), f"{name}: the player's script is not inline"
    off_machine: list[str] = []
    page = new_page(browser, WIDTHS[0], off_machine)
    for name, count in players.items():
        page.goto(f"{server}/{name}", wait_until="load")
        image = page.locator("div.animation img").first
        image.scroll_into_view_if_needed()
        first = image.get_attribute("src")
        page.locator("div.animation button[title='Play']").first.click()
        page.wait_for_function("src => document.querySelector('div.animation img').src !== src", arg=first,
                               timeout=10_000)
    page.close()
    assert off_machine == []
