"""The short-period cases: the two model kinds against each other, the poles, the data.

References: the hand-written right-hand side, the characteristic
polynomial's roots, DOP853 for the noise-free data (sample by sample, the
elevator held, for the digital loop of the unstable variant), the configuration layer
for the registry entries.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from lftid import Record, estimate, simulate
from lftid.cases.registry import CASES
from lftid.cases.short_period import (
    SHORT_PERIOD_CUBIC_TRUE,
    SHORT_PERIOD_GAINS,
    SHORT_PERIOD_TRUE,
    SHORT_PERIOD_UNSTABLE_TRUE,
    SHORT_PERIOD_X0,
    short_period,
    short_period_cubic,
    short_period_input,
    short_period_record,
    short_period_records,
    stabilised_short_period,
)
from lftid.config import load_config
from lftid.estimation.filter_error.gain import sampled_system

rng = np.random.default_rng(0)
X = rng.normal(scale=0.1, size=(20, 2))
U = rng.normal(scale=0.02, size=(20, 1))
T = np.zeros(20)


def _hand_rhs(p, x, u):
    a, q, de = x[:, 0], x[:, 1], u[:, 0]
    return np.column_stack([p["Za"] * a + q + p["Zd"] * de,
                            p["Ma"] * a + p["Mq"] * q + p["Md"] * de
                            + p.get("Ma3", 0.0) * a**3])


def test_both_model_kinds_are_the_written_equations():
    ss = short_period()
    np.testing.assert_allclose(ss.rhs(T, X, ss.parameter_vector(SHORT_PERIOD_TRUE), U),
                               _hand_rhs(SHORT_PERIOD_TRUE, X, U), rtol=1e-13)
    lft = short_period_cubic()
    np.testing.assert_allclose(lft.rhs(T, X, lft.parameter_vector(SHORT_PERIOD_CUBIC_TRUE), U),
                               _hand_rhs(SHORT_PERIOD_CUBIC_TRUE, X, U), rtol=1e-13)
    np.testing.assert_allclose(lft.output(T, X, lft.parameter_vector(SHORT_PERIOD_CUBIC_TRUE),
                                          U), X)


@pytest.mark.parametrize("truth, unstable", [(SHORT_PERIOD_TRUE, False),
                                             (SHORT_PERIOD_UNSTABLE_TRUE, True)])
def test_the_poles_are_those_of_the_characteristic_polynomial(truth, unstable):
    ss = short_period()
    fx = ss.evaluate(T[:1], X[:1] * 0, ss.parameter_vector(truth), U[:1] * 0, order=1).fx[0]
    tr = truth["Za"] + truth["Mq"]
    det = truth["Za"] * truth["Mq"] - truth["Ma"]
    roots = np.roots([1.0, -tr, det])
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(fx)), np.sort_complex(roots))
    assert (np.max(roots.real) > 0) == unstable
    if unstable:
        assert np.max(roots.real) == pytest.approx(0.41, abs=0.005)


@pytest.mark.parametrize("variant, model", [("linear", short_period),
                                            ("cubic", short_period_cubic)])
def test_noise_free_data_agree_with_an_adaptive_integrator(variant, model):
    rec = short_period_record(noise=None, variant=variant)
    truth = SHORT_PERIOD_TRUE if variant == "linear" else SHORT_PERIOD_CUBIC_TRUE
    ref = simulate(model(), truth, SHORT_PERIOD_X0, rec, integrator="DOP853")
    np.testing.assert_allclose(rec.y, ref.y, atol=1e-8 * np.max(np.abs(ref.y)))


def _held_response(t: np.ndarray, de: np.ndarray) -> np.ndarray:
    """The unstable airframe's states on the elevator held over each sample, by DOP853."""
    p = SHORT_PERIOD_UNSTABLE_TRUE
    A = np.array([[p["Za"], 1.0], [p["Ma"], p["Mq"]]])
    B = np.array([p["Zd"], p["Md"]])
    X = np.zeros((t.size, 2))
    for k in range(t.size - 1):
        sol = solve_ivp(lambda _t, z, u=de[k]: A @ z + B * u, (t[k], t[k + 1]), X[k],
                        method="DOP853", rtol=1e-12, atol=1e-14)
        X[k + 1] = sol.y[:, -1]
    return X


def _fed_back(t: np.ndarray, signal: np.ndarray) -> np.ndarray:
    """The augmentation's elevator for the fed-back ``alpha, q`` signal (N, 2)."""
    g = SHORT_PERIOD_GAINS
    return short_period_input(t) - g["Ka"] * signal[:, 0] - g["Kq"] * signal[:, 1]


