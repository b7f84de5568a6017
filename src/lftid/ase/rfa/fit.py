"""The fit of eq. (12) to a table: :func:`fit_rfa` and its checked settings :class:`RFAOptions`."""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from lftid.ase.rfa.lags import (
    FixedRootFit,
    LagOptimizer,
    Method,
    default_lag_roots,
    fit_at_roots,
    optimise_lags,
)
from lftid.ase.rfa.problem import Problem, table_weights
from lftid.ase.rfa.result import RFAResult, evaluate_rfa
from lftid.ase.rfa.roger import roger_common_form
from lftid.ase.tables import check_aero_table

__all__ = ["RFAOptions", "fit_rfa"]

_METHODS = ("minimum-state", "roger")
_OPTIMIZERS = ("L-BFGS-B", "Nelder-Mead")


@dataclass(frozen=True, eq=False)
class RFAOptions:
    """The settings of one :func:`fit_rfa` call, checked where no table is needed.

    The fields are :func:`fit_rfa`'s keywords (and ``method``), with the
    same defaults and meaning; ``fit_rfa(k, Q, **vars(options))`` repeats a
    fit with other tables.

    Raises
    ------
    ValueError
        An unknown ``method`` or ``lag_optimizer`` (with ``optimize_lags``),
        ``max_iter < 1``, or ``lag_bounds`` not ``0 < low < high``.
    """

    method: Method = "minimum-state"
    lags: ArrayLike | None = None
    n_lags: int | None = None
    optimize_lags: bool = False
    lag_optimizer: LagOptimizer = "L-BFGS-B"
    lag_bounds: tuple[float, float] | None = None
    weights: ArrayLike | None = None
    row_weights: ArrayLike | None = None
    col_weights: ArrayLike | None = None
    magnitude_weighting: bool = False
    magnitude_floor: float = 0.01
    exact_at_zero: bool = True
    Q0: ArrayLike | None = None
    A2: ArrayLike | None = None
    max_iter: int = 1000
    tol: float = 1e-9
    polish: bool = True
    options: Mapping[str, object] | None = None

    def __post_init__(self) -> None:
        if self.method not in _METHODS:
            raise ValueError(f"`method` must be 'minimum-state' or 'roger'; got {self.method!r}.")
        if int(self.max_iter) < 1:
            raise ValueError(f"`max_iter` must be at least 1; got {self.max_iter}.")
        if not self.exact_at_zero and self.Q0 is not None:
            raise ValueError("`Q0` is used only with exact_at_zero=True.")
        if self.optimize_lags:
            if self.lag_bounds is not None and not 0 < self.lag_bounds[0] < self.lag_bounds[1]:
                raise ValueError(
                    f"`lag_bounds` must satisfy 0 < low < high; got {self.lag_bounds}."
                )
            if self.lag_optimizer not in _OPTIMIZERS:
                raise ValueError(f"`lag_optimizer` must be 'L-BFGS-B' or 'Nelder-Mead'; got "
                                 f"{self.lag_optimizer!r}.")


