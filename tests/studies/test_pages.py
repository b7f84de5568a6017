"""Study folders (what ``lftid demo`` writes) told from result folders; the cubic demo's page."""

from __future__ import annotations

import json
import re

import pytest

from lftid.demo import run_cubic_demo
from lftid.io.results import ResultError, save_result
from lftid.studies.pages import load_study, study_kind, write_any_report


@pytest.fixture(scope="module")
def cubic_folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("cubic-demo")
    run_cubic_demo(out, quiet=True)
    return out


def test_study_kind_tells_the_uav_study_the_cubic_demo_and_anything_else(quick_uav_study,
                                                                          cubic_folder):
    uav = json.loads((quick_uav_study / "results.json").read_text())
    cubic = json.loads((cubic_folder / "results.json").read_text())
    assert study_kind(uav) == "uav"
    assert study_kind(cubic) == "cubic"
    assert study_kind({}) is None and study_kind([1, 2]) is None
    assert study_kind({"ql2": {"params": {}}}) is None  # not an Estimate's dict
    assert study_kind({k: v for k, v in uav.items() if k != "verdict"}) is None


def test_the_cubic_demo_writes_a_page_of_every_method(cubic_folder):
    page = (cubic_folder / "report.html").read_text()
    head = re.search(r"<tr><th class='l'></th><th>true</th><th>guess</th>(.*?)</tr>", page)
    assert head and re.findall(r"<th>([^<]+)</th>", head[1]) == ["QL2", "TH", "Kogan"]
    assert page.count("<span class='status ok'>converged</span>") == 4  # all, then each
    assert len(re.findall(r"<img [^>]*src='data:image/png;base64,", page)) == 3
    assert "standard error" in page  # the estimates' flags, under Warnings


def test_write_any_report_writes_the_cubic_demos_page_again_elsewhere(cubic_folder, tmp_path):
    kind, page = write_any_report(cubic_folder, tmp_path)
    assert kind == "study" and page == tmp_path / "report.html"
    hrefs = re.findall(r"<a href='([^']+)'>", page.read_text())
    assert hrefs and all((tmp_path / h).resolve() == cubic_folder / "results.json"
                         for h in hrefs)


def test_a_result_folder_stays_a_result_folder_with_a_results_json_beside(tmp_path):
    save_result(tmp_path, "identifiability", {"parameters": ["k"], "sensitivity": [1.0]})
    (tmp_path / "results.json").write_text("{}")
    kind, page = write_any_report(tmp_path)
    assert kind == "identifiability" and "Ranking" in page.read_text()


def test_a_folder_of_neither_kind_names_the_files_it_looked_for(tmp_path):
    with pytest.raises(ResultError) as err:
        write_any_report(tmp_path)
    msg = str(err.value)
    assert "not a result folder" in msg and "result.json" in msg and "results.json" in msg
    assert "lftid demo" in msg and "lftid estimate" in msg


def test_a_results_json_of_another_program_is_refused_saying_what_a_study_has(tmp_path):
    (tmp_path / "results.json").write_text(json.dumps({"accuracy": 0.9}))
    with pytest.raises(ResultError, match="not the results of `lftid demo`"):
        write_any_report(tmp_path)
    (tmp_path / "results.json").write_text("{not json")
    with pytest.raises(ResultError, match="not valid JSON"):
        load_study(tmp_path)
