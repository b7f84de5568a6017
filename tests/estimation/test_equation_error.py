"""The equation-error start: against the truth, an independent regression and real data."""

import re
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import savgol_filter

import lftid
from lftid import Record, StateSpaceModel, simulate
from lftid.cases.hfb320 import (
    HFB320_START,
    HFB320_X0,
    hfb320_data_path,
    hfb320_model,
    load_hfb320,
)
from lftid.config import parse_config
from lftid.config.errors import ConfigError
from lftid.estimation.equation_error import equation_error

#: The output-error solution of the HFB-320 flight (docs/flight-data.md), used as
#: the truth of simulated data.
HFB320_SOLUTION = {"CD0": 0.11777, "CDV": -0.051768, "CDal": 0.23494, "CL0": -0.20451,
                   "CLV": 0.36342, "CLal": 3.2117, "Cm0": 0.1344, "CmV": -0.013897,
                   "Cmal": -1.0023, "Cmq": -27.061, "Cmde": -1.4372}


def _hfb320_simulated(dt: float) -> Record:
    """30 s of noise-free HFB-320 outputs under a smooth elevator input."""
    t = np.arange(0.0, 30.0 + dt / 2, dt)
    u = np.column_stack([-0.07 + 0.02 * np.sin(0.9 * t) + 0.01 * np.sin(2.3 * t),
                         np.full_like(t, 5000.0)])
    sim = simulate(hfb320_model(), HFB320_SOLUTION, HFB320_X0, t, u, rtol=1e-12, atol=1e-12)
    return sim.to_record()


def _max_relative_error(params: dict) -> float:
    return max(abs(params[k] - v) / abs(v) for k, v in HFB320_SOLUTION.items())


def test_state_equations_alone_are_limited_by_the_second_order_differentiation_error():
    # With the state equations only, the error is that of the derivative: the
    # five-sample quadratic Savitzky-Golay slope errs by 0.57 dt^2 |x'''|, so
    # halving dt divides the estimates' error by 4 (measured: 0.235 -> 0.059,
    # the worst being CmV, whose effect is small over a near-constant speed).
    coarse = equation_error(hfb320_model(), _hfb320_simulated(0.1), outputs=False)
    fine = equation_error(hfb320_model(), _hfb320_simulated(0.05), outputs=False)
    e_coarse, e_fine = _max_relative_error(coarse.params), _max_relative_error(fine.params)
    assert e_fine < 0.07
    assert 3.5 < e_coarse / e_fine < 4.5
    assert coarse.channels == ("V'", "alpha'", "q'")  # theta' = q has no parameter


def test_exact_output_equations_recover_the_true_parameters_from_a_zero_start():
    # qdot, ax and az are algebraic in the measured states: no derivative error,
    # and the re-estimated weights let them decide. Round-off only.
    ee = equation_error(hfb320_model(), _hfb320_simulated(0.1))
    assert ee.converged
    assert _max_relative_error(ee.params) < 1e-10
    assert ee.channels == ("V'", "alpha'", "q'", "qdot", "ax", "az")


def _linear_model() -> StateSpaceModel:
    return StateSpaceModel({"x1": "a11*x1 + a12*x2 + b1*u", "x2": "a21*x1 + a22*x2 + b2*u"},
                           {"y1": "x1", "y2": "x2"}, inputs=["u"],
                           parameters=["a11", "a12", "b1", "a21", "a22", "b2"])


def test_matches_a_regression_solved_by_numpy_lstsq_with_its_standard_errors():
    # Each parameter enters one equation, so the weighted joint fit is the
    # per-equation ordinary least squares: lstsq on the same Savitzky-Golay
    # derivatives of the noisy measured states (two records stacked).
    model = _linear_model()
    true = {"a11": -0.8, "a12": 1.0, "b1": 0.3, "a21": -2.0, "a22": -0.5, "b2": 1.5}
    recs = []
    for seed, f in ((1, 1.3), (2, 0.7)):
        t = np.linspace(0.0, 20.0, 401)
        rec = Record(t, np.sin(f * t) + 0.5 * np.sign(np.sin(0.4 * t)))
        recs.append(simulate(model, true, [0.2, -0.1], rec).to_record(noise=0.01, seed=seed))
    ee = equation_error(model, recs)
    x = np.concatenate([r.y for r in recs])
    xd = np.concatenate([savgol_filter(r.y, 5, 2, deriv=1, delta=r.t[1] - r.t[0], axis=0)
                         for r in recs])
    u = np.concatenate([r.u for r in recs])
    regressors = np.column_stack([x, u])
    for eq, names in enumerate((["a11", "a12", "b1"], ["a21", "a22", "b2"])):
        theta, *_ = np.linalg.lstsq(regressors, xd[:, eq], rcond=None)
        s2 = np.mean((xd[:, eq] - regressors @ theta) ** 2)
        se = np.sqrt(np.diag(s2 * np.linalg.inv(regressors.T @ regressors)))
        for k, name in enumerate(names):
            assert ee.params[name] == pytest.approx(theta[k], rel=1e-10, abs=1e-12)
            assert ee.standard_errors[name] == pytest.approx(se[k], rel=1e-8)
        assert ee.variances[f"x{eq + 1}'"] == pytest.approx(s2, rel=1e-8)
    assert ee.n_samples == 802
    np.testing.assert_array_equal(ee.derivatives[1], xd[401:])


