"""Output folders: every command records its kind; another kind is refused, or --force."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from lftid.cli import cli

FLUTTER = """
[flutter]
rho = 1.225
speeds = {linspace = [10.0, 100.0, 10]}
[flutter.typical_section]
b = 1.0
a = -0.4
x_alpha = 0.2
r_alpha = 0.5
omega_h = 10.0
omega_alpha = 25.0
mu = 20.0
"""
GRID = '[sweep.grid]\n"estimate.guess.be" = [0.8, 3.0]\n'


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def kind_of(folder):
    return json.loads((folder / ".lftid.json").read_text())["kind"]


@pytest.fixture
def configs(tmp_path, cubic_toml):
    cubic = tmp_path / "cubic.toml"
    cubic.write_text(cubic_toml(n_samples=41, max_steps=10) + GRID)
    flutter = tmp_path / "flutter.toml"
    flutter.write_text(FLUTTER)
    return {"estimate": ["estimate", cubic], "simulate": ["simulate", cubic],
            "identifiability": ["identifiability", cubic], "flutter": ["flutter", flutter],
            "sweep": ["sweep", cubic, "--scheduler", "serial"],
            "demo-cubic": ["demo", "--cubic"]}


def a_fake_full_study(folder):
    """What `lftid demo` leaves: results.json, report.md and the figures (no marker: older)."""
    folder.mkdir(parents=True)
    (folder / "results.json").write_text(json.dumps({"table4": {}, "quick": False}))
    (folder / "report.md").write_text("# the study\n")
    for i in range(18):
        (folder / f"fig{i}.png").write_bytes(b"\x89PNG\r\n\x1a\n")


def test_the_cubic_demo_into_the_folder_of_the_study_is_refused_and_force_clears_it(
        tmp_path):
    out = tmp_path / "demo"
    a_fake_full_study(out)
    res = run("demo", "--cubic", "--out", out, "--json")
    assert res.exit_code == 2 and res.stdout == ""
    line = res.stderr
    assert line.count("\n") == 1 and line.startswith(f"lftid: error: {out} holds ")
    assert "kind 'demo'" in line and "kind 'demo-cubic'" in line
    assert "--out" in line and "--force" in line
    assert (out / "report.md").is_file() and len(list(out.glob("*.png"))) == 18
    res = run("demo", "--cubic", "--out", out, "--json", "--force")
    assert res.exit_code == 0, res.stderr
    assert json.loads(res.stdout)["study"] == "cubic"  # stdout is still one JSON document
    assert "--force: cleared the earlier result from" in res.stderr
    assert sorted(p.name for p in out.iterdir()) == [".lftid.json", "report.html", "results.json"]
    assert kind_of(out) == "demo-cubic"


@pytest.mark.parametrize("kind", ["estimate", "simulate", "identifiability", "flutter",
                                  "sweep", "demo-cubic"])
def test_every_command_records_its_kind_and_refuses_a_folder_of_another(tmp_path, configs,
                                                                        kind):
    out = tmp_path / "out"
    res = run(*configs[kind], "--out", out, "--quiet")
    assert res.exit_code == 0, res.stderr
    assert kind_of(out) == kind
    other = "simulate" if kind == "estimate" else "estimate"
    res = run(*configs[other], "--out", out, "--quiet")
    assert res.exit_code == 2 and res.stderr.count("\n") == 1
    assert f"kind {kind!r}" in res.stderr and f"kind {other!r}" in res.stderr
    assert kind_of(out) == kind


def test_the_same_kind_into_its_own_folder_runs_as_before(tmp_path, configs):
    out = tmp_path / "out"
    assert run(*configs["estimate"], "--out", out, "-q").exit_code == 0
    assert run(*configs["estimate"], "--out", out, "-q").exit_code == 0
    assert run("report", out, "-q").exit_code == 0
    assert run(*configs["estimate"], "--out", out, "-q").exit_code == 0  # report.html: ours


def test_a_folder_that_is_not_lftids_is_refused_and_force_writes_beside_its_files(
        tmp_path, configs):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    res = run(*configs["estimate"], "--out", out)
    assert res.exit_code == 2 and "not an lftid result (notes.txt)" in res.stderr
    res = run(*configs["estimate"], "--out", out, "--force", "-q")
    assert res.exit_code == 0, res.stderr
    assert (out / "notes.txt").read_text() == "mine" and (out / "result.json").is_file()


@pytest.mark.parametrize("command", [["sweep", "CONFIG"], ["demo", "--quick"]])
def test_force_and_resume_together_are_refused(tmp_path, configs, command):
    args = [configs["sweep"][1] if a == "CONFIG" else a for a in command]
    res = run(*args, "--out", tmp_path / "o", "--force", "--resume")
    assert res.exit_code == 2 and res.stderr.count("\n") == 1
    assert "--force" in res.stderr and "--resume" in res.stderr


@pytest.mark.parametrize("command", ["simulate", "estimate", "sweep", "identifiability",
                                     "flutter", "demo"])
def test_every_command_that_writes_a_result_has_force_in_its_help(command):
    assert "--force" in run(command, "--help").stdout
