"""Result folders: each records its kind; another kind, or other files, is refused."""

from __future__ import annotations

import json

import pytest

from lftid.io.folders import FOLDER_KINDS, MARKER_FILE, FolderError, claim, folder_kinds


def marker(folder):
    return json.loads((folder / MARKER_FILE).read_text())


def test_a_claimed_folder_records_its_kind_and_takes_the_same_kind_again(tmp_path):
    out = tmp_path / "a" / "b"
    assert claim(out, "sweep") == []
    assert marker(out)["kind"] == "sweep" and marker(out)["command"] == "lftid sweep"
    (out / "sweep.json").write_text("{}")
    (out / "runs").mkdir()
    assert claim(out, "sweep") == []  # the same kind: its files stay (a sweep resumes)
    assert (out / "sweep.json").is_file() and (out / "runs").is_dir()
    assert folder_kinds(out) == ("sweep",)


@pytest.mark.parametrize("found, wanted", [("demo", "demo-cubic"), ("demo", "demo-quick"),
                                           ("estimate", "simulate"), ("sweep", "estimate"),
                                           ("flutter", "identifiability")])
def test_a_folder_of_another_kind_is_refused_naming_the_folder_and_both_kinds(
        tmp_path, found, wanted):
    out = tmp_path / "out"
    claim(out, found)
    (out / "results.json" if found.startswith("demo") else out / "result.json").write_text("{}")
    with pytest.raises(FolderError) as info:
        claim(out, wanted)
    text = str(info.value)
    assert "\n" not in text and text.startswith(f"{out} holds ")
    assert f"kind {found!r}" in text and f"kind {wanted!r}" in text
    assert FOLDER_KINDS[found][0] in text and FOLDER_KINDS[wanted][0] in text
    assert "--out" in text and "--force" in text
    assert marker(out)["kind"] == found  # nothing was touched


def test_a_folder_holding_only_a_marker_is_taken_by_another_kind(tmp_path):
    # a run that stopped before writing anything leaves nothing to mix up
    claim(tmp_path, "estimate")
    claim(tmp_path, "simulate")
    assert marker(tmp_path)["kind"] == "simulate"


def test_force_clears_lftids_files_of_the_kind_found_and_nothing_else(tmp_path):
    claim(tmp_path, "demo")
    for name in ("results.json", "report.md", "fig4.png", "map_plain.png", "notes.txt"):
        (tmp_path / name).write_text("x")
    (tmp_path / "sweeps" / "grid").mkdir(parents=True)
    removed = claim(tmp_path, "demo-cubic", force=True)
    assert sorted(removed) == ["fig4.png", "map_plain.png", "report.md", "results.json",
                               "sweeps/"]
    assert sorted(p.name for p in tmp_path.iterdir()) == [MARKER_FILE, "notes.txt"]
    assert marker(tmp_path)["kind"] == "demo-cubic"


def test_a_folder_that_is_not_lftids_is_refused_and_force_leaves_its_files(tmp_path):
    (tmp_path / "thesis.tex").write_text("x")
    (tmp_path / "data").mkdir()
    with pytest.raises(FolderError, match=r"holds other files, not an lftid result "
                                          r"\(data/, thesis.tex\)") as info:
        claim(tmp_path, "estimate")
    assert "kind 'estimate'" in str(info.value) and "--force" in str(info.value)
    assert claim(tmp_path, "estimate", force=True) == []
    assert {p.name for p in tmp_path.iterdir()} == {MARKER_FILE, "thesis.tex", "data"}


def _study_results(folder, quick):
    (folder / "results.json").write_text(json.dumps({"table4": {}, "quick": quick}))


@pytest.mark.parametrize("make, kinds", [
    (lambda f: (f / "result.json").write_text(json.dumps(
        {"schema": "lftid.result", "kind": "identifiability"})), ("identifiability",)),
    (lambda f: (f / "sweep.json").write_text(json.dumps({"schema": "lftid.sweep"})),
     ("sweep",)),
    (lambda f: _study_results(f, False), ("demo",)),
    (lambda f: _study_results(f, True), ("demo-quick",)),
    (lambda f: (f / "results.json").write_text(json.dumps(
        {"ql2": {"status": "converged"}, "kogan": {"status": "diverged"}})), ("demo-cubic",)),
    (lambda f: (f / "sweeps").mkdir(), ("demo", "demo-complete", "demo-quick")),
    (lambda f: (f / "results.json").write_text("[1, 2]"), ()),
], ids=["result.json", "unfinished sweep", "full study", "quick study", "cubic demo",
        "interrupted study", "someone else's results.json"])
def test_a_folder_written_before_the_marker_is_recognised_by_its_files(tmp_path, make, kinds):
    make(tmp_path)
    assert folder_kinds(tmp_path) == kinds
    for kind in kinds:
        claim(tmp_path, kind)  # taken by its own kind
        (tmp_path / MARKER_FILE).unlink()
    other = next(k for k in FOLDER_KINDS if k not in kinds)
    with pytest.raises(FolderError):
        claim(tmp_path, other)


def test_an_absent_or_empty_folder_is_anyones(tmp_path):
    (tmp_path / "empty").mkdir()
    assert folder_kinds(tmp_path / "absent") == () and folder_kinds(tmp_path / "empty") == ()
    claim(tmp_path / "absent", "flutter")
    claim(tmp_path / "empty", "demo-quick")
    assert marker(tmp_path / "absent")["kind"] == "flutter"
    assert marker(tmp_path / "empty")["kind"] == "demo-quick"
