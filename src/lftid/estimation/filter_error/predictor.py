"""The predictor-corrector of the filter error method over one record (FEM.md).

    prediction  x~_{k+1} = x^_k + integral of f(x, u, th) over [t_k, t_{k+1}]
    correction  x^_k     = x~_k + K nu_k
    innovation  nu_k     = z_k - g(x~_k, u_k, th)

The prediction is the classical RK4 of the estimator's fixed grid
(:class:`~lftid.numerics.grid.Grid`, the stages at the evaluation points of
:meth:`~lftid.numerics.grid.Grid.evaluation_points`, as in
:func:`lftid.simulate.integrate_fixed`), restarted from the corrected state
at every sample.

Sensitivities of the innovations to the unknowns ``p`` (free parameters,
process-noise entries, initial states) are propagated exactly for this
discrete map: through the prediction by RK4 of the variational equation
``S' = fx S + fw`` with the same stages (the derivative of an RK4 step is
RK4 of the variational system), through the correction by

    d nu_k / dp = -(gx S~_k + gw),    S^_k = S~_k + K d nu_k / dp + (dK/dp) nu_k

with ``dK/dp`` from :meth:`.gain.Gain.derivative`. All columns are carried
together: one model evaluation per stage serves every column.

The gain is one matrix for the steady-state filter, or one per sample
(``K_k``, with ``dK_k/dp``) for the extended filter of :mod:`.extended`;
the same equations hold with ``K_k`` in place of ``K``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ...models.base import Model
from ...numerics.grid import EvaluationPoints, Grid
from .compiled_predictor import compiled_prediction

__all__ = ["FilterRun", "innovation_cost", "innovation_covariance", "run_filter"]


@dataclass(frozen=True)
class FilterRun:
    """The predictor-corrector over one record.

    Attributes
    ----------
    x_pred, x_filt : ndarray, shape (N, n)
        Predicted ``x~_k`` and corrected ``x^_k`` states at the samples.
    y_pred : ndarray, shape (N, r)
        Predicted outputs ``g(x~_k)``.
    nu : ndarray, shape (N, r)
        Innovations ``z_k - g(x~_k)``: the residuals of the method.
    dnu : ndarray, shape (N, r, c), or None
        Their sensitivities to the unknowns, where asked for.
    stages : ndarray, shape (S, 4, n), or None
        The RK4 stage states of every step of the prediction (where the
        extended filter linearizes).
    """

    x_pred: np.ndarray
    x_filt: np.ndarray
    y_pred: np.ndarray
    nu: np.ndarray
    dnu: np.ndarray | None = None
    stages: np.ndarray | None = None


def run_filter(model: Model, w: np.ndarray, x0: np.ndarray, K: np.ndarray, grid: Grid,
               ev: EvaluationPoints, y: np.ndarray, *, w_columns: np.ndarray | None = None,
               dK: np.ndarray | None = None, x_columns: np.ndarray | None = None,
               forcing: np.ndarray | None = None) -> FilterRun:
    """Run the predictor-corrector, with the innovations' sensitivities if ``dK`` is given.

    The values run first, sample by sample: as one compiled loop for an
    explicit-loop LFT of scalar elements (:mod:`.compiled_predictor`), else
    through the model's fastest right-hand side
    (:meth:`~lftid.models.base.Model.explicit_loop`,
    :meth:`~lftid.models.base.Model.float_rhs`, else
    :meth:`~lftid.models.base.Model.rhs`), keeping the RK4 stage states;
    the Jacobians at all of them then come from one vectorised
    :meth:`~lftid.models.base.Model.evaluate`, and the sensitivities are
    propagated with them.

    Parameters
    ----------
    model : Model
    w : ndarray, shape (nw,)
        Parameters.
    x0 : ndarray, shape (n,)
        Initial state (the first prediction).
    K : ndarray, shape (n, r) or (N, n, r)
        Steady-state gain, or one gain per sample.
    grid, ev : Grid, EvaluationPoints
        The record's integration grid and evaluation points.
    y : ndarray, shape (N, r)
        Measurements ``z_k``.
    w_columns : ndarray of int, shape (cw,), optional
        Parameters that are unknowns: the first ``cw`` columns.
    dK : ndarray, shape (c, n, r) or (N, c, n, r), optional
        ``dK/dp_j`` for every unknown (per sample with a per-sample gain);
        asks for the sensitivities.
    x_columns : ndarray of int, shape (cx,), optional
        Initial states that are unknowns: the last ``cx`` columns.
    forcing : ndarray, shape (S, 4, n), optional
        A known term added to the right-hand side at each RK4 stage of the
        prediction (the second-order filter's mean correction,
        :mod:`.extended`); the sensitivities take it as fixed.

    Raises
    ------
    FloatingPointError
        The prediction became non-finite.
    """
    fast = compiled_prediction(model, w, x0, K, grid, ev, y, forcing)
    fn = None if fast is not None or model.explicit_loop(w) is not None else \
        model.float_rhs(check=(float(ev.t[0]), np.asarray(x0, dtype=float), w, ev.u[0]))
    if fast is not None:
        x_pred, x_filt, y_pred, nu, stages = fast
    elif fn is not None:
        x_pred, x_filt, y_pred, nu, stages = _predict_floats(fn, model, w, x0, K, grid, ev, y,
                                                             forcing)
    else:
        x_pred, x_filt, y_pred, nu, stages = _predict(_rhs(model, w, ev, x0), model, w, x0, K,
                                                      grid, ev, y, forcing)
    if dK is None:
        return FilterRun(x_pred, x_filt, y_pred, nu, None, stages)
    dnu = _sensitivities(model, w, K, grid, ev, x_pred, nu, stages, dK, w_columns, x_columns)
    return FilterRun(x_pred, x_filt, y_pred, nu, dnu, stages)


def _predict(f: Callable[[int, np.ndarray], np.ndarray], model: Model, w: np.ndarray,
             x0: np.ndarray, K: np.ndarray, grid: Grid, ev: EvaluationPoints, y: np.ndarray,
             forcing: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
    """The values of the predictor-corrector on arrays: ``x_pred, x_filt, y_pred, nu, stages``."""
    if forcing is not None:
        g = f

        def f(i: int, x: np.ndarray, j: int = 0, s: int = 0) -> np.ndarray:
            return g(i, x) + forcing[j, s]

    n, N = x0.size, y.shape[0]
    x_pred, x_filt = np.empty((N, n)), np.empty((N, n))
    y_pred, nu = np.empty((N, y.shape[1])), np.empty_like(y)
    stages = np.empty((grid.n_steps, 4, n))  # the RK4 stage states of every step
    nodes, h_all = grid.sample_nodes, grid.h
    x = np.asarray(x0, dtype=float).copy()
    for k in range(N):
        sk = nodes[k]
        x_pred[k] = x
        y_pred[k] = model.output(ev.t[sk:sk + 1], x[None, :], w, ev.u[sk:sk + 1])[0]
        nu[k] = y[k] - y_pred[k]
        x = x + (K[k] if K.ndim == 3 else K) @ nu[k]
        x_filt[k] = x
        if k == N - 1:
            break
        for j in range(nodes[k], nodes[k + 1]):
            h = h_all[j]
            st = stages[j]
            st[0] = x
            k1 = f(ev.start[j], x) if forcing is None else f(ev.start[j], x, j, 0)
            st[1] = x + 0.5 * h * k1
            k2 = f(ev.mid[j], st[1]) if forcing is None else f(ev.mid[j], st[1], j, 1)
            st[2] = x + 0.5 * h * k2
            k3 = f(ev.mid[j], st[2]) if forcing is None else f(ev.mid[j], st[2], j, 2)
            st[3] = x + h * k3
            k4 = f(ev.end[j], st[3]) if forcing is None else f(ev.end[j], st[3], j, 3)
            x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        _check_finite(x, k, ev.t[nodes[k]])
    return x_pred, x_filt, y_pred, nu, stages


def _float_output(hn: Callable[..., list[float]], r: int, t: float, x: list[float],
                  w: list[float], u: list[float]) -> list[float]:
    """The outputs on floats at one point; nan where :mod:`math` raises (numpy's inf/nan)."""
    try:
        return list(hn(t, *x, *w, *u))
    except (ArithmeticError, ValueError, TypeError):
        return [float("nan")] * r


def _predict_floats(fn: Callable[..., list[float]], model: Model, w: np.ndarray,
                    x0: np.ndarray, K: np.ndarray, grid: Grid, ev: EvaluationPoints,
                    y: np.ndarray, forcing: np.ndarray | None = None
                    ) -> tuple[np.ndarray, ...]:
    """:func:`_predict` with the state and the RK4 stages on Python floats.

    For a model with :meth:`~lftid.models.base.Model.float_rhs`: a numpy call
    on a 2-element array costs more than the arithmetic, so the stages are
    lists (the same operations in the same order, per entry); the outputs
    too where the model has :meth:`~lftid.models.base.Model.float_output`,
    else through its arrays one sample at a time.
    """
    n, N = x0.size, y.shape[0]
    sk0 = int(grid.sample_nodes[0])
    hn = model.float_output(check=(float(ev.t[sk0]), np.asarray(x0, dtype=float), w,
                                   ev.u[sk0]))
    tl, ul, wl = ev.t.tolist(), ev.u.tolist(), [float(v) for v in w]
    start, mid, end = ev.start.tolist(), ev.mid.tolist(), ev.end.tolist()
    nodes, hl = grid.sample_nodes.tolist(), grid.h.tolist()
    Kl, yl = K.tolist(), y.tolist()
    per_sample = K.ndim == 3
    nan = [float("nan")] * n

    fl = None if forcing is None else forcing.tolist()

    def f(i: int, x: list[float], j: int = 0, s: int = 0) -> list[float]:
        try:
            out = fn(tl[i], *x, *wl, *ul[i])
        except (ArithmeticError, ValueError, TypeError):
            return nan
        return out if fl is None else [a + b for a, b in zip(out, fl[j][s], strict=True)]

    x_pred, x_filt, y_pred, nu, stages = [], [], [], [], []
    x = [float(v) for v in x0]
    for k in range(N):
        sk = nodes[k]
        x_pred.append(x)
        yk = _float_output(hn, y.shape[1], tl[sk], x, wl, ul[sk]) if hn is not None else \
            model.output(ev.t[sk:sk + 1], np.array([x]), w, ev.u[sk:sk + 1])[0].tolist()
        e = [a - b for a, b in zip(yl[k], yk, strict=True)]
        y_pred.append(yk)
        nu.append(e)
        x = [xi + sum(Ki[i] * e[i] for i in range(len(e)))
             for xi, Ki in zip(x, Kl[k] if per_sample else Kl, strict=True)]
        x_filt.append(x)
        if k == N - 1:
            break
        for j in range(nodes[k], nodes[k + 1]):
            h = hl[j]
            k1 = f(start[j], x, j, 0)
            s1 = [a + 0.5 * h * b for a, b in zip(x, k1, strict=True)]
            k2 = f(mid[j], s1, j, 1)
            s2 = [a + 0.5 * h * b for a, b in zip(x, k2, strict=True)]
            k3 = f(mid[j], s2, j, 2)
            s3 = [a + h * b for a, b in zip(x, k3, strict=True)]
            k4 = f(end[j], s3, j, 3)
            stages.append((x, s1, s2, s3))
            x = [a + h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
                 for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4, strict=True)]
        if not all(map(math.isfinite, x)):
            _check_finite(np.array(x), k, tl[nodes[k]])
    return (np.array(x_pred), np.array(x_filt), np.array(y_pred), np.array(nu),
            np.array(stages, dtype=float).reshape(grid.n_steps, 4, n))


