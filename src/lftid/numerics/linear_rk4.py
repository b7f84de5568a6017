"""The fused RK4 loop of the propagation: ``Y' = M(t) Y + [G(t), 0]`` (MATH.md eq. 29).

The propagation of a quasi-linearization step (:mod:`lftid.estimation.propagate`)
integrates the particular solution and the estimated columns of the
fundamental matrix, ``Y`` (n, c), through the linear model of the step on
the RK4 grid of :mod:`lftid.numerics.rk4`. Its matrix is

* ``M_e = M0 + U V_e`` for an LFT (:class:`~lftid.estimation.linearize.LowRankJacobian`):
  a constant ``M0`` (n, n) plus a rank-``R`` term, ``U`` (n, R) constant and
  ``V_e`` (R, n) at each evaluation point ``e``; or
* a dense ``M_e`` (n, n) at each point (any other model);

and the forcing ``G_e`` drives the first ``cg`` columns (the particular
solution and the parameter columns).

The hardware floor of a step is its four (n, n) @ (n, c) products (k2, k3,
k4 and the derivative at the step's end, which is the next step's k1): what
else a stage does must cost little next to one such product. So every stage
is one product and one pass over its (n, c) result:

* the low-rank term rides in the product: the stage's argument is held as
  ``X = [Y; V_e Y]`` ((n + R), c) and multiplied by ``[M0 U]`` (n, n + R), a
  product only ``R/n`` longer than ``M0 Y`` instead of two more products;
* that product is a register-blocked loop (:func:`_rows_product`), not a
  BLAS call (for one column of the low-rank form BLAS is as fast): at these
  sizes BLAS's fixed cost and packing are most of the work. A dense
  ``M_e`` is taken as it is, row by row, so that the linearisation's
  (E, n, n) array needs no transposed copy;
* the pass adds the forcing, keeps what the step's update needs, forms the
  next stage's argument ``Y + a k`` and, row by row as it goes, the next
  point's ``V_e' X``; the update pass stores the new node (flushing
  entries below :data:`FLUSH_BELOW`), the pass of the end derivative the
  Hermite midpoint (:func:`~lftid.numerics.grid.hermite_midpoints`) and the
  next step's first argument.

The forcing is given transposed, ``G`` (E, cg, n), the layout in which the
linearisation builds it (one BLAS product per block, no strided copy).
:func:`rk4_linear_kernel` runs compiled (numba) through
:func:`lftid.numerics.rk4.kernels`; its source runs as Python in the tests.
"""

from __future__ import annotations

import numpy as np

__all__ = ["FLUSH_BELOW", "rk4_linear_kernel"]

#: The propagation sets node entries below this to zero: far below any column's
#: scale (round-off is 1e-16 of it), far above the subnormals, which cost the FPU
#: ~100x per operation (a fast-decaying mode's column sinks into them).
FLUSH_BELOW = 1e-250


def _product(dense: np.ndarray, MU: np.ndarray, A: np.ndarray, e: int, X: np.ndarray,
             out: np.ndarray) -> None:
    """``out = X M_e^T``: by the rows of ``dense[e] = M_e`` (dense) or of ``A = MU^T``
    (low rank)."""
    if dense.shape[0] > 0:
        _rows_product(dense[e], X, out)
    elif X.shape[0] >= 2:
        _rows_product(A, X, out)
    else:  # one column: BLAS's matrix-vector product is as fast
        np.dot(X, MU, out)


def _rows_product(A: np.ndarray, X: np.ndarray, out: np.ndarray) -> None:
    """``out[k, i] = A[i] . X[k]`` in register blocks of 4 rows of ``X`` by 2 rows of ``A``.

    At a step's sizes (``c`` of 2 to 12 columns, ``n`` of 20 to 200 states)
    a BLAS call was 1.2-4x slower than this loop, at 40 columns about as
    fast (``benchmarks/bench_step.py --products`` measures both): its fixed cost and its
    packing are most of a product this small. Each block keeps its eight
    sums in registers and reads every element of ``A`` once per four rows
    of ``X``; the sums over ``j`` are vectorized (reassociation allowed,
    :data:`FASTMATH`).
    """
    c, N = out.shape
    K = A.shape[1]
    k = 0
    while k + 4 <= c:
        i = 0
        while i + 2 <= N:
            a0 = a1 = a2 = a3 = b0 = b1 = b2 = b3 = 0.0
            for j in range(K):
                m, p = A[i, j], A[i + 1, j]
                x0, x1, x2, x3 = X[k, j], X[k + 1, j], X[k + 2, j], X[k + 3, j]
                a0 += m * x0
                a1 += m * x1
                a2 += m * x2
                a3 += m * x3
                b0 += p * x0
                b1 += p * x1
                b2 += p * x2
                b3 += p * x3
            out[k, i], out[k + 1, i], out[k + 2, i], out[k + 3, i] = a0, a1, a2, a3
            out[k, i + 1], out[k + 1, i + 1], out[k + 2, i + 1], out[k + 3, i + 1] = (
                b0, b1, b2, b3)
            i += 2
        if i < N:
            a0 = a1 = a2 = a3 = 0.0
            for j in range(K):
                m = A[i, j]
                a0 += m * X[k, j]
                a1 += m * X[k + 1, j]
                a2 += m * X[k + 2, j]
                a3 += m * X[k + 3, j]
            out[k, i], out[k + 1, i], out[k + 2, i], out[k + 3, i] = a0, a1, a2, a3
        k += 4
    while k + 2 <= c:
        i = 0
        while i + 2 <= N:
            a0 = a1 = b0 = b1 = 0.0
            for j in range(K):
                m, p, x0, x1 = A[i, j], A[i + 1, j], X[k, j], X[k + 1, j]
                a0 += m * x0
                a1 += m * x1
                b0 += p * x0
                b1 += p * x1
            out[k, i], out[k + 1, i], out[k, i + 1], out[k + 1, i + 1] = a0, a1, b0, b1
            i += 2
        if i < N:
            a0 = a1 = 0.0
            for j in range(K):
                m = A[i, j]
                a0 += m * X[k, j]
                a1 += m * X[k + 1, j]
            out[k, i], out[k + 1, i] = a0, a1
        k += 2
    if k < c:
        for i in range(N):
            a0 = 0.0
            for j in range(K):
                a0 += A[i, j] * X[k, j]
            out[k, i] = a0


