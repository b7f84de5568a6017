"""The autocorrelation of the residuals: whether they are white, as the bounds assume.

The Cramer-Rao bounds of output error assume white residuals
(:mod:`lftid.estimation.covariance`); a flight-test report shows the
residual autocorrelation with its 95 % band for white noise, ``+-1.96 /
sqrt(N)``, to judge that (and ``coloured_residuals=`` where it fails).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ResidualAutocorrelation", "residual_autocorrelation"]


@dataclass(frozen=True)
class ResidualAutocorrelation:
    """Normalised autocorrelation of each output's residuals.

    Attributes
    ----------
    lags : ndarray, shape (K + 1,)
        Lags in samples, 0..K.
    rho : ndarray, shape (K + 1, r)
        ``rho[k, j] = sum_i e_{i+k,j} e_{i,j} / sum_i e_{i,j}^2`` (the biased
        estimate: ``rho[0] = 1``); NaN for an output without residuals.
    n_samples : ndarray, shape (r,)
        The samples with a residual, per output.
    band : ndarray, shape (r,)
        ``1.96 / sqrt(n_samples)``: 95 % of a white sequence's ``rho[k > 0]``
        fall within ``+-band``.
    """

    lags: np.ndarray
    rho: np.ndarray
    n_samples: np.ndarray
    band: np.ndarray

    def fraction_outside(self) -> np.ndarray:
        """Per output, the fraction of lags ``k > 0`` with ``|rho| > band`` (0.05 if white)."""
        return np.mean(np.abs(self.rho[1:]) > self.band, axis=0)


def residual_autocorrelation(residuals: np.ndarray,
                             max_lag: int | None = None) -> ResidualAutocorrelation:
    """The normalised autocorrelation of residuals (N, r), lags 0..``max_lag``.

    Parameters
    ----------
    residuals : array_like, shape (N,) or (N, r)
        Measured minus model outputs; NaN where an output was not measured
        (counted as zero in the sums, left out of ``n_samples``).
    max_lag : int, optional
        Largest lag in samples (default ``min(N - 1, max(10, N // 4))``).

    Raises
    ------
    ValueError
        ``residuals`` with fewer than two samples, or a negative ``max_lag``.
    """
    e = np.asarray(residuals, dtype=float)
    if e.ndim == 1:
        e = e[:, None]
    if e.ndim != 2 or e.shape[0] < 2:
        raise ValueError(f"`residuals` must have shape (N, r) with N >= 2, got {e.shape}.")
    N = e.shape[0]
    K = min(N - 1, max(10, N // 4)) if max_lag is None else int(max_lag)
    if K < 0:
        raise ValueError(f"`max_lag` must be >= 0, got {max_lag}.")
    K = min(K, N - 1)
    ok = np.isfinite(e)
    e0 = np.where(ok, e, 0.0)
    # all lags at once through the FFT of the zero-padded sequence (a direct sum is N K)
    size = 1 << int(np.ceil(np.log2(2 * N)))
    spec = np.fft.rfft(e0, size, axis=0)
    acf = np.fft.irfft(spec * np.conj(spec), size, axis=0)[: K + 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        rho = acf / acf[0]
    rho[:, acf[0] == 0] = np.nan
    n = ok.sum(axis=0)
    band = 1.96 / np.sqrt(np.maximum(n, 1))
    return ResidualAutocorrelation(np.arange(K + 1), rho, n, band)