def test_the_unstable_variant_is_flown_in_a_digital_loop_and_records_the_elevator():
    rec = short_period_record(noise=None, variant="unstable")
    t, de = rec.t, rec.u[:, 0]
    assert rec.interpolation == "zoh"
    # the airframe's response to the recorded elevator is the record ...
    X = _held_response(t, de)
    np.testing.assert_allclose(rec.y, X, atol=1e-9 * np.max(np.abs(X)))
    # ... and that elevator is the command less the feedback
    np.testing.assert_allclose(de, _fed_back(t, X), atol=1e-12)
    assert np.max(np.abs(rec.y[:, 0])) < 0.05  # bounded: the loop holds the airframe
    # the closed loop is stable though the airframe is not
    g = SHORT_PERIOD_GAINS
    A = np.array([[-1.4, 1.0], [4.0, -1.8]])
    B = np.array([[-0.12], [-9.0]])
    K = np.array([[g["Ka"], g["Kq"]]])
    assert np.max(np.linalg.eigvals(A).real) > 0 > np.max(np.linalg.eigvals(A - B @ K).real)


def test_the_continuous_stabilised_model_is_the_digital_loops_limit():
    # a first-order hold error: the held elevator lags the continuous one by h/2
    err = []
    for n in (1001, 4001):
        rec = short_period_record(noise=None, variant="unstable", n_samples=n)
        cmd = Record(rec.t, short_period_input(rec.t), inputs=["dc"])
        ref = simulate(stabilised_short_period(), SHORT_PERIOD_UNSTABLE_TRUE, SHORT_PERIOD_X0,
                       cmd, integrator="DOP853")
        err.append(np.max(np.abs(rec.y - ref.y[:, :2])) / np.max(np.abs(ref.y[:, :2])))
    assert err[1] < 0.05 and err[0] / err[1] == pytest.approx(4.0, rel=0.1)


def test_the_digital_loop_feeds_back_the_measurements_not_the_state():
    meas = short_period_record(variant="unstable", seed=5)
    true = short_period_records(1, variant="unstable", seed=5, feedback="true")[0]
    t = meas.t
    # the sensors' signals, noise and all, are what the measured loop feeds back
    np.testing.assert_allclose(meas.u[:, 0], _fed_back(t, meas.y), atol=1e-12)
    X = _held_response(t, true.u[:, 0])
    np.testing.assert_allclose(true.u[:, 0], _fed_back(t, X), atol=1e-9)
    # the same noise draws in both: only what is fed back differs
    Xm = _held_response(t, meas.u[:, 0])
    np.testing.assert_allclose(meas.y - Xm, true.y - X, atol=1e-9)
    assert np.std((meas.y - Xm)[:, 0]) == pytest.approx(1e-3, rel=0.15)
    with pytest.raises(ValueError, match="feedback"):
        short_period_records(1, variant="unstable", feedback="sensor")
    with pytest.raises(ValueError, match="feedback"):
        short_period_records(1, variant="linear", feedback="true")


def test_the_cubic_variant_reaches_where_its_cubic_term_matters():
    rec = short_period_record(noise=None, variant="cubic")
    a = np.max(np.abs(rec.y[:, 0]))
    assert 0.08 < a < 0.12
    # the cubic moment at the peak against the linear one
    assert abs(SHORT_PERIOD_CUBIC_TRUE["Ma3"] * a**2 / SHORT_PERIOD_TRUE["Ma"]) > 0.15


def test_the_elevator_input_has_its_rms():
    t = np.linspace(0, 10, 5001)[:-1]  # one period
    assert np.sqrt(np.mean(short_period_input(t) ** 2)) == pytest.approx(0.02, rel=1e-9)


def test_records_are_realizations_the_same_whatever_their_number():
    one = short_period_records(1, process_noise=0.01, seed=6)
    three = short_period_records(3, process_noise=0.01, seed=6)
    np.testing.assert_array_equal(one[0].y, three[0].y)
    assert len(three) == 3 and not np.allclose(three[0].y, three[1].y)


@pytest.mark.parametrize("variant, model, truth", [
    ("linear", short_period(), SHORT_PERIOD_TRUE),
    ("cubic", short_period_cubic(), SHORT_PERIOD_CUBIC_TRUE)])
def test_noise_at_samples_without_noise_is_the_fixed_grid_simulation(variant, model, truth):
    rec = short_period_records(1, variant=variant, noise=None, noise_at_samples="linear",
                               n_samples=301, duration=6.0)[0]
    sim = simulate(model, truth, SHORT_PERIOD_X0, rec, integrator="RK4", refine=4)
    np.testing.assert_allclose(rec.y, sim.y, rtol=0, atol=1e-13)