def fit_rfa(
    k: ArrayLike,
    Q: ArrayLike,
    method: Method = "minimum-state",
    *,
    lags: ArrayLike | None = None,
    n_lags: int | None = None,
    optimize_lags: bool = False,
    lag_optimizer: LagOptimizer = "L-BFGS-B",
    lag_bounds: tuple[float, float] | None = None,
    weights: ArrayLike | None = None,
    row_weights: ArrayLike | None = None,
    col_weights: ArrayLike | None = None,
    magnitude_weighting: bool = False,
    magnitude_floor: float = 0.01,
    exact_at_zero: bool = True,
    Q0: ArrayLike | None = None,
    A2: ArrayLike | None = None,
    max_iter: int = 1000,
    tol: float = 1e-9,
    polish: bool = True,
    options: Mapping[str, object] | None = None,
) -> RFAResult:
    """Fit ``Q(sb) = A0 + A1 sb + A2 sb^2 + D (I sb - R)^-1 E sb`` to a table (eq. 12).

    Parameters
    ----------
    k : array_like, shape (nk,)
        Reduced frequencies ``k = omega b / V`` [-] (``omega`` [rad/s]),
        non-negative and strictly increasing.
    Q : array_like, shape (nk, rows, cols)
        Tabulated ``Q(ik)``, complex.
    method : {"minimum-state", "roger"}
        Karpel's minimum-state form or Roger's form (see the module notes).
    lags : array_like, shape (nr,), optional
        Lag constants ``gamma > 0`` (the roots of ``R`` are ``-gamma``; all
        negative values are read as the roots themselves). Default
        :func:`default_lag_roots` over the tabulated range. With
        ``optimize_lags`` they are the starting point.
    n_lags : int, optional
        Number of roots when ``lags`` is not given: the number of lag states
        for the minimum-state form (default: ``cols``, as many as modes), the
        number of roots for Roger (default 4; ``nr * cols`` lag states).
    optimize_lags : bool
        Optimise the roots: a bounded search on ``log(gamma)`` minimising the
        fitted weighted least-squares cost (recommended: the default roots
        are only a starting point).
    lag_optimizer : {"L-BFGS-B", "Nelder-Mead"}
        The search: L-BFGS-B with the exact gradient of the fitted cost
        (envelope theorem, cheap for large tables), or derivative-free
        Nelder-Mead (robust, for few roots).
    lag_bounds : (float, float), optional
        Bounds on ``gamma`` for the optimisation; default
        ``(1e-3 k_max, 10 k_max)``.
    weights : array_like, optional
        Weights broadcastable to (nk, rows, cols), e.g. (nk, 1, 1) to weight
        reduced frequencies.
    row_weights : array_like, shape (rows,), optional
    col_weights : array_like, shape (cols,), optional
        Physical weighting (Karpel): the weight of element ``(i, j)`` is
        multiplied by ``row_weights[i] * col_weights[j]``, e.g. modal
        amplitudes and force sensitivities of the flight conditions of
        interest.
    magnitude_weighting : bool
        Divide each element's weight by ``max(max_k |Q_ij|, magnitude_floor *
        max |Q|)``, so small elements are fitted to a comparable relative
        accuracy (Karpel's normalisation).
    magnitude_floor : float
        Relative floor of the magnitude weighting, in (0, 1].
    exact_at_zero : bool
        Enforce ``Q_fit(0) = A0 = Q0`` exactly.
    Q0 : array_like, shape (rows, cols), optional
        The steady value to enforce. Default: the real part of the table's
        entry at ``k = 0``, or at its smallest ``k`` when it has none (a
        warning is given when that ``k`` is not small, > 1e-2 k_max).
    A2 : array_like or float, optional
        Fix the apparent-mass term (e.g. 0, or the noncirculatory mass
        matrix); by default it is fitted.
    max_iter : int
        Most alternating least-squares sweeps (minimum state).
    tol : float
        Stop the sweeps when the cost decreases by less than ``tol`` times
        its value (or falls to round-off of the data).
    polish : bool
        Minimum state: after the sweeps, refine ``D`` and ``E`` jointly by
        Levenberg-Marquardt (:func:`scipy.optimize.least_squares` with the
        analytic Jacobian; kept only if it lowers the cost; skipped for
        problems whose Jacobian would exceed 2e7 entries).
    options : mapping, optional
        Passed to :func:`scipy.optimize.minimize` when optimising the roots
        (the cost is scaled by the data's weighted sum of squares); defaults
        ``{"maxiter": 200, "ftol": 1e-13, "gtol": 1e-10}`` (L-BFGS-B),
        ``{"xatol": 1e-6, "fatol": 1e-13, "maxiter": 200 nr}`` (Nelder-Mead).

    Returns
    -------
    RFAResult
        ``A0, A1, A2, D, E, R`` and the fit error per element.

    Raises
    ------
    ValueError
        Arrays of the wrong shape, bad options, or too few reduced
        frequencies for the number of unknowns.

    Notes
    -----
    The objective is ``sum_kij W_kij^2 |Q_fit_ij(ik) - Q_ij(ik)|^2``, with
    all coefficients real, over the real and imaginary parts. For Roger's
    form with fixed roots each element is solved independently (so a
    weight that does not depend on ``k`` has no effect except on root
    optimisation). For the minimum-state form, ``D`` (given ``E``, row by
    row) and ``E`` (given ``D``, column by column) are solved in turn, each
    step minimising the same objective (so the cost never increases), from
    an ``E`` whose row ``l`` is the dominant right singular vector of
    Roger's lag matrix for root ``l`` (Roger's fit with the same roots); the
    sweeps stop when the relative cost decrease is below ``tol``, and a
    joint Levenberg-Marquardt refinement of ``D`` and ``E`` (``polish``)
    then removes the slow linear tail of the alternation. The polynomial
    terms are eliminated from every step by projection (variable
    projection) and recovered at the end. The root search minimises the
    resulting cost over ``log(gamma)``; its gradient follows from the
    envelope theorem (only the explicit dependence of the lag columns
    ``sb / (sb + gamma)`` counts at the least-squares optimum).

    Examples
    --------
    >>> res = fit_rfa(k, Q, "minimum-state", n_lags=Q.shape[2])  # doctest: +SKIP
    >>> res.max_relative_error < 0.01  # doctest: +SKIP
    True
    """
    opts = RFAOptions(
        method=method, lags=lags, n_lags=n_lags, optimize_lags=optimize_lags,
        lag_optimizer=lag_optimizer, lag_bounds=lag_bounds, weights=weights,
        row_weights=row_weights, col_weights=col_weights,
        magnitude_weighting=magnitude_weighting, magnitude_floor=magnitude_floor,
        exact_at_zero=exact_at_zero, Q0=Q0, A2=A2, max_iter=max_iter, tol=tol, polish=polish,
        options=options,
    )
    k_arr, q_arr = check_aero_table(k, Q)
    k_max = float(k_arr[-1])
    if k_max <= 0:
        raise ValueError("`k` must contain a positive reduced frequency.")
    gam = np.sort(_starting_lags(opts, q_arr.shape[2], k_max))
    fixed, q0_note = _fixed_terms(opts, k_arr, q_arr)
    if q0_note:
        warnings.warn(q0_note, stacklevel=2)
    _check_equations(k_arr, 3 - len(fixed), gam.size)
    prob = Problem(k_arr, q_arr,
                   table_weights(q_arr, opts.weights, opts.row_weights, opts.col_weights,
                                 opts.magnitude_weighting, opts.magnitude_floor),
                   fixed, [a for a in (0, 1, 2) if a not in fixed])
    n_eval, E_start = 1, None
    if opts.optimize_lags:
        bounds = opts.lag_bounds or (1e-3 * k_max, 10.0 * k_max)
        gam, n_search, E_start = optimise_lags(prob, opts.method, gam, bounds,
                                               opts.lag_optimizer, opts.max_iter, opts.options)
        n_eval = n_search + 1
    fit = fit_at_roots(prob, opts.method, gam, opts.max_iter, opts.tol, polish_fit=opts.polish,
                       E0=E_start)
    result = _result(prob, opts.method, gam, fit, n_eval)
    if opts.method == "minimum-state" and not result.converged:
        warnings.warn(
            f"minimum-state: the alternating least squares did not converge in {max_iter} "
            f"sweeps{' nor in the joint refinement' if polish else ''} (max relative error "
            f"{result.max_relative_error:.3g}); the fit may still serve.",
            stacklevel=2,
        )
    return result