def _check_finite(x: np.ndarray, k: int, t: float) -> None:
    if not np.all(np.isfinite(x)):
        raise FloatingPointError(f"the filter's prediction became non-finite after sample "
                                 f"{k} (t = {t:.6g} s)")


def _rhs(model: Model, w: np.ndarray, ev: EvaluationPoints, x0: np.ndarray
         ) -> Callable[[int, np.ndarray], np.ndarray]:
    """``f(i, x)``: the right-hand side at evaluation point ``i``, by the fastest path."""
    loop = model.explicit_loop(w)
    if loop is not None:
        Bu, Du = ev.u @ loop.B1.T, ev.u @ loop.D21.T
        A, B2, C2 = loop.A, loop.B2, loop.C2
        if B2.shape[1] == 0:
            return lambda i, x: A @ x + Bu[i]
        # the scalar forms on floats, as the fixed-grid integrator: the element's
        # checked numpy call on one point costs most of the prediction otherwise
        q_of = loop.point_q()
        return lambda i, x: A @ x + Bu[i] + B2 @ q_of(C2 @ x + Du[i])
    fn = model.float_rhs(check=(float(ev.t[0]), x0, w, ev.u[0]))
    if fn is not None:
        tl, ul, wl = ev.t.tolist(), ev.u.tolist(), [float(v) for v in w]

        def f(i: int, x: np.ndarray) -> np.ndarray:
            try:
                return np.array(fn(tl[i], *x.tolist(), *wl, *ul[i]))
            except (ArithmeticError, ValueError, TypeError):
                return np.full(x.size, np.nan)

        return f
    return lambda i, x: model.rhs(ev.t[i:i + 1], x[None, :], w, ev.u[i:i + 1])[0]


