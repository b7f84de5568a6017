"""The sparse products of an LFT's parameter derivatives equal the dense sums they replace."""

from __future__ import annotations

import numpy as np
import pytest
import sympy

from lftid.models.parametric import AffineMatrix, ConstantMatrix, SymbolicMatrix
from lftid.models.sparsity import ThetaProducts


def _dense(mats, signals):
    """The dense sum the products replace: ``out[:, l] = sum_s mats[s][l] z_s``."""
    return sum(np.einsum("lij,nj->nli", K, z) for K, z in zip(mats, signals, strict=True))


def _random_terms(rng, d=5, rows=7, cols=(6, 3, 4), density=(0.05, 1.0, 0.3)):
    supports, mats, signals = [], [], []
    for k, p in zip(cols, density, strict=True):
        sup = rng.random((d, rows, k)) < p
        sup[0] = False  # a parameter the term does not depend on
        supports.append(sup)
        mats.append(np.where(sup, rng.standard_normal(sup.shape), 0.0))
        signals.append(rng.standard_normal((11, k)))
    return supports, mats, signals


@pytest.mark.parametrize("dense_above", [0.0, 1.0 / 32.0, 1.0])
def test_theta_products_equal_the_dense_sum_whatever_the_slices_density(dense_above):
    rng = np.random.default_rng(4)
    supports, mats, signals = _random_terms(rng)
    prod = ThetaProducts(supports, dense_above=dense_above)
    np.testing.assert_allclose(prod(mats, signals), _dense(mats, signals), rtol=1e-13,
                               atol=1e-13)


def test_a_slice_with_several_entries_in_one_row_keeps_every_contribution():
    sup = np.zeros((1, 10, 12), dtype=bool)
    sup[0, 1, [0, 2, 3]] = True  # one row, three entries: the scatter must add all three
    K = np.where(sup, 2.0, 0.0)
    z = np.arange(24.0).reshape(2, 12)
    prod = ThetaProducts([sup])
    assert prod.is_sparse()
    np.testing.assert_array_equal(prod([K], [z]), _dense([K], [z]))


def test_an_element_parameter_has_a_one_entry_support():
    A = AffineMatrix.with_elements(np.ones((4, 4)), {"a": (2, 1), "b": (0, 3)})
    sup = A.d1_support()
    assert sup.shape == (2, 4, 4)
    assert sup.sum(axis=(1, 2)).tolist() == [1, 1]
    assert sup[0, 2, 1] and sup[1, 0, 3]


def test_the_supports_cover_every_non_zero_derivative():
    a, b = sympy.symbols("a b")
    S = SymbolicMatrix(sympy.Matrix([[a * b, 0, 1], [sympy.sin(a), b ** 2, 0]]))
    th = np.array([0.3, -1.2])
    assert np.all(S.d1_support() | (S.d1(th) == 0.0))
    assert not S.d1_support()[:, :, 2].any()  # constant entries
    assert ConstantMatrix(np.eye(2)).d1_support().shape == (0, 2, 2)
