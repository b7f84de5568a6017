"""Cramer-Rao bounds, correlations and the measurement-noise covariance.

At the estimate, with sensitivities ``Yz_i = dy(t_i)/dz0`` of the nonlinear
model (MATH.md section 5), residuals ``e_i`` and the weighting ``Q_i`` that
was minimised, the covariance of the estimate is the sandwich

    P = V^-1 F V^-1,   V = sum_i Yz_i' Q_i Yz_i,   F = sum_i sum_j G_i Rvv(i-j) G_j'

with ``G_i = Yz_i' Q_i``. For white residuals ``Rvv(i-j) = R delta_ij``
and, with maximum-likelihood weighting ``Q = R^-1``, ``P = V^-1``: the
Cramer-Rao bound of output-error practice. ``R`` is estimated from the
residuals (diagonal, one variance per output). The correction for coloured
residuals (Morelli and Klein, J. Aircraft 34(2), 1997) keeps the lags of the
residual autocorrelation in ``F``, in one of two conventions
(:data:`COLOURED_CONVENTIONS`):

``"morelli-klein"`` (the default, the textbook formula)
    ``Rvv(k) = 1/N sum_i e_{i+k} e_i'`` for ``k >= 0`` and
    ``Rvv(-k) = Rvv(k)'``: the biased estimate, whose sum over lags stays
    positive semi-definite.
``"sidpac"`` (SIDPAC's ``m_colores``)
    ``Rvv(k) = 1/(N - k) sum_i e_{i+k} e_i'`` (the unbiased estimate) and
    the same block at ``-k`` (``m_colores`` treats the autocorrelation as an
    even function). The two differ where lags are long next to the record
    (the unbiased estimate weights them up) and where outputs are
    cross-correlated at a lag (the block is not symmetric).

Both weight the sensitivities with the same ``Q`` and estimate ``R`` the
same way; only the correlation sum in ``F`` differs.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .result import Flag

__all__ = ["COLOURED_CONVENTIONS", "Uncertainty", "coloured_convention", "cramer_rao",
           "noise_covariance", "not_identifiable", "scaled_inverse", "uncertainty_from"]

#: The conventions of the coloured-residual correction (the module's docstring).
COLOURED_CONVENTIONS = ("morelli-klein", "sidpac")


def coloured_convention(value: object) -> str | None:
    """The convention ``coloured_residuals=value`` asks for: ``None`` (white residuals).

    ``False`` or ``None``: no correction; ``True``: ``"morelli-klein"``; or a
    name of :data:`COLOURED_CONVENTIONS`.

    Raises
    ------
    ValueError
        ``value`` is none of these.
    """
    if value is None or value is False:
        return None
    if value is True:
        return COLOURED_CONVENTIONS[0]
    if isinstance(value, str) and value in COLOURED_CONVENTIONS:
        return value
    raise ValueError(f"`coloured_residuals` must be true, false or one of "
                     f"{list(COLOURED_CONVENTIONS)}, got {value!r}.")


@dataclass(frozen=True)
class Uncertainty:
    """Standard errors and correlations of the estimated components of ``z0``.

    Attributes
    ----------
    labels : list of str
        Parameter names, then ``"x0[record].state"`` for initial states.
    values : ndarray, shape (c,)
        The estimates.
    covariance : ndarray, shape (c, c)
    standard_errors : ndarray, shape (c,)
        Square roots of the diagonal of ``covariance`` (Cramer-Rao bounds).
    correlation : ndarray, shape (c, c)
    noise_covariance : ndarray, shape (r, r)
        Estimated measurement-noise covariance ``R`` (diagonal).
    coloured : bool
        Whether the coloured-residual correction was applied.
    flags : list of Flag
        Warnings: components V does not determine, large relative standard
        errors and high correlations.
    convention : str or None
        The convention of the correction (:data:`COLOURED_CONVENTIONS`),
        ``None`` without it.
    """

    labels: list[str]
    values: np.ndarray
    covariance: np.ndarray
    standard_errors: np.ndarray
    correlation: np.ndarray
    noise_covariance: np.ndarray
    coloured: bool
    flags: list[Flag]
    convention: str | None = None


def noise_covariance(residuals: Sequence[np.ndarray], masks: Sequence[np.ndarray]) -> np.ndarray:
    """Diagonal ``R``: the mean square residual of each output, pooled over records."""
    r = residuals[0].shape[1]
    ss, count = np.zeros(r), np.zeros(r)
    for e, m in zip(residuals, masks, strict=True):
        ss += np.sum(np.where(m, e, 0.0) ** 2, axis=0)
        count += m.sum(axis=0)
    var = ss / np.maximum(count, 1)
    return np.diag(np.where(var > 0, var, np.finfo(float).tiny))


#: Weight in V's null space above which a component is named as not
#: identifiable: the rule by which the estimator names the components of its
#: weakest direction (:func:`lftid.estimation.lstsq.weakest_direction`), so the
#: flag and the "V is singular" message agree.
NULL_WEIGHT = 0.1


def not_identifiable(V: np.ndarray) -> tuple[np.ndarray, int]:
    """Components that V does not determine, and the numerical rank of V.

    V is scaled to unit diagonal first, so that a parameter is not judged by
    its units; an eigenvalue of the scaled V at most ``c eps`` times the
    largest (the rule of :func:`numpy.linalg.matrix_rank`) is zero at the
    precision V is formed in. A component is not identifiable when its weight
    in those null directions (the norm of its row of their basis) reaches
    :data:`NULL_WEIGHT`: a zero column of the sensitivities, or columns that
    are a combination of one another.

    Parameters
    ----------
    V : ndarray, shape (c, c)
        The information matrix ``sum Yz' Q Yz`` (symmetric, positive semi-definite).

    Returns
    -------
    indices : ndarray of int
        The components not identifiable, in order.
    rank : int
        The numerical rank of the scaled V.
    """
    c = V.shape[0]
    if c == 0:
        return np.zeros(0, dtype=int), 0
    d = np.sqrt(np.clip(np.diag(V), 0.0, None))
    # a zero diagonal means a zero row and column (V is semi-definite): leave it unscaled
    scale = 1.0 / np.where(d > 0, d, 1.0)
    lam, vec = np.linalg.eigh(0.5 * (V + V.T) * np.outer(scale, scale))
    null = lam <= max(float(lam[-1]), 0.0) * c * np.finfo(float).eps
    weight = np.linalg.norm(vec[:, null], axis=1)
    return np.flatnonzero(weight >= NULL_WEIGHT), int(c - np.count_nonzero(null))


#: Samples whose terms :func:`_white_information` forms at once (bounded memory).
_BLOCK = 16384


def _white_information(S: np.ndarray, Q: np.ndarray, R: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
    """``V = sum_i G_i S_i`` and ``F = sum_i G_i R G_i'``, ``G_i = S_i' Q_i``, (c, c) each.

    ``S`` (N, r, c), ``Q`` (N, r, r), ``R`` (r, r). By BLAS products a block of
    samples at a time, not einsum: 3x faster on 200 000 samples, the
    temporaries of one block only; the sums over the samples are ordered
    differently, equal to round-off.
    """
    c = S.shape[2]
    V = np.zeros((c, c))
    F = np.zeros((c, c))
    for i0 in range(0, S.shape[0], _BLOCK):
        Sb, Qb = S[i0:i0 + _BLOCK], Q[i0:i0 + _BLOCK]
        G = np.matmul(Sb.transpose(0, 2, 1), Qb)  # (n, c, r)
        V += np.tensordot(G, Sb, axes=([0, 2], [0, 1]))
        F += np.tensordot(G @ R, G, axes=([0, 2], [0, 2]))
    return V, F


def cramer_rao(labels: Sequence[str], values: np.ndarray, Yz: Sequence[np.ndarray],
               residuals: Sequence[np.ndarray], masks: Sequence[np.ndarray],
               weights: Sequence[np.ndarray] | None, *, coloured: bool | str = False,
               max_lag: int | None = None, relative_threshold: float = 0.1,
               correlation_threshold: float = 0.95) -> Uncertainty:
    """Covariance of the estimate from the sensitivities at the solution.

    Parameters
    ----------
    labels, values : the estimated components and their values.
    Yz : list of ndarray, each (N_r, r, c)
        Output sensitivities of each record at the estimate.
    residuals, masks : list of ndarray, each (N_r, r)
        Measured minus model outputs, and where they were measured.
    weights : list of ndarray, each (N_r, r, r), or None
        The ``Q_i`` that was minimised; ``None`` for maximum likelihood
        (``Q = R^-1`` with ``R`` estimated here).
    coloured : bool or str
        Correct for coloured residuals: ``True`` or ``"morelli-klein"`` (the
        textbook formula), ``"sidpac"`` (SIDPAC's ``m_colores``); see the
        module's docstring.
    max_lag : int, optional
        Most lags of the residual autocorrelation kept (default all, up to
        1000 per record).
    relative_threshold, correlation_threshold : float
        Flag standard errors above this fraction of ``|value|``, and pairs
        with ``|correlation|`` above this.

    Notes
    -----
    Components in a null direction of V (:func:`not_identifiable`) get an
    infinite standard error and a ``"not_identifiable"`` flag instead of
    the other two: the pseudo-inverse alone would give a parameter the
    outputs do not depend on a standard error of 0. ``covariance`` stays the
    pseudo-inverse's, finite, for code that multiplies by it.
    """
    convention = coloured_convention(coloured)
    R = noise_covariance(residuals, masks)
    c = len(labels)
    Rinv = np.diag(1.0 / np.diag(R))
    V = np.zeros((c, c))
    F = np.zeros((c, c))
    for r_i, (S, e, m) in enumerate(zip(Yz, residuals, masks, strict=True)):
        N, nr, _ = S.shape
        Q = np.broadcast_to(Rinv, (N, nr, nr)) if weights is None else weights[r_i]
        Q = Q * m[:, :, None] * m[:, None, :]
        if convention is None:
            V_r, F_r = _white_information(S, Q, R)
            V += V_r
            F += F_r
            continue
        G = np.einsum("nic,nij->ncj", S, Q)  # G_i = Yz_i' Q_i, (N, c, r)
        V += np.einsum("ncj,njd->cd", G, S)
        em = np.where(m, e, 0.0)
        K = min(N - 1, 1000 if max_lag is None else int(max_lag))
        sidpac = convention == "sidpac"
        for k in range(K + 1):
            # Rvv(k) = E[v_{i+k} v_i'], biased (1/N) or unbiased (1/(N - k))
            Rk = em[k:].T @ em[: N - k] / (N - k if sidpac else N)
            term = np.einsum("ncj,jk,ndk->cd", G[k:], Rk, G[: N - k])
            if k == 0:
                F += term
            elif sidpac:  # the same block at -k: sum_i G_i Rvv(k) G_{i+k}'
                F += term + np.einsum("ncj,jk,ndk->cd", G[: N - k], Rk, G[k:])
            else:  # Rvv(-k) = Rvv(k)': the transpose of the +k term
                F += term + term.T
    Vinv = np.linalg.pinv(V)
    return uncertainty_from(labels, values, V, Vinv @ F @ Vinv, R, convention,
                            relative_threshold=relative_threshold,
                            correlation_threshold=correlation_threshold)


def scaled_inverse(V: np.ndarray) -> np.ndarray:
    """``V^-1`` (pseudo-inverse) through ``V`` scaled to a unit diagonal.

    Unknowns of many scales (measurement variances of 1e-8 beside
    derivatives of 40) make ``V`` ill-conditioned in its units alone;
    unscaled, :func:`numpy.linalg.pinv` drops as round-off the directions
    that only the units made weak and the bounds collapse (the extended
    filter error estimate of the HFB-320 record put ``Cmq``'s at 2.5e-4,
    against the 0.72 it has). A zero diagonal entry is left unscaled.
    """
    d = np.sqrt(np.clip(np.diag(V), 0.0, None))
    d = np.where(d > 0, d, 1.0)
    return np.linalg.pinv(V / np.outer(d, d)) / np.outer(d, d)


def uncertainty_from(labels: Sequence[str], values: np.ndarray, V: np.ndarray, P: np.ndarray,
                     R: np.ndarray, convention: str | None = None, *,
                     relative_threshold: float = 0.1,
                     correlation_threshold: float = 0.95) -> Uncertainty:
    """The :class:`Uncertainty` of a covariance ``P`` formed from the information ``V``.

    ``V`` (c, c) decides which components are not identifiable (their
    standard errors infinite, flagged); ``P`` (c, c) gives the standard
    errors and correlations of the rest, flagged as :func:`cramer_rao`
    describes. ``R`` is the noise covariance reported with them.
    """
    c = len(labels)
    P = 0.5 * (P + P.T)
    se = np.sqrt(np.clip(np.diag(P), 0.0, None))
    blind, rank = not_identifiable(V)
    se[blind] = np.inf
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = P / np.outer(se, se)
    corr = np.where(np.isfinite(corr), corr, 0.0)
    np.fill_diagonal(corr, 1.0)
    flags = []
    if blind.size:
        flags.append(Flag.not_identifiable(tuple(labels[i] for i in blind), rank, c))
    seen = np.ones(c, dtype=bool)
    seen[blind] = False
    for i, lab in enumerate(labels):
        if seen[i] and abs(values[i]) > 0 and se[i] > relative_threshold * abs(values[i]):
            flags.append(Flag.relative_error(lab, se[i], values[i]))
    for i in range(c):
        for j in range(i + 1, c):
            if seen[i] and seen[j] and abs(corr[i, j]) > correlation_threshold:
                flags.append(Flag.correlation(labels[i], labels[j], corr[i, j]))
    return Uncertainty(list(labels), np.asarray(values, dtype=float), P, se, corr, R,
                       convention is not None, flags, convention)
