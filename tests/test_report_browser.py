"""The report in a real browser: headless Chromium opens report.html from disk, every figure
loads and decodes, nothing is fetched from the network, and a screenshot is kept.

Needs Chromium (Debian's ``chromium`` package; ``.ci/run`` installs it) and the ``playwright``
Python package (the test extra), which drives it. Skipped where either is missing, except under
CI (``CI`` set), where a missing browser is a failure.
"""

import os
import shutil
from pathlib import Path

import pytest

from rodvision.report import REPORT_FILE, build_report
from test_report import FIGURE_STEMS, write_finished_sweep, write_results

SCREENSHOT_DIR = Path(__file__).resolve().parents[1] / "test-output"
CHROMIUM_FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync"]


def _chromium():
    path = os.environ.get("CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        if os.environ.get("CI"):
            pytest.fail("Chromium not found: .ci/run installs Debian's chromium package")
        pytest.skip("Chromium not installed (apt-get install chromium)")
    return path


@pytest.fixture(scope="module")
def report_page(tmp_path_factory):
    """The report of small inputs opened in headless Chromium: the page's images, the URLs it
    asked for and the screenshot's path."""
    playwright = pytest.importorskip("playwright.sync_api")
    chromium = _chromium()
    root = tmp_path_factory.mktemp("browser")
    (root / "results").mkdir()
    write_results(root / "results")
    write_finished_sweep(root / "sweep")
    build_report(root / "results", root / "sweep", root / "report", progress=False)
    requested = []
    SCREENSHOT_DIR.mkdir(exist_ok=True)
    screenshot = SCREENSHOT_DIR / "report.png"
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=CHROMIUM_FLAGS)
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        page.on("request", lambda request: requested.append(request.url))
        page.route("http*://**", lambda route: route.abort())  # offline: anything asked of the network fails
        page.goto((root / "report" / REPORT_FILE).as_uri(), wait_until="load")
        images = page.evaluate("Array.from(document.images).map(i => ({complete: i.complete, width: i.naturalWidth,"
                               " height: i.naturalHeight, alt: i.alt}))")
        page.screenshot(path=str(screenshot), full_page=True)
        browser.close()
    print(f"screenshot of the report: {screenshot}")
    return images, requested, screenshot


def test_every_figure_loads_and_decodes(report_page):
    images, _, _ = report_page
    assert len(images) >= len(FIGURE_STEMS)
    undecoded = [image for image in images if not image["complete"] or image["width"] < 100 or image["height"] < 100]
    assert undecoded == []


def test_nothing_is_fetched_from_the_network(report_page):
    _, requested, _ = report_page
    assert requested, "the page itself was requested"
    assert [url for url in requested if not url.startswith(("file:", "data:"))] == []


def test_a_screenshot_is_kept(report_page):
    _, _, screenshot = report_page
    assert screenshot.stat().st_size > 10_000