def _low(V: np.ndarray, e: int, X: np.ndarray) -> None:
    """``X[k, n + r] = V_e[r] . X[k, :n]`` for every row: the low-rank coordinates at ``e``.

    Compiled with reassociation allowed (:data:`FASTMATH`): a sum in strict
    order is a chain of dependent multiply-adds, twice as slow.
    """
    R, n = V.shape[1], V.shape[2]
    for k in range(X.shape[0]):
        for r in range(R):
            acc = 0.0
            for i in range(n):
                acc += V[e, r, i] * X[k, i]
            X[k, n + r] = acc


#: numba's fastmath flags of the helpers that reduce: reassociation and
#: contraction only (no assumption about infinities or NaN, which must propagate).
FASTMATH = {"_low": {"reassoc", "contract"}, "_rows_product": {"reassoc", "contract"}}


def _stage(out: np.ndarray, G: np.ndarray, e: int, K: np.ndarray, Y: np.ndarray, a: float,
           X: np.ndarray, V: np.ndarray, e_next: int) -> None:
    """``K = out + [G_e; 0]``; the next argument ``X`` from ``Y + a K`` at point ``e_next``."""
    c, n = K.shape
    cg = G.shape[1]
    for k in range(c):
        if k < cg:
            for i in range(n):
                v = out[k, i] + G[e, k, i]
                K[k, i] = v
                X[k, i] = Y[k, i] + a * v
        else:
            for i in range(n):
                v = out[k, i]
                K[k, i] = v
                X[k, i] = Y[k, i] + a * v
    _low(V, e_next, X)


def _stage3(out: np.ndarray, G: np.ndarray, e: int, s23: np.ndarray, Y: np.ndarray,
            a: float, X: np.ndarray, V: np.ndarray, e_next: int) -> None:
    """``k3 = out + [G_e; 0]``, ``s23 = k2 + k3`` (``s23`` holds k2); ``X`` from ``Y + a k3``."""
    c, n = s23.shape
    cg = G.shape[1]
    for k in range(c):
        if k < cg:
            for i in range(n):
                v = out[k, i] + G[e, k, i]
                s23[k, i] = s23[k, i] + v
                X[k, i] = Y[k, i] + a * v
        else:
            for i in range(n):
                v = out[k, i]
                s23[k, i] = s23[k, i] + v
                X[k, i] = Y[k, i] + a * v
    _low(V, e_next, X)


def _update(out: np.ndarray, G: np.ndarray, e: int, Y: np.ndarray, b: float, k1: np.ndarray,
            s23: np.ndarray, Yn: np.ndarray, X: np.ndarray, V: np.ndarray,
            e_next: int) -> None:
    """``Yn = Y + b (k1 + 2 (k2 + k3) + k4)``, ``k4 = out + [G_e; 0]``, flushed; ``X``
    from ``Yn``."""
    c, n = Y.shape
    cg = G.shape[1]
    for k in range(c):
        if k < cg:
            for i in range(n):
                v = Y[k, i] + b * (k1[k, i] + 2.0 * s23[k, i] + (out[k, i] + G[e, k, i]))
                v = v if abs(v) >= FLUSH_BELOW else 0.0
                Yn[k, i] = v
                X[k, i] = v
        else:
            for i in range(n):
                v = Y[k, i] + b * (k1[k, i] + 2.0 * s23[k, i] + out[k, i])
                v = v if abs(v) >= FLUSH_BELOW else 0.0
                Yn[k, i] = v
                X[k, i] = v
    _low(V, e_next, X)


