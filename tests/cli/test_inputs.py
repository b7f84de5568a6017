"""What the commands read: errors in a configuration name its key and the file as given."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from lftid.cli import cli

STATESPACE = """
[model.statespace]
inputs = ["F"]
parameters = ["k", "be"]
definitions = {f = "be * vel**3"}
rhs = {pos = "vel", vel = "-k*pos - f + F"}
outputs = {pos = "pos", vel = "vel"}
[[record]]
signals = {F = "2*sin(1.3*t)"}
t = {stop = 10.0, samples = 101}
[record.simulate]
params = {k = 4.0, be = 0.5}
[estimate]
guess = {k = 3.0, be = 0.8}
"""

LFT = """
[model]
states = ["pos", "vel"]
inputs = ["F"]
outputs = ["pos", "vel"]
[model.matrices]
A = [[0.0, 1.0], ["-k", -0.2]]
B1 = [[0.0], [1.0]]
B2 = [[0.0], [-1.0]]
C1 = [[1.0, 0.0], [0.0, 1.0]]
C2 = [[0.0, 1.0]]
[model.nonlinearity]
element = "sympy"
expr = "be*p**3"
parameters = ["be"]
[[record]]
signals = {F = "2*sin(1.3*t)"}
t = {stop = 10.0, samples = 101}
[record.simulate]
params = {k = 4.0, be = 0.5}
[estimate]
guess = {k = 3.0, be = 0.8}
"""


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


@pytest.mark.parametrize("text, bad, key, expression, where", [
    (STATESPACE, ('"be * vel**3"', '"be * p **"'), "model.statespace.definitions.f",
     "'be * p **'", "character 9"),
    (STATESPACE, ('"-k*pos - f + F"', '"-k*pos - (f + F"'), "model.statespace.rhs.vel",
     "'-k*pos - (f + F'", "character 10"),
    (LFT, ('"-k"', '"-k *"'), "model.matrices.A[1][0]", "'-k *'", "character 4"),
    (LFT, ('"be*p**3"', '"be*p**"'), "model.nonlinearity.expr", "'be*p**'", "character 6"),
    (STATESPACE, ('"2*sin(1.3*t)"', '"2*sin(1.3*t"'), "record[0].signals.F",
     "'2*sin(1.3*t'", "character 6"),
], ids=["definition", "rhs", "lft matrix entry", "nonlinear element", "record signal"])
def test_an_expression_that_does_not_parse_is_one_line_naming_the_key_and_the_position(
        tmp_path, text, bad, key, expression, where):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text.replace(*bad))
    res = run("estimate", cfg, "--out", tmp_path / "o")
    assert res.exit_code == 2 and res.stdout == ""
    line = res.stderr
    assert line.count("\n") == 1 and line.startswith(f"lftid: error: {key}: ")
    assert expression in line and where in line
    for leak in ("SyntaxError", "Sympify", "Traceback", "TokenError"):
        assert leak not in line


def test_the_configuration_file_is_named_as_given_whether_read_or_built(tmp_path,
                                                                        monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "exp").mkdir()
    # a key unknown (found when read) and a guess of an unknown parameter (when built)
    (tmp_path / "exp" / "read.toml").write_text(STATESPACE.replace("[estimate]",
                                                                   "[estimate]\nmetod = 1"))
    (tmp_path / "exp" / "built.toml").write_text(
        STATESPACE.replace("guess = {k = 3.0, be = 0.8}", "guess = {k = 3.0, bee = 0.8}"))
    for name in ("read", "built"):
        given = f"exp/{name}.toml"
        res = run("estimate", given, "--out", "o")
        assert res.exit_code == 2
        assert res.stderr.rstrip("\n").endswith(f"(in {given})"), res.stderr
        absolute = str(tmp_path / given)
        res = run("estimate", absolute, "--out", "o")
        assert res.stderr.rstrip("\n").endswith(f"(in {absolute})"), res.stderr


def test_a_data_file_is_named_relative_to_the_working_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "run1.csv").write_text(
        "time,F,pos,vel\n0,0,0,0\n0.5,1,1,1\n1.5,1,1,1\n1.2,1,1,1\n2,1,1,1\n")
    (tmp_path / "dec.toml").write_text('[model]\ncase = "cubic_damper"\n[[record]]\n'
                                       'file = "data/run1.csv"\ntime = "time"\n')
    res = run("estimate", "dec.toml", "--out", "o")
    assert res.exit_code == 2
    assert res.stderr == ("lftid: error: time column 'time' of data/run1.csv must be strictly "
                          "increasing: t[3] = 1.2 follows t[2] = 1.5 (decreasing at row 3 "
                          "(line 5)).\n")
