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

__all__ = ["StepSensitivity", "step_sensitivity"]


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
    lin: LinearModel = linearize(model, procedure if increment is not None else QL2, ev.t,
                                 ev.u, ref, increment, evaluator)
    prop = propagate(lin, ev, grid, ref.x, x0, w_columns, x_columns)
    s = grid.sample_nodes  # sample nodes are the first evaluation points
    Y = prop.nodes[s]
    Hx, Hw = lin.Hx[s], lin.Hw[s]
    y_part = lin.h0[s] + np.einsum("nij,nj->ni", Hx, Y[:, :, 0] - ref.x[s])
    Yz = np.einsum("nij,njc->nic", Hx, Y[:, :, 1:])
    Yz[:, :, : w_columns.size] += Hw[:, :, w_columns]
    return StepSensitivity(y_part, Yz, prop)
