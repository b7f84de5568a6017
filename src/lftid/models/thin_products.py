"""Products over all evaluation points with a thin inner dimension.

A linearisation multiplies every point's signals by a constant block
(``q B2^T``, ``(V_e x_e) U^T``, ``D12 dq/dx``) whose inner dimension is the
number of loop signals or inputs, often one. For an inner dimension of one numpy's
``matmul`` ran about 4x slower than the broadcast product, which gives the
same values (45 us against 11 us for 801 points and 38 rows, the generic
UAV's sizes, numpy 2 with OpenBLAS on one thread).
"""

from __future__ import annotations

import numpy as np

__all__ = ["left_times", "times_transposed"]


def times_transposed(z: np.ndarray, K: np.ndarray) -> np.ndarray:
    """``z @ K.T`` for ``z`` (N, k) and ``K`` (r, k), as a new (N, r) array.

    Parameters
    ----------
    z : ndarray, shape (N, k)
        One row per point.
    K : ndarray, shape (r, k)
        The constant block.
    """
    if z.shape[1] == 1:
        return z * K[:, 0]
    return z @ K.T


def left_times(K: np.ndarray, Z: np.ndarray) -> np.ndarray:
    """``K @ Z[e]`` for every point: ``K`` (r, k), ``Z`` (E, k, m) to (E, r, m).

    One BLAS product over all points (a broadcast ``matmul`` makes one call
    per point); for ``k = 1`` a broadcast product, the same values and
    1.5-2.5x faster there (7 against 18 us at 801 points, measured).
    """
    if K.shape[1] == 1:
        return Z[:, 0, None, :] * K[:, 0, None]
    return np.tensordot(Z, K, axes=(1, 1)).transpose(0, 2, 1)
