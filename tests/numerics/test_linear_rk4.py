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


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
@pytest.mark.parametrize("form", ["dense", "low-rank"])
@pytest.mark.parametrize("c", [1, 2, 5])
def test_the_kernel_past_the_small_size_equals_the_numpy_loop(form, c):
    """A 16-state system (past the small-model loops): the compiled kernel, whose products
    are the register-blocked loop (dense ``M_e`` taken as it is, row by row), against the
    numpy loop's ``matmul`` to round-off."""
    from lftid.numerics.linear_rk4_batch import rk4_linear_batch_numpy

    rk4.kernels()
    rng = np.random.default_rng(7)
    n, R, S, cg = 16, 2, 40, min(c, 2)
    E = 2 * S + 1
    start, mid, end = np.arange(S), S + 1 + np.arange(S), np.arange(1, S + 1)
    h = np.full(S, 0.02)
    G = rng.standard_normal((E, cg, n))
    Y0 = rng.standard_normal((c, n))
    if form == "dense":
        dense = -np.eye(n) + 0.3 * rng.standard_normal((E, n, n))
        MU, V = np.zeros((n, n)), np.zeros((0, 0, n))
    else:
        dense = np.zeros((0, n, n))
        MU, V = rng.standard_normal((n + R, n)), 0.3 * rng.standard_normal((E, R, n))
    nodes, mids = np.empty((S + 1, c, n)), np.empty((S, c, n))
    rk4.kernels()["rk4_linear_kernel"](dense, MU, V, G, Y0, start, mid, end, h, nodes, mids)
    want_n, want_m = np.empty((1, S + 1, c, n)), np.empty((1, S, c, n))
    rk4_linear_batch_numpy(dense[None], MU[None], V[None], G[None], Y0[None], start, mid, end,
                           h, want_n, want_m)
    scale = np.abs(want_n).max()
    np.testing.assert_allclose(nodes, want_n[0], rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(mids, want_m[0], rtol=0, atol=1e-12 * scale)