def test_noise_at_samples_has_the_van_loan_covariance_and_no_other():
    # linear plant: the state's departure e from the noise-free run obeys
    # e_{k+1} = Phi e_k + w_k with Phi the RK4 map of 4 steps of h/4
    kw = dict(variant="linear", noise=None, n_samples=20001, duration=400.0,
              noise_at_samples="linear")
    clean = short_period_records(1, **kw)[0].y
    e = short_period_records(1, process_noise=0.03, seed=4, **kw)[0].y - clean
    p = SHORT_PERIOD_TRUE
    A = np.array([[p["Za"], 1.0], [p["Ma"], p["Mq"]]])
    Ah = A * 0.02 / 4
    step = np.eye(2) + Ah + Ah @ Ah / 2 + Ah @ Ah @ Ah / 6 + Ah @ Ah @ Ah @ Ah / 24
    w = e[1:] - e[:-1] @ np.linalg.matrix_power(step, 4).T
    Qd = sampled_system(A, np.diag([0.03, 0.0]), 0.02)[1]
    # 20 000 draws: the sample covariance within a few of its standard errors (~1 %)
    np.testing.assert_allclose(w.T @ w / w.shape[0], Qd, rtol=0.04, atol=0.04 * Qd[0, 0])
    assert abs(np.mean(w[:, 0])) < 4 * math.sqrt(Qd[0, 0] / w.shape[0])


def test_local_noise_at_samples_differs_only_where_the_cubic_term_stiffens():
    kw = dict(variant="cubic", process_noise=0.03, noise=None, n_samples=501, seed=5)
    lin = short_period_records(1, noise_at_samples="linear", **kw)[0].y
    loc = short_period_records(1, noise_at_samples="local", **kw)[0].y
    # the same draws: from alpha = 0 at the start the first step's covariances agree
    np.testing.assert_array_equal(loc[:2], lin[:2])
    assert 1e-4 < np.abs(loc - lin).max() < 0.05
    # linear plant: no cubic term, the same data
    lin_plant = dict(kw, variant="linear")
    np.testing.assert_array_equal(
        short_period_records(1, noise_at_samples="local", **lin_plant)[0].y,
        short_period_records(1, noise_at_samples="linear", **lin_plant)[0].y)
    with pytest.raises(ValueError, match="noise_at_samples"):
        short_period_records(1, noise_at_samples="continuous", **kw)


def test_process_noise_moves_the_data_and_the_seed_repeats_it():
    clean = short_period_record(noise=None, seed=3)
    noisy = short_period_record(noise=None, seed=3, process_noise=0.01)
    assert np.std(noisy.y[:, 0] - clean.y[:, 0]) > 1e-3
    # the same draws; the arithmetic may differ in the last bit (1e-17 measured)
    np.testing.assert_allclose(noisy.y, short_period_record(noise=None, seed=3,
                                                            process_noise=0.01).y,
                               rtol=1e-12, atol=1e-15)
    with pytest.raises(ValueError, match="variant"):
        short_period_record(variant="lateral")


@pytest.mark.parametrize("name", ["short_period", "short_period_cubic",
                                  "short_period_unstable"])
def test_each_case_estimates_from_its_toml_table(name):
    case = CASES[name]
    model = case.build({})
    guess, x0 = case.defaults({})
    assert set(guess) == set(model.parameter_names) and set(x0) == set(model.state_names)
    exp = load_config({"model": {"case": name},
                       "estimate": {"method": "kogan", "weights": "ml"}}).build()
    assert exp.records[0].n_samples == 501
    res = exp.estimate()
    assert res.converged, res.message
    truth = {k: v / 1.05 for k, v in guess.items()}
    # no process noise: output error is consistent, within 4 of its standard errors
    assert all(abs(res.params[k] - truth[k]) < 4 * res.standard_errors[k] for k in truth)


def test_output_error_breaks_down_on_the_unstable_plant_with_process_noise():
    # The motivation of the filter error method: the open-loop model, driven by the
    # recorded elevator, runs away from the closed-loop data the noise drives, and
    # output error either fails or lands many of its own standard errors away from
    # the truth.
    rec = short_period_record(seed=1, process_noise=0.03, variant="unstable")
    guess = {k: 1.05 * v for k, v in SHORT_PERIOD_UNSTABLE_TRUE.items()}
    res = estimate(short_period(), rec, guess, x0=SHORT_PERIOD_X0, weights="ml")
    if res.converged:
        z = [abs(res.params[k] - v) / res.standard_errors[k]
             for k, v in SHORT_PERIOD_UNSTABLE_TRUE.items()]
        assert max(z) > 4, z
    else:
        assert res.message
    assert math.isfinite(rec.y[-1, 0])
