"""The fitted rational approximation :class:`RFAResult` and eq. (12) itself."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["RFAResult", "evaluate_rfa"]


def evaluate_rfa(A0: np.ndarray, A1: np.ndarray, A2: np.ndarray, D: np.ndarray,
                 E: np.ndarray, r: np.ndarray, sb: np.ndarray) -> np.ndarray:
    """Eq. (12) at ``sb`` (n,) for the diagonal ``R = diag(r)``: shape (n, rows, cols)."""
    # R is diagonal, so (I sb - R)^-1 E sb is a row scaling of E.
    lag = sb[:, None] / (sb[:, None] - r[None, :])
    return (
        A0[None]
        + sb[:, None, None] * A1[None]
        + (sb**2)[:, None, None] * A2[None]
        + np.einsum("il,nl,lj->nij", D, lag, E)
    )


@dataclass(frozen=True, eq=False)
class RFAResult:
    """A fitted rational approximation ``Q(sb)`` (MATH.md eq. 12).

    Attributes
    ----------
    A0, A1, A2 : ndarray, shape (rows, cols)
        Real polynomial coefficient matrices (stiffness-, damping- and
        mass-like terms).
    D : ndarray, shape (rows, nlag)
    E : ndarray, shape (nlag, cols)
        Lag coupling matrices.
    R : ndarray, shape (nlag, nlag)
        Diagonal matrix of the lag roots (negative, in reduced frequency).
    lags : ndarray, shape (nr,)
        The distinct lag constants ``gamma > 0`` (``R`` holds ``-gamma``):
        ``nr = nlag`` for the minimum-state form, ``nlag / cols`` for Roger.
    method : {"minimum-state", "roger"}
    k : ndarray, shape (nk,)
        Reduced frequencies of the table that was fitted.
    error : ndarray, shape (rows, cols)
        Per element ``(i, j)``, the largest ``|Q_fit_ij(ik) - Q_ij(ik)|``
        over the tabulated ``k``, divided by the largest ``|Q_mn(ik)|`` of
        the whole table (all elements, all ``k``).
    cost : float
        The minimised objective ``sum W^2 |Q_fit - Q|^2`` (weights scaled
        to a largest value of 1).
    n_iter : int
        Alternating least-squares sweeps of the final fit (minimum state;
        0 for Roger).
    converged : bool
        Whether the sweeps or the final joint refinement met their
        tolerance (always True for Roger).
    n_evaluations : int
        Number of fits made while optimising the lag roots (1 without).
    info : mapping
        Diagnostics: ``"weights"`` (nk, rows, cols), ``"Q0"`` (the enforced
        steady value or None), ``"polished"`` (whether the joint refinement
        was kept).
    """

    A0: np.ndarray
    A1: np.ndarray
    A2: np.ndarray
    D: np.ndarray
    E: np.ndarray
    R: np.ndarray
    lags: np.ndarray
    method: str
    k: np.ndarray
    error: np.ndarray
    cost: float
    n_iter: int = 0
    converged: bool = True
    n_evaluations: int = 1
    info: Mapping[str, np.ndarray | bool | None] = field(default_factory=dict, repr=False)

    @property
    def max_relative_error(self) -> float:
        """Largest entry of :attr:`error` (fraction of the largest ``|Q|``)."""
        return float(np.max(self.error))

    @property
    def n_lag(self) -> int:
        """Number of aerodynamic lag states ``nlag``."""
        return int(self.R.shape[0])

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)`` of ``Q``."""
        return (int(self.A0.shape[0]), int(self.A0.shape[1]))

    @property
    def roger_terms(self) -> np.ndarray:
        """Roger's lag matrices ``A_{j+2}``, shape (nr, rows, cols) (Roger fits only)."""
        if self.method != "roger":
            raise AttributeError("roger_terms exist only for method='roger'.")
        rows, cols = self.shape
        return self.D.reshape(rows, -1, cols).transpose(1, 0, 2)

    def evaluate_s(self, sb: ArrayLike) -> np.ndarray:
        """Evaluate ``Q(sb)`` at non-dimensional Laplace values ``sb = s b / V``.

        Parameters
        ----------
        sb : array_like, shape (n,)
            Complex values of ``s b / V``.

        Returns
        -------
        ndarray, shape (n, rows, cols), complex
        """
        sb = np.atleast_1d(np.asarray(sb, dtype=complex))
        if sb.ndim != 1:
            raise ValueError(f"`sb` must have shape (n,); got shape {sb.shape}.")
        return evaluate_rfa(self.A0, self.A1, self.A2, self.D, self.E, np.diag(self.R), sb)

    def evaluate(self, k: ArrayLike) -> np.ndarray:
        """Evaluate ``Q(ik)`` at reduced frequencies ``k`` (``s = i omega``, eq. 12).

        Parameters
        ----------
        k : array_like, shape (n,)
            Reduced frequencies ``omega b / V`` [-].

        Returns
        -------
        ndarray, shape (n, rows, cols), complex
        """
        k = np.atleast_1d(np.asarray(k, dtype=float))
        if k.ndim != 1:
            raise ValueError(f"`k` must have shape (n,); got shape {k.shape}.")
        return self.evaluate_s(1j * k)
