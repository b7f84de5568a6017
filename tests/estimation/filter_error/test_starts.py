"""The filter error method from several guesses of F (`lftid.estimation.filter_error.starts`)."""

from __future__ import annotations

import numpy as np
import pytest

from lftid import Record, estimate
from lftid.cases.cubic_damper import CUBIC_DAMPER_GUESS, cubic_damper, cubic_damper_record
from lftid.cases.short_period import (
    SHORT_PERIOD_NOISE,
    SHORT_PERIOD_TRUE,
    SHORT_PERIOD_X0,
    short_period,
    short_period_records,
)
from lftid.estimation.filter_error.noise import noise_structure
from lftid.estimation.filter_error.starts import best_of_starts, start_guesses
from lftid.estimation.result import Estimate
from lftid.simulate_noise import simulate_realizations
from lftid.status import Status


def test_the_starts_are_the_guess_then_each_entry_ten_times_larger_then_smaller():
    structure = noise_structure(short_period(), np.array([[0.005, 0.0], [0.002, 0.0]]))
    guesses = start_guesses(structure, 5)
    assert [name for name, _ in guesses] == ["the guess", "F[alpha] x 10", "F[q,0] x 10",
                                            "F[alpha] x 0.1", "F[q,0] x 0.1"]
    np.testing.assert_array_equal(guesses[0][1], structure.guess)
    np.testing.assert_allclose(guesses[2][1], [[0.005, 0.0], [0.02, 0.0]], rtol=1e-15)
    np.testing.assert_allclose(guesses[3][1], [[0.0005, 0.0], [0.002, 0.0]], rtol=1e-15)
    assert len(start_guesses(structure, 2)) == 2


@pytest.mark.parametrize("bad", [0, 6, 2.5])
def test_a_number_of_starts_out_of_range_names_the_limit(bad):
    structure = noise_structure(short_period(), {"alpha": 0.01, "q": 0.01})
    with pytest.raises(ValueError, match=r"`noise_starts` must be an integer from 1 to 5"):
        start_guesses(structure, bad)


def _estimate(cost: float, status: Status = Status.CONVERGED) -> Estimate:
    return Estimate(params={"a": cost}, x0=[], free_parameters=["a"], free_states=[[]],
                    converged=status == Status.CONVERGED, status=status, message="",
                    method="ql2", n_steps=1, n_iterations=1, history=[], cost=cost,
                    cost_initial=cost, n_samples=1, state_names=["x"], output_names=["y"],
                    guess={"a": 0.0}, fitted=[], options={"noise": "process"},
                    process_noise={"F[x]": cost})


def test_the_lowest_converged_cost_is_returned_and_a_worse_first_start_is_flagged():
    costs = {"the guess": (-9.0, Status.CONVERGED), "b": (-10.5, Status.CONVERGED),
             "c": (-12.0, Status.MAX_STEPS), "d": (-11.0, Status.DIVERGED)}
    guesses = [(name, np.full((1, 1), k + 1.0)) for k, name in enumerate(costs)]
    by_f = {float(F[0, 0]): costs[name] for name, F in guesses}
    best = best_of_starts(lambda F: _estimate(*by_f[float(F[0, 0])]), guesses)
    assert best.cost == -10.5  # not the lower cost of a run that did not converge
    assert any("from 4 guesses of F" in w and "returned: b" in w for w in best.warnings)
    assert any("local minimum" in w and "J/N -9" in w for w in best.warnings)
    assert [s["start"] for s in best.options["noise_starts"]] == list(costs)
    assert best.options["noise"] == "process"


def test_no_local_minimum_is_flagged_where_the_guess_given_is_the_best():
    guesses = [("the guess", np.ones((1, 1))), ("b", 2 * np.ones((1, 1)))]
    best = best_of_starts(lambda F: _estimate(-10.0 if F[0, 0] == 1 else -10.0 + 1e-9),
                          guesses)
    assert best.cost == -10.0
    assert not any("local minimum" in w for w in best.warnings)


def test_noise_starts_returns_the_run_of_the_lowest_cost_on_a_real_record():
    rec = cubic_damper_record(noise=0.002, seed=1, n_samples=81)
    kw = dict(x0={"pos": 0.5}, noise="process")
    alone = [estimate(cubic_damper(), rec, dict(CUBIC_DAMPER_GUESS), process_noise=F, **kw)
             for F in ({"vel": 0.01}, {"vel": 0.1}, {"vel": 0.001})]
    best = estimate(cubic_damper(), rec, dict(CUBIC_DAMPER_GUESS),
                    process_noise={"vel": 0.01}, noise_starts=3, **kw)
    k = int(np.argmin([a.cost for a in alone]))
    assert best.params == pytest.approx(alone[k].params, rel=1e-12)
    assert [s["cost"] for s in best.options["noise_starts"]] == pytest.approx(
        [a.cost for a in alone], rel=1e-12)