# --------------------------------------------------------------------------- steps


def _as_lags(lags: ArrayLike) -> np.ndarray:
    """Positive, distinct lag constants from ``gamma`` or from the roots ``-gamma``."""
    g = np.asarray(lags, dtype=float).ravel()
    if g.size == 0:
        raise ValueError("`lags` is empty.")
    if not np.all(np.isfinite(g)) or np.any(g == 0):
        raise ValueError(f"`lags` must be finite and non-zero; got {g}.")
    if np.all(g < 0):
        g = -g  # given as the roots themselves
    elif np.any(g < 0):
        raise ValueError(
            f"`lags` mixes signs ({g}); give the positive lag constants gamma "
            "(or all the roots -gamma)."
        )
    if np.unique(g).size != g.size:
        raise ValueError(f"`lags` must be distinct; got {g}.")
    return g


def _starting_lags(opts: RFAOptions, cols: int, k_max: float) -> np.ndarray:
    """The given lag constants, or the default spread of ``n_lags`` of them."""
    if opts.lags is None:
        n_lags = opts.n_lags
        if n_lags is None:
            n_lags = cols if opts.method == "minimum-state" else 4
        return default_lag_roots(int(n_lags), k_max)
    gam = _as_lags(opts.lags)
    if opts.n_lags is not None and opts.n_lags != gam.size:
        raise ValueError(f"`n_lags` = {opts.n_lags} but {gam.size} `lags` were given.")
    return gam