def test_a_state_no_output_measures_is_named():
    model = StateSpaceModel({"x1": "x2", "x2": "-k*x1 + u"}, {"y": "x1"}, inputs=["u"],
                            parameters=["k"])
    rec = Record(np.linspace(0, 1, 11), np.zeros(11), np.zeros(11))
    with pytest.raises(ValueError, match=r"no output of the model is the state\(s\) \['x2'\]"):
        equation_error(model, rec)


@pytest.mark.parametrize("case, match", [
    ("nonuniform", r"record 0 \('r'\) is not uniformly sampled"),
    ("window", r"`window` must be an odd number"),
    ("missing", r"missing samples of \['y2'\], which measure states"),
    ("unused", r"no state equation or output depends on the parameters \['c'\]"),
])
def test_bad_input_gets_one_error_naming_it(case, match):
    model = _linear_model()
    t = np.linspace(0.0, 2.0, 21)
    if case == "nonuniform":
        t = t**2
    y = np.column_stack([np.sin(t), np.cos(t)])
    if case == "missing":
        y[3, 1] = np.nan
    if case == "unused":
        model = StateSpaceModel({"x1": "a*x1 + u"}, {"y1": "x1", "y2": "c"}, inputs=["u"],
                                parameters=["a", "c"])
        y = y[:, :1].repeat(2, axis=1)
    rec = Record(t, np.sin(2 * t), y, missing="drop", name="r")
    with pytest.raises(ValueError, match=match):
        equation_error(model, rec, window=4 if case == "window" else 5,
                       outputs=case != "unused")


def test_estimate_refuses_an_unknown_guess_word():
    model = _linear_model()
    rec = Record(np.linspace(0, 1, 11), np.zeros(11), np.zeros((11, 2)))
    with pytest.raises(ValueError, match=r"`guess` must be a mapping, an array or "
                                         r"'equation-error'; got 'regression'"):
        lftid.estimate(model, rec, "regression")


@pytest.fixture(scope="module")
def hfb320_record():
    try:
        data = load_hfb320()
    except FileNotFoundError as exc:
        pytest.skip(f"HFB-320 data folder absent: {exc}")
    return Record(data["t"], data["u"], data["y"], inputs=data["input_names"],
                  outputs=data["output_names"])


def test_hfb320_output_error_from_equation_error_reaches_the_books_solution(hfb320_record):
    model = hfb320_model()
    fit = dict(x0=HFB320_X0, method="ql2", weights="ml", refine=2)
    book = lftid.estimate(model, hfb320_record, HFB320_START, **fit)
    ee = lftid.estimate(model, hfb320_record, "equation-error", **fit)
    assert book.converged and ee.converged
    for k in model.parameter_names:
        assert abs(ee.params[k] - book.params[k]) < 0.01 * book.standard_errors[k], k
    assert ee.det_r == pytest.approx(book.det_r, rel=1e-6)
    assert ee.n_steps <= book.n_steps


def test_a_configuration_may_ask_for_the_equation_error_start(hfb320_record):
    root = Path(__file__).resolve().parents[2]
    text = (root / "examples" / "hfb320.toml").read_text()
    text = re.sub(r"^guess = .*$", 'guess = "equation-error"', text, flags=re.M)
    text = re.sub(r'^file = ".*"$', f'file = "{hfb320_data_path().as_posix()}"', text,
                  flags=re.M)
    exp = parse_config(text, base_dir=root / "examples").build()
    direct = equation_error(hfb320_model(), hfb320_record).params
    assert exp.estimate_options["guess"] == pytest.approx(direct, rel=1e-12)
    with pytest.raises(ConfigError, match=r"estimate.guess: must be a table of guesses or "
                                          r"'equation-error', got 'regression'"):
        parse_config(text.replace('"equation-error"', '"regression"'),
                     base_dir=root / "examples")
