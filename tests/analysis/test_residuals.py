"""The residual autocorrelation of the reports, against np.correlate and known processes."""

from __future__ import annotations

import numpy as np
import pytest

from lftid.analysis.residuals import residual_autocorrelation


def test_the_autocorrelation_equals_np_correlate_normalised_with_gaps_as_zero():
    rng = np.random.default_rng(1)
    e = rng.normal(size=(300, 2))
    e[[5, 77], 1] = np.nan
    acf = residual_autocorrelation(e, max_lag=40)
    for j in range(2):
        x = np.nan_to_num(e[:, j])
        full = np.correlate(x, x, mode="full")[x.size - 1:]
        np.testing.assert_allclose(acf.rho[:, j], full[:41] / full[0], rtol=0, atol=1e-12)
    assert acf.n_samples.tolist() == [300, 298]
    np.testing.assert_allclose(acf.band, 1.96 / np.sqrt([300, 298]))


def test_white_noise_stays_in_its_band_and_an_ar1_process_does_not():
    rng = np.random.default_rng(7)
    N = 4000
    white = rng.normal(size=N)
    ar = np.empty(N)
    ar[0] = white[0]
    for i in range(1, N):
        ar[i] = 0.8 * ar[i - 1] + white[i]
    acf = residual_autocorrelation(np.column_stack([white, ar]), max_lag=100)
    outside = acf.fraction_outside()
    assert outside[0] < 0.12  # about 5 % for white noise
    assert acf.rho[1, 1] == pytest.approx(0.8, abs=0.03)  # rho(k) = 0.8^k for AR(1)
    assert acf.rho[5, 1] == pytest.approx(0.8 ** 5, abs=0.05)
    assert outside[1] > 0.1


def test_bad_residuals_are_named():
    with pytest.raises(ValueError, match=r"`residuals` must have shape \(N, r\) with N >= 2"):
        residual_autocorrelation(np.zeros((1, 2)))
    with pytest.raises(ValueError, match=r"`max_lag` must be >= 0, got -1"):
        residual_autocorrelation(np.zeros((10, 1)), max_lag=-1)