def _matrix_or_none(value: ArrayLike | None, shape: tuple[int, int], name: str
                    ) -> np.ndarray | None:
    """A real, finite (rows, cols) matrix (a scalar is broadcast), or None."""
    if value is None:
        return None
    arr = np.asarray(value)
    if np.iscomplexobj(arr):
        if np.any(arr.imag != 0):
            raise ValueError(f"`{name}` must be real.")
        arr = arr.real
    arr = np.broadcast_to(arr.astype(float), shape) if arr.ndim == 0 else arr.astype(float)
    if arr.shape != shape:
        raise ValueError(f"`{name}` must have shape {shape} (rows, cols); got {arr.shape}.")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"`{name}` has non-finite values.")
    return np.array(arr)


def _fixed_terms(opts: RFAOptions, k: np.ndarray, Q: np.ndarray
                 ) -> tuple[dict[int, np.ndarray], str | None]:
    """The polynomial terms held fixed (by power) and a warning for a guessed ``Q(0)``."""
    shape = Q.shape[1:]
    fixed: dict[int, np.ndarray] = {}
    note = None
    if opts.exact_at_zero:
        Q0 = opts.Q0
        if Q0 is None:
            if k[0] > 1e-2 * k[-1]:
                note = (f"exact_at_zero: the table has no small reduced frequency (smallest "
                        f"k = {k[0]:g}); its entry there is taken as Q(0). Pass `Q0`.")
            Q0 = Q[0].real
        fixed[0] = _matrix_or_none(Q0, shape, "Q0")
    a2 = _matrix_or_none(opts.A2, shape, "A2")
    if a2 is not None:
        fixed[2] = a2
    return fixed, note


def _check_equations(k: np.ndarray, n_polynomial: int, n_roots: int) -> None:
    """Enough real equations per element for its unknowns."""
    # Real equations per element: 2 per k, less the imaginary part at k = 0,
    # which every term of eq. (12) gives as zero.
    n_eq = 2 * k.size - int(k[0] == 0)
    n_unknown = n_polynomial + n_roots
    if n_eq < n_unknown:
        raise ValueError(
            f"{k.size} reduced frequencies give {n_eq} real equations per element, fewer than "
            f"the {n_unknown} unknowns of each element ({n_polynomial} polynomial, {n_roots} lag)."
        )


def _result(prob: Problem, method: Method, gam: np.ndarray, fit: FixedRootFit,
            n_eval: int) -> RFAResult:
    """The common ``A0..A2, D, E, R`` form and the error per element."""
    poly = prob.polynomial(gam, fit.C)
    if method == "roger":
        D, E, R = roger_common_form(fit.C, gam)
    else:
        D, E, R = fit.D, fit.E, np.diag(-gam)
    peak = np.abs(prob.Q).max()
    q_fit = evaluate_rfa(poly[0], poly[1], poly[2], D, E, np.diag(R), 1j * prob.k)
    err = np.abs(q_fit - prob.Q).max(axis=0) / (peak if peak > 0 else 1.0)
    return RFAResult(
        A0=poly[0], A1=poly[1], A2=poly[2], D=D, E=E, R=R, lags=gam, method=method,
        k=prob.k, error=err, cost=float(fit.cost), n_iter=int(fit.n_iter),
        converged=bool(fit.converged), n_evaluations=n_eval,
        info={"weights": prob.W, "Q0": prob.fixed.get(0), "polished": fit.polished},
    )
