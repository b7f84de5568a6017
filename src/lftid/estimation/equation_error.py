"""A start that needs no guess: equation error (regression) on measured states.

Output-error fits are started, in practice, from a regression: with every
state measured, the state equations ``x' = phi(t, x, w, u)`` of MATH.md
eq. (1) hold at the measured states, with ``x'`` their numerical
derivative, and the output equations (eq. 2) of the outputs that are not
plain states hold at them too. The parameters then enter a least-squares
problem whose regressors are data, not a simulation (SIDPAC's ``lesq``):

    min_w  sum_k  sum_c  e_kc(w)^2 / R_c,
    e_k = [x'_k - phi(t_k, x_k, w, u_k);  y_k - h(t_k, x_k, w, u_k)]

over the channels ``c`` (state equations and the other outputs) that
depend on the estimated parameters, each weighted by the inverse of its
residual variance ``R_c``, re-estimated after every step (the maximum
likelihood weighting of an unknown diagonal noise covariance).

It is solved by Gauss-Newton with the model's own Jacobians ``fw`` and
``hw``. Where the model is affine in the parameters (stability and control
derivatives are), a step is exact: the iteration only settles the weights.
Otherwise the guess is the linearisation point of the first step (zeros
by default) and the steps are halved until the weighted cost falls.

The derivative is a Savitzky-Golay filter (:func:`scipy.signal.savgol_filter`,
``deriv=1``): the slope at each sample of the polynomial fitted by least
squares to the ``window`` samples around it. The default, a quadratic over
five samples, is the slope of a local regression line: its error is
``0.57 dt^2 |x'''|`` on smooth data and it divides white measurement noise by
``dt sqrt(10)`` (a central difference divides it by ``dt sqrt(2)``). A
wider window smooths noise further and blurs quick manoeuvres (an input step
spreads over ``window`` samples). The measured states themselves are used
as they are.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.signal import savgol_filter

from ..models.base import Model
from ..record import Record
from .globalization import observed_states
from .records import as_records, outputs_for

__all__ = ["EquationErrorResult", "equation_error"]

#: Relative spacing error below which a record counts as uniformly sampled: recorded
#: times are rounded (the HFB-320 file's 0.1 s steps differ by 1e-5 s).
_UNIFORM_RTOL = 1e-3


@dataclass(frozen=True)
class EquationErrorResult:
    """An equation-error (regression) estimate.

    Attributes
    ----------
    params : dict of str to float
        Every parameter: the estimated ones and the fixed ones at their guesses.
    standard_errors : dict of str to float
        Of the estimated parameters: square roots of the diagonal of
        ``(sum_k J_k' R^-1 J_k)^-1``, ``J_k`` the Jacobian of the model
        side of ``e_k``. They assume white residuals and error-free
        regressors, so they are optimistic where the states are noisy.
    variances : dict of str to float
        Residual variance ``R_c`` of each channel used (mean square, divisor
        the number of samples), in the channel's unit squared. State
        equations are named ``"x'"``, outputs by their names.
    channels : tuple of str
        The channels used, in the order of :attr:`variances`.
    n_iterations : int
        Gauss-Newton steps taken.
    converged : bool
        The last step changed no estimate by more than ``tol`` times its
        magnitude plus its standard error.
    n_samples : int
        Samples of all records together.
    states, derivatives : list of ndarray, each (N_r, n)
        Each record's measured states and their derivatives, as used.
    """

    params: dict[str, float]
    standard_errors: dict[str, float]
    variances: dict[str, float]
    channels: tuple[str, ...]
    n_iterations: int
    converged: bool
    n_samples: int
    states: list[np.ndarray] = field(repr=False)
    derivatives: list[np.ndarray] = field(repr=False)


def equation_error(model: Model, records: Record | Sequence[Record],
                   guess: Mapping[str, float] | Sequence[float] | np.ndarray | None = None, *,
                   free: Sequence[str] | None = None, window: int = 5, polyorder: int = 2,
                   outputs: bool = True, max_iterations: int = 20,
                   tol: float = 1e-8) -> EquationErrorResult:
    """Estimate parameters by equation error on measured states and their derivatives.

    Parameters
    ----------
    model : Model
        A model every state of which some output measures directly
        (:func:`~lftid.estimation.globalization.observed_states`).
    records : Record or sequence of Record
        Uniformly sampled maneuvers, stacked into one regression. The
        outputs that measure states may not have missing samples; missing
        samples of the other outputs are left out.
    guess : mapping or array_like, shape (nw,), optional
        The linearisation point of the first step and the values of the
        fixed parameters; default zeros. For a model affine in the
        parameters the estimate does not depend on it.
    free : sequence of str, optional
        The parameters to estimate (default all).
    window : int
        Samples in the Savitzky-Golay window of the derivative (odd, more
        than ``polyorder``): 5 spans 0.4 s at 10 Hz.
    polyorder : int
        Degree of the local polynomial.
    outputs : bool
        Also fit the output equations of the outputs that are not states
        (accelerations, say); False: the state equations only.
    max_iterations : int
        Most Gauss-Newton steps.
    tol : float
        Convergence: every step below ``tol (|w_i| + sigma_i)``.

    Returns
    -------
    EquationErrorResult

    Raises
    ------
    ValueError
        Naming what is wrong: a state no output measures, a record not
        uniformly sampled or too short for the window, a missing sample of
        a measured state, a parameter no channel depends on.

    Examples
    --------
    >>> ee = equation_error(model, record)  # doctest: +SKIP
    >>> fit = estimate(model, record, ee.params)  # doctest: +SKIP
    """
    recs = as_records(records)
    w = np.zeros(model.n_parameters) if guess is None else model.parameter_vector(guess,
                                                                                 "guess")
    if free is not None and len(set(free)) != len(free):
        raise ValueError(f"`free` repeats names: {list(free)}.")
    idx = np.array(model.index_of("parameter", list(free)) if free is not None
                   else range(model.n_parameters), dtype=int)
    if idx.size == 0:
        raise ValueError("nothing to estimate: `free` is empty.")
    if int(window) != window or window % 2 == 0 or window <= polyorder or polyorder < 1:
        raise ValueError(f"`window` must be an odd number of samples above `polyorder` >= 1; "
                         f"got window={window!r}, polyorder={polyorder!r}.")
    state_out = _state_outputs(model, w)
    others = [i for i in range(model.n_outputs) if i not in state_out] if outputs else []
    data = [_record_data(model, rec, r, state_out, others, int(window), int(polyorder))
            for r, rec in enumerate(recs)]
    t, x, xd, u, y, mask = (np.concatenate([d[k] for d in data]) for k in range(6))
    names = [f"{s}'" for s in model.state_names] + [model.output_names[i] for i in others]
    valid = np.column_stack([np.ones_like(xd, dtype=bool), mask])

    def residuals(wv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ev = model.evaluate(t, x, wv, u, order=1)
        e = np.column_stack([xd - ev.f, y - ev.h[:, others]])
        jac = np.concatenate([ev.fw, ev.hw[:, others]], axis=1)[:, :, idx]
        return np.where(valid, e, 0.0), jac * valid[:, :, None]

    _, jac = residuals(w)
    used = np.flatnonzero(np.any(jac != 0.0, axis=(0, 2)))
    unused = [model.parameter_names[i] for i, c in zip(idx, np.any(jac != 0.0, axis=(0, 1)),
                                                        strict=True) if not c]
    if unused:
        raise ValueError(f"no state equation or output depends on the parameters {unused} at "
                         "the guesses: equation error cannot estimate them; leave them out of "
                         "`free`.")
    counts = valid[:, used].sum(axis=0)
    scale = np.array([np.mean(np.square(np.column_stack([xd, y])[valid[:, c], c]))
                      for c in used])
    w, var, cov, n_it, converged = _gauss_newton(residuals, w, idx, used, counts, scale,
                                                 max_iterations, tol)
    se = np.sqrt(np.diag(cov))
    return EquationErrorResult(
        params=dict(zip(model.parameter_names, map(float, w), strict=True)),
        standard_errors={model.parameter_names[i]: float(s) for i, s in zip(idx, se,
                                                                            strict=True)},
        variances={names[c]: float(v) for c, v in zip(used, var, strict=True)},
        channels=tuple(names[c] for c in used), n_iterations=n_it, converged=converged,
        n_samples=int(t.size), states=[d[1] for d in data], derivatives=[d[2] for d in data])


def _gauss_newton(residuals, w: np.ndarray, idx: np.ndarray, used: np.ndarray,
                  counts: np.ndarray, scale: np.ndarray, max_iterations: int, tol: float):
    """Weighted Gauss-Newton with the weights re-estimated after each step.

    Returns the parameters, the channels' variances, the covariance of the
    estimated parameters, the steps taken and whether they converged.
    """
    def variances(e: np.ndarray) -> np.ndarray:
        # A channel the model fits exactly (noise-free data) would get an infinite
        # weight; a floor far below any noise keeps the normal equations finite.
        v = np.sum(np.square(e[:, used]), axis=0) / counts
        return np.maximum(v, 1e-20 * scale + np.finfo(float).tiny)

    e, jac = residuals(w)
    var = variances(e)
    converged, n_it = False, 0
    while n_it < max_iterations and not converged:
        s = 1.0 / np.sqrt(var)
        a = (jac[:, used, :] * s[None, :, None]).reshape(-1, idx.size)
        b = (e[:, used] * s).reshape(-1)
        dw, *_ = np.linalg.lstsq(a, b, rcond=None)
        cost0, step = float(b @ b), 1.0
        while True:
            w_new = w.copy()
            w_new[idx] += step * dw
            with np.errstate(all="ignore"):
                e_new, jac_new = residuals(w_new)
            cost = float(np.sum(np.square(e_new[:, used] * s)))
            # affine models pass at once; the halving is for the others
            if (np.isfinite(cost) and cost <= cost0 * (1.0 + 1e-12)) or step < 1.0 / 256.0:
                break
            step *= 0.5
        n_it += 1
        if not (np.isfinite(cost) and cost <= cost0 * (1.0 + 1e-12)):
            break  # stalled: no step along the Gauss-Newton direction lowers the cost
        cov = _covariance(a)
        sigma = np.sqrt(np.diag(cov))
        converged = bool(np.all(np.abs(step * dw) <= tol * (np.abs(w_new[idx]) + sigma)))
        w, e, jac = w_new, e_new, jac_new
        var = variances(e)
    s = 1.0 / np.sqrt(var)
    cov = _covariance((jac[:, used, :] * s[None, :, None]).reshape(-1, idx.size))
    return w, var, cov, n_it, converged


def _covariance(a: np.ndarray) -> np.ndarray:
    """``(A' A)^-1`` by the singular values of the weighted Jacobian ``A``."""
    _, sv, vt = np.linalg.svd(a, full_matrices=False)
    if sv[-1] <= sv[0] * 1e-14:
        raise ValueError("the equation-error regressors are linearly dependent: the data do "
                         "not tell the parameters apart; fix some of them (`free`).")
    return (vt.T / sv**2) @ vt


def _state_outputs(model: Model, w: np.ndarray) -> list[int]:
    """For each state, the first output that measures it; every state must have one."""
    observed = observed_states(model, w, model.n_inputs)
    first: dict[int, int] = {}
    for i, j in sorted(observed.items()):
        first.setdefault(j, i)
    missing = [s for j, s in enumerate(model.state_names) if j not in first]
    if missing:
        raise ValueError(f"equation error needs every state measured; no output of the model "
                         f"is the state(s) {missing}.")
    return [first[j] for j in range(model.n_states)]


def _record_data(model: Model, rec: Record, r: int, state_out: list[int], others: list[int],
                 window: int, polyorder: int) -> tuple[np.ndarray, ...]:
    """One record's times, measured states, their derivatives, inputs, other outputs, mask."""
    y, mask = outputs_for(model, rec, r)
    label = f"record {r} ({rec.name!r})"
    dt = np.diff(rec.t)
    if np.max(np.abs(dt - dt.mean())) > _UNIFORM_RTOL * dt.mean():
        raise ValueError(f"{label} is not uniformly sampled (intervals {dt.min():g} to "
                         f"{dt.max():g} s); equation error differentiates on a uniform grid.")
    if rec.n_samples < window:
        raise ValueError(f"{label} has {rec.n_samples} samples, fewer than the derivative's "
                         f"window of {window}.")
    gaps = [model.output_names[i] for i in state_out if not mask[:, i].all()]
    if gaps:
        raise ValueError(f"{label} has missing samples of {gaps}, which measure states; "
                         "equation error differentiates them and needs every sample.")
    x = y[:, state_out]
    xd = savgol_filter(x, window, polyorder, deriv=1, delta=float(dt.mean()), axis=0)
    return rec.t, x, xd, np.asarray(rec.u, dtype=float), y[:, others], mask[:, others]
