"""``[estimate] noise = "process"``: the filter error method from a configuration and the CLI."""

from __future__ import annotations

import json

import pytest

from lftid.cli import EXIT_BAD_INPUT, main
from lftid.config import ConfigError, parse_config

FEM = """
[model]
benchmark = "cubic_damper"
[[record]]
benchmark = "cubic_damper"
noise = 0.002
seed = 1
n_samples = 81
[estimate]
x0 = {pos = 0.5}
"""


def test_noise_process_runs_the_filter_error_method_from_the_cli(tmp_path):
    cfg = tmp_path / "fem.toml"
    cfg.write_text(FEM + 'noise = "process"\nprocess_noise = {vel = 0.01}\n')
    # exit code 0: converged
    assert main(["estimate", str(cfg), "--out", str(tmp_path / "out"), "-q"]) == 0
    saved = json.loads((tmp_path / "out" / "result.json").read_text())["estimate"]
    assert saved["options"]["noise"] == "process"
    # the benchmark's record has measurement noise only: F is found to vanish
    assert saved["process_noise"] == {"F[vel]": 0.0}
    assert any("no process noise" in w for w in saved["warnings"])
    assert saved["params"]["k"] == pytest.approx(4.0, rel=1e-2)
    # and the report of that folder has the method's own section
    assert main(["report", str(tmp_path / "out"), "-q"]) == 0
    page = (tmp_path / "out" / "report.html").read_text()
    assert "Process noise (filter error method)" in page and "F[vel]" in page
    assert "Steady-state gain K" in page


def test_the_experiment_passes_noise_and_process_noise_to_estimate():
    exp = parse_config(FEM + 'noise = "process"\nprocess_noise = {vel = 0.01}\n').build()
    assert exp.estimate_options["noise"] == "process"
    assert exp.estimate_options["process_noise"] == {"vel": 0.01}


@pytest.mark.parametrize("lines, key, words", [
    ("process_noise = {vel = 0.01}\n", "estimate.process_noise", "noise = \"process\""),
    ('noise = "process"\n', "estimate.noise", "process_noise = {state"),
    ('noise = "process"\nprocess_noise = {speed = 0.01}\n', "estimate.process_noise",
     "speed"),
    ('noise = "turbulent"\n', "estimate.noise", "must be one of"),
])
def test_bad_noise_options_are_config_errors_naming_the_key(lines, key, words):
    with pytest.raises(ConfigError) as info:
        parse_config(FEM + lines).build()
    assert info.value.key == key
    assert words in str(info.value)


