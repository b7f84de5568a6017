"""The fixed integration grid shared by the fixed-step simulator and the estimator.

Each sample interval ``[t_i, t_{i+1}]`` is cut into ``refine`` equal steps
(more where ``max_step`` asks for it), so sample times are always nodes and
the samples need not be uniform. Both integrators are the classical
fourth-order Runge-Kutta method (:mod:`lftid.numerics.rk4`); its stages sit
at the step's start, middle and end, so a trajectory on this grid is held at
the nodes and at the step midpoints.

Where the input is a zero-order hold it may jump at a node: the step that
ends there sees the value before the jump, the step that starts there the
value after it. The grid therefore defines *evaluation points*: the nodes
(right limits), the midpoints and, for a discontinuous input, the step ends
(left limits).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..names import shown
from ..record import Record

__all__ = ["EvaluationPoints", "Grid", "hermite_midpoints"]


@dataclass(frozen=True)
class EvaluationPoints:
    """Where models are evaluated on a grid.

    Attributes
    ----------
    t : ndarray, shape (E,)
        Times [s] of all evaluation points.
    u : ndarray, shape (E, m)
        Inputs there (right limits at nodes, left limits at step ends).
    start, mid, end : ndarray of int, shape (S,)
        For each step, the index of its start, midpoint and end point in
        ``t``. For a continuous input ``end[j] == start[j + 1]``.
    n_nodes : int
        The nodes occupy indices ``0 .. n_nodes - 1``.
    """

    t: np.ndarray
    u: np.ndarray
    start: np.ndarray
    mid: np.ndarray
    end: np.ndarray
    n_nodes: int

    def states(self, x_nodes: np.ndarray, x_mids: np.ndarray) -> np.ndarray:
        """Stack a trajectory's node and midpoint values into evaluation order."""
        parts = [x_nodes, x_mids]
        if self.t.shape[0] > x_nodes.shape[0] + x_mids.shape[0]:
            parts.append(x_nodes[1:])
        return np.concatenate(parts, axis=0)


@dataclass(frozen=True)
class Grid:
    """Nodes of the fixed-step integration, refining the sample times.

    Attributes
    ----------
    nodes : ndarray, shape (S + 1,)
        Node times [s].
    sample_nodes : ndarray of int, shape (N,)
        Index of each sample time among the nodes.
    """

    nodes: np.ndarray
    sample_nodes: np.ndarray

    @classmethod
    def from_samples(cls, t: np.ndarray, refine: int = 4, max_step: float | None = None) -> Grid:
        """Refine the sample times ``t`` (shape (N,)).

        Parameters
        ----------
        refine : int
            Steps per sample interval (at least 1).
        max_step : float, optional
            Longest step [s]; long intervals of irregular records get more.
        """
        if int(refine) != refine or refine < 1:
            raise ValueError(f"`refine` must be a positive integer, got {shown(refine)}.")
        if max_step is not None and not max_step > 0:
            raise ValueError(f"`max_step` must be positive, got {max_step!r}.")
        t = np.asarray(t, dtype=float)
        dt = np.diff(t)
        counts = np.full(dt.shape, int(refine))
        if max_step is not None:
            counts = np.maximum(counts, np.ceil(dt / max_step).astype(int))
        # Node k of interval i is t_i + dt_i k / c_i, formed without a loop
        # over the samples in the same operation order as the formula.
        sample_nodes = np.concatenate([[0], np.cumsum(counts)]).astype(int)
        interval = np.repeat(np.arange(dt.size), counts)
        k = np.arange(1, interval.size + 1) - sample_nodes[interval]
        nodes = np.concatenate([t[:1], t[interval] + dt[interval] * k / counts[interval]])
        nodes[sample_nodes] = t  # exact sample times
        return cls(nodes, sample_nodes)

    @property
    def n_steps(self) -> int:
        return self.nodes.size - 1

    @property
    def h(self) -> np.ndarray:
        """Step sizes [s], shape (S,)."""
        return np.diff(self.nodes)

    @property
    def mids(self) -> np.ndarray:
        """Step midpoints [s], shape (S,)."""
        return 0.5 * (self.nodes[:-1] + self.nodes[1:])

    def evaluation_points(self, record: Record) -> EvaluationPoints:
        """Evaluation points of this grid for the inputs of ``record``."""
        S = self.n_steps
        nn = self.nodes.size
        t = [self.nodes, self.mids]
        u = [record.input_at(self.nodes, "right"), record.input_at(self.mids)]
        start = np.arange(S)
        mid = nn + np.arange(S)
        if record.has_discontinuous_input:
            t.append(self.nodes[1:])
            u.append(record.input_at(self.nodes[1:], "left"))
            end = nn + S + np.arange(S)
        else:
            end = np.arange(1, S + 1)
        return EvaluationPoints(np.concatenate(t), np.concatenate(u, axis=0), start, mid, end,
                                nn)


def hermite_midpoints(x_nodes: np.ndarray, f_start: np.ndarray, f_end: np.ndarray,
                      h: np.ndarray) -> np.ndarray:
    """Midpoint values of the cubic Hermite interpolant of each step.

    ``x(t_j + h/2) = (x_j + x_{j+1})/2 + h/8 (x'_j - x'_{j+1}) + O(h^4)``,
    the dense output that keeps the fourth order of the Runge-Kutta steps.
    ``x_nodes`` has shape (S + 1, ...), ``f_start``/``f_end`` (S, ...): the
    derivative at each step's start and end, ``h`` (S,).
    """
    hb = h.reshape((-1,) + (1,) * (x_nodes.ndim - 1))
    return 0.5 * (x_nodes[:-1] + x_nodes[1:]) + hb / 8.0 * (f_start - f_end)
