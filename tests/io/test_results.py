"""Result folders: layout, schema, atomic writes, reading back."""

from __future__ import annotations

import json
import shutil
import tomllib
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lftid.cli import cli
from lftid.config import load_config, parse_config
from lftid.estimation.result import Estimate
from lftid.io.results import (
    RESULT_SCHEMA_VERSION,
    ResultError,
    load_result,
    save_estimate,
    save_result,
    save_simulation,
)


@pytest.fixture(scope="module")
def experiment(cubic_toml):
    return parse_config(cubic_toml(n_samples=101)).build()


@pytest.fixture(scope="module")
def estimate(experiment):
    return experiment.estimate()


def test_estimate_folder_round_trip(tmp_path, experiment, estimate):
    path = save_estimate(tmp_path, estimate, experiment.records, config=experiment.config)
    assert path == tmp_path / "result.json"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["arrays.npz", "config.toml",
                                                          "result.json"]
    doc = json.loads(path.read_text())
    assert doc["schema"] == "lftid.result" and doc["schema_version"] == RESULT_SCHEMA_VERSION
    assert doc["kind"] == "estimate" and doc["config"] == experiment.config
    assert doc["records"][0]["units"] == {"F": "N", "pos": "m", "vel": "m/s"}

    res = load_result(tmp_path)
    back = res.estimate
    assert isinstance(back, Estimate)
    assert back.params == estimate.params and back.status == estimate.status
    np.testing.assert_array_equal(back.fitted[0], estimate.fitted[0])
    rec = res.record(0)
    np.testing.assert_array_equal(rec["t"], experiment.records[0].t)
    np.testing.assert_array_equal(rec["residuals"], rec["measured"] - rec["fitted"])
    np.testing.assert_array_equal(rec["measured"], experiment.records[0].y)
    hist = res.arrays["history/params"]
    assert hist.shape == (estimate.n_steps + 1, 2)
    np.testing.assert_array_equal(hist[0], [estimate.guess["k"], estimate.guess["be"]])
    assert list(res.arrays["history/param_names"]) == ["k", "be"]
    assert np.isnan(res.arrays["history/cost"][0])
    # config.toml repeats the run: it loads to the same configuration.
    again = load_config(tmp_path / "config.toml").build()
    assert again.config["estimate"] == experiment.config["estimate"]
    assert tomllib.loads((tmp_path / "config.toml").read_text())["record"][0]["seed"] == 1


def test_load_result_by_file_and_no_temporary_files(tmp_path, experiment, estimate):
    save_estimate(tmp_path, estimate, experiment.records)
    assert load_result(tmp_path / "result.json").kind == "estimate"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_missing_samples_are_nan_in_measured(tmp_path):
    from lftid import Record, estimate
    from lftid.cases.cubic_damper import (
        CUBIC_DAMPER_GUESS,
        CUBIC_DAMPER_X0,
        cubic_damper,
        cubic_damper_record,
    )

    r = cubic_damper_record(n_samples=51)
    y = r.y.copy()
    y[5, 1] = np.nan
    rec = Record(r.t, r.u, y, inputs=r.input_names, outputs=r.output_names, missing="drop")
    est = estimate(cubic_damper(), rec, CUBIC_DAMPER_GUESS, x0=CUBIC_DAMPER_X0, max_steps=3)
    save_estimate(tmp_path, est, [rec])
    arr = load_result(tmp_path).record(0)
    assert np.isnan(arr["measured"][5, 1]) and np.isnan(arr["residuals"][5, 1])
    assert np.isfinite(arr["residuals"][5, 0])


def test_simulation_folder(tmp_path, experiment):
    sims = experiment.simulate()
    save_simulation(tmp_path, sims, experiment.records, config=experiment.config,
                    files=["record0.csv"])
    res = load_result(tmp_path)
    assert res.kind == "simulate" and res.data["simulate"]["success"]
    assert res.record(0)["x"].shape == (101, 2)


def test_errors(tmp_path):
    with pytest.raises(ResultError, match="not a result folder"):
        load_result(tmp_path)
    (tmp_path / "result.json").write_text("{not json")
    with pytest.raises(ResultError, match="not valid JSON"):
        load_result(tmp_path)
    (tmp_path / "result.json").write_text(json.dumps({"schema": "other"}))
    with pytest.raises(ResultError, match="not an lftid result"):
        load_result(tmp_path)
    save_result(tmp_path, "flutter", {"x": 1})
    doc = json.loads((tmp_path / "result.json").read_text())
    doc["schema_version"] = RESULT_SCHEMA_VERSION + 1
    (tmp_path / "result.json").write_text(json.dumps(doc))
    with pytest.raises(ResultError, match="newer than this lftid reads"):
        load_result(tmp_path)
    save_result(tmp_path, "flutter", {"x": 1}, arrays={"a": np.zeros(3)})
    (tmp_path / "arrays.npz").unlink()
    with pytest.raises(ResultError, match=r"arrays\.npz, which is missing"):
        load_result(tmp_path)
    with pytest.raises(ValueError, match="`kind` must be one of"):
        save_result(tmp_path, "nonsense", {})


def test_complex_and_numpy_values_are_stored(tmp_path):
    save_result(tmp_path, "flutter", {"p": np.array([1 + 2j]), "n": np.int64(3),
                                      "f": np.float32(0.5)})
    d = load_result(tmp_path).data["flutter"]
    assert d == {"p": {"real": [1.0], "imag": [2.0]}, "n": 3, "f": 0.5}


@settings(max_examples=40, deadline=5000,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.one_of(st.binary(max_size=200),
                      st.recursive(st.one_of(st.none(), st.integers(), st.text(max_size=5)),
                                   lambda s: st.one_of(st.lists(s, max_size=3),
                                                       st.dictionaries(st.sampled_from(
                                                           ["schema", "schema_version", "kind",
                                                            "files", "estimate", "arrays"]),
                                                           s, max_size=4)),
                                   max_leaves=8).map(lambda d: json.dumps(d).encode())))
def test_fuzz_result_files(tmp_path, data):
    (tmp_path / "result.json").write_bytes(data)
    try:
        res = load_result(tmp_path)
    except ResultError:
        return
    assert res.kind in ("estimate", "simulate", "sweep", "identifiability", "flutter")
    if res.kind == "estimate":
        assert isinstance(res.estimate, Estimate)


def test_a_result_folder_written_before_the_restructuring_still_loads(tmp_path):
    """`data/result_v0.1_cubic`: `lftid estimate examples/cubic_damper.toml` by the code of
    commit bdd1f60 (before the configuration, estimation and command-line packages)."""
    old = Path(__file__).with_name("data") / "result_v0.1_cubic"
    res = load_result(old)
    assert res.kind == "estimate"
    est = res.estimate
    assert est.converged and est.params["k"] == pytest.approx(4.0, rel=1e-2)
    # flags written as plain text: text-only flags that star no row
    assert est.flags and all(f.kind == "text" and not f.components and str(f)
                             for f in est.flags)
    # its saved configuration loads and builds the same experiment
    cfg = parse_config((old / "config.toml").read_text(), base_dir=old)
    assert cfg.build().model.state_names == ("pos", "vel")
    # and a report of it can be written
    shutil.copytree(old, tmp_path / "old")
    out = CliRunner().invoke(cli, ["report", str(tmp_path / "old")], catch_exceptions=False)
    assert out.exit_code == 0, out.output
    assert (tmp_path / "old" / "report.html").is_file()
