"""The built experiment: bad input is a ConfigError, a bug is not; identifiability's components."""

from __future__ import annotations

import numpy as np
import pytest

import lftid.config.experiment as experiment_module
from lftid import sensitivity
from lftid.cli import EXIT_BAD_INPUT, EXIT_INTERNAL, main
from lftid.config import ConfigError, parse_config

SMALL = """
[model]
benchmark = "cubic_damper"
[[record]]
benchmark = "cubic_damper"
noise = 0.002
seed = 1
n_samples = 41
[estimate]
x0 = {pos = 0.5}
max_steps = 5
"""


def _bug(*args, **kwargs):
    raise ValueError("a bug inside the estimator")


def test_an_error_inside_the_estimation_propagates_as_it_is(monkeypatch):
    exp = parse_config(SMALL).build()
    monkeypatch.setattr(experiment_module, "estimate", _bug)
    with pytest.raises(ValueError, match="a bug inside") as info:
        exp.estimate()
    assert not isinstance(info.value, ConfigError)


def test_an_error_inside_the_simulation_propagates_as_it_is(monkeypatch):
    exp = parse_config(SMALL).build()
    monkeypatch.setattr(experiment_module, "simulate", _bug)
    with pytest.raises(ValueError, match="a bug inside") as info:
        exp.simulate()
    assert not isinstance(info.value, ConfigError)


def test_internal_error_exits_3_and_bad_input_exits_2(tmp_path, monkeypatch, capsys):
    good = tmp_path / "good.toml"
    good.write_text(SMALL)
    bad = tmp_path / "bad.toml"
    bad.write_text(SMALL + 'free = []\nestimate_x0 = "none"\n')
    assert main(["estimate", str(bad), "--out", str(tmp_path / "b"), "-q"]) == EXIT_BAD_INPUT
    assert "nothing to estimate" in capsys.readouterr().err
    monkeypatch.setattr(experiment_module, "estimate", _bug)
    assert main(["estimate", str(good), "--out", str(tmp_path / "g"), "-q"]) == EXIT_INTERNAL
    assert "internal error" in capsys.readouterr().err


@pytest.mark.parametrize("lines, key", [
    ('free = []\nestimate_x0 = "none"\n', "estimate.free"),
    ("bounds = {be = [1.0, 2.0]}\n", "estimate.bounds.be"),
])
def test_input_the_estimator_would_reject_is_a_config_error_at_build(lines, key):
    with pytest.raises(ConfigError) as info:
        parse_config(SMALL + lines).build()
    assert info.value.key == key


def _full_table(exp):
    params, kwargs = exp.sensitivity_arguments()
    return sensitivity(exp.model, list(exp.records), params, **kwargs)


@pytest.mark.parametrize("lines, components", [
    ('free = ["k"]\nestimate_x0 = []\n', ["k"]),
    ('free = ["k"]\nestimate_x0 = ["pos"]\n', ["pos", "k"]),
    ('estimate_x0 = "all"\n', ["pos", "vel", "k", "be"]),
    ('estimate_x0 = "none"\n', ["k", "be"]),
])
def test_identifiability_honours_free_and_estimate_x0(lines, components):
    exp = parse_config(SMALL + lines).build()
    table = exp.identifiability()
    assert sorted(table.labels) == sorted(components)
    full = _full_table(exp)  # every component, from lftid.sensitivity itself
    want = {lab: full.sup_norms[i] for i, lab in enumerate(full.labels) if lab in components}
    assert dict(zip(table.labels, table.sup_norms, strict=True)) == want
    ranked = [lab for lab, _ in full.ranked() if lab in components]
    assert [lab for lab, _ in table.ranked()] == ranked


def test_identifiability_table_overrides_estimate():
    exp = parse_config(SMALL + '[identifiability]\nfree = ["be"]\nestimate_x0 = ["vel"]\n'
                               'params = {be = 0.6}\n').build()
    assert exp.identifiability_components() == (["be"], ["vel"])
    params, _ = exp.sensitivity_arguments()
    assert params == {"k": 3.0, "be": 0.6}
    assert sorted(exp.identifiability().labels) == ["be", "vel"]


def test_identifiability_option_unknown_to_sensitivity_names_the_key():
    exp = parse_config(SMALL + "[identifiability]\noptions = {tolerance = 1.0}\n").build()
    with pytest.raises(ConfigError) as info:
        exp.sensitivity_arguments()
    assert info.value.key == "identifiability.options.tolerance"


@pytest.mark.parametrize("text, key, meant", [
    (SMALL.replace("[estimate]", "[estimat]"), "estimat", "estimate"),
    (SMALL.replace("max_steps", "max_stpes"), "estimate.max_stpes", "max_steps"),
    (SMALL.replace("noise =", "nosie ="), "record[0].nosie", "noise"),
    (SMALL + "[simulate]\nmetod = 'RK4'\n", "simulate.metod", "method"),
    (SMALL + "[sweep]\ngrdi = {}\n", "sweep.grdi", "grid"),
    (SMALL + "[identifiability]\nparam = {}\n", "identifiability.param", "params"),
    ("[model.statespace]\nrsh = {x = '-x'}\noutputs = {x = 'x'}\n", "model.statespace.rsh",
     "rhs"),
    ("[flutter]\nrho = 1.2\nspeeds = [1.0]\n[flutter.typical_section]\nb = 1.0\na = 0.0\n"
     "omega_alfa = 2.0\n", "flutter.typical_section.omega_alfa", "omega_alpha"),
])
def test_unknown_key_suggests_the_closest_known_key(text, key, meant):
    with pytest.raises(ConfigError) as info:
        parse_config(text).build()
    assert info.value.key == key
    assert f"did you mean {meant!r}" in info.value.problem


def test_resolved_values_are_plain_python_numbers():
    # pydantic models are an implementation detail: the resolved data is JSON-ready.
    data = parse_config(SMALL).build().config
    assert type(data["estimate"]["tol"]) is float
    assert type(data["record"][0]["seed"]) is int
    assert np.isfinite(data["estimate"]["blowup"])