def _end(out: np.ndarray, G: np.ndarray, e: int, Y: np.ndarray, Yn: np.ndarray, hb: float,
         k1: np.ndarray, mid: np.ndarray, a: float, X: np.ndarray, V: np.ndarray,
         e_next: int, continuous: bool) -> None:
    """The derivative ``d = out + [G_e; 0]`` at the step's end: the Hermite midpoint
    ``(Y + Yn)/2 + hb (k1 - d)``. Where the input is continuous at the node ``d`` is the
    next step's k1 and ``X`` is formed from ``Yn + a d``."""
    c, n = Y.shape
    cg = G.shape[1]
    for k in range(cg):
        for i in range(n):
            out[k, i] += G[e, k, i]
    if not continuous:
        for k in range(c):
            for i in range(n):
                mid[k, i] = 0.5 * (Y[k, i] + Yn[k, i]) + hb * (k1[k, i] - out[k, i])
        return
    for k in range(c):
        for i in range(n):
            d = out[k, i]
            mid[k, i] = 0.5 * (Y[k, i] + Yn[k, i]) + hb * (k1[k, i] - d)
            k1[k, i] = d
            X[k, i] = Yn[k, i] + a * d
    _low(V, e_next, X)


def _argument(Y: np.ndarray, X: np.ndarray, V: np.ndarray, e: int) -> None:
    """``X = [Y, Y V_e^T]``."""
    c, n = Y.shape
    for k in range(c):
        for i in range(n):
            X[k, i] = Y[k, i]
    _low(V, e, X)


def rk4_linear_kernel(dense: np.ndarray, MU: np.ndarray, V: np.ndarray, G: np.ndarray,
                      Y0: np.ndarray, start: np.ndarray, mid: np.ndarray, end: np.ndarray,
                      h: np.ndarray, nodes: np.ndarray, mids: np.ndarray) -> None:
    """RK4 for ``Y' = M_e Y + [G_e, 0]``: nodes and Hermite midpoints in one pass (compiled).

    Every array holds the columns of ``Y`` as rows (``Y^T``, (c, n)): a
    column is one contiguous row of ``n`` entries, along which the passes
    run. The stage argument ``X`` (c, n + R) carries each row's low-rank
    coordinates ``V_e y`` in its last ``R`` entries.

    Parameters
    ----------
    dense : ndarray, shape (E, n, n) or (0, n, n)
        ``M_e`` at every evaluation point; empty for the low-rank form.
    MU : ndarray, shape (n + R, n)
        ``[M0 U]^T`` of the low-rank form ``M_e = M0 + U V_e`` (ignored when
        ``dense`` is given).
    V : ndarray, shape (E, R, n)
        ``V_e`` (R = 0 for a dense ``M``).
    G : ndarray, shape (E, cg, n)
        ``G_e^T``: ``G[e, k]`` forces column ``k``.
    Y0 : ndarray, shape (c, n)
        ``Y^T`` at node 0.
    start, mid, end : ndarray of int, shape (S,)
        Evaluation points of each step (:class:`~lftid.numerics.grid.EvaluationPoints`).
    h : ndarray, shape (S,)
        Step sizes [s].
    nodes : ndarray, shape (S + 1, c, n)
        Receives ``Y^T`` at the nodes.
    mids : ndarray, shape (S, c, n)
        Receives the cubic Hermite midpoints of every step, transposed alike.
    """
    S = h.shape[0]
    c, n = Y0.shape
    X = np.zeros((c, n + V.shape[1]))  # the stage argument [Y, Y V_e^T]
    A = np.ascontiguousarray(MU.T)  # [M0 U]: the rows of the product's dot products
    out = np.empty((c, n))
    k1 = np.empty((c, n))
    s23 = np.empty((c, n))  # k2, then k2 + k3
    nodes[0] = Y0
    # k1 of the first step; later ones are the previous step's end derivative
    _argument(nodes[0], X, V, start[0])
    _product(dense, MU, A, start[0], X, out)
    _stage(out, G, start[0], k1, nodes[0], 0.5 * h[0], X, V, mid[0])
    for j in range(S):
        hj = h[j]
        Y, Yn = nodes[j], nodes[j + 1]
        _product(dense, MU, A, mid[j], X, out)
        _stage(out, G, mid[j], s23, Y, 0.5 * hj, X, V, mid[j])
        _product(dense, MU, A, mid[j], X, out)
        _stage3(out, G, mid[j], s23, Y, hj, X, V, end[j])
        _product(dense, MU, A, end[j], X, out)
        _update(out, G, end[j], Y, hj / 6.0, k1, s23, Yn, X, V, end[j])
        _product(dense, MU, A, end[j], X, out)
        last = j + 1 == S
        continuous = not last and end[j] == start[j + 1]
        a_next = 0.0 if last else 0.5 * h[j + 1]
        e_next = 0 if last else mid[j + 1]
        _end(out, G, end[j], Y, Yn, hj / 8.0, k1, mids[j], a_next, X, V, e_next, continuous)
        if not last and not continuous:
            # a jump of the input at the node: k1 at its right limit
            _argument(Yn, X, V, start[j + 1])
            _product(dense, MU, A, start[j + 1], X, out)
            _stage(out, G, start[j + 1], k1, Yn, a_next, X, V, e_next)