def _sensitivities(model: Model, w: np.ndarray, K: np.ndarray, grid: Grid,
                   ev: EvaluationPoints, x_pred: np.ndarray, nu: np.ndarray,
                   stages: np.ndarray, dK: np.ndarray, w_columns: np.ndarray | None,
                   x_columns: np.ndarray | None) -> np.ndarray:
    """``d nu / dp`` (N, r, c) along the run: RK4 of ``S' = fx S + fw`` and the correction."""
    n, c = x_pred.shape[1], dK.shape[-3]
    N = nu.shape[0]
    wc = np.zeros(0, dtype=int) if w_columns is None else np.asarray(w_columns, dtype=int)
    xc = np.zeros(0, dtype=int) if x_columns is None else np.asarray(x_columns, dtype=int)
    nodes, h_all = grid.sample_nodes, grid.h
    # the Jacobians at every stage point and sample, in one call each
    idx = np.stack([ev.start, ev.mid, ev.mid, ev.end], axis=1)
    S_ = grid.n_steps
    es = model.evaluate(ev.t[idx.ravel()], stages.reshape(-1, n), w, ev.u[idx.ravel()],
                        order=1) if S_ else None
    fx = es.fx.reshape(S_, 4, n, n) if S_ else None
    fw = es.fw[:, :, wc].reshape(S_, 4, n, wc.size) if S_ else None
    eo = model.evaluate(ev.t[nodes], x_pred, w, ev.u[nodes], order=1)
    hx, hw = eo.hx, eo.hw[:, :, wc]
    # A sample's correction and the RK4 steps of the linear variational equation
    # that follow it are affine in S: S_{k+1} = M_k S_k + V_k. M_k and V_k of all
    # samples come at once, and the sequential loop costs one product per sample.
    r = nu.shape[1]
    hwc = np.zeros((N, r, c))
    hwc[:, :, :wc.size] = hw
    G = np.eye(n) - K @ hx                                # (N, n, n): S + K dn, in S
    g = np.einsum("cnr,kr->knc" if dK.ndim == 3 else "kcnr,kr->knc", dK, nu) - K @ hwc
    # ... g is its constant part, (N, n, c)
    if N > 1:
        T, U = _sample_maps(fx, fw, h_all, nodes, c)      # (N-1, n, n), (N-1, n, c)
        M, V = T @ G[:-1], T @ g[:-1] + U
    S_all = np.empty((N, n, c))
    S = np.zeros((n, c))
    S[xc, c - xc.size + np.arange(xc.size)] = 1.0
    S_all[0] = S
    for k in range(N - 1):
        S = M[k] @ S + V[k]
        S_all[k + 1] = S
    dnu = -(hx @ S_all) - hwc
    return dnu


