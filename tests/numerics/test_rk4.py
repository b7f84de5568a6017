"""The one RK4 stepping contract: its loop, its two state algebras and its compiled loops."""

import math

import numpy as np
import pytest

from lftid import grid as grid_facade
from lftid.numerics import ARRAYS, FLOATS, compiled, rk4_fixed
from lftid.numerics import grid as grid_mod
from lftid.numerics import rk4 as rk4_mod
from lftid.numerics.compiled import compiled_available


def steps(S, h=0.1):
    """A continuous-input grid of S steps: start j, end j + 1, midpoints after the nodes."""
    return np.arange(S), S + 1 + np.arange(S), np.arange(1, S + 1), np.full(S, h)


def test_rk4_of_exponential_decay_is_the_fourth_order_taylor_polynomial_per_step():
    # x' = -x: one RK4 step multiplies by 1 - h + h^2/2 - h^3/6 + h^4/24 exactly.
    S, h = 20, 0.1
    start, mid, end, hh = steps(S, h)
    x_nodes = np.empty((S + 1, 1))
    x_nodes[0] = 1.0
    failed = rk4_fixed(lambda e, x: -x, np.ones(1), start, mid, end, hh, x_nodes)
    factor = 1 - h + h**2 / 2 - h**3 / 6 + h**4 / 24
    assert failed == -1
    np.testing.assert_allclose(x_nodes[:, 0], factor ** np.arange(S + 1), rtol=1e-14)


def test_the_float_algebra_gives_the_numbers_of_the_array_algebra():
    S = 30
    start, mid, end, h = steps(S, 0.05)
    t = np.concatenate([np.arange(S + 1), np.arange(S) + 0.5]) * 0.05

    def f_arr(e, x):
        return np.array([x[1], -4.0 * x[0] - 0.3 * x[1] ** 3 + math.sin(t[e])])

    def f_flt(e, x):
        return [x[1], -4.0 * x[0] - 0.3 * x[1] ** 3 + math.sin(t[e])]

    a, b = np.empty((S + 1, 2)), np.empty((S + 1, 2))
    assert rk4_fixed(f_arr, np.array([1.0, 0.0]), start, mid, end, h, a, algebra=ARRAYS) == -1
    assert rk4_fixed(f_flt, [1.0, 0.0], start.tolist(), mid.tolist(), end.tolist(),
                     h.tolist(), b, algebra=FLOATS) == -1
    np.testing.assert_allclose(a[1:], b[1:], rtol=1e-15, atol=1e-15)


def test_the_loop_stops_at_the_first_non_finite_state_and_keeps_the_stage_derivatives():
    S = 10
    start, mid, end, h = steps(S, 0.5)
    x_nodes = np.full((S + 1, 1), np.nan)
    x_nodes[0] = 1.0
    k1 = np.zeros((S, 1))
    with np.errstate(over="ignore", invalid="ignore"):
        failed = rk4_fixed(lambda e, x: x**2, np.ones(1), start, mid, end, h, x_nodes,
                           k_start=k1)
    # x' = x^2 from 1 blows up at t = 1: RK4 with h = 0.5 overflows within a few steps.
    assert 0 <= failed < S
    assert np.all(np.isfinite(x_nodes[: failed + 1])) and np.all(np.isnan(x_nodes[failed + 1:]))
    np.testing.assert_array_equal(k1[:failed, 0], x_nodes[:failed, 0] ** 2)


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
def test_compiled_updates_equal_their_python_source():
    rk4_mod.kernels()
    rng = np.random.default_rng(3)
    x, k1, k2, k3, k4 = (rng.standard_normal((3, 4)) for _ in range(5))
    for fn_name, args in (("_axpy", (x, 0.3, k1)), ("_update", (x, 0.1, k1, k2, k3, k4))):
        fn = getattr(rk4_mod, fn_name)
        a, b = np.empty((3, 4)), np.empty((3, 4))
        extra = (0.0,) if fn_name == "_update" else ()
        fn(*args, a, *extra)
        fn.py_func(*args, b, *extra)
        np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose(a, x + 0.1 * (k1 + 2 * (k2 + k3) + k4), rtol=1e-15)


def test_update_flushes_tiny_entries_only_when_asked():
    update = getattr(rk4_mod._update, "py_func", rk4_mod._update)
    x = np.array([1e-300, 1.0])
    z = np.zeros(2)
    out = np.empty(2)
    assert update(x, 1.0, z, z, z, z, out, 0.0) and out[0] == 1e-300
    assert update(x, 1.0, z, z, z, z, out, 1e-250) and out[0] == 0.0 and out[1] == 1.0
    assert not update(np.array([np.inf, 0.0]), 1.0, z, z, z, z, out, 0.0)


def test_lftid_grid_re_exports_the_numerics_names():
    assert grid_facade.Grid is grid_mod.Grid
    assert grid_facade.EvaluationPoints is grid_mod.EvaluationPoints
    assert grid_facade.hermite_midpoints is grid_mod.hermite_midpoints
    assert grid_facade.use_compiled is compiled.use_compiled
    assert grid_facade.compiled_enabled is compiled.compiled_enabled
