"""The automatic strategy (aids="auto"): the plain result where it converges, aids and
restarts only where it does not, and every stage reported."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lftid import Record, estimate, simulate
from lftid.cases.cubic_damper import CUBIC_DAMPER_TRUE, CUBIC_DAMPER_X0, cubic_damper
from lftid.config import ConfigError, parse_config
from lftid.estimation.options import DEFAULTS, EstimateOptions
from lftid.estimation.result import Estimate
from lftid.estimation.strategy import Auto, plan, run_auto, sobol_starts
from lftid.models.nonlinear import Cubic, Freeplay


@pytest.fixture(scope="module")
def long_record():
    model = cubic_damper()
    t = np.linspace(0, 30, 301)
    data = simulate(model, CUBIC_DAMPER_TRUE, CUBIC_DAMPER_X0,
                    Record(t, 2.0 * np.sin(1.3 * t))).to_record(noise=0.01, seed=3)
    return model, data


def _fit(model, data, guess, aids, method="kogan", x0=(0.0, 0.0)):
    return estimate(model, data, guess, x0=list(x0), estimate_x0="all", method=method,
                    max_steps=80, aids=aids)


def test_auto_is_the_default_everywhere():
    assert DEFAULTS.aids == "auto"
    assert EstimateOptions().strategy == Auto()


def test_aids_none_with_an_aid_given_is_an_error_that_names_both():
    with pytest.raises(ValueError, match=r"aids='none'.*damping"):
        EstimateOptions(aids="none", damping=True)
    with pytest.raises(ValueError, match="`aids` must be"):
        EstimateOptions(aids="sometimes")


def test_aids_given_one_by_one_replace_the_automatic_choice(long_record):
    model, data = long_record
    res = estimate(model, data, {"k": 16.0, "be": 4.0}, x0=[0, 0], estimate_x0="all",
                   damping=True)
    assert res.attempts == []  # no strategy ran
    assert EstimateOptions(damping=True).strategy is None


@pytest.mark.parametrize("method", ["ql2", "tangent-hyperbolas", "kogan"])
def test_where_the_plain_procedure_converges_auto_returns_its_very_result(long_record, method):
    """The invariant on a 4 x 4 map (the benchmark holds it on 7 x 7 maps of 8 families)."""
    model, data = long_record
    plain_converged = 0
    for k in np.geomspace(0.5, 2.0, 4) * 4.0:
        for b in np.geomspace(0.5, 2.0, 4) * 0.5:
            g = {"k": float(k), "be": float(b)}
            plain, auto = _fit(model, data, g, "none", method), _fit(model, data, g, "auto",
                                                                      method)
            if plain.converged and plain.params["be"] >= 0:  # within the declared bounds
                plain_converged += 1
                assert auto.params == plain.params and auto.n_steps == plain.n_steps
                assert [h.params for h in auto.history] == [h.params for h in plain.history]
                assert [a.name for a in auto.attempts] == ["plain"]
                assert auto.options == {**plain.options, "aids": "auto"}
            else:
                assert [a.name for a in auto.attempts][:2] == ["plain", "aided"]
    assert plain_converged >= 4  # the map holds both kinds of cell


@settings(max_examples=12, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(k=st.floats(1.0, 10.0), be=st.floats(0.1, 2.0), fk=st.floats(0.5, 2.0),
       fb=st.floats(0.5, 2.0), method=st.sampled_from(["ql2", "kogan"]))
def test_property_auto_ends_where_the_plain_procedure_converges(k, be, fk, fb, method):
    """Random cubic-damper problems (truth and guess): auto = plain wherever plain converges."""
    model = cubic_damper()
    t = np.linspace(0, 12, 121)
    data = simulate(model, {"k": k, "be": be}, CUBIC_DAMPER_X0,
                    Record(t, 2.0 * np.sin(1.3 * t))).to_record(noise=0.005, seed=1)
    g = {"k": fk * k, "be": fb * be}
    plain = _fit(model, data, g, "none", method)
    auto = _fit(model, data, g, "auto", method)
    if plain.converged and plain.params["be"] >= 0:  # within the declared bounds
        assert auto.params == plain.params and auto.x0[0].tolist() == plain.x0[0].tolist()
    else:
        assert auto.attempts[0].status == plain.status
        assert auto.n_steps >= plain.n_steps  # the plain stage is counted


def test_auto_rescues_a_start_where_the_plain_procedure_diverges(long_record):
    model, data = long_record
    g = {"k": 16.0, "be": 4.0}
    plain = _fit(model, data, g, "none")
    auto = _fit(model, data, g, "auto")
    assert not plain.converged
    assert auto.converged
    assert auto.params == pytest.approx({"k": 4.0, "be": 0.5}, rel=0.02)
    first, aided = auto.attempts[:2]
    assert (first.name, first.status, first.n_steps) == ("plain", plain.status, plain.n_steps)
    assert aided.status == "converged" and "measured start" in aided.aids
    # the counts are the whole strategy's
    assert auto.n_steps == sum(a.n_steps for a in auto.attempts) == len(auto.history)
    assert auto.guess == g
    # the result records what was asked for, not the aids of the stage that ended
    assert auto.options["aids"] == "auto" and auto.options["damping"] is None
    assert "aids='auto'" in auto.summary()
    again = Estimate.from_json(auto.to_json())
    assert again.attempts == auto.attempts


def test_a_plain_solution_outside_the_declared_bounds_is_not_accepted():
    """The freeplay's mirror image (negative stiffness and gap) fits as well; it is no
    solution of the model, which declares both non-negative."""
    from lftid.cases.families import family
    fam = family("section2-freeplay")
    g = fam.guess(0.5, 0.5)
    plain = fam.run(g, "tangent-hyperbolas", max_steps=100, aids="none")
    assert plain.converged and plain.params["delta"] < 0 and plain.params["kfp"] < 0
    auto = fam.run(g, "tangent-hyperbolas", max_steps=100, aids="auto")
    assert auto.attempts[0].status == "converged" and len(auto.attempts) >= 2
    assert auto.converged and fam.reached_truth(auto)
    assert any("outside the bounds the model declares" in w for w in auto.warnings)


def test_plan_reads_the_structure_of_the_problem(long_record):
    model, data = long_record
    w = model.parameter_vector({"k": 4.0, "be": 0.5})
    p = plan(model, [data], w, [np.zeros(2)], [0, 1], None)
    assert p.measured_start  # the outputs are the states
    assert p.continuation  # damping ratio 0.05, 9.5 cycles in 30 s
    assert p.bounds == {"be": (0.0, math.inf)}  # declared by the damper element
    # a short record of the same plant: too few cycles for continuation
    short = Record(data.t[:21], data.u[:21], data.y[:21], inputs=data.input_names,
                   outputs=data.output_names)
    assert not plan(model, [short], w, [np.zeros(2)], [0, 1], None).continuation
    # a guess outside the declared bounds: the bounds are not used, and it is said
    w_neg = model.parameter_vector({"k": 4.0, "be": -0.5})
    p = plan(model, [data], w_neg, [np.zeros(2)], [0, 1], None)
    assert p.bounds == {} and any("outside its declared bounds" in r for r in p.reasons)
    # the user's bounds win over the declared ones
    p = plan(model, [data], w, [np.zeros(2)], [0, 1], {"be": (0.1, 3.0)})
    assert p.bounds == {"be": (0.1, 3.0)}


def test_elements_and_models_declare_bounds():
    assert Cubic("be", bounds=(0, math.inf)).parameter_bounds() == {"be": (0.0, math.inf)}
    assert Cubic("be").parameter_bounds() == {}
    assert Freeplay(0.01).parameter_bounds() == {"k": (0.0, math.inf),
                                                 "delta": (0.0, math.inf)}
    assert Freeplay(0.01, bounds={"k": (1.0, 2.0)}).parameter_bounds()["k"] == (1.0, 2.0)
    with pytest.raises(ValueError, match=r"'c'.*not one of the parameters"):
        Cubic("be", bounds={"c": (0, 1)})
    with pytest.raises(ValueError, match="low must be below high"):
        Cubic("be", bounds=(1, 0))
    assert cubic_damper().parameter_bounds == {"be": (0.0, math.inf)}


def test_sobol_starts_stay_within_the_box_and_the_bounds():
    w = np.array([4.0, 0.5, 0.0])
    s = sobol_starts(w, [0, 1, 2], {1: (0.2, 1.0)}, Auto(screen=64, spread=4.0))
    assert s.shape == (64, 3)
    assert np.all((s[:, 0] >= 1.0) & (s[:, 0] <= 16.0))
    assert np.all((s[:, 1] >= 0.2) & (s[:, 1] <= 1.0))
    assert np.all(np.abs(s[:, 2]) <= 4.0) and np.ptp(s[:, 2]) > 4.0
    assert np.array_equal(s, sobol_starts(w, [0, 1, 2], {1: (0.2, 1.0)},
                                          Auto(screen=64, spread=4.0)))  # reproducible


def _fake(status: str, cost: float, guess: dict, params: dict) -> Estimate:
    return Estimate(params=params, x0=[np.zeros(1)], free_parameters=["a"],
                    free_states=[[]], converged=status == "converged", status=status,
                    message=status, method="ql2", n_steps=3, n_iterations=3, history=[],
                    cost=cost, cost_initial=1.0, n_samples=10, state_names=["x"],
                    output_names=["x"], guess=guess, fitted=[np.zeros((10, 1))])


def test_restarts_keep_the_converged_run_of_lowest_cost_and_say_so(long_record):
    """The logic of the last resort, with a stand-in for the estimation."""
    model, data = long_record
    calls = []

    def solve(w, x0s, opts):
        g = {"k": float(w[0]), "be": float(w[1])}
        calls.append(opts)
        if len(calls) <= 2:  # the plain and the aided run from the guesses fail
            return _fake("diverged", np.inf, g, g)
        cost = 1.0 + abs(w[0] - 4.0)  # every restart converges; the one nearest k = 4 is best
        return _fake("converged", cost, g, {"k": 4.0 + 0.01 * len(calls), "be": 0.5})

    settings_ = Auto(restarts=3, screen=8)
    opts = replace(EstimateOptions(aids="none"), estimate_x0="all")
    res = run_auto(settings_, model, [data], model.parameter_vector({"k": 16.0, "be": 4.0}),
                   [np.zeros(2)], [0, 1], [[0, 1]], opts, solve,
                   lambda w: float(np.sum((w - [4.0, 0.5]) ** 2)))
    assert [a.name for a in res.attempts] == ["plain", "aided", "restart 1", "restart 2",
                                              "restart 3"]
    assert calls[0].strategy is None and calls[0].damping is None  # plain
    assert calls[1].damping is not None and calls[1].levenberg_marquardt is not None
    best = min(res.attempts[2:], key=lambda a: a.cost)
    assert res.converged and res.cost == best.cost and res.params == best.params
    assert any("found by restart" in w and "did not converge" in w for w in res.warnings)
    # the restarts ran from the best-ranked Sobol starts, within 4x of the guesses
    for a in res.attempts[2:]:
        assert 4.0 <= a.guess["k"] <= 64.0 and 1.0 <= a.guess["be"] <= 16.0


def test_auto_in_toml_and_its_table(cubic_toml):
    base = cubic_toml()
    text = base.replace("[estimate]", "[estimate]\naids = \"none\"")
    assert parse_config(text).build().estimate_options["aids"] == "none"
    text = base.replace("[estimate]", "[estimate]\naids = {restarts = 2}")
    assert parse_config(text).build().estimate_options["aids"] == {"restarts": 2}
    bad = base.replace("[estimate]", "[estimate]\naids = {tries = 2}")
    with pytest.raises(ConfigError, match=r"estimate\.aids"):
        parse_config(bad)