def test_noise_starts_with_output_error_is_a_clear_error():
    rec = cubic_damper_record(noise=0.002, seed=1, n_samples=81)
    with pytest.raises(ValueError, match="no F"):
        estimate(cubic_damper(), rec, dict(CUBIC_DAMPER_GUESS), noise_starts=3)


@pytest.mark.slow
def test_a_second_start_finds_the_minimum_a_gust_record_hides_from_the_first():
    """The gust record of the docs (realization 59 of seed 2026's 100 at 0.01 rad/sqrt(s),
    benchmarks/bench_filter_error.py --gust): from F = [0.005, 0.005]' the method ends at
    J/N -9.00 with Mq half its true value; a start with F[q,0] 10x larger reaches -10.56."""
    base = short_period_records(1, noise=None, n_samples=501, duration=10.0)[0]
    F = 0.01 * np.array([[SHORT_PERIOD_TRUE["Za"]], [SHORT_PERIOD_TRUE["Ma"]]])
    sims = simulate_realizations(short_period(), dict(SHORT_PERIOD_TRUE), SHORT_PERIOD_X0,
                                 Record(base.t, base.u, inputs=["de"]), process_noise=F,
                                 measurement_noise=SHORT_PERIOD_NOISE, n_realizations=100,
                                 seed=2026, refine=4)
    rec = sims[59].to_record()
    guess = {k: 1.05 * v for k, v in SHORT_PERIOD_TRUE.items()}
    F0 = np.array([[0.005, 0.0], [0.005, 0.0]])
    kw = dict(x0=SHORT_PERIOD_X0, noise="process", process_noise=F0)
    one = estimate(short_period(), rec, dict(guess), **kw)
    three = estimate(short_period(), rec, dict(guess), noise_starts=3, **kw)
    assert one.converged and three.converged
    assert one.cost > three.cost + 1.0  # -9.00 against -10.56
    assert abs(three.params["Mq"] - SHORT_PERIOD_TRUE["Mq"]) < 0.2 < abs(
        one.params["Mq"] - SHORT_PERIOD_TRUE["Mq"])
    assert any("local minimum" in w and "F[q,0] x 10" in w for w in three.warnings)


def test_noise_starts_with_the_extended_filter_starts_each_run_from_its_guess():
    """Each start is a whole run, the extended filter's included: the estimate returned is
    the extended one of the best start, with the measurement-noise variances it adds."""
    rec = cubic_damper_record(noise=0.002, seed=1, n_samples=81)
    kw = dict(x0={"pos": 0.5}, noise="process", gain="extended")
    best = estimate(cubic_damper(), rec, dict(CUBIC_DAMPER_GUESS),
                    process_noise={"vel": 0.01}, noise_starts=2, **kw)
    second = estimate(cubic_damper(), rec, dict(CUBIC_DAMPER_GUESS),
                      process_noise={"vel": 0.1}, **kw)
    assert best.options["gain"] == "extended" and "R[pos]" in best.labels
    assert best.options["noise_starts"][1]["cost"] == pytest.approx(second.cost, rel=1e-12)
    assert best.cost <= second.cost + 1e-12


def test_noise_starts_on_a_state_space_model_returns_its_best_start():
    """The same on the short-period ``StateSpaceModel`` (the cubic damper is an LFT)."""
    rec = short_period_records(1, process_noise=0.01, n_samples=251, duration=5.0, seed=3)[0]
    guess = {k: 1.05 * v for k, v in SHORT_PERIOD_TRUE.items()}
    kw = dict(x0=SHORT_PERIOD_X0, noise="process")
    alone = [estimate(short_period(), rec, dict(guess), process_noise={"alpha": F}, **kw)
             for F in (0.005, 0.05)]
    best = estimate(short_period(), rec, dict(guess), process_noise={"alpha": 0.005},
                    noise_starts=2, **kw)
    k = int(np.argmin([a.cost for a in alone]))
    assert best.params == pytest.approx(alone[k].params, rel=1e-12)
    assert [s["start"] for s in best.options["noise_starts"]] == ["the guess",
                                                                  "F[alpha] x 10"]
