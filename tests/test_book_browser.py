"""Every page of the built HTML book, opened in headless Chromium with the network cut.

Run after `jupyter-book build .` (.ci/run does, with BOOK_BUILT=1): each page must load nothing from
outside the machine, log no console error, fit its column (wide tables scroll in their own box), and
stay light; exercise pages show the student's statement and code, never executed "0 points" output;
search finds pages when the book is served. Without a built book the test skips (with BOOK_BUILT=1
it fails instead); without Chromium or Playwright it skips, except under CI=true.
"""

from __future__ import annotations

import contextlib
import functools
import http.server
import os
import re
import shutil
import socketserver
import threading
from pathlib import Path
from urllib.parse import urlparse

import pytest

ROOT = Path(__file__).resolve().parents[1]
HTML = ROOT / "_build" / "html"
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ARTIFACTS = ROOT / "test-artifacts"
MAX_PAGE_BYTES = 5 * 2**20


def _why_not():
    if not (HTML / "index.html").is_file():
        if os.environ.get("BOOK_BUILT") == "1":
            pytest.fail(f"BOOK_BUILT=1 but there is no built book in {HTML}")
        return "no built book (run `jupyter-book build .` first; .ci/run runs this test after the build)"
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "the playwright package is missing"
    if not Path(CHROMIUM).exists():
        return "chromium is missing (apt-get install chromium)"
    return None


REASON = _why_not()
if REASON and (os.environ.get("CI") != "true" or "no built book" in REASON):
    pytest.skip(f"book browser test skipped: {REASON}", allow_module_level=True)

PAGES = sorted(p.relative_to(HTML).as_posix() for p in HTML.rglob("*.html")
               if not {"_static", "_sources", "_images"} & set(p.relative_to(HTML).parts))


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


@pytest.fixture(scope="module")
def site():
    assert REASON is None, REASON
    server = socketserver.ThreadingTCPServer(("127.0.0.1", 0), functools.partial(_Quiet, directory=str(HTML)))
    threading.Thread(target=server.serve_forever, daemon=True).start()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--disable-gpu"])
        yield browser, f"http://127.0.0.1:{server.server_address[1]}/"
        browser.close()
    server.shutdown()


def _open(browser, url):
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    outside, errors = [], []

    def route(r, request):
        host = urlparse(request.url).hostname
        if request.url.startswith(("data:", "blob:")) or host in ("127.0.0.1", "localhost"):
            r.continue_()
        else:
            outside.append(request.url)
            r.abort()

    page.route("**/*", route)
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda exc: errors.append(f"page error: {exc}"))
    page.goto(url, wait_until="load")
    # a redirect page (index.html: <meta http-equiv="Refresh" content="0; url=...">) navigates on by
    # itself: wait until its target has loaded, or the checks below would read a document in transit
    local = HTML / urlparse(url).path.lstrip("/")
    if local.is_file():
        redirect = re.search(r'http-equiv="Refresh" content="\d+; url=([^"]+)"', local.read_text(errors="replace"), re.I)
        if redirect:
            page.wait_for_url("**/" + redirect.group(1).split("#")[0], wait_until="load")
    page.wait_for_timeout(300)
    return page, outside, errors


@contextlib.contextmanager
def _visit(browser, url, shot):
    """Open ``url``; yield (page, outside requests, console errors); keep a screenshot if the block fails."""
    page, outside, errors = _open(browser, url)
    try:
        yield page, outside, errors
    except BaseException:
        ARTIFACTS.mkdir(exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / (shot.replace("/", "_") + ".png")), full_page=True)
        raise
    finally:
        page.close()


def test_the_book_has_pages():
    assert "index.html" in PAGES and any(p.startswith("book/") for p in PAGES) and any(p.startswith("exercises/")
                                                                                          for p in PAGES)


@pytest.mark.parametrize("name", PAGES)
def test_every_page_loads_nothing_from_outside_logs_no_error_and_fits(site, name):
    browser, base = site
    assert (HTML / name).stat().st_size < MAX_PAGE_BYTES, f"{name} is over 5 MB"
    with _visit(browser, base + name, name) as (page, outside, errors):
        assert outside == [], f"{name} asked for {outside}"
        assert errors == [], f"{name} logged {errors}"
        overflow = page.evaluate("""() => {
            const main = document.querySelector('main') || document.body;
            const column = main.getBoundingClientRect().right;
            return Array.from(main.querySelectorAll('table')).map(t => t.getBoundingClientRect().right - column)
                        .filter(d => d > 2).length }""")
        assert overflow == 0, f"{name}: {overflow} table(s) stick out of the column"
        assert page.evaluate("document.documentElement.scrollWidth <= window.innerWidth + 1"), \
            f"{name} scrolls sideways"
        if name.startswith("exercises/"):
            text = page.inner_text("main")
            assert "# YOUR CODE HERE" in text, f"{name} does not show the code to fill in"
            assert not re.search(r"\] \d+(\.\d+)?/\d+(\.\d+)? points|Total: \d", text), \
                f"{name} shows executed check output"
            assert "grading.run(" in text and "How to work on it" in text


def test_search_finds_pages_when_the_book_is_served(site):
    browser, base = site
    with _visit(browser, base + "search.html?q=Smith+predictor", "search") as (page, outside, errors):
        page.wait_for_selector("#search-results li", timeout=30_000)
        hits = page.locator("#search-results li").count()
        assert hits >= 2, f"search found {hits} page(s)"
        assert outside == [] and errors == []


def _explorer_pages():
    return [name for name in PAGES if "dtx-explorer" in (HTML / name).read_text(encoding="utf-8")]


