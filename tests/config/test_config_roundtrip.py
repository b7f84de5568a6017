"""The saved configuration reproduces the experiment: examples unchanged, every model kind.

The resolved configuration of each example is compared with the one the
code wrote before the configuration became a package (``resolved/``); every
kind of model survives resolve -> dump -> load -> resolve, and a sweep's key
paths work on each kind.
"""

from __future__ import annotations

import tomllib

import numpy as np
import pytest
from _resolved import NAMES, load_stored, ordered, resolved
from test_config import LFT_TOML, STATESPACE_TOML

from lftid.cases.cubic_damper import CUBIC_DAMPER_TRUE, cubic_damper
from lftid.config import ConfigError, load_config, parse_config, to_toml


@pytest.mark.parametrize("name", NAMES)
def test_resolved_example_is_what_the_code_before_the_package_wrote(name):
    try:
        data = resolved(name)
    except FileNotFoundError as exc:
        pytest.skip(f"HFB-320 data folder absent: {exc}")
    stored_json = (load_stored.__globals__["RESOLVED"] / f"{name}.json").read_text()
    assert ordered(data) + "\n" == stored_json  # same values, same key order
    assert tomllib.loads(to_toml(data)) == load_stored(name)  # and the same TOML content


def _npz_model(tmp_path):
    ref = cubic_damper()
    M = ref.matrices(CUBIC_DAMPER_TRUE)
    A0 = M["A"].copy()
    A0[1, 0] = 0.0
    np.savez(tmp_path / "plant.npz", A=A0, B1=M["B1"], B2=M["B2"], C1=M["C1"], C2=M["C2"],
             A_k=np.array([[0.0, 0.0], [-1.0, 0.0]]))
    return """
[model]
file = "plant.npz"
states = ["pos", "vel"]
inputs = ["F"]
outputs = ["pos", "vel"]
parameters = {k = {matrix = "A", term = "A_k"}}
nonlinearity = {element = "cubic", parameters = ["be"]}
[[record]]
signals = {F = "2*sin(1.3*t)"}
t = {stop = 10.0, samples = 201}
[record.simulate]
params = {k = 4.0, be = 0.5}
x0 = {pos = 0.5}
[estimate]
guess = {k = 3.0, be = 0.8}
"""


def _csv_record(tmp_path):
    t = np.linspace(0.0, 2.0, 21)
    rows = "\n".join(f"{a},{np.sin(a)},{np.cos(a)},{-np.sin(a)}" for a in t)
    (tmp_path / "d.csv").write_text("time,force,x,v\n" + rows + "\n")
    return ('[model]\ncase = "cubic_damper"\n[[record]]\nfile = "d.csv"\ntime = "time"\n'
            'inputs = {F = "force"}\noutputs = {vel = "v", pos = "x"}\n')


KINDS = {
    "case": lambda tmp_path: '[model]\nbenchmark = "cubic_damper"\n',
    "inline_lft": lambda tmp_path: LFT_TOML,
    "statespace": lambda tmp_path: STATESPACE_TOML,
    "file_lft": _npz_model,
    "case_with_data_file": _csv_record,
}


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_saved_configuration_of_every_model_kind_loads_to_the_same_experiment(tmp_path, kind):
    exp = parse_config(KINDS[kind](tmp_path), base_dir=tmp_path).build()
    saved = tmp_path / "out" / "config.toml"
    saved.parent.mkdir()
    saved.write_text(to_toml(exp.config))
    again = load_config(saved).build()
    assert {k: v for k, v in again.config.items() if k != "source"} == \
        {k: v for k, v in exp.config.items() if k != "source"}
    t = np.linspace(0, 1, 4)
    x = np.ones((4, exp.model.n_states))
    u = np.ones((4, exp.model.n_inputs))
    w = exp.model.parameter_vector(exp.estimate_options["guess"])
    np.testing.assert_array_equal(again.model.evaluate(t, x, w, u).f,
                                  exp.model.evaluate(t, x, w, u).f)
    np.testing.assert_array_equal(again.records[0].y, exp.records[0].y)


def test_statespace_configuration_written_before_the_package_still_loads():
    new = parse_config(STATESPACE_TOML).data["model"]
    # The form lftid wrote before: the [model.statespace] keys in [model] itself.
    legacy = {"kind": "statespace", **new["statespace"]}
    raw = tomllib.loads(STATESPACE_TOML)
    raw["model"] = legacy
    assert load_config(raw).data["model"] == new


