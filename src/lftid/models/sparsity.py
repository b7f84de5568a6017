"""Products with the parameter derivatives of an LFT's blocks, by their sparsity (eqs. A5-A7).

Appendix A's coefficients ``Mth``, ``Hth`` and ``Gth`` of an LFT (MATH.md
section 1 and Appendix A, eqs. A5-A7) have the columns

    column l = sum_s (dK_s/dth_l) z_s,

a sum over terms ``s`` of a block's parameter derivative ``dK_s/dth_l``
(rows, cols_s) times a signal ``z_s`` (N, cols_s) at N points (``x``, ``u``,
``q`` and, for the directional derivative of the tangent-hyperbolas method,
``dx``, ``dq``). Done densely that is ``rows x cols_s`` multiply-adds per
point and parameter, although a parameter that is one element of a matrix
(the paper's ``th1 = A(22, 8)``) has one non-zero entry: a rank-1 slice.

:class:`ThetaProducts` looks at the *support* of every slice once, when the
model is built (:meth:`~lftid.models.parametric.ParametricMatrix.d1_support`:
the entries that can be non-zero at any parameter value), and then forms
each column from the slice's non-zero entries by index (a gather of the
signal's columns, a product with the entries' values, a scatter into the
rows), or by one BLAS product where the slice is dense. A second
derivative vanishes wherever the first does, so the directional derivative
of a slice shares its support.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["DENSE_ABOVE", "ThetaProducts"]

#: A slice with more than this fraction of its entries non-zero is multiplied
#: densely (BLAS); below it a gather-multiply-scatter per entry costs less.
DENSE_ABOVE = 1.0 / 32.0


@dataclass(frozen=True)
class _Slice:
    """The non-zero entries of one term's slice ``dK_s/dth_l``.

    ``groups`` splits the entries so that no row repeats within a group: a
    group's scatter is then one vectorised add (a repeated row would keep
    only one of its contributions). ``None``: the slice is dense.
    """

    term: int
    theta: int
    groups: tuple[tuple[np.ndarray, np.ndarray], ...] | None


def _groups(rows: np.ndarray, cols: np.ndarray) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    """Split entries ``(rows[k], cols[k])`` into groups of distinct rows (the k-th of each)."""
    order = np.lexsort((cols, rows))
    rows, cols = rows[order], cols[order]
    # occurrence number of each entry within its row
    first = np.r_[0, np.flatnonzero(np.diff(rows)) + 1]
    rank = np.arange(rows.size) - np.repeat(first, np.diff(np.r_[first, rows.size]))
    return tuple((rows[rank == k], cols[rank == k]) for k in range(int(rank.max()) + 1))


class ThetaProducts:
    """``out[:, l] = sum_s (dK_s/dth_l) z_s`` for one set of blocks sharing their rows.

    Parameters
    ----------
    supports : sequence of ndarray of bool, each shape (d, rows, cols_s)
        Where each term's block derivative can be non-zero, in the model's
        global parameter order (all d of them; a block that does not depend
        on a parameter has an empty slice there).
    dense_above : float
        Fraction of non-zero entries above which a slice is multiplied densely.

    Attributes
    ----------
    n_theta, n_rows : int
        ``d`` and ``rows``.
    """

    def __init__(self, supports: Sequence[np.ndarray], dense_above: float = DENSE_ABOVE):
        supports = [np.asarray(s, dtype=bool) for s in supports]
        if not supports:
            raise ValueError("ThetaProducts needs at least one term.")
        self.n_theta, self.n_rows = supports[0].shape[:2]
        self._cols = tuple(s.shape[2] for s in supports)
        slices = []
        for term, sup in enumerate(supports):
            if sup.shape[:2] != (self.n_theta, self.n_rows):
                raise ValueError(f"term {term}: support of shape {sup.shape}; the first has "
                                 f"{(self.n_theta, self.n_rows)} leading.")
            for theta in range(self.n_theta):
                rows, cols = np.nonzero(sup[theta])
                if rows.size == 0:
                    continue
                dense = rows.size > dense_above * sup[theta].size
                slices.append(_Slice(term, theta, None if dense else _groups(rows, cols)))
        self._slices = tuple(slices)

    @property
    def n_terms(self) -> int:
        return len(self._cols)

    def is_sparse(self) -> bool:
        """Whether every non-empty slice is multiplied by index (none densely)."""
        return all(s.groups is not None for s in self._slices)

    def __call__(self, mats: Sequence[np.ndarray], signals: Sequence[np.ndarray]
                 ) -> np.ndarray:
        """The columns, transposed: ``out`` (N, d, rows), ``out[:, l] = sum_s mats[s][l] z_s``.

        Parameters
        ----------
        mats : sequence of ndarray, each shape (d, rows, cols_s)
            The terms' block derivatives at the current parameters (zero
            outside their supports).
        signals : sequence of ndarray, each shape (N, cols_s)
            ``z_s``.

        The terms are added in order, as the dense sum would be; within a
        row of a sparse slice the entries in order of their columns.
        """
        N = signals[0].shape[0]
        out = np.zeros((N, self.n_theta, self.n_rows))
        for sl in self._slices:
            K, z = mats[sl.term][sl.theta], signals[sl.term]
            target = out[:, sl.theta]
            if sl.groups is None:
                target += z @ K.T
                continue
            for rows, cols in sl.groups:
                target[:, rows] += z[:, cols] * K[rows, cols]
        return out