def test_lessons_have_explorers_that_work_without_a_kernel():
    lessons = {"dead_time/judging", "dead_time/models", "dtc/smith", "dtc/pid_from_fsp", "mpc/gpc",
               "constraints/antiwindup", "constraints/mapping", "csg/csg"}
    assert {f"book/{n}.html" for n in lessons} <= set(_explorer_pages())


@pytest.mark.parametrize("name", _explorer_pages())
def test_moving_a_control_changes_the_figure_and_the_readout(site, name):
    browser, base = site
    with _visit(browser, base + name, name + "-explorer") as (page, outside, errors):
        for explorer in page.locator(".dtx-explorer").all():
            visible = explorer.locator(".dtx-state:visible")
            assert visible.count() == 1
            before = (visible.get_attribute("data-setting"), visible.locator("img").get_attribute("src"),
                      visible.locator(".dtx-readout").inner_text())
            params = explorer.locator(".dtx-param")
            for i in range(params.count()):
                params.nth(i).locator("label").last.click()
            assert visible.count() == 1
            after = (visible.get_attribute("data-setting"), visible.locator("img").get_attribute("src"),
                     visible.locator(".dtx-readout").inner_text())
            assert after[0] != before[0] and after[1] != before[1], f"{name}: the figure did not change"
            assert after[2] and after[2] != before[2], f"{name}: the readout did not change"
        assert outside == [] and errors == []


def test_the_dead_time_explorer_shows_what_the_library_computes(site):
    """A PI on e^{-Ls}/(s + 1): the readout of each setting clicked is the margins the library computes."""
    import control

    import deadtime as dt
    from deadtime.widgets import margins_readout

    browser, base = site
    with _visit(browser, base + "book/dead_time/judging.html", "judging-readouts") as (page, _, _):
        explorer = page.locator("#judging-dead-time")
        for L_index, Kc_index in ((0, 0), (3, 2), (5, 1)):
            explorer.locator(f'label[for="judging-dead-time-p0-{L_index}"]').click()
            explorer.locator(f'label[for="judging-dead-time-p1-{Kc_index}"]').click()
            L, Kc = [0.25, 0.5, 0.75, 1.0, 1.25, 1.5][L_index], [0.5, 1.0, 1.5][Kc_index]
            m = dt.margins(control.tf([Kc * 1.0, Kc], [1.0, 0.0]), dt.fopdt(1.0, 1.0, L))
            shown = explorer.locator(".dtx-state:visible .dtx-readout").inner_text()
            assert shown == margins_readout(m), (L, Kc, shown)


# the block diagrams each lesson draws (deadtime.diagrams), as vector images in the built page
DIAGRAMS = {"book/dtc/smith.html": 4, "book/dtc/pid_from_fsp.html": 1, "book/mpc/gpc.html": 2,
            "book/constraints/antiwindup.html": 5, "book/csg/csg.html": 3}


@pytest.mark.parametrize("name", sorted(DIAGRAMS))
def test_lessons_show_their_block_diagrams_as_svg(site, name):
    browser, base = site
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    try:
        page.goto(base + name, wait_until="load")
        sizes = page.evaluate("""() => Array.from(document.querySelectorAll('.cell_output img'))
            .filter(i => i.getAttribute('src').endsWith('.svg'))
            .map(i => [i.naturalWidth, i.getBoundingClientRect().width])""")
    finally:
        page.close()
    assert len(sizes) >= DIAGRAMS[name], f"{name}: {len(sizes)} SVG diagrams, expected {DIAGRAMS[name]}"
    assert all(natural > 100 and shown > 100 for natural, shown in sizes), f"{name}: an SVG did not render: {sizes}"


def test_which_controller_answers_as_the_library_reads_the_maps(site):
    """The kernel-free "which controller?" grid: each setting clicked shows the table the library computes."""
    import warnings

    from deadtime import advisor
    from deadtime.widgets import advice_maps

    browser, base = site
    x, errors = (0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0), (0.02, 0.10, 0.20)
    reqs = ({"Ms_max": 1.4}, {"Ms_max": 1.7}, {"Ms_max": 2.0}, {"DM_min": "0.5L"}, {"DM_min": "1L"})
    kinds = ("stable", "integrating", "unstable")
    rows = advice_maps(x, errors)
    with _visit(browser, base + "book/choosing/which_controller.html", "which-controller") as (page, outside, errors_):
        block = page.locator("#which-controller")
        seen_marks, seen_maps = set(), set()
        for ci, xi, ei, ri in ((0, 3, 0, 2), (0, 6, 1, 4), (1, 2, 2, 0), (2, 1, 0, 3), (2, 7, 1, 2)):
            for p, j in enumerate((ci, xi, ei, ri)):
                block.locator(f'label[for="which-controller-p{p}-{j}"]').click()
            shown = block.locator("pre.dtx-advice:visible")
            assert shown.count() == 1
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                ref = advisor.recommend_from_map(rows[kinds[ci]], x[xi], model_error=errors[ei], **reqs[ri])
            assert shown.inner_text().strip() == ref.summary(), (ci, xi, ei, ri)
            maps_shown = block.locator("img.dtx-map:visible")
            assert maps_shown.count() == 1 and kinds[ci] in maps_shown.get_attribute("alt")
            seen_maps.add(maps_shown.get_attribute("alt"))
            dots = block.locator(".dtx-mark:visible .dtx-dot")
            assert dots.count() == sum(t.design is not None for t in (ref.pid, ref.fsp))
            assert block.locator(".dtx-mark:visible .dtx-chosen").count() == 1
            seen_marks.add(tuple(dots.nth(k).get_attribute("style") for k in range(dots.count())))
        assert len(seen_maps) == 3 and len(seen_marks) == 5, "the map or the marks did not move"
        assert outside == [] and errors_ == []
