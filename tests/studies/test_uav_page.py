"""The UAV study's HTML page (``report.html``): tables beside the paper's, figures, verdicts."""

from __future__ import annotations

import base64
import html
import json
import re
import shutil

import pytest

from lftid.studies.pages import write_study_page
from lftid.studies.uav import PAPER_TABLE3, PAPER_TABLE4
from lftid.studies.uav.page import render_uav_page

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def study(quick_uav_study):
    doc = json.loads((quick_uav_study / "results.json").read_text())
    return quick_uav_study, doc


@pytest.fixture(scope="module")
def page(study):
    return (study[0] / "report.html").read_text()


def _text(page: str) -> str:
    """The page's text without tags, entities decoded: what a reader sees."""
    return html.unescape(re.sub(r"<[^>]+>", " ", page))


def test_the_study_writes_report_html_beside_report_md(study, page):
    folder, _ = study
    assert (folder / "report.md").is_file()
    assert page.startswith("<!DOCTYPE html>") and page.rstrip().endswith("</html>")
    assert "The paper's numerical study (section VI) on the generic UAV" in _text(page)


def test_every_figure_of_the_study_is_embedded_and_nothing_is_fetched(study, page):
    _, doc = study
    images = re.findall(r"<img [^>]*src='([^']*)'", page)
    assert all(src.startswith("data:image/png;base64,") for src in images)
    assert all(base64.b64decode(src.split(",", 1)[1]).startswith(PNG) for src in images)
    # each figure the study listed is shown once, by its own name as alt text
    alts = re.findall(r"<img alt='([^']*)'", page)
    assert len(images) == len(doc["figures"]) == len(alts)
    assert "<script" not in page and "<link" not in page


def test_each_table_has_the_papers_numbers_beside_ours(page):
    text = _text(page)
    for heading in ("Table 1: the modes", "Table 2: sensitivities at the initial guesses",
                    "Table 3: estimated initial conditions", "Table 4: steps to convergence"):
        assert heading in text, heading
    # Table 2: the paper's first row; Table 3: each set's paper row; Table 4: the paper's
    # row over its eight guesses of be0, in a row of its own
    assert "xi14" in text and "3.640e+01" in text
    for key, row in PAPER_TABLE3.items():
        assert f"{key} (paper)" in text and f"{row['J/N']:.4e}" in text
    for method, short in (("ql2", "QL2"), ("tangent-hyperbolas", "TH"), ("kogan", "Kogan")):
        cells = "".join(f"<td>{re.escape(c)}</td>" for c in PAPER_TABLE4[method])
        assert re.search(rf"<tr class='paper'><td class='l'>{short} \(paper\)</td>"
                         rf"{cells}</tr>", page), method
        assert f"{short} (ours)" in text
    assert "39.8" in text and "37.6" in text  # the paper's flutter point


def test_the_verdicts_are_the_studys_own(study, page):
    _, doc = study
    words = {"holds", "does not hold", "partly", "equal", "not testable", "mixed"}
    overall = doc["verdict"]["overall"]
    assert set(overall.values()) <= words
    badges = re.findall(r"<span class='status (\w+)'>([^<]+)</span>", page)
    for word in overall.values():
        assert any(w == word for _, w in badges), word
    colour = {"holds": "ok", "does not hold": "bad"}
    assert all(cls == colour[w] for cls, w in badges if w in colour)
    lin = doc["responses"]["linear"]["verdict"]
    assert f"stabilizes the system: <span class='status {colour[lin['stabilizes']]}'>" in page


def test_the_contents_link_to_every_section(page):
    anchors = re.findall(r"<a href='#([^']+)'>", page)
    ids = set(re.findall(r"<h2 id='([^']+)'>", page))
    assert anchors and set(anchors) == ids
    assert {"verdicts", "settings", "table-4-steps-to-convergence"} <= ids


def test_the_page_is_built_from_results_json_not_from_the_markdown(study, tmp_path):
    folder, _ = study
    copy = tmp_path / "copy"
    shutil.copytree(folder, copy)
    (copy / "report.md").unlink()
    (copy / "report.html").unlink()
    page = write_study_page(copy).read_text()
    assert "Table 4: steps to convergence" in page
    # no Markdown syntax leaks into the page: bold, table rules, image links
    body = page[page.index("<body>"):]
    assert "**" not in body and "|---" not in body and "![" not in body


def test_a_page_written_elsewhere_links_back_to_the_study_folder(study, tmp_path):
    folder, _ = study
    page = write_study_page(folder, tmp_path / "pages").read_text()
    hrefs = [h for h in re.findall(r"<a href='([^']+)'>", page) if not h.startswith("#")]
    assert hrefs and all((tmp_path / "pages" / h).resolve().is_file() for h in hrefs)
    assert {(tmp_path / "pages" / h).resolve().name for h in hrefs} == {"results.json",
                                                                         "report.md"}


def test_a_figure_missing_from_the_folder_is_a_warning_not_an_error(study, tmp_path):
    folder, doc = study
    copy = tmp_path / "copy"
    shutil.copytree(folder, copy)
    (copy / "map_plain.png").unlink()
    page = render_uav_page(copy, doc, copy)
    assert "figure map_plain.png is listed in results.json but missing" in page
    assert len(re.findall(r"<img ", page)) == len(doc["figures"]) - 1
