"""Karpel's minimum-state form: alternating least squares for ``D`` and ``E``, then a joint
refinement of both."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from lftid.ase.rfa.problem import Problem
from lftid.ase.rfa.roger import roger_coefficients

__all__ = ["MinimumStateFit", "alternating_least_squares", "polish"]

# Largest Jacobian (entries) of the joint polish; beyond it the sweeps alone are used.
POLISH_MAX_ENTRIES = 2e7
# Most residual evaluations of the joint polish (the trust region takes one or
# two per step; the hand-written Levenberg-Marquardt it replaces took 200 steps).
POLISH_MAX_EVALUATIONS = 400


@dataclass(frozen=True)
class MinimumStateFit:
    """``D`` (rows, nlag) and ``E`` (nlag, cols) at fixed roots, and how they were found."""

    D: np.ndarray
    E: np.ndarray
    H: np.ndarray  # the projected lag design, (rows, cols, 2nk, nlag)
    cost: float
    n_iter: int
    converged: bool


def normalise(D: np.ndarray, E: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rescale ``E``'s rows to unit peak (``D T, T^-1 E`` is the same fit, T diagonal)."""
    scale = np.abs(E).max(axis=1)
    scale[scale == 0] = 1.0
    return D * scale[None, :], E / scale[:, None]


def _start(prob: Problem, gam: np.ndarray, E0: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """The lag design and the starting ``E``: ``E0``, or from Roger's fit with the same roots."""
    if E0 is not None:
        return prob.lag_design(gam), np.array(E0, dtype=float)
    H, C0 = roger_coefficients(prob, gam)
    nlag, cols = H.shape[3], H.shape[1]
    # Row l is the dominant right singular vector of Roger's lag matrix for
    # root l, i.e. the best rank-one (one lag state) version of that root's term.
    E = np.empty((nlag, cols))
    for lag in range(nlag):
        _, sv, vt = np.linalg.svd(C0[:, :, lag])
        E[lag] = vt[0] if sv[0] > 0 else 1.0
    return H, E


def alternating_least_squares(
    prob: Problem, gam: np.ndarray, max_iter: int, tol: float, E0: np.ndarray | None = None,
) -> MinimumStateFit:
    """Karpel's alternating least squares for ``D`` and ``E`` with fixed roots.

    Each sweep solves ``D`` given ``E`` row by row, then ``E`` given ``D``
    column by column; both steps minimise the same objective, so the cost
    never increases. The sweeps stop when its relative decrease is below
    ``tol`` or it falls to round-off of the data.
    """
    H, E = _start(prob, gam, E0)
    rows, cols, m, nlag = H.shape
    D = np.zeros((rows, nlag))
    floor = (1e-14) ** 2 * float(np.sum(prob.z**2))  # a residual this small is an exact fit
    cost_prev = np.inf
    converged = False
    n_iter = 0
    cost = np.inf
    for n_iter in range(1, max_iter + 1):  # noqa: B007 - n_iter reported after the loop
        # D-step: row i couples all columns through D[i, :].
        for i in range(rows):
            G = (H[i] * E.T[:, None, :]).reshape(cols * m, nlag)
            D[i] = np.linalg.lstsq(G, prob.z[i].ravel(), rcond=None)[0]
        # E-step: column j couples all rows through E[:, j].
        for j in range(cols):
            G = (H[:, j] * D[:, None, :]).reshape(rows * m, nlag)
            E[:, j] = np.linalg.lstsq(G, prob.z[:, j].ravel(), rcond=None)[0]
        D, E = normalise(D, E)
        cost = prob.cost(H, D[:, None, :] * E.T[None, :, :])
        if cost <= floor or (np.isfinite(cost_prev) and cost_prev - cost <= tol * cost_prev):
            converged = True
            break
        cost_prev = cost
    return MinimumStateFit(D, E, H, cost, n_iter, converged)


def polish(prob: Problem, fit: MinimumStateFit) -> MinimumStateFit | None:
    """Joint refinement of ``D`` and ``E`` after the sweeps (:func:`scipy.optimize.least_squares`).

    Alternating least squares converges only linearly (slowly where the two
    factors trade off); Levenberg-Marquardt steps on both, with the analytic
    Jacobian, reach the local minimum the sweeps are heading for. ``D T,
    T^-1 E`` (T diagonal) leave the objective unchanged: each row of ``E``
    keeps its largest entry fixed (at +-1 after the normalisation), which
    removes that singular direction.

    Returns
    -------
    MinimumStateFit or None
        The refined fit (``converged`` when a tolerance of the solver was
        met), or None where the problem has fewer residuals than unknowns
        or a Jacobian above ``POLISH_MAX_ENTRIES`` entries.
    """
    H = fit.H
    rows, cols, m, nlag = H.shape
    D0, E0 = normalise(fit.D, fit.E)
    pivot = np.abs(E0).argmax(axis=1)
    free_e = np.ones((nlag, cols), dtype=bool)
    free_e[np.arange(nlag), pivot] = False
    n_res, n_par = rows * cols * m, nlag * rows + int(free_e.sum())
    if n_res < n_par or n_res * n_par > POLISH_MAX_ENTRIES:
        return None
    if fit.cost <= (1e-14) ** 2 * float(np.sum(prob.z**2)):
        return MinimumStateFit(D0, E0, H, fit.cost, fit.n_iter, True)  # already exact

    def unpack(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        E = E0.copy()
        E[free_e] = x[rows * nlag:]
        return x[: rows * nlag].reshape(rows, nlag), E

    def residual(x: np.ndarray) -> np.ndarray:
        D, E = unpack(x)
        return prob.residual(H, D[:, None, :] * E.T[None, :, :]).ravel()

    def jacobian(x: np.ndarray) -> np.ndarray:
        # The residual is z - sum_l H_ijkl D_il E_lj: minus d(model)/dD, d(model)/dE.
        D, E = unpack(x)
        JD = np.zeros((rows, cols, m, rows, nlag))
        JE = np.zeros((rows, cols, m, nlag, cols))
        for i in range(rows):
            JD[i, :, :, i, :] = H[i] * E.T[:, None, :]
        for j in range(cols):
            JE[:, j, :, :, j] = H[:, j] * D[:, None, :]
        return -np.concatenate(
            [JD.reshape(n_res, -1), JE.reshape(n_res, -1)[:, free_e.ravel()]], axis=1
        )

    x0 = np.concatenate([D0.ravel(), E0[free_e]])
    # Tolerances near round-off: the refinement is there to remove the
    # alternation's slow tail, so it runs to the local minimum.
    sol = least_squares(residual, x0, jac=jacobian, method="lm", ftol=1e-15, xtol=1e-15,
                        gtol=1e-15, max_nfev=POLISH_MAX_EVALUATIONS)
    D, E = normalise(*unpack(sol.x))
    return MinimumStateFit(D, E, H, float(sol.fun @ sol.fun), fit.n_iter, bool(sol.status > 0))
