"""An unstable airframe in turbulence: output error fails, the filter error method does not.

The statically unstable short period (a pole at +0.41 1/s) flown 30 s in
closed loop (a digital stability augmentation of the measured alpha and
q), identified open loop from the elevator it saw. Independent
references: the true parameters of the simulation and the eigenvalues of
the true plant.
"""

from __future__ import annotations

import numpy as np
import pytest

import lftid
from lftid.analysis.residuals import residual_autocorrelation
from lftid.cases.short_period import (
    SHORT_PERIOD_UNSTABLE_TRUE,
    SHORT_PERIOD_X0,
    short_period,
    short_period_record,
)

TRUE = SHORT_PERIOD_UNSTABLE_TRUE
GUESS = {k: 1.05 * v for k, v in TRUE.items()}


def _poles(p):
    return np.sort(np.linalg.eigvals([[p["Za"], 1.0], [p["Ma"], p["Mq"]]]).real)


def _pole_standard_error(res) -> float:
    """The unstable pole's standard error from the estimate's covariance (delta method)."""
    names = ["Za", "Ma", "Mq"]
    grad = []
    for k in names:
        hi, lo = dict(res.params), dict(res.params)
        hi[k] += 1e-6
        lo[k] -= 1e-6
        grad.append((_poles(hi)[-1] - _poles(lo)[-1]) / 2e-6)
    idx = [res.labels.index(k) for k in names]
    g = np.array(grad)
    return float(np.sqrt(g @ res.covariance[np.ix_(idx, idx)] @ g))


@pytest.fixture(scope="module")
def record():
    return short_period_record(variant="unstable", process_noise=0.01, seed=1,
                               n_samples=1501, duration=30.0)


def test_plain_output_error_is_reported_as_diverged(record):
    oe = lftid.estimate(short_period(), record, GUESS, x0=SHORT_PERIOD_X0, aids="none")
    assert oe.status == "diverged" and not oe.converged


def test_the_filter_error_method_converges_to_the_unstable_plant(record):
    fem = lftid.estimate(short_period(), record, GUESS, x0=SHORT_PERIOD_X0, noise="process",
                         process_noise={"alpha": 0.005})
    assert fem.converged, fem.message
    for k, v in TRUE.items():
        assert abs(fem.params[k] - v) < 3.0 * fem.standard_errors[k], k
    assert abs(fem.process_noise["F[alpha]"] - 0.01) < 3.0 * fem.standard_errors["F[alpha]"]
    # the identified plant is unstable, its pole within 3 of its standard errors of the
    # true +0.41 1/s (the pole hangs mostly on Za, the weak parameter)
    pole, se = _poles(fem.params)[-1], _pole_standard_error(fem)
    assert pole > 0.0 and abs(pole - _poles(TRUE)[-1]) < 3.0 * se, (pole, se)
    # its innovations are white: within the 95 % band at most at about 5 % of the lags
    nu = record.y - fem.fitted[0]
    assert np.all(residual_autocorrelation(nu, max_lag=50).fraction_outside() < 0.15)


@pytest.mark.slow
def test_output_error_with_its_aids_fits_a_stable_airframe_with_coloured_residuals(record):
    """The default aids return "converged", but the unstable mode is fitted away."""
    oe = lftid.estimate(short_period(), record, GUESS, x0=SHORT_PERIOD_X0)
    assert oe.converged
    assert _poles(oe.params)[-1] < 0.0 < _poles(TRUE)[-1]
    assert abs(oe.params["Ma"] - TRUE["Ma"]) > 10 * oe.standard_errors["Ma"]
    e = record.y - oe.fitted[0]
    assert np.all(residual_autocorrelation(e, max_lag=50).fraction_outside() > 0.5)
