"""The products of the linear RK4 kernel (:mod:`lftid.numerics.linear_rk4`)."""

from __future__ import annotations

import numpy as np
import pytest

from lftid.grid import compiled_available
from lftid.numerics import linear_rk4, rk4

SHAPES = [(c, n, R) for c in range(1, 14) for n, R in ((1, 0), (2, 1), (7, 2), (38, 1),
                                                         (41, 3))]


def _case(c: int, n: int, R: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(100 * c + n + R)
    return rng.standard_normal((c, n + R)), rng.standard_normal((n + R, n))


@pytest.mark.parametrize("compiled", [pytest.param(True, id="numba", marks=pytest.mark.skipif(
    not compiled_available(), reason="numba is not installed")), pytest.param(False, id="python")])
@pytest.mark.parametrize(("c", "n", "R"), SHAPES)
def test_rows_product_equals_the_matrix_product_for_every_block_remainder(compiled, c, n, R):
    """Every remainder of the 4 x 2 blocks (c mod 4, n odd or even) against numpy's product,
    to round-off of the sums' length."""
    X, MU = _case(c, n, R)
    out = np.full((c, n), np.nan)
    if compiled:
        rk4.kernels()
    fn = linear_rk4._rows_product
    assert hasattr(fn, "py_func") == compiled or not compiled
    fn = fn if compiled else getattr(fn, "py_func", fn)
    fn(np.ascontiguousarray(MU.T), X, out)
    want = X @ MU
    np.testing.assert_allclose(out, want, rtol=0, atol=1e-13 * max(1.0, np.abs(want).max()))


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
def test_rows_product_propagates_nan_and_inf():
    """Reassociation is allowed, finite-math assumptions are not: a NaN or an infinity in
    the columns reaches the product (a diverging step must be seen)."""
    rk4.kernels()
    X, MU = _case(4, 38, 1)
    X[1, 5], X[2, 7] = np.nan, np.inf
    out = np.zeros((4, 38))
    linear_rk4._rows_product(np.ascontiguousarray(MU.T), X, out)
    assert np.all(np.isnan(out[1]))
    assert np.all(~np.isfinite(out[2]))
    assert np.all(np.isfinite(out[[0, 3]]))
