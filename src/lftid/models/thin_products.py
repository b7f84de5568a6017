"""Products over all evaluation points with a thin inner dimension.

A linearisation multiplies every point's signals by a constant block
(``q B2^T``, ``(V_e x_e) U^T``) whose inner dimension is the number of
loop signals or inputs, often one. For an inner dimension of one numpy's
``matmul`` ran about 4x slower than the broadcast product, which gives the
same values (45 us against 11 us for 801 points and 38 rows, the generic
UAV's sizes, numpy 2 with OpenBLAS on one thread).
"""

from __future__ import annotations

import numpy as np

__all__ = ["times_transposed"]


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
