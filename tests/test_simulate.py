"""Simulation: analytic solutions, agreement of the two integrators, RK4 order, failures."""

import numpy as np
import pytest
from scipy.linalg import expm

from lftid import LFTModel, Record, simulate
from lftid.cases.cubic_damper import CUBIC_DAMPER_TRUE, CUBIC_DAMPER_X0, cubic_damper


def linear_forced():
    A = np.array([[0.0, 1.0], [-4.0, -0.4]])
    B = np.array([[0.0], [1.0]])
    return A, B, LFTModel(A, B1=B, C1=np.eye(2), inputs=["F"])


@pytest.mark.parametrize("method", ["DOP853", "RK4", "Radau"])
def test_linear_step_response_matches_matrix_exponential(method):
    A, B, model = linear_forced()
    t = np.linspace(0, 4, 81)
    sim = simulate(model, None, [0.2, 0.0], t, np.ones_like(t), integrator=method)
    # x(t) = e^{At} x0 + A^-1 (e^{At} - I) B for a unit step
    exact = np.array([expm(A * tk) @ [0.2, 0.0] + np.linalg.solve(A, (expm(A * tk) - np.eye(2))
                                                                   @ B[:, 0]) for tk in t])
    tol = 1e-9 if method == "DOP853" else 1e-6
    assert np.allclose(sim.x, exact, rtol=tol, atol=tol)


def test_fixed_grid_and_adaptive_integrators_agree_to_1e8_on_a_smooth_problem():
    model = cubic_damper()
    t = np.linspace(0, 10, 401)
    rec = Record(t, 2.0 * np.sin(1.3 * t))
    ref = simulate(model, CUBIC_DAMPER_TRUE, CUBIC_DAMPER_X0, rec)
    fix = simulate(model, CUBIC_DAMPER_TRUE, CUBIC_DAMPER_X0, rec, integrator="RK4")
    assert np.max(np.abs(fix.y - ref.y)) <= 1e-8 * np.max(np.abs(ref.y))


def test_fixed_grid_error_falls_at_fourth_order():
    model = cubic_damper()
    t = np.linspace(0, 10, 51)
    u = lambda tt: np.column_stack([2.0 * np.sin(1.3 * tt)])  # noqa: E731
    rec = Record(t, u)
    ref = simulate(model, CUBIC_DAMPER_TRUE, CUBIC_DAMPER_X0, rec, rtol=1e-12, atol=1e-14)
    errs = [np.max(np.abs(simulate(model, CUBIC_DAMPER_TRUE, CUBIC_DAMPER_X0, rec,
                                   integrator="RK4", refine=r).y - ref.y)) for r in (2, 4, 8)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 3.7), orders


def test_zero_order_hold_input_is_integrated_piecewise():
    A, B, model = linear_forced()
    t = np.array([0.0, 0.5, 1.0, 1.5])
    u = np.array([1.0, -1.0, 2.0, 0.0])
    rec = Record(t, u, interpolation="zoh")
    x = np.array([0.0, 0.0])
    exact = [x]
    for i in range(3):
        Ad = expm(A * 0.5)
        x = Ad @ x + np.linalg.solve(A, (Ad - np.eye(2)) @ B[:, 0] * u[i])
        exact.append(x)
    for method in ("DOP853", "RK4"):
        sim = simulate(model, None, [0, 0], rec, integrator=method, refine=16)
        assert np.allclose(sim.x, exact, atol=1e-8), method


def test_unstable_model_reports_failure_instead_of_raising():
    model = LFTModel([[500.0]], C1=[[1.0]])
    sim = simulate(model, None, [1.0], np.linspace(0, 100, 11), integrator="RK4")
    assert not sim.success and "non-finite" in sim.message


def test_lft_simulation_returns_loop_signals():
    model = cubic_damper()
    sim = simulate(model, CUBIC_DAMPER_TRUE, CUBIC_DAMPER_X0, np.linspace(0, 1, 11),
                   np.zeros(11))
    assert np.allclose(sim.p[:, 0], sim.x[:, 1])
    assert np.allclose(sim.q[:, 0], CUBIC_DAMPER_TRUE["be"] * sim.x[:, 1] ** 3)


def test_wrong_input_count_is_an_error():
    model = cubic_damper()
    with pytest.raises(ValueError, match="record has 2 input channels"):
        simulate(model, CUBIC_DAMPER_TRUE, None, Record([0.0, 1.0], np.zeros((2, 2))))


def test_unknown_method_lists_the_choices():
    with pytest.raises(ValueError, match="unknown `method`"), \
            pytest.warns(DeprecationWarning, match="integrator="):
        simulate(cubic_damper(), CUBIC_DAMPER_TRUE, None, [0.0, 1.0], [0.0, 0.0], method="euler")


def test_unknown_integrator_lists_the_choices():
    with pytest.raises(ValueError, match=r"unknown `integrator` 'euler'; choose one of.*RK4"):
        simulate(cubic_damper(), CUBIC_DAMPER_TRUE, None, [0.0, 1.0], [0.0, 0.0],
                 integrator="euler")


@pytest.mark.parametrize("integrator", ["RK4", "DOP853"])
def test_method_is_a_deprecated_alias_of_integrator(integrator):
    model, t = cubic_damper(), np.linspace(0.0, 2.0, 21)
    new = simulate(model, CUBIC_DAMPER_TRUE, CUBIC_DAMPER_X0, t, np.zeros_like(t),
                   integrator=integrator)
    with pytest.warns(DeprecationWarning, match="use `integrator=`"):
        old = simulate(model, CUBIC_DAMPER_TRUE, CUBIC_DAMPER_X0, t, np.zeros_like(t),
                       method=integrator)
    np.testing.assert_array_equal(old.x, new.x)
    assert new.integrator == integrator
    with pytest.warns(DeprecationWarning, match="Simulation.integrator"):
        assert new.method == integrator


def test_integrator_and_method_together_are_an_error():
    with pytest.raises(TypeError, match="`integrator` only"):
        simulate(cubic_damper(), CUBIC_DAMPER_TRUE, None, [0.0, 1.0], [0.0, 0.0],
                 integrator="RK4", method="RK4")