def test_a_bad_noise_option_exits_with_code_2(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(FEM + "process_noise = {vel = 0.01}\n")
    assert main(["estimate", str(cfg), "--out", str(tmp_path / "b"), "-q"]) == EXIT_BAD_INPUT
    assert "estimate.process_noise" in capsys.readouterr().err


def test_gain_extended_runs_the_extended_filter_from_the_cli_and_the_report_says_so(tmp_path):
    cfg = tmp_path / "ekf.toml"
    cfg.write_text(FEM + 'noise = "process"\nprocess_noise = {vel = 0.01}\n'
                         'gain = "extended"\n')
    assert main(["estimate", str(cfg), "--out", str(tmp_path / "out"), "-q"]) == 0
    saved = json.loads((tmp_path / "out" / "result.json").read_text())["estimate"]
    assert saved["options"]["gain"] == "extended"
    # the measurement-noise variances are unknowns with their own bounds
    assert {"R[pos]"} <= set(saved["labels"]) and saved["standard_errors"]["R[pos]"] > 0
    assert saved["params"]["k"] == pytest.approx(4.0, rel=1e-2)
    assert main(["report", str(tmp_path / "out"), "-q"]) == 0
    page = (tmp_path / "out" / "report.html").read_text()
    assert "extended Kalman filter" in page and "Measurement-noise covariance R" in page
    assert "Mean gain K over the record" in page and "R[pos]" in page
    # the saved configuration repeats the run
    assert main(["estimate", str(tmp_path / "out" / "config.toml"), "--out",
                 str(tmp_path / "again"), "-q"]) == 0
    again = json.loads((tmp_path / "again" / "result.json").read_text())["estimate"]
    assert again["options"]["gain"] == "extended"
    assert again["params"] == pytest.approx(saved["params"], rel=1e-12)


def test_gain_extended_with_output_error_is_a_clear_error(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(FEM + 'gain = "extended"\n')
    code = main(["estimate", str(cfg), "--out", str(tmp_path / "b"), "-q"])
    assert code != 0
    assert "noise='measurement'" in capsys.readouterr().err


def test_a_sweep_over_the_gain_runs_every_filter(tmp_path):
    from lftid.analysis import sweep
    from lftid.analysis.sweep import tasks_from_config

    cfg = parse_config(FEM + 'noise = "process"\nprocess_noise = {vel = 0.01}\n'
                             '[sweep.grid]\n"estimate.gain" = ["steady", "extended", '
                             '"second-order"]\n')
    result = sweep(tasks_from_config(cfg), scheduler="serial", out=tmp_path,
                   meta={"config": cfg.data})
    runs = {r["label"]["estimate.gain"]: r for r in result.runs}
    assert set(runs) == {"steady", "extended", "second-order"}
    assert all(r["converged"] for r in runs.values())
    steady = runs["steady"]["estimate"]
    for gain in ("extended", "second-order"):
        est = runs[gain]["estimate"]
        assert est["options"]["gain"] == gain
        assert "R[pos]" in est["labels"] and "R[pos]" not in steady["labels"]


def test_noise_starts_from_the_cli_lists_every_start_and_the_saved_config_repeats_it(tmp_path):
    cfg = tmp_path / "starts.toml"
    cfg.write_text(FEM + 'noise = "process"\nprocess_noise = {vel = 0.01}\nnoise_starts = 3\n')
    assert main(["estimate", str(cfg), "--out", str(tmp_path / "out"), "-q"]) == 0
    saved = json.loads((tmp_path / "out" / "result.json").read_text())["estimate"]
    assert [s["start"] for s in saved["options"]["noise_starts"]] == [
        "the guess", "F[vel] x 10", "F[vel] x 0.1"]
    assert any("from 3 guesses of F" in w for w in saved["warnings"])
    assert main(["report", str(tmp_path / "out"), "-q"]) == 0
    assert "from 3 guesses of F" in (tmp_path / "out" / "report.html").read_text()
    assert main(["estimate", str(tmp_path / "out" / "config.toml"), "--out",
                 str(tmp_path / "again"), "-q"]) == 0
    again = json.loads((tmp_path / "again" / "result.json").read_text())["estimate"]
    assert again["params"] == pytest.approx(saved["params"], rel=1e-12)
    assert len(again["options"]["noise_starts"]) == 3


def test_a_sweep_over_noise_starts_runs_each(tmp_path):
    from lftid.analysis import sweep
    from lftid.analysis.sweep import tasks_from_config

    cfg = parse_config(FEM + 'noise = "process"\nprocess_noise = {vel = 0.01}\n'
                             '[sweep.grid]\n"estimate.noise_starts" = [1, 2]\n')
    result = sweep(tasks_from_config(cfg), scheduler="serial", out=tmp_path,
                   meta={"config": cfg.data})
    runs = {r["label"]["estimate.noise_starts"]: r["estimate"] for r in result.runs}
    assert "noise_starts" not in runs[1]["options"]
    assert len(runs[2]["options"]["noise_starts"]) == 2


def test_noise_starts_past_the_entries_of_f_is_a_clear_error(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(FEM + 'noise = "process"\nprocess_noise = {vel = 0.01}\nnoise_starts = 9\n')
    assert main(["estimate", str(cfg), "--out", str(tmp_path / "b"), "-q"]) != 0
    assert "from 1 to 3" in capsys.readouterr().err