# One key path per kind of model, and the same change written into the file by hand.
SWEEPS = {
    "case": ("model.options.c", 0.3, "[model]\nbenchmark = \"cubic_damper\"\n",
             "[model]\nbenchmark = \"cubic_damper\"\noptions = {c = 0.3}\n"),
    "inline_lft": ("model.parameters.k[0].scale", -2.0, LFT_TOML,
                   LFT_TOML.replace("scale = -1.0", "scale = -2.0")),
    "statespace": ("model.statespace.constants.c", 0.3, STATESPACE_TOML,
                   STATESPACE_TOML.replace("c = 0.2", "c = 0.3")),
}


@pytest.mark.parametrize("kind", sorted(SWEEPS))
def test_sweep_key_path_on_every_model_kind_equals_the_edited_file(kind):
    path, value, text, edited = SWEEPS[kind]
    sub = parse_config(text + '[sweep]\ngrid = {"' + path + f'" = [{value}]}}\n')
    (over,) = sub.sweep_overrides()
    got = sub.with_overrides(over).build()
    want = parse_config(edited).build()
    assert got.config["model"] == want.config["model"]
    t, x, u = np.linspace(0, 1, 3), np.ones((3, 2)), np.ones((3, 1))
    w = want.model.parameter_vector(want.estimate_options["guess"])
    np.testing.assert_array_equal(got.model.evaluate(t, x, w, u).f,
                                  want.model.evaluate(t, x, w, u).f)


def test_sweep_key_path_on_a_file_based_model(tmp_path):
    text = _npz_model(tmp_path)
    cfg = parse_config(text, base_dir=tmp_path)
    sub = cfg.with_overrides({"record[0].simulate.params.k": 5.0, "model.name": "plant"})
    want = parse_config(text.replace("k = 4.0", "k = 5.0").replace(
        'file = "plant.npz"', 'file = "plant.npz"\nname = "plant"'), base_dir=tmp_path)
    assert sub.build().config["record"] == want.build().config["record"]
    assert sub.build().model.name == "plant"


def test_case_is_the_new_spelling_of_benchmark():
    old = parse_config('[model]\nbenchmark = "cubic_damper"\n[[record]]\n'
                       'benchmark = "cubic_damper"\nseed = 3\n')
    new = parse_config('[model]\ncase = "cubic_damper"\n[[record]]\n'
                       'case = "cubic_damper"\nseed = 3\n')
    assert new.data == old.data
    with pytest.raises(ConfigError, match="one of `case` and `benchmark`") as info:
        parse_config('[model]\ncase = "cubic_damper"\nbenchmark = "cubic_damper"\n')
    assert info.value.key == "model.case"


_WITH_BOUNDS = {
    # TOML models declare bounds in [model] (an LFT) or [model.statespace]
    "inline_lft": lambda: LFT_TOML.replace("[model.matrices]",
                                           'bounds = {be = [0.0, inf], k = [0.5, 40.0]}\n'
                                           "[model.matrices]"),
    "statespace": lambda: STATESPACE_TOML.replace(
        "[model.statespace]\n",
        "[model.statespace]\nbounds = {be = [0.0, inf], k = [0.5, 40.0]}\n"),
}


@pytest.mark.parametrize("kind", sorted(_WITH_BOUNDS))
def test_declared_bounds_of_a_toml_model_survive_the_saved_configuration(tmp_path, kind):
    want = {"be": (0.0, float("inf")), "k": (0.5, 40.0)}
    exp = parse_config(_WITH_BOUNDS[kind]()).build()
    assert exp.model.parameter_bounds == want
    saved = tmp_path / "config.toml"
    saved.write_text(to_toml(exp.config))
    assert load_config(saved).build().model.parameter_bounds == want


def test_a_built_in_case_declares_its_bounds_in_code():
    exp = parse_config('[model]\ncase = "cubic_damper"\n').build()
    assert exp.model.parameter_bounds == {"be": (0.0, float("inf"))}


def test_a_bound_on_an_unknown_parameter_names_it():
    bad = STATESPACE_TOML.replace("[model.statespace]\n",
                                  "[model.statespace]\nbounds = {c = [0.0, 1.0]}\n")
    with pytest.raises(ConfigError, match="'c'"):
        parse_config(bad).build()
