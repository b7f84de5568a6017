"""The HTML pages in a real browser: headless Chromium, driven by Selenium.

Each page (an estimate's, the cubic demo's, the UAV study's) is opened as a
``file://`` URL and must load without a console error or an uncaught script
error; every ``<img>`` must have decoded (``naturalWidth > 0``) and every
``<a href>`` must resolve: an in-page anchor to an element of the page, a
relative link to a file that exists, nothing outside. The tests skip, saying
why, where Chromium, its driver or the ``selenium`` package is missing
(``.ci/run`` installs Debian's ``chromium`` and ``chromium-driver`` where it can).
"""

from __future__ import annotations

import shutil
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest
from click.testing import CliRunner

from lftid.cli import cli
from lftid.config import parse_config
from lftid.io.results import save_estimate
from lftid.report import write_report
from lftid.studies.pages import write_study_page

CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path("/usr/bin/chromedriver")
#: What Chromium needs to run headless here (as root, no GPU, no display) and what keeps
#: it from reaching out (updates, sync, QUIC) while a test runs.
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--window-size=1280,1024")
#: What the checker reads back from the loaded page: its images, links and ids.
_PROBE = """
return {
  images: Array.from(document.images, i => ({alt: i.alt, complete: i.complete,
                                             width: i.naturalWidth})),
  links: Array.from(document.querySelectorAll('a[href]'),
                    a => ({raw: a.getAttribute('href'), url: a.href})),
  ids: Array.from(document.querySelectorAll('[id]'), e => e.id),
  ready: document.readyState,
};
"""

_NO_SELENIUM = "the selenium package is not installed (pip install -e '.[test]')"
webdriver = pytest.importorskip("selenium.webdriver", reason=_NO_SELENIUM)
Service = pytest.importorskip("selenium.webdriver.chrome.service", reason=_NO_SELENIUM).Service
WebDriverWait = pytest.importorskip("selenium.webdriver.support.wait",
                                    reason=_NO_SELENIUM).WebDriverWait
TimeoutException = pytest.importorskip("selenium.common.exceptions",
                                       reason=_NO_SELENIUM).TimeoutException
# at import, not in the browser fixture: the session's study fixture would run first
_MISSING = [str(p) for p in (CHROMIUM, CHROMEDRIVER) if not p.is_file()]
if _MISSING:
    pytest.skip(f"no {' or '.join(_MISSING)}: install Debian's chromium and chromium-driver "
                "(apt-get install -y chromium chromium-driver)", allow_module_level=True)


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    """One headless Chromium for the module, on a fresh profile."""
    opts = webdriver.ChromeOptions()
    opts.binary_location = str(CHROMIUM)
    for flag in (*FLAGS, f"--user-data-dir={tmp_path_factory.mktemp('chromium-profile')}"):
        opts.add_argument(flag)
    # the browser's console, errors and uncaught exceptions included, read by get_log
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=opts)
    driver.set_page_load_timeout(60)
    yield driver
    driver.quit()


def problems(driver, page: Path) -> list[str]:
    """Everything wrong with ``page`` in the browser: errors, broken images, dangling links."""
    driver.get(page.resolve().as_uri())
    # get() may return while a large page (its PNGs inline) is still parsed on a
    # loaded machine: wait for the load to complete, or report that it did not
    try:
        WebDriverWait(driver, 30).until(
            lambda d: d.execute_script("return document.readyState") == "complete")
    except TimeoutException:
        pass
    seen = driver.execute_script(_PROBE)
    out = [f"console: {e['message']}" for e in driver.get_log("browser")
           if e["level"] == "SEVERE"]
    if seen["ready"] != "complete":
        out.append(f"the page did not finish loading ({seen['ready']})")
    out += [f"image {i['alt']!r} did not decode" for i in seen["images"]
            if not i["complete"] or i["width"] <= 0]
    ids = set(seen["ids"])
    for link in seen["links"]:
        url = urlparse(link["url"])
        if link["raw"].startswith("#"):
            if unquote(link["raw"][1:]) not in ids:
                out.append(f"link {link['raw']}: no element with that id")
        elif url.scheme == "file":
            if not Path(unquote(url.path)).exists():
                out.append(f"link {link['raw']}: no file {unquote(url.path)}")
        elif url.scheme != "data":
            out.append(f"link {link['raw']}: leaves the page's folder ({url.scheme})")
    return out


def images(driver) -> int:
    return driver.execute_script("return document.images.length")


@pytest.fixture(scope="module")
def estimate_page(tmp_path_factory, cubic_toml):
    """The report page of a small cubic-damper estimate."""
    out = tmp_path_factory.mktemp("estimate")
    experiment = parse_config(cubic_toml(n_samples=61, max_steps=20)).build()
    save_estimate(out, experiment.estimate(), experiment.records, config=experiment.config)
    return write_report(out)


def test_the_checker_catches_an_error_a_broken_image_and_dangling_links(browser, tmp_path):
    # so that a page passing the tests below passes for its own sake
    page = tmp_path / "bad.html"
    page.write_text("<!DOCTYPE html><html><head><meta charset='utf-8'><title>bad</title>"
                    "</head><body><script>console.error('boom'); undefinedFunction();"
                    "</script><img alt='broken' src='data:image/png;base64,AAAA'>"
                    "<a href='#nowhere'>a</a><a href='missing.json'>b</a></body></html>")
    found = problems(browser, page)
    assert any("boom" in p for p in found), found
    assert any("undefinedFunction" in p for p in found), found
    assert "image 'broken' did not decode" in found
    assert "link #nowhere: no element with that id" in found
    assert any(p.startswith("link missing.json: no file") for p in found), found


def test_the_estimate_page_loads_cleanly_in_chromium(browser, estimate_page):
    assert problems(browser, estimate_page) == []
    assert images(browser) >= 4  # fit, residuals, parameters, cost


def test_the_cubic_demo_page_loads_cleanly_in_chromium(browser, tmp_path):
    res = CliRunner().invoke(cli, ["demo", "--cubic", "--out", str(tmp_path), "--quiet"],
                             catch_exceptions=False)
    assert res.exit_code == 0, res.stderr
    assert problems(browser, tmp_path / "report.html") == []
    assert images(browser) == 3  # one parameter history per method


def test_the_uav_study_page_loads_cleanly_in_chromium(browser, quick_uav_study):
    assert problems(browser, quick_uav_study / "report.html") == []
    # every figure of the study, and the contents' links, which the checker followed
    assert images(browser) == len(list(quick_uav_study.glob("*.png")))
    assert browser.execute_script("return document.querySelectorAll(\"a[href^='#']\").length")


def test_the_uav_study_page_written_elsewhere_still_resolves_its_links(browser, quick_uav_study,
                                                                      tmp_path):
    # `lftid report STUDY --out PAGES`: its links to results.json and report.md go back
    page = write_study_page(quick_uav_study, tmp_path / "pages")
    assert problems(browser, page) == []


def test_the_uav_study_page_shows_its_figures_without_the_study_folder(browser, quick_uav_study,
                                                                     tmp_path):
    alone = tmp_path / "report.html"
    shutil.copy(quick_uav_study / "report.html", alone)
    found = problems(browser, alone)
    # only the links to the files left behind dangle: the figures are in the page
    assert sorted(found) == [f"link {n}: no file {tmp_path / n}"
                             for n in ("report.md", "results.json")]
