"""lftid.sensitivity: Yz = HB Phi against the analytic solution; ranking and flags."""

import numpy as np
import pytest
from scipy.linalg import expm

from lftid import AffineMatrix, LFTModel, Record, sensitivity


def test_initial_state_sensitivities_of_a_linear_model_are_c_expm_at():
    A = np.array([[0.0, 1.0], [-4.0, -0.4]])
    model = LFTModel(A, C1=[[1.0, 0.0]])
    t = np.linspace(0, 3, 31)
    tab = sensitivity(model, Record(t), None, [0.1, 0.0], refine=8)
    exact = np.array([[1.0, 0.0] @ expm(A * tk) for tk in t])
    assert np.allclose(tab.Yz[0][:, 0, :2], exact, atol=1e-8)


def test_parameter_sensitivity_matches_finite_differences_of_simulations():
    from lftid import simulate
    A = AffineMatrix([[0.0, 1.0], [0.0, -0.4]], {"k": [[0, 0], [-1, 0]]})
    model = LFTModel(A, B1=[[0], [1]], C1=[[1.0, 0.0]], inputs=["F"])
    t = np.linspace(0, 4, 41)
    rec = Record(t, np.cos(t))
    tab = sensitivity(model, rec, {"k": 4.0}, [0.1, 0.0], refine=8)
    h = 1e-6
    fd = (simulate(model, {"k": 4 + h}, [0.1, 0], rec, integrator="RK4", refine=8).y
          - simulate(model, {"k": 4 - h}, [0.1, 0], rec, integrator="RK4", refine=8).y) / (2 * h)
    assert np.allclose(tab.Yz[0][:, :, 2], fd, atol=1e-7)


def test_ranking_puts_the_most_sensitive_first_and_flags_zero_columns():
    A = AffineMatrix([[0, 1, 0], [0, -0.2, 0], [0, 0, -1.0]],
                     {"k": [[0, 0, 0], [-1, 0, 0], [0, 0, 0]]})
    model = LFTModel(A, B1=[[0], [1], [0]], C1=[[1, 0, 0]], inputs=["F"],
                     states=["pos", "vel", "x3"])
    t = np.linspace(0, 5, 51)
    tab = sensitivity(model, Record(t, np.sin(t)), {"k": 4.0}, [0.5, 0, 1.0])
    assert tab.unobservable == ["x3"]
    ranked = tab.ranked("state")
    assert ranked[-1][0] == "x3" and ranked[-1][1] == 0.0
    assert ranked[0][1] == pytest.approx(np.max(np.abs(tab.Yz[0][:, 0, :2])))
    assert "unobservable" in tab.table()
