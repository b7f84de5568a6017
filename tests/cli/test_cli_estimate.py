"""`lftid estimate`: the saved configuration of every kind of model repeats the run exactly."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from lftid.cli import cli
from lftid.io.results import load_result

#: The cubic-damper oscillator as each kind of [model]: a built-in case, an inline
#: LFT and a [model.statespace] table; the same record (simulated, noise, seed).
RECORD = """
[[record]]
signals = {F = "2*sin(1.3*t)"}
t = {stop = 10.0, samples = 101}
[record.simulate]
params = {k = 4.0, be = 0.5}
x0 = {pos = 0.5}
noise = 0.002
seed = 1
"""
ESTIMATE = """
[estimate]
guess = {k = 3.0, be = 0.8}
x0 = {pos = 0.5, vel = 0.0}
estimate_x0 = "all"
max_steps = 30
"""
MODELS = {
    "case": """
name = "osc"
[model]
case = "cubic_damper"
options = {c = 0.2}
[[record]]
case = "cubic_damper"
noise = 0.002
seed = 1
n_samples = 101
""",
    "lft": """
name = "osc"
[model]
states = ["pos", "vel"]
inputs = ["F"]
outputs = ["pos", "vel"]
bounds = {be = [0.0, inf]}
[model.matrices]
A = [[0.0, 1.0], [0.0, -0.2]]
B1 = [[0.0], [1.0]]
B2 = [[0.0], [-1.0]]
C1 = [[1.0, 0.0], [0.0, 1.0]]
C2 = [[0.0, 1.0]]
[model.parameters]
k = {matrix = "A", element = [1, 0], scale = -1.0}
[model.nonlinearity]
element = "cubic"
parameters = ["be"]
""" + RECORD,
    "statespace": """
name = "osc"
[model.statespace]
inputs = ["F"]
parameters = ["k", "be"]
constants = {c = 0.2}
definitions = {damping = "c*vel + be*vel**3"}
rhs = {pos = "vel", vel = "-k*pos - damping + F"}
outputs = {pos = "pos", vel = "vel"}
time = "t"
states = ["pos", "vel"]
""" + RECORD,
}


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def estimate_json(config, out):
    res = run("estimate", config, "--out", out, "--json")
    assert res.exit_code == 0, res.stderr
    return json.loads(res.stdout)


@pytest.mark.parametrize("kind", sorted(MODELS))
def test_the_saved_configuration_repeats_the_estimate_of_every_model_kind(tmp_path, kind):
    cfg = tmp_path / "osc.toml"
    cfg.write_text(MODELS[kind] + ESTIMATE)
    first = estimate_json(cfg, tmp_path / "out" / "osc")
    assert first["converged"]
    assert first["params"]["k"] == pytest.approx(4.0, rel=1e-2)
    for saved in ("config.toml", "result.json"):  # the TOML file and the result repeat it
        again = estimate_json(tmp_path / "out" / "osc" / saved, tmp_path / "again" / saved)
        for key in ("status", "params", "x0", "cost", "n_steps", "standard_errors"):
            assert again[key] == first[key], (saved, key)
    a = load_result(tmp_path / "out" / "osc")
    b = load_result(tmp_path / "again" / "config.toml")
    np.testing.assert_array_equal(a.arrays["record0/fitted"], b.arrays["record0/fitted"])
    np.testing.assert_array_equal(a.arrays["record0/measured"], b.arrays["record0/measured"])
    assert {k: v for k, v in a.config.items() if k != "source"} == \
        {k: v for k, v in b.config.items() if k != "source"}
