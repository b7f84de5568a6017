"""The weighted least-squares problem of one table, with the polynomial terms projected out.

Each element's least-squares problem is linear in its polynomial
coefficients ``A0..A2``; they are eliminated by projecting the weighted data
and lag columns on the orthogonal complement of the weighted polynomial
columns (variable projection), so the Roger and minimum-state fits solve
only for the lag coefficients and the polynomial part is recovered once at
the end (:meth:`Problem.polynomial`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["Problem", "real_imag", "table_weights"]


def real_imag(x: np.ndarray) -> np.ndarray:
    """Stack real and imaginary parts along axis 0 (the reduced-frequency axis)."""
    return np.concatenate([x.real, x.imag], axis=0)


def table_weights(
    Q: np.ndarray,
    weights: ArrayLike | None,
    row_weights: ArrayLike | None,
    col_weights: ArrayLike | None,
    magnitude_weighting: bool,
    magnitude_floor: float,
) -> np.ndarray:
    """Total weight per table entry, shape (nk, rows, cols), largest 1."""
    _, rows, cols = Q.shape
    W = np.ones(Q.shape)
    if weights is not None:
        w = np.asarray(weights, dtype=float)
        try:
            W = W * np.broadcast_to(w, Q.shape)
        except ValueError:
            raise ValueError(
                f"`weights` (shape {w.shape}) must broadcast to Q's shape {Q.shape} "
                "(nk, rows, cols); e.g. (nk, 1, 1) for frequency weights."
            ) from None
    for name, w, n, axis in (("row_weights", row_weights, rows, 1),
                             ("col_weights", col_weights, cols, 2)):
        if w is None:
            continue
        w = np.asarray(w, dtype=float)
        if w.shape != (n,):
            raise ValueError(f"`{name}` must have shape ({n},); got {w.shape}.")
        W = W * np.expand_dims(w, [a for a in (0, 1, 2) if a != axis])
    if magnitude_weighting:
        if not 0 < magnitude_floor <= 1:
            raise ValueError(f"`magnitude_floor` must be in (0, 1]; got {magnitude_floor}.")
        # Karpel's normalisation: every element's peak counts alike, but an
        # element smaller than floor * max|Q| is not blown up beyond that.
        peak = np.abs(Q).max(axis=0)
        W = W / np.maximum(peak, magnitude_floor * peak.max())[None]
    if not np.all(np.isfinite(W)) or np.any(W <= 0):
        raise ValueError("The weights must be positive and finite.")
    return W / W.max()


@dataclass
class Problem:
    """The weighted, projected least-squares data shared by all fits of one table.

    Parameters
    ----------
    k : ndarray, shape (nk,)
        Reduced frequencies.
    Q : ndarray, shape (nk, rows, cols)
        The table.
    W : ndarray, shape (nk, rows, cols)
        Weights (:func:`table_weights`).
    fixed : dict of int to ndarray (rows, cols)
        Polynomial terms held fixed, by power (0: ``A0``, 2: ``A2``).
    free : list of int
        The powers fitted.
    """

    k: np.ndarray
    Q: np.ndarray
    W: np.ndarray
    fixed: dict[int, np.ndarray]
    free: list[int]
    Y: np.ndarray = field(init=False)  # data less the fixed terms, (nk, rows, cols)

    def __post_init__(self) -> None:
        p = 1j * self.k
        self.phi = np.stack([p**a for a in self.free], axis=1)  # (nk, nf)
        Y = self.Q.copy()
        for a, A in self.fixed.items():
            Y = Y - (p**a)[:, None, None] * A[None]
        self.Y = Y
        # Weighted polynomial columns per element and their orthonormal bases.
        W2 = np.concatenate([self.W, self.W], axis=0).transpose(1, 2, 0)  # (rows, cols, 2nk)
        self.W2 = W2
        Phi = real_imag(self.phi)  # (2nk, nf)
        Fw = W2[..., None] * Phi[None, None]
        self.U, self.Rq = np.linalg.qr(Fw)  # (rows, cols, 2nk, nf), (.., nf, nf)
        self.wy = W2 * np.transpose(real_imag(Y), (1, 2, 0))  # (rows, cols, 2nk)
        self.z = self._project(self.wy[..., None])[..., 0]

    def _project(self, X: np.ndarray) -> np.ndarray:
        return X - self.U @ (np.swapaxes(self.U, -1, -2) @ X)

    def lag_design(self, gam: np.ndarray, derivative: bool = False) -> np.ndarray:
        """Projected weighted lag columns ``H_ij``, shape (rows, cols, 2nk, nr).

        With ``derivative``, their derivatives in ``gamma`` (column l in
        ``gamma_l``) instead.
        """
        p = 1j * self.k[:, None]
        g = p / (p + gam[None, :])
        S = real_imag(-g / (p + gam[None, :]) if derivative else g)  # (2nk, nr)
        return self._project(self.W2[..., None] * S[None, None])

    def residual(self, H: np.ndarray, C: np.ndarray) -> np.ndarray:
        """Projected weighted residual per element, shape (rows, cols, 2nk)."""
        return self.z - np.einsum("ijkl,ijl->ijk", H, C)

    def cost_gradient(self, gam: np.ndarray, H: np.ndarray, C: np.ndarray) -> np.ndarray:
        """d cost / d gamma at lag coefficients ``C`` that minimise the cost.

        Envelope theorem: at the least-squares optimum in ``C`` (and in the
        eliminated polynomial terms), only the explicit dependence of the lag
        columns on ``gamma`` counts.
        """
        dH = self.lag_design(gam, derivative=True)
        r = self.residual(H, C)
        return -2.0 * np.einsum("ijk,ijkl,ijl->l", r, dH, C)

    def cost(self, H: np.ndarray, C: np.ndarray) -> float:
        """Objective for lag coefficients ``C`` (rows, cols, nr) of each element."""
        return float(np.sum(self.residual(H, C) ** 2))

    def polynomial(self, gam: np.ndarray, C: np.ndarray) -> dict[int, np.ndarray]:
        """Recover the free ``A_a`` given the lag coefficients of each element."""
        p = 1j * self.k[:, None]
        S = real_imag(p / (p + gam[None, :]))
        resid = self.wy - self.W2 * np.einsum("kl,ijl->ijk", S, C)
        rhs = np.swapaxes(self.U, -1, -2) @ resid[..., None]  # (rows, cols, nf, 1)
        coef = np.linalg.solve(self.Rq, rhs)[..., 0]  # (rows, cols, nf)
        out = dict(self.fixed)
        for n, a in enumerate(self.free):
            out[a] = coef[..., n]
        return out
