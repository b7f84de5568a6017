"""One Runge-Kutta stepping contract for the simulator and the propagation.

The classical fourth-order Runge-Kutta method on the grid of
:mod:`lftid.numerics.grid`. Step ``j`` goes from node ``j`` to node
``j + 1`` with the step ``h_j``; its stages are evaluated at the step's
evaluation points ``start[j]``, ``mid[j]``, ``mid[j]``, ``end[j]``
(:class:`~lftid.numerics.grid.EvaluationPoints`)::

    k1 = f(start, x)
    k2 = f(mid, x + h/2 k1)
    k3 = f(mid, x + h/2 k2)
    k4 = f(end, x + h k3)
    x_{j+1} = x + h/6 (k1 + 2 (k2 + k3) + k4)

A *stage function* ``f(e, x)`` is the derivative at evaluation point ``e``
(an index into ``EvaluationPoints.t``). Every loop fills ``x_nodes[1:]`` up
to the first non-finite state and returns the index of the step that
produced it, or -1.

Two variants of the one scheme:

* :func:`rk4_fixed`, the loop in Python over any stage function, for a
  state held as a numpy array of any shape (:data:`ARRAYS`) or as a list of
  Python floats (:data:`FLOATS`, several times cheaper per call than numpy
  on a handful of states);
* two compiled loops (numba), for the right-hand sides worth compiling:
  :func:`rk4_lft_kernel`, an LFT with an explicit loop of built-in scalar
  elements (its stage updates :func:`_axpy` and :func:`_update`), and
  :func:`~lftid.numerics.linear_rk4.rk4_linear_kernel`, the linear
  time-varying system ``Y' = M(t) Y + [G(t), 0]`` of the propagation with
  its Hermite midpoints, its stage work fused into one pass per stage
  (:mod:`lftid.numerics.linear_rk4`). A compiled loop cannot call a Python
  stage function, so each inlines its own. :func:`kernels` compiles them on
  first use, where :func:`~lftid.numerics.compiled.compiled_enabled` says so.

Both variants give the same numbers to round-off.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..models import elements as _elements
from ..models.elements import SCALAR_HELPERS, scalar_value
from . import linear_rk4 as _linear
from .compiled import compile_kernels
from .linear_rk4 import FLUSH_BELOW, rk4_linear_kernel

__all__ = ["ARRAYS", "FLOATS", "FLUSH_BELOW", "StateAlgebra", "kernels", "loop_values",
           "rk4_fixed", "rk4_lft_kernel", "rk4_linear_kernel"]

#: The compiled helpers of the propagation's fused loop, in the order they call each other.
_LINEAR_HELPERS = ("_product", "_rows_product", "_low", "_stage", "_stage3", "_update", "_end",
                   "_argument")


# -- the loop in Python -------------------------------------------------------------------


@dataclass(frozen=True)
class StateAlgebra:
    """The three operations :func:`rk4_fixed` needs on a state.

    Attributes
    ----------
    axpy : callable
        ``axpy(x, a, k) = x + a k``.
    update : callable
        ``update(x, b, k1, k2, k3, k4) = x + b (k1 + 2 (k2 + k3) + k4)``.
    finite : callable
        Whether every entry of a state is finite.
    """

    axpy: Callable[[Any, float, Any], Any]
    update: Callable[[Any, float, Any, Any, Any, Any], Any]
    finite: Callable[[Any], bool]


#: States as numpy arrays, of any shape.
ARRAYS = StateAlgebra(
    axpy=lambda x, a, k: x + a * k,
    update=lambda x, b, k1, k2, k3, k4: x + b * (k1 + 2.0 * (k2 + k3) + k4),
    finite=lambda x: bool(np.all(np.isfinite(x))),
)

#: States as lists of Python floats.
FLOATS = StateAlgebra(
    axpy=lambda x, a, k: [xi + a * ki for xi, ki in zip(x, k, strict=True)],
    update=lambda x, b, k1, k2, k3, k4: [
        xi + b * (q1 + 2.0 * (q2 + q3) + q4)
        for xi, q1, q2, q3, q4 in zip(x, k1, k2, k3, k4, strict=True)],
    finite=lambda x: all(math.isfinite(v) for v in x),
)


def rk4_fixed(stage: Callable[[int, Any], Any], x0: Any, start: Sequence[int],
              mid: Sequence[int], end: Sequence[int], h: Sequence[float],
              x_nodes: np.ndarray, *, algebra: StateAlgebra = ARRAYS,
              k_start: np.ndarray | None = None, check_finite: bool = True) -> int:
    """Classical RK4 over the steps of a grid, one stage function call per stage.

    Parameters
    ----------
    stage : callable
        ``stage(e, x)``: the derivative at evaluation point ``e``, a state
        like ``x``.
    x0 : state
        Initial state at node 0.
    start, mid, end : sequence of int, length S
        Evaluation points of each step.
    h : sequence of float, length S
        Step sizes [s].
    x_nodes : ndarray, shape (S + 1, ...)
        Receives the states at nodes 1..S (``x_nodes[j + 1] = x``).
    algebra : StateAlgebra
        :data:`ARRAYS` or :data:`FLOATS`, the kind of ``x0``.
    k_start : ndarray, shape (S, ...), optional
        Receives ``k1`` of every step, the derivative at its start.
    check_finite : bool
        Stop at the first non-finite state.

    Returns
    -------
    int
        The step that produced a non-finite state, or -1.
    """
    axpy, update, finite = algebra.axpy, algebra.update, algebra.finite
    x = x0
    for j in range(len(h)):
        hj = h[j]
        a = 0.5 * hj
        k1 = stage(start[j], x)
        k2 = stage(mid[j], axpy(x, a, k1))
        k3 = stage(mid[j], axpy(x, a, k2))
        k4 = stage(end[j], axpy(x, hj, k3))
        x = update(x, hj / 6.0, k1, k2, k3, k4)
        if check_finite and not finite(x):
            return j
        x_nodes[j + 1] = x
        if k_start is not None:
            k_start[j] = k1
    return -1


# -- the compiled loops (numba); the same source runs as Python in the tests ---------------


def _axpy(x: np.ndarray, a: float, k: np.ndarray, out: np.ndarray) -> None:
    """``out = x + a k`` for C-contiguous arrays of one shape."""
    xf, kf, of = x.reshape(-1), k.reshape(-1), out.reshape(-1)
    for i in range(xf.shape[0]):
        of[i] = xf[i] + a * kf[i]


def _update(x: np.ndarray, b: float, k1: np.ndarray, k2: np.ndarray, k3: np.ndarray,
            k4: np.ndarray, out: np.ndarray, flush: float) -> bool:
    """``out = x + b (k1 + 2 (k2 + k3) + k4)``; whether every entry is finite.

    With ``flush > 0`` an entry of magnitude below ``flush`` becomes 0: a
    column of a fast-decaying mode would otherwise sink into subnormal
    numbers, which cost the FPU ~100x per operation.
    """
    xf, of = x.reshape(-1), out.reshape(-1)
    f1, f2, f3, f4 = k1.reshape(-1), k2.reshape(-1), k3.reshape(-1), k4.reshape(-1)
    finite = True
    for i in range(xf.shape[0]):
        v = xf[i] + b * (f1[i] + 2.0 * (f2[i] + f3[i]) + f4[i])
        if flush > 0.0:
            v = v if abs(v) >= flush else 0.0
        of[i] = v
        if not math.isfinite(v):
            finite = False
    return finite


#: Largest state dimension whose ``A x`` the compiled simulation writes as a loop.
SMALL_MATVEC = 12


def loop_values(C2: np.ndarray, D21: np.ndarray, u: np.ndarray, codes: np.ndarray,
                offsets: np.ndarray, par: np.ndarray, e: int, x: np.ndarray, p: np.ndarray,
                q: np.ndarray) -> None:
    """The loop's ``p = C2 x + D21 u_e`` and ``q_r = scalar_value(codes[r], p_r, ...)``.

    Compiled; shared by the simulator's stage and the filter error method's
    outputs (:mod:`lftid.estimation.filter_error.compiled_predictor`).
    """
    n = x.shape[0]
    m = u.shape[1]
    for r in range(p.shape[0]):
        acc = 0.0
        for k in range(n):
            acc += C2[r, k] * x[k]
        du = 0.0
        for k in range(m):
            du += D21[r, k] * u[e, k]
        p[r] = acc + du
        q[r] = scalar_value(codes[r], p[r], par[offsets[r]:offsets[r + 1]])


def _lft_stage(A: np.ndarray, B1: np.ndarray, B2: np.ndarray, C2: np.ndarray, D21: np.ndarray,
               u: np.ndarray, codes: np.ndarray, offsets: np.ndarray, par: np.ndarray, e: int,
               x: np.ndarray, out: np.ndarray, p: np.ndarray, q: np.ndarray) -> None:
    """``out = A x + B1 u_e + B2 f(C2 x + D21 u_e)`` with scalar loops (compiled)."""
    n = x.shape[0]
    m = u.shape[1]
    if n > SMALL_MATVEC:
        np.dot(A, x, out)  # BLAS: a strict-order scalar loop is several times slower
    else:  # ... but a BLAS call's fixed cost is most of a small model's product
        for i in range(n):
            acc = 0.0
            for k in range(n):
                acc += A[i, k] * x[k]
            out[i] = acc
    for i in range(n):
        acc = 0.0
        for k in range(m):
            acc += B1[i, k] * u[e, k]
        out[i] += acc
    loop_values(C2, D21, u, codes, offsets, par, e, x, p, q)
    for i in range(n):
        for r in range(q.shape[0]):
            out[i] += B2[i, r] * q[r]


def rk4_lft_kernel(A: np.ndarray, B1: np.ndarray, B2: np.ndarray, C2: np.ndarray,
                   D21: np.ndarray, u: np.ndarray, codes: np.ndarray, offsets: np.ndarray,
                   par: np.ndarray, x0: np.ndarray, start: np.ndarray, mid: np.ndarray,
                   end: np.ndarray, h: np.ndarray, x_nodes: np.ndarray) -> int:
    """RK4 of an explicit-loop LFT with scalar elements (compiled); see :func:`rk4_fixed`.

    ``x' = A x + B1 u_e + B2 q``, ``q_r = scalar_value(codes[r], p_r,
    par[offsets[r]:offsets[r + 1]])``, ``p = C2 x + D21 u_e``, with ``u``
    (E, m) the inputs at the evaluation points.
    """
    n = x0.shape[0]
    m = C2.shape[0]
    x = x0.copy()
    tmp = np.empty(n)
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    p = np.empty(m)
    q = np.empty(m)
    for j in range(h.shape[0]):
        hj = h[j]
        a = 0.5 * hj
        _lft_stage(A, B1, B2, C2, D21, u, codes, offsets, par, start[j], x, k1, p, q)
        _axpy(x, a, k1, tmp)
        _lft_stage(A, B1, B2, C2, D21, u, codes, offsets, par, mid[j], tmp, k2, p, q)
        _axpy(x, a, k2, tmp)
        _lft_stage(A, B1, B2, C2, D21, u, codes, offsets, par, mid[j], tmp, k3, p, q)
        _axpy(x, hj, k3, tmp)
        _lft_stage(A, B1, B2, C2, D21, u, codes, offsets, par, end[j], tmp, k4, p, q)
        if not _update(x, hj / 6.0, k1, k2, k3, k4, x, 0.0):
            return j
        x_nodes[j + 1] = x
    return -1


_COMPILED: dict[str, Callable] = {}


def kernels() -> dict[str, Callable] | None:
    """The compiled loops by name (``"rk4_lft_kernel"``, ``"rk4_linear_kernel"``).

    Compiled on first use (numba's disk cache keeps them across
    processes); None where numba does not load.
    """
    global scalar_value
    if not _COMPILED:
        if compile_kernels(vars(_elements), SCALAR_HELPERS, ()) is None:
            return None
        scalar_value = _elements.scalar_value  # the compiled dispatcher
        compiled = compile_kernels(globals(), ("_axpy", "_update", "loop_values", "_lft_stage"),
                                   ("rk4_lft_kernel",))
        linear = compile_kernels(vars(_linear), _LINEAR_HELPERS, ("rk4_linear_kernel",),
                                 fastmath=_linear.FASTMATH)
        if compiled is None or linear is None:
            return None
        _COMPILED.update(compiled)
        _COMPILED.update(linear)
    return _COMPILED
