"""One step's sensitivities for many starts at once (MATH.md section 5, eqs. 29-30).

The batched counterpart of :func:`~.sensitivity.step_sensitivity`: for B
iterates of one model on one record, linearise (:mod:`.batch_linearize`),
propagate the particular solution and the estimated columns of the
fundamental matrix (:mod:`lftid.numerics.linear_rk4_batch`) and evaluate
``y_part`` and ``Yz = HB Phi S`` at the samples, every array with a leading
batch axis. Records longer than :data:`~.sensitivity.CHUNK_STEPS` steps are
not batched (:func:`~.batch.estimate_many` runs them start by start).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..models.base import Model
from ..numerics.compiled import compiled_enabled
from ..numerics.grid import EvaluationPoints, Grid
from ..numerics.linear_rk4_batch import (
    SMALL,
    batch_kernel,
    rk4_linear_batch_numpy,
    shared_differences,
)
from .batch_linearize import LinearModels, ManyEvaluator, linearize_many
from .procedures import Procedure

__all__ = ["ManySensitivity", "propagate_many", "step_sensitivity_many"]


@dataclass(frozen=True)
class ManySensitivity:
    """One record's step for B starts, at the samples.

    Attributes
    ----------
    y_part : ndarray, shape (B, N, r)
    Yz : ndarray, shape (B, N, r, c)
    nodes, mids : ndarray, shapes (B, S + 1, n, 1 + c), (B, S, n, 1 + c)
        The propagated columns (views of the kernel's transposed layout).
    """

    y_part: np.ndarray
    Yz: np.ndarray
    nodes: np.ndarray
    mids: np.ndarray

    def states(self, b: int, ev: EvaluationPoints, delta: np.ndarray) -> np.ndarray:
        """Start ``b``'s new trajectory ``Y_p + Y delta`` at the evaluation points, (E, n)."""
        coef = np.concatenate([[1.0], delta])
        return ev.states(self.nodes[b] @ coef, self.mids[b] @ coef)


def propagate_many(lin: LinearModels, ev: EvaluationPoints, grid: Grid, X0: np.ndarray,
                   cw: int, x_columns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Integrate each start's particular solution and columns (eq. 29).

    Parameters
    ----------
    lin : LinearModels
    ev, grid : EvaluationPoints, Grid
    X0 : ndarray, shape (B, n)
        Each start's initial state.
    cw : int
        Number of forced parameter columns (``lin.G`` has ``1 + cw``).
    x_columns : ndarray of int
        The estimated initial states.

    Returns
    -------
    nodes, mids : ndarray, shapes (B, S + 1, c, n), (B, S, c, n)
        The columns as rows (the kernel's layout).
    """
    B, n = X0.shape
    x_columns = np.asarray(x_columns, dtype=np.int64)
    cx = x_columns.size
    c = 1 + cw + cx
    Y0 = np.zeros((B, c, n))
    Y0[:, 0] = X0
    Y0[:, 1 + cw + np.arange(cx), x_columns] = 1.0
    if lin.dense is None:
        dense = np.zeros((B, 0, n, n))
        MU = np.ascontiguousarray(np.concatenate([lin.const, lin.left], axis=2)
                                  .transpose(0, 2, 1))
        V = np.ascontiguousarray(lin.right)
    else:
        dense = np.ascontiguousarray(lin.dense)  # M_e, the kernels' layout
        MU, V = np.zeros((B, n, n)), np.zeros((B, 0, 0, n))
    G = np.ascontiguousarray(lin.G)
    S = grid.n_steps
    nodes = np.empty((B, S + 1, c, n))
    mids = np.empty((B, S, c, n))
    start, mid, end = (np.asarray(a, dtype=np.int64) for a in (ev.start, ev.mid, ev.end))
    h = np.asarray(grid.h, dtype=float)
    if not compiled_enabled() or batch_kernel() is None:
        rk4_linear_batch_numpy(dense, MU, V, G, Y0, start, mid, end, h, nodes, mids)
        return nodes, mids
    if n + V.shape[2] <= SMALL:
        batch_kernel("small")(dense, MU, V, G, Y0, start, mid, end, h, nodes, mids)
        return nodes, mids
    shared = shared_differences(MU, 2 * n) if lin.dense is None and B > 1 else None
    if shared is not None:
        batch_kernel("shared")(*shared, V, G, Y0, start, mid, end, h, nodes, mids)
    else:
        batch_kernel()(dense, MU, V, G, Y0, start, mid, end, h, nodes, mids)
    return nodes, mids


def step_sensitivity_many(model: Model, procedure: Procedure, grid: Grid, ev: EvaluationPoints,
                          mev: ManyEvaluator, X0: np.ndarray, w_columns: np.ndarray,
                          x_columns: np.ndarray, DX: np.ndarray | None = None,
                          DW: np.ndarray | None = None) -> ManySensitivity:
    """Linearise about the iterates of ``mev``, propagate, evaluate at the samples.

    Parameters
    ----------
    model, procedure : Model, Procedure
    grid, ev : Grid, EvaluationPoints
        The record's grid (at most :data:`~.sensitivity.CHUNK_STEPS` steps).
    mev : ManyEvaluator
        The B iterates (their states at the evaluation points, parameters).
    X0 : ndarray, shape (B, n)
        Their initial states.
    w_columns, x_columns : ndarray of int
        The components of ``z0`` to differentiate for.
    DX, DW : ndarray, shapes (B, E, n), (B, nw), optional
        The previous step's increments (later steps of an iteration).
    """
    w_columns = np.asarray(w_columns, dtype=int)
    lin = linearize_many(model, procedure, mev, DX, DW, w_columns)
    nodes, mids = propagate_many(lin, ev, grid, X0, w_columns.size, x_columns)
    nodes_t, mids_t = nodes.transpose(0, 1, 3, 2), mids.transpose(0, 1, 3, 2)
    s = grid.sample_nodes
    Y = nodes_t[:, s]
    Hx = lin.Hx[:, s]
    y_part = lin.h0[:, s] + np.einsum("bnij,bnj->bni", Hx, Y[..., 0] - mev.X[:, s])
    Yz = np.einsum("bnij,bnjc->bnic", Hx, Y[..., 1:])
    Yz[..., : w_columns.size] += lin.Hw[:, s][..., w_columns]
    return ManySensitivity(y_part, Yz, nodes_t, mids_t)
