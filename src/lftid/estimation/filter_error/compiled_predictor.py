"""The predictor-corrector's values for an explicit-loop LFT, as one compiled loop.

:func:`~.predictor.run_filter` runs the values sample by sample: for most
models on Python floats, where a numpy call on a handful of states costs more
than its arithmetic. An :class:`~lftid.LFTModel` whose loop is explicit and
made of built-in scalar elements (those with
:meth:`~lftid.models.elements.ScalarElement.scalar_form`) has the whole
loop compiled instead: the fixed-grid simulator's stage
(:func:`lftid.numerics.rk4._lft_stage`), the outputs ``y = C1 x + D11 u +
D12 q`` at each sample and the correction ``x^ = x~ + K nu``, in the order
of :func:`~.predictor._predict`, so that the numbers agree with it to
round-off. On the cubic short-period model a 60 s record's estimation took
28 s of CPU through the Python loop (most of it in that loop).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ...models.lft import LFTModel
from ...numerics import rk4 as _rk4
from ...numerics.compiled import compile_kernels, compiled_enabled
from ...numerics.grid import EvaluationPoints, Grid

__all__ = ["compiled_prediction", "lft_filter_kernel"]


def _lft_output(C1: np.ndarray, D11: np.ndarray, D12: np.ndarray, C2: np.ndarray,
                D21: np.ndarray, u: np.ndarray, codes: np.ndarray, offsets: np.ndarray,
                par: np.ndarray, e: int, x: np.ndarray, out: np.ndarray, p: np.ndarray,
                q: np.ndarray) -> None:
    """``out = C1 x + D11 u_e + D12 f(C2 x + D21 u_e)`` with scalar loops (compiled)."""
    n = x.shape[0]
    m = u.shape[1]
    _rk4.loop_values(C2, D21, u, codes, offsets, par, e, x, p, q)
    for i in range(out.shape[0]):
        acc = 0.0
        for k in range(n):
            acc += C1[i, k] * x[k]
        for k in range(m):
            acc += D11[i, k] * u[e, k]
        for r in range(q.shape[0]):
            acc += D12[i, r] * q[r]
        out[i] = acc


def _add(k: np.ndarray, forcing: np.ndarray, j: int, stage: int) -> None:
    """``k += forcing[j, stage]`` (compiled)."""
    for i in range(k.shape[0]):
        k[i] += forcing[j, stage, i]


def lft_filter_kernel(A: np.ndarray, B1: np.ndarray, B2: np.ndarray, C2: np.ndarray,
                      D21: np.ndarray, C1: np.ndarray, D11: np.ndarray, D12: np.ndarray,
                      u: np.ndarray, codes: np.ndarray, offsets: np.ndarray,
                      par: np.ndarray, x0: np.ndarray, K: np.ndarray, y: np.ndarray,
                      sample_nodes: np.ndarray, start: np.ndarray, mid: np.ndarray,
                      end: np.ndarray, h: np.ndarray, x_pred: np.ndarray, x_filt: np.ndarray,
                      y_pred: np.ndarray, nu: np.ndarray, stages: np.ndarray,
                      forcing: np.ndarray, forced: bool) -> int:
    """The predictor-corrector over one record (compiled); -1, or the sample it failed after.

    Fills ``x_pred, x_filt`` (N, n), ``y_pred, nu`` (N, r) and ``stages``
    (S, 4, n), the RK4 stage states of every step, as
    :func:`~.predictor._predict` does. ``u`` (E, m) holds the inputs at the
    evaluation points, ``sample_nodes`` (N,) each sample's node, ``K``
    (N, n, r) the gain at every sample; the element's scalar forms are ``codes``, ``offsets``,
    ``par`` as for :func:`lftid.numerics.rk4.rk4_lft_kernel`. With
    ``forced``, ``forcing`` (S, 4, n) is added to the right-hand side at each
    stage (:func:`~.predictor.run_filter`'s ``forcing``).
    """
    n = x0.shape[0]
    r = y.shape[1]
    N = y.shape[0]
    x = x0.copy()
    tmp = np.empty(n)
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    p = np.empty(C2.shape[0])
    q = np.empty(C2.shape[0])
    yk = np.empty(r)
    for k in range(N):
        sk = sample_nodes[k]
        x_pred[k] = x
        _lft_output(C1, D11, D12, C2, D21, u, codes, offsets, par, sk, x, yk, p, q)
        for i in range(r):
            y_pred[k, i] = yk[i]
            nu[k, i] = y[k, i] - yk[i]
        for i in range(n):
            acc = 0.0
            for j in range(r):
                acc += K[k, i, j] * nu[k, j]
            x[i] = x[i] + acc
        x_filt[k] = x
        if k == N - 1:
            break
        for j in range(sample_nodes[k], sample_nodes[k + 1]):
            hj = h[j]
            a = 0.5 * hj
            stages[j, 0] = x
            _rk4._lft_stage(A, B1, B2, C2, D21, u, codes, offsets, par, start[j], x, k1, p, q)
            if forced:
                _add(k1, forcing, j, 0)
            _rk4._axpy(x, a, k1, tmp)
            stages[j, 1] = tmp
            _rk4._lft_stage(A, B1, B2, C2, D21, u, codes, offsets, par, mid[j], tmp, k2, p, q)
            if forced:
                _add(k2, forcing, j, 1)
            _rk4._axpy(x, a, k2, tmp)
            stages[j, 2] = tmp
            _rk4._lft_stage(A, B1, B2, C2, D21, u, codes, offsets, par, mid[j], tmp, k3, p, q)
            if forced:
                _add(k3, forcing, j, 2)
            _rk4._axpy(x, hj, k3, tmp)
            stages[j, 3] = tmp
            _rk4._lft_stage(A, B1, B2, C2, D21, u, codes, offsets, par, end[j], tmp, k4, p, q)
            if forced:
                _add(k4, forcing, j, 3)
            if not _rk4._update(x, hj / 6.0, k1, k2, k3, k4, x, 0.0):
                return k
    return -1


_COMPILED: dict[str, Callable] = {}


def _kernel() -> Callable | None:
    """:func:`lft_filter_kernel` compiled on first use; None where numba does not load."""
    if not _COMPILED:
        if _rk4.kernels() is None:  # compiles, and rebinds, the simulator's helpers
            return None
        compiled = compile_kernels(globals(), ("_lft_output", "_add"), ("lft_filter_kernel",))
        if compiled is None:
            return None
        _COMPILED.update(compiled)
    return _COMPILED["lft_filter_kernel"]


def compiled_prediction(model: object, w: np.ndarray, x0: np.ndarray, K: np.ndarray,
                        grid: Grid, ev: EvaluationPoints, y: np.ndarray,
                        forcing: np.ndarray | None = None
                        ) -> tuple[np.ndarray, ...] | None:
    """``x_pred, x_filt, y_pred, nu, stages`` by the compiled loop; None where it does not apply.

    It applies to an :class:`~lftid.LFTModel` with an explicit loop of scalar
    elements while the compiled loops are on
    (:func:`~lftid.numerics.compiled.compiled_enabled`).

    Raises
    ------
    FloatingPointError
        The prediction became non-finite (the sample is named).
    """
    if not isinstance(model, LFTModel) or not compiled_enabled():
        return None
    loop = model.explicit_loop(w)
    if loop is None or loop.scalar_forms is None:
        return None
    kernel = _kernel()
    if kernel is None:
        return None
    forms = loop.scalar_forms
    codes = np.array([code for code, _ in forms], dtype=np.int64)
    offsets = np.cumsum([0] + [len(c) for _, c in forms]).astype(np.int64)
    par = np.array([v for _, c in forms for v in c], dtype=float)
    M = model.matrices(w)
    C1, D11, D12 = (np.ascontiguousarray(M[k], dtype=float) for k in ("C1", "D11", "D12"))
    n, N, r = x0.size, y.shape[0], y.shape[1]
    x_pred, x_filt = np.empty((N, n)), np.empty((N, n))
    y_pred, nu = np.empty((N, r)), np.empty((N, r))
    stages = np.empty((grid.n_steps, 4, n))
    idx = [np.asarray(a, dtype=np.int64) for a in (grid.sample_nodes, ev.start, ev.mid,
                                                   ev.end)]
    failed = int(kernel(loop.A, loop.B1, loop.B2, loop.C2, loop.D21, C1, D11, D12,
                        np.ascontiguousarray(ev.u, dtype=float), codes, offsets, par,
                        np.ascontiguousarray(x0, dtype=float),
                        np.ascontiguousarray(K if K.ndim == 3 else
                                             np.broadcast_to(K, (N, *K.shape)), dtype=float),
                        np.ascontiguousarray(y, dtype=float), *idx,
                        np.asarray(grid.h, dtype=float), x_pred, x_filt, y_pred, nu, stages,
                        np.zeros((0, 4, n)) if forcing is None else
                        np.ascontiguousarray(forcing, dtype=float), forcing is not None))
    if failed >= 0:
        raise FloatingPointError(f"the filter's prediction became non-finite after sample "
                                 f"{failed} (t = {float(ev.t[grid.sample_nodes[failed]]):.6g}"
                                 f" s)")
    return x_pred, x_filt, y_pred, nu, stages
