"""Propagation of the linear model: the needed fundamental-matrix columns and
the particular solution (eq. 29).

The linear model of a step (see :mod:`.linearize`) is solved in increments
about the current initial conditions: with ``z0 = z0_k + S delta`` (``S``
selects the estimated components),

    x(t) = Y_p(t) + Y(t) delta,

where ``Y_p`` is the linear model's trajectory from ``z0_k`` (the particular
solution, ``psi`` of eq. 29 shifted by the fixed part of ``Phi z0``) and the
columns of ``Y`` are the state rows of ``Phi S``. Only the estimated columns
are propagated, and the parameter rows of ``Phi`` are never stored: they
are constant (``w' = 0``), so a parameter column enters as a forcing term
``Mw e_l``.

Both are integrated together by the classical Runge-Kutta method on the
grid of :mod:`lftid.numerics.grid`, the stepping contract of
:mod:`lftid.numerics.rk4` that the fixed-step simulator uses too.

The loop over the steps is sequential. It runs compiled by numba when that
is installed (:func:`lftid.numerics.compiled.use_compiled`,
:func:`~lftid.numerics.rk4.rk4_linear_kernel`): one product of the
(n, n) state matrix with the (n, 1 + c) columns per stage, and the Hermite
midpoints formed in the same pass from the stage derivatives the step
already has. For an LFT the low-rank part of ``Mx``
(:class:`~.linearize.LowRankJacobian`) rides in that product, a
register-blocked loop; a dense ``Mx`` is multiplied by BLAS. A small model (``n + R <= 12``,
:data:`SMALL_LOOPS`) has its products written as loops instead
(:func:`~lftid.numerics.linear_rk4_batch.rk4_linear_small_kernel` with one
start), where a BLAS call's fixed cost would be most of the work. Without numba the Python loop
(:func:`~lftid.numerics.rk4.rk4_fixed`) does the same, the low-rank part
kept as two thin products and the derivatives at the step ends of the
Hermite midpoints formed a chunk of steps at a time, so that memory stays
linear in the number of samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..numerics.compiled import compiled_enabled
from ..numerics.grid import EvaluationPoints, Grid, hermite_midpoints
from ..numerics.linear_rk4_batch import SMALL, batch_kernel, sized_small_kernel
from ..numerics.rk4 import kernels, rk4_fixed
from .linearize import LinearModel, LowRankJacobian

__all__ = ["SMALL_LOOPS", "Propagation", "forcing", "propagate"]

#: Whether a small model (``n + R <= SMALL`` of :mod:`~lftid.numerics.linear_rk4_batch`)
#: is propagated by the kernel that writes its products as loops
#: (:func:`~lftid.numerics.linear_rk4_batch.rk4_linear_small_kernel`, one start):
#: a BLAS call's fixed cost is most of a 2-state model's product. The same numbers
#: to round-off; ``False`` keeps the BLAS kernel (the benchmarks' baseline).
SMALL_LOOPS = True

#: Steps whose derivatives at the step ends the numpy loop forms at once (an
#: (n, n) matrix per step for a dense ``Mx``: a few MB for n = 38).
_CHUNK = 512


@dataclass(frozen=True)
class Propagation:
    """Solution of a step's linear model on one record.

    Attributes
    ----------
    nodes : ndarray, shape (S + 1, n, 1 + c)
        Column 0: the particular solution ``Y_p``; columns 1..c: ``Y``, the
        estimated columns of the fundamental matrix, at the nodes.
    mids : ndarray, shape (S, n, 1 + c)
        The same at the step midpoints.
    """

    nodes: np.ndarray
    mids: np.ndarray

    def states(self, ev: EvaluationPoints, delta: np.ndarray) -> np.ndarray:
        """The new trajectory ``Y_p + Y delta`` at the evaluation points, (E, n)."""
        coef = np.concatenate([[1.0], delta])
        return ev.states(_columns_times(self.nodes, coef), _columns_times(self.mids, coef))


def _columns_times(Y: np.ndarray, coef: np.ndarray) -> np.ndarray:
    """``Y @ coef`` for ``Y`` (S, n, c): one BLAS product where ``Y`` is contiguous (a
    stacked ``matmul`` by a vector is 2.5x slower on a long record)."""
    if Y.flags.c_contiguous:
        return (Y.reshape(-1, Y.shape[2]) @ coef).reshape(Y.shape[:2])
    return Y @ coef


def propagate(lin: LinearModel, ev: EvaluationPoints, grid: Grid, x_ref: np.ndarray,
              x0_ref: np.ndarray, w_columns: np.ndarray, x_columns: np.ndarray,
              initial: np.ndarray | None = None, sized: bool = False,
              out: tuple[np.ndarray, np.ndarray] | None = None) -> Propagation:
    """Integrate the particular solution and the estimated columns.

    Parameters
    ----------
    lin : LinearModel
        Coefficients at the evaluation points of ``ev``.
    ev, grid : EvaluationPoints, Grid
    x_ref : ndarray, shape (E, n)
        The iterate's states ``x_k`` at the evaluation points.
    x0_ref : ndarray, shape (n,)
        The iterate's initial state ``x_k(t0)``.
    w_columns : ndarray of int
        Indices of the estimated parameters (columns of ``Mw``).
    x_columns : ndarray of int
        Indices of the estimated initial states.
    initial : ndarray, shape (n, 1 + c), optional
        The columns at the grid's first node, where the grid is one chunk of
        a longer one (the previous chunk's last node); default
        ``[x0_ref, I[:, x_columns]]`` with zero parameter columns.
    sized : bool
        A small model's loops compiled for its sizes
        (:func:`~lftid.numerics.linear_rk4_batch.sized_small_kernel`): the
        same numbers, faster, after a compilation of seconds the first time;
        for long records (:data:`lftid.estimation.sensitivity.SIZED_FROM`).
    out : (ndarray, ndarray), shapes (S + 1, 1 + c, n) and (S, 1 + c, n), optional
        Where to write the nodes and midpoints, in the kernel's layout (the
        columns as rows; C-contiguous): a chunk's slices of a long record's
        arrays, which then need no copy.

    Returns
    -------
    Propagation
    """
    Mx = lin.Mx
    n = lin.f0.shape[1]
    w_columns = np.asarray(w_columns, dtype=np.int64)
    x_columns = np.asarray(x_columns, dtype=np.int64)
    cw, cx = w_columns.size, x_columns.size
    c = 1 + cw + cx
    # The columns are held as rows, Y^T (c, n): the compiled loop's layout,
    # in which each column is contiguous; `Propagation` shows them as (n, c).
    if initial is None:
        Y0 = np.zeros((c, n))
        Y0[0] = x0_ref
        Y0[1 + cw + np.arange(cx), x_columns] = 1.0
    else:
        Y0 = np.array(np.asarray(initial, dtype=float).T, order="C")
    G = forcing(lin, x_ref, w_columns)
    S = grid.n_steps
    if out is None:
        nodes, mids = np.empty((S + 1, c, n)), np.empty((S, c, n))
    else:
        nodes, mids = out
        if nodes.shape != (S + 1, c, n) or mids.shape != (S, c, n) or not (
                nodes.flags.c_contiguous and mids.flags.c_contiguous):
            raise ValueError(f"`out` must be C-contiguous arrays of shapes {(S + 1, c, n)} "
                             f"and {(S, c, n)}, got {nodes.shape} and {mids.shape}.")
    h = grid.h
    start, mid, end = (np.asarray(a, dtype=np.int64) for a in (ev.start, ev.mid, ev.end))
    compiled = kernels() if compiled_enabled() else None
    if compiled is not None:
        if isinstance(Mx, LowRankJacobian):
            dense = np.zeros((0, n, n))
            MU = np.concatenate([Mx.const, Mx.left], axis=1).T.copy()
            V = np.ascontiguousarray(Mx.right)
        else:
            dense = np.ascontiguousarray(Mx)  # M_e, (E, n, n): the kernels' layout
            MU, V = np.zeros((n, n)), np.zeros((0, 0, n))
        small = None
        if SMALL_LOOPS and n + V.shape[1] <= SMALL:
            small = sized_small_kernel(c, n, G.shape[1], V.shape[1], dense.shape[0] == 0) \
                if sized else batch_kernel("small")
        if small is not None:  # the batch kernel with a batch of one start
            small(dense[None], MU[None], V[None], G[None], Y0[None], start, mid, end, h,
                  nodes[None], mids[None])
        else:
            compiled["rk4_linear_kernel"](dense, MU, V, G, Y0, start, mid, end, h, nodes,
                                          mids)
    else:
        _propagate_numpy(Mx, G, Y0.T, start, mid, end, h, nodes.transpose(0, 2, 1),
                         mids.transpose(0, 2, 1))
    return Propagation(nodes.transpose(0, 2, 1), mids.transpose(0, 2, 1))


def forcing(lin: LinearModel, x_ref: np.ndarray, w_columns: np.ndarray) -> np.ndarray:
    """The forcing of the forced columns, transposed: ``G`` (E, 1 + cw, n).

    The particular solution obeys ``Y_p' = Mx Y_p + (phi(z_k) - Mx x_k)``, a
    parameter column ``Y_l' = Mx Y_l + Mw e_l`` (eq. 29 in increments).
    ``G[e, k]`` is the forcing of column ``k`` at point ``e``: the layout in
    which the linearisation builds ``Mw`` (:func:`~.linearize.linearize`),
    so that each row is one contiguous copy.
    """
    Mx = lin.Mx
    E, n = lin.f0.shape
    if lin.forcing is not None:
        nw = lin.forcing.shape[1] - 1
        if np.array_equal(w_columns, np.arange(nw)):
            return lin.forcing
        return lin.forcing[:, np.concatenate([[0], 1 + w_columns])]
    G = np.empty((E, 1 + w_columns.size, n))
    if isinstance(Mx, LowRankJacobian):
        G[:, 0] = lin.f0 - Mx.matvec(x_ref)
    else:
        G[:, 0] = lin.f0 - np.einsum("eij,ej->ei", Mx, x_ref)
    G[:, 1:] = lin.Mw.transpose(0, 2, 1)[:, w_columns]
    return G


def _propagate_numpy(Mx: np.ndarray | LowRankJacobian, G: np.ndarray, Y0: np.ndarray,
                     start: np.ndarray, mid: np.ndarray, end: np.ndarray, h: np.ndarray,
                     nodes: np.ndarray, mids: np.ndarray) -> None:
    """RK4 for ``Y' = M(t) Y + [G(t), 0]`` as a Python loop, into ``nodes`` and ``mids``.

    ``G`` is transposed, (E, cg, n). A chunk of steps at a time: the dense
    matrices and the forcing at the chunk's start, mid and end points are
    gathered at once (a numpy call per stage costs more), into ``Mc``, ``Gc``
    indexed by the chunk's own points.
    """
    cg = G.shape[1]
    S = h.size
    Y = Y0.copy()
    nodes[0] = Y
    for j0 in range(0, S, _CHUNK):
        j1 = min(j0 + _CHUNK, S)
        k = j1 - j0
        points = np.concatenate([start[j0:j1], mid[j0:j1], end[j0:j1]])
        Mc, Gc = Mx[points], G[points].transpose(0, 2, 1)

        def stage(e: int, Yc: np.ndarray, Mc: np.ndarray = Mc, Gc: np.ndarray = Gc
                  ) -> np.ndarray:
            out = Mc[e] @ Yc
            out[:, :cg] += Gc[e]
            return out

        local = np.arange(k)
        # k1 of every step, the derivative at its start, is kept in `mids`
        # until the Hermite midpoints replace it.
        rk4_fixed(stage, Y, local, k + local, 2 * k + local, h[j0:j1], nodes[j0:j1 + 1],
                  k_start=mids[j0:j1], check_finite=False)
        Y = nodes[j1]
        d_end = np.matmul(Mc[2 * k:], nodes[j0 + 1:j1 + 1])
        d_end[:, :, :cg] += Gc[2 * k:]
        mids[j0:j1] = hermite_midpoints(nodes[j0:j1 + 1], mids[j0:j1], d_end, h[j0:j1])