def _rk4_affine(fx: np.ndarray, fw: np.ndarray, h: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """The classical RK4 step of ``S' = fx S + fw`` as ``S -> T S + U``, every step at once.

    Parameters
    ----------
    fx : ndarray, shape (steps, 4, n, n)
        ``df/dx`` at the four stage points of each step.
    fw : ndarray, shape (steps, 4, n, cw)
        ``df/dw`` of the parameter columns there.
    h : ndarray, shape (steps,)
        Step lengths [s].

    Returns
    -------
    T : ndarray, shape (steps, n, n)
        The step's map of ``S`` (RK4 of ``S' = fx S`` applied to the identity).
    U : ndarray, shape (steps, n, cw)
        Its constant part (RK4 of ``S' = fx S + fw`` from ``S = 0``).
    """
    n = fx.shape[-1]
    hh = h[:, None, None]
    A0, A1, A2, A3 = (fx[:, i] for i in range(4))
    B0, B1, B2, B3 = (fw[:, i] for i in range(4))
    eye = np.eye(n)
    t1 = A0
    t2 = A1 @ (eye + 0.5 * hh * t1)
    t3 = A2 @ (eye + 0.5 * hh * t2)
    t4 = A3 @ (eye + hh * t3)
    T = eye + hh / 6.0 * (t1 + 2.0 * t2 + 2.0 * t3 + t4)
    u1 = B0
    u2 = A1 @ (0.5 * hh * u1) + B1
    u3 = A2 @ (0.5 * hh * u2) + B2
    u4 = A3 @ (hh * u3) + B3
    U = hh / 6.0 * (u1 + 2.0 * u2 + 2.0 * u3 + u4)
    return T, U


def _sample_maps(fx: np.ndarray, fw: np.ndarray, h: np.ndarray, nodes: np.ndarray, c: int
                 ) -> tuple[np.ndarray, np.ndarray]:
    """The RK4 steps of each sample interval composed: ``S -> T_k S + U_k``.

    ``fx``, ``fw``, ``h`` as in :func:`_rk4_affine`; ``nodes`` (N,) the first
    step of each sample; ``c`` the number of columns of ``S`` (the parameter
    columns first). Returns ``T`` (N-1, n, n) and ``U`` (N-1, n, c).
    """
    Ts, Us = _rk4_affine(fx, fw, h)
    n, cw, N = Ts.shape[1], Us.shape[2], nodes.size
    Up = np.zeros((Ts.shape[0], n, c))
    Up[:, :, :cw] = Us
    counts = np.diff(nodes)
    if counts.size and np.all(counts == counts[0]):
        # uniform steps per sample: compose across the samples at once
        m = int(counts[0])
        first = nodes[0]
        Tr = Ts[first:first + m * (N - 1)].reshape(N - 1, m, n, n)
        Ur = Up[first:first + m * (N - 1)].reshape(N - 1, m, n, c)
        T, U = Tr[:, 0], Ur[:, 0]
        for i in range(1, m):
            T, U = Tr[:, i] @ T, Tr[:, i] @ U + Ur[:, i]
        return T, U
    T, U = np.empty((N - 1, n, n)), np.empty((N - 1, n, c))
    for k in range(N - 1):
        Tk, Uk = np.eye(n), np.zeros((n, c))
        for j in range(nodes[k], nodes[k + 1]):
            Tk, Uk = Ts[j] @ Tk, Ts[j] @ Uk + Up[j]
        T[k], U[k] = Tk, Uk
    return T, U


def innovation_covariance(nus: list[np.ndarray], structure: str = "diagonal") -> np.ndarray:
    """The closed-form update ``R = 1/N sum nu nu'`` (FEM.md step 1), pooled over records.

    ``structure="diagonal"`` keeps its diagonal (one variance per output,
    the maximum-likelihood weighting of output error); ``"full"`` all of it.
    """
    cat = np.concatenate(nus, axis=0)
    R = cat.T @ cat / cat.shape[0]
    if structure == "diagonal":
        R = np.diag(np.diag(R))
    tiny = np.finfo(float).tiny
    R[np.diag_indices_from(R)] = np.maximum(np.diag(R), tiny)
    return R


def innovation_cost(nus: list[np.ndarray], R: np.ndarray) -> float:
    """``J = 1/2 sum_k nu_k' R^-1 nu_k + N/2 ln det R`` over all records."""
    Ri = np.linalg.inv(R)
    N = sum(v.shape[0] for v in nus)
    quad = sum(float(np.einsum("ki,ij,kj->", v, Ri, v)) for v in nus)
    return 0.5 * quad + 0.5 * N * float(np.linalg.slogdet(R)[1])
