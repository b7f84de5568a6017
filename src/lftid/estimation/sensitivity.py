"""Output sensitivities to the extended initial conditions: ``Yz = HB Phi S``.

MATH.md section 5: ``Yz(t0, t) = HB(t) Phi(t0, t) = dy(t)/dz0``, for the
columns ``S`` of ``z0`` that are asked for. The same quantity is the
regressor of every least-squares step (eq. 30), the basis of the
identifiability table (Table 2), of the automatic choice of initial states
and of the Cramer-Rao bounds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..models.base import Model
from ..numerics.grid import EvaluationPoints, Grid
from .linearize import Evaluator, LinearModel, Trajectory, linearize
from .procedures import QL2, Procedure
from .propagate import Propagation, propagate

__all__ = ["CHUNK_STEPS", "SIZED_FROM", "StepSensitivity", "step_sensitivity"]

#: Steps of the grid linearised at once. The linear model's coefficients
#: take about 1 KB per evaluation point for the cubic damper and more for
#: larger models (measured); on a long record they are formed and used one
#: chunk at a time, so that the memory they take does not grow with N. Short
#: records (the paper's 101 samples) are one chunk: the same operations as
#: without chunks. Chunks give the same numbers: the linearisation is
#: pointwise and the propagation continues from each chunk's last node.
CHUNK_STEPS = 4096

#: A record of at least this many integration steps has a small model's
#: propagation compiled for its sizes (``propagate(..., sized=True)``): the same
#: numbers several times faster, after a compilation of seconds per set of sizes
#: the first time (numba's disk cache keeps it), which such a record repays.
SIZED_FROM = 100_000


@dataclass(frozen=True)
class StepSensitivity:
    """One record's linear model of a step, evaluated at the samples.

    Attributes
    ----------
    y_part : ndarray, shape (N, r)
        Outputs of the particular solution (the linear model from the
        current initial conditions).
    Yz : ndarray, shape (N, r, c)
        Sensitivities of the outputs to the estimated components of ``z0``:
        parameter columns first, then initial-state columns.
    propagation : Propagation
        The propagated columns, from which the new trajectory is formed.
    """

    y_part: np.ndarray
    Yz: np.ndarray
    propagation: Propagation


def step_sensitivity(model: Model, procedure: Procedure, grid: Grid, ev: EvaluationPoints,
                     ref: Trajectory, x0: np.ndarray, w_columns: np.ndarray,
                     x_columns: np.ndarray, increment: Trajectory | None = None,
                     evaluator: Evaluator | None = None) -> StepSensitivity:
    """Linearise about ``ref``, propagate, and evaluate at the sample times.

    Parameters
    ----------
    model, procedure : Model, Procedure
        ``increment=None`` gives the classic step (and the true sensitivities
        of the nonlinear model when ``ref`` is its simulated trajectory).
    grid, ev : Grid, EvaluationPoints
    ref : Trajectory
        The iterate about which to linearise.
    x0 : ndarray, shape (n,)
        Its initial state.
    w_columns, x_columns : ndarray of int
        The components of ``z0`` to differentiate for.
    """
    procedure = procedure if increment is not None else QL2
    if grid.n_steps > CHUNK_STEPS:
        return _chunked(model, procedure, grid, ev, ref, x0, w_columns, x_columns, increment)
    lin: LinearModel = linearize(model, procedure, ev.t, ev.u, ref, increment, evaluator)
    prop = propagate(lin, ev, grid, ref.x, x0, w_columns, x_columns)
    s = grid.sample_nodes  # sample nodes are the first evaluation points
    y_part, Yz = _at_samples(lin, prop.nodes, ref.x, s, w_columns)
    return StepSensitivity(y_part, Yz, prop)


def _at_samples(lin: LinearModel, nodes: np.ndarray, x_ref: np.ndarray, s: np.ndarray,
                w_columns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``y_part`` and ``Yz`` at the sample nodes ``s`` (indices of evaluation points)."""
    Y = nodes[s]
    Hx, Hw = lin.Hx[s], lin.Hw[s]
    y_part = lin.h0[s] + np.einsum("nij,nj->ni", Hx, Y[:, :, 0] - x_ref[s])
    Yz = np.matmul(Hx, Y[:, :, 1:])  # 2x (cubic damper) to 4x (UAV) faster than einsum
    Yz[:, :, : w_columns.size] += Hw[:, :, w_columns]
    return y_part, Yz


def _chunked(model: Model, procedure: Procedure, grid: Grid, ev: EvaluationPoints,
             ref: Trajectory, x0: np.ndarray, w_columns: np.ndarray, x_columns: np.ndarray,
             increment: Trajectory | None) -> StepSensitivity:
    """:func:`step_sensitivity` a chunk of :data:`CHUNK_STEPS` steps at a time.

    Each chunk's evaluations are its own (no evaluator shared across the
    steps of an iteration, which would hold every point's again).
    """
    S, n = grid.n_steps, x0.size
    c1 = 1 + w_columns.size + x_columns.size
    sn = grid.sample_nodes
    # the kernel's layout, columns as rows (see `propagate`): a chunk is copied as is
    nodes_t, mids_t = np.empty((S + 1, c1, n)), np.empty((S, c1, n))
    nodes, mids = nodes_t.transpose(0, 2, 1), mids_t.transpose(0, 2, 1)
    y_part = np.empty((sn.size, model.n_outputs))
    Yz = np.empty((sn.size, model.n_outputs, c1 - 1))
    separate_ends = ev.t.shape[0] > ev.n_nodes + S
    first = None
    for j0 in range(0, S, CHUNK_STEPS):
        j1 = min(j0 + CHUNK_STEPS, S)
        k = j1 - j0
        # the chunk's nodes first (so that node i is point i - j0), then its midpoints
        # and, for a held input, its step ends
        parts = [np.arange(j0, j1 + 1), ev.mid[j0:j1]] + ([ev.end[j0:j1]] if separate_ends
                                                           else [])
        points = np.concatenate(parts)
        local = np.arange(k)
        end = (2 * k + 1 + local) if separate_ends else (1 + local)
        sub_ev = EvaluationPoints(ev.t[points], ev.u[points], local, k + 1 + local, end, k + 1)
        sub_grid = Grid(grid.nodes[j0:j1 + 1], np.zeros(1, dtype=int))
        sub_ref = Trajectory(ref.x[points], ref.w)
        sub_inc = None if increment is None else Trajectory(increment.x[points], increment.w)
        lin = linearize(model, procedure, sub_ev.t, sub_ev.u, sub_ref, sub_inc)
        prop = propagate(lin, sub_ev, sub_grid, sub_ref.x, x0, w_columns, x_columns,
                         initial=first, sized=S >= SIZED_FROM,
                         out=(nodes_t[j0:j1 + 1], mids_t[j0:j1]))
        first = prop.nodes[-1]
        # the samples of this chunk: nodes j0 .. j1 - 1, and the last node in the last one
        lo = int(np.searchsorted(sn, j0))
        hi = int(np.searchsorted(sn, j1)) if j1 < S else sn.size
        y_part[lo:hi], Yz[lo:hi] = _at_samples(lin, prop.nodes, sub_ref.x, sn[lo:hi] - j0,
                                               w_columns)
    return StepSensitivity(y_part, Yz, Propagation(nodes, mids))
