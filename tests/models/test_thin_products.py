"""Products over all points with a thin inner dimension (:mod:`lftid.models.thin_products`)."""

from __future__ import annotations

import numpy as np
import pytest

from lftid.models.thin_products import left_times, times_transposed


@pytest.mark.parametrize("k", [0, 1, 2, 5])
def test_both_products_equal_matmul_and_are_exact_for_one_signal(k):
    rng = np.random.default_rng(k)
    z, K = rng.standard_normal((801, k)), rng.standard_normal((38, k))
    Z, L = rng.standard_normal((801, k, 7)), rng.standard_normal((3, k))
    a, b = times_transposed(z, K), left_times(L, Z)
    want_a, want_b = z @ K.T, np.matmul(L, Z)
    assert a.shape == (801, 38) and b.shape == (801, 3, 7)
    if k == 1:  # one product per entry: no sum, nothing to round differently
        np.testing.assert_array_equal(a, want_a)
        np.testing.assert_array_equal(b, want_b)
    else:
        np.testing.assert_allclose(a, want_a, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(b, want_b, rtol=1e-13, atol=1e-13)
