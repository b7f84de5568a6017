"""`lftid sweep`: workers, what it prints, and sweeps of every kind of model."""

from __future__ import annotations

import importlib
import json

import pytest
from click.testing import CliRunner

from lftid.cli import cli

GRID_2 = """
[sweep.grid]
"estimate.method" = ["ql2", "kogan"]
"estimate.guess.be" = [0.8, 3.0]
"""
# 3 x 4 x 2 = 24 runs: printed as one row of runs, this was 130 columns wide.
GRID_3 = """
[sweep.grid]
"estimate.method" = ["ql2", "kogan", "tangent-hyperbolas"]
"estimate.guess.be" = [0.8, 1.5, 3.0, 6.0]
"record[0].seed" = [1, 2]
"""


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture
def no_dask(monkeypatch):
    """Any attempt to reach or start a Dask cluster fails the test."""
    runner = importlib.import_module("lftid.analysis.sweep.runner")

    def refused(*args, **kwargs):
        raise AssertionError("a Dask cluster was started")

    monkeypatch.setattr(runner, "connect", refused)


def test_workers_0_runs_the_sweep_in_this_process_without_dask(tmp_path, cubic_toml, no_dask):
    cfg = tmp_path / "sweep.toml"
    cfg.write_text(cubic_toml(n_samples=41, max_steps=10) + GRID_2)
    res = run("sweep", cfg, "--out", tmp_path / "a", "--workers", "0", "--json")
    assert res.exit_code == 0, res.stderr
    assert json.loads(res.stdout)["n_ran"] == 4
    # the same from the file: [sweep] workers = 0
    cfg.write_text(cubic_toml(n_samples=41, max_steps=10) + "[sweep]\nworkers = 0\n" + GRID_2)
    res = run("sweep", cfg, "--out", tmp_path / "b", "--json")
    assert res.exit_code == 0, res.stderr


def test_workers_0_with_a_cluster_address_is_refused_naming_both(tmp_path, cubic_toml):
    cfg = tmp_path / "sweep.toml"
    cfg.write_text(cubic_toml(n_samples=41, max_steps=10) + GRID_2)
    res = run("sweep", cfg, "--out", tmp_path / "a", "--workers", "0", "--scheduler",
              "tcp://127.0.0.1:1")
    assert res.exit_code == 2 and res.stderr.count("\n") == 1
    assert "workers" in res.stderr and "tcp://127.0.0.1:1" in res.stderr


@pytest.mark.parametrize("command", ["sweep", "demo"])
def test_workers_0_means_this_process_in_the_help_of_sweep_and_demo(command):
    text = " ".join(run(command, "--help").stdout.split())
    assert "0: run in this process, no Dask" in text


def test_a_three_key_grid_prints_lines_of_at_most_100_columns(tmp_path, cubic_toml, no_dask):
    cfg = tmp_path / "sweep.toml"
    # aids = "none": a run that fails fails at once (the map, not the aids, is tested)
    cfg.write_text(cubic_toml(n_samples=41, max_steps=10) + 'aids = "none"\n' + GRID_3)
    res = run("sweep", cfg, "--out", tmp_path / "s", "--scheduler", "serial")
    assert res.exit_code in (0, 1), res.stderr
    lines = res.stdout.splitlines()
    assert max(len(line) for line in lines) <= 100, res.stdout
    # every key and value of the grid is there, with the total
    for word in ("estimate.method", "tangent-hyperbolas", "estimate.guess.be", "1.5",
                 "record[0].seed", "24 runs"):
        assert word in res.stdout


#: A key of each kind of model to vary, beside the guess of be.
MODEL_KEYS = {"case": '"model.options.c" = [0.2, 0.25]',
              "lft": '"model.parameters.k[0].scale" = [-1.0, -1.1]',
              "statespace": '"model.statespace.constants.c" = [0.2, 0.25]'}


@pytest.mark.parametrize("kind", sorted(MODEL_KEYS))
def test_a_small_sweep_runs_on_every_model_kind(tmp_path, kind, no_dask):
    from test_cli_estimate import ESTIMATE, MODELS

    cfg = tmp_path / "sweep.toml"
    cfg.write_text(MODELS[kind] + ESTIMATE + '[sweep.grid]\n"estimate.guess.be" = [0.8, 2.0]\n'
                   + MODEL_KEYS[kind] + "\n")
    res = run("sweep", cfg, "--out", tmp_path / "s", "--scheduler", "serial", "--json")
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["n_runs"] == 4 and doc["n_converged"] == 4
    assert [r["label"]["estimate.guess.be"] for r in doc["runs"]] == [0.8, 0.8, 2.0, 2.0]
    # the sweep folder's saved configuration reads back, and runs again the same
    again = run("sweep", tmp_path / "s" / "config.toml", "--out", tmp_path / "t",
                "--scheduler", "serial", "--json")
    assert again.exit_code == 0, again.stderr
    assert [r["params"] for r in json.loads(again.stdout)["runs"]] == \
        [r["params"] for r in doc["runs"]]
