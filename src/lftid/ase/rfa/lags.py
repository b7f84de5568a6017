"""The lag roots: their default spread, the fit at fixed roots, and the search for better ones."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.optimize import minimize

from lftid.ase.rfa.minimum_state import alternating_least_squares, polish
from lftid.ase.rfa.problem import Problem
from lftid.ase.rfa.roger import roger_coefficients

__all__ = ["FixedRootFit", "default_lag_roots", "fit_at_roots", "optimise_lags"]

Method = Literal["minimum-state", "roger"]
LagOptimizer = Literal["L-BFGS-B", "Nelder-Mead"]


def default_lag_roots(n: int, k_max: float) -> np.ndarray:
    """Default lag constants ``gamma_i = 1.7 k_max (i / (n + 1))^2``, i = 1..n.

    Spreads the roots over the tabulated range, densest at low ``k`` where
    the aerodynamic lag (Theodorsen's ``C(k)``) changes fastest.

    Parameters
    ----------
    n : int
        Number of roots.
    k_max : float
        Largest tabulated reduced frequency.

    Returns
    -------
    ndarray, shape (n,)
        Positive lag constants (the roots of ``R`` are their negatives).
    """
    if n < 1:
        raise ValueError(f"The number of lag roots must be at least 1; got {n}.")
    if not k_max > 0:
        raise ValueError(f"`k_max` must be positive; got {k_max}.")
    i = np.arange(1, n + 1)
    return 1.7 * k_max * (i / (n + 1)) ** 2


@dataclass(frozen=True)
class FixedRootFit:
    """The fit at fixed roots: lag coefficients ``C`` (rows, cols, nr) of every element.

    ``C[i, j, l] = D[i, l] E[l, j]`` for the minimum-state form (``D``, ``E``
    None for Roger); ``H`` is the projected lag design (rows, cols, 2nk, nr).
    """

    H: np.ndarray
    C: np.ndarray
    cost: float
    n_iter: int = 0
    converged: bool = True
    polished: bool = False
    D: np.ndarray | None = None
    E: np.ndarray | None = None


def fit_at_roots(
    prob: Problem, method: Method, gam: np.ndarray, max_iter: int, tol: float,
    polish_fit: bool = False, E0: np.ndarray | None = None,
) -> FixedRootFit:
    """Fit the lag coefficients at the roots ``gam`` (Roger's or the minimum-state form)."""
    if method == "roger":
        H, C = roger_coefficients(prob, gam)
        return FixedRootFit(H, C, prob.cost(H, C))
    fit = alternating_least_squares(prob, gam, max_iter, tol, E0)
    converged, polished = fit.converged, False
    if polish_fit and fit.cost > 0:
        refined = polish(prob, fit)
        if refined is not None and refined.cost <= fit.cost:  # kept only where it helps
            fit, polished = refined, True
            converged = converged or refined.converged
    return FixedRootFit(fit.H, fit.D[:, None, :] * fit.E.T[None, :, :], fit.cost, fit.n_iter,
                        converged, polished, fit.D, fit.E)


def optimise_lags(
    prob: Problem, method: Method, gam0: np.ndarray, bounds: tuple[float, float],
    optimizer: LagOptimizer, max_iter: int, options: Mapping[str, object] | None,
) -> tuple[np.ndarray, int, np.ndarray | None]:
    """Minimise the fitted cost over ``log(gamma)`` (bounded).

    Returns the sorted roots, the number of fits made and the last trial's
    ``E`` (minimum state), a warm start for the final fit.
    """
    lo, hi = bounds
    scale = float(np.sum(prob.z**2)) or 1.0
    # Shorter sweeps while searching, each started from the last trial's E:
    # neighbouring roots have neighbouring factors, and the search needs the
    # optimum roots, not the last digits of every trial fit.
    search_iter = min(max_iter, 200)
    last_E: list[np.ndarray | None] = [None]
    n_fits = [0]

    def fit(x: np.ndarray) -> tuple[np.ndarray, FixedRootFit]:
        g = np.exp(x)
        out = fit_at_roots(prob, method, g, search_iter, 1e-10, E0=last_E[0])
        if method == "minimum-state":
            last_E[0] = out.E
        n_fits[0] += 1
        return g, out

    def value(x: np.ndarray) -> float:
        return fit(x)[1].cost / scale

    def value_and_gradient(x: np.ndarray) -> tuple[float, np.ndarray]:
        g, out = fit(x)
        grad = prob.cost_gradient(g, out.H, out.C) * g  # d/d log(gamma)
        return out.cost / scale, grad / scale

    x0 = np.clip(np.log(gam0), np.log(lo), np.log(hi))
    box = [(np.log(lo), np.log(hi))] * x0.size
    if optimizer == "L-BFGS-B":
        opts = {"maxiter": 200, "ftol": 1e-13, "gtol": 1e-10, **(options or {})}
        res = minimize(value_and_gradient, x0, jac=True, method="L-BFGS-B", bounds=box,
                       options=opts)
    elif optimizer == "Nelder-Mead":
        opts = {"xatol": 1e-6, "fatol": 1e-13, "maxiter": 200 * x0.size, **(options or {})}
        res = minimize(value, x0, method="Nelder-Mead", bounds=box, options=opts)
    else:
        raise ValueError(
            f"`lag_optimizer` must be 'L-BFGS-B' or 'Nelder-Mead'; got {optimizer!r}."
        )
    order = np.argsort(res.x)
    gam = np.exp(res.x[order])
    E_last = None if last_E[0] is None else last_E[0][order]
    if np.unique(gam).size < gam.size:
        # Merged roots: Roger's columns would be dependent.
        gam, E_last = np.sort(gam0), None
    return gam, n_fits[0], E_last
