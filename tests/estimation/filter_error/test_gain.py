"""The steady-state gain against a time-varying Kalman filter run to convergence in numpy."""

import numpy as np
import pytest
from scipy.integrate import quad_vec
from scipy.linalg import expm, solve_discrete_are

from lftid.estimation.filter_error import GainError, sampled_system, steady_gain

DT = 0.05


def _plant(seed: int = 3):
    rng = np.random.default_rng(seed)
    A = np.array([[-0.8, 1.0, 0.0], [-3.0, -1.1, 0.4], [0.2, 0.0, -2.0]])
    C = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.5]])
    F = np.diag([0.05, 0.3, 0.1]) + 0.02 * rng.standard_normal((3, 3))
    Rm = np.array([[4e-4, 5e-5], [5e-5, 1e-3]])
    return A, C, F, Rm


def _qd_by_quadrature(A, F, dt):
    return quad_vec(lambda s: expm(A * s) @ F @ F.T @ expm(A * s).T, 0.0, dt, epsabs=1e-15)[0]


def _kalman_loop(Phi, C, Qd, Rm, iterations=20000):
    """The time-varying Kalman filter's covariance recursion, until it stops changing."""
    P = np.eye(Phi.shape[0])
    for _ in range(iterations):
        S = C @ P @ C.T + Rm
        K = P @ C.T @ np.linalg.inv(S)
        P_new = Phi @ (P - K @ C @ P) @ Phi.T + Qd
        if np.max(np.abs(P_new - P)) < 1e-17:
            P = P_new
            break
        P = P_new
    S = C @ P @ C.T + Rm
    return P, P @ C.T @ np.linalg.inv(S), S


def test_sampled_system_matches_quadrature_of_the_noise_integral():
    A, _, F, _ = _plant()
    Phi, Qd = sampled_system(A, F, DT)
    np.testing.assert_allclose(Phi, expm(A * DT), rtol=1e-13)
    np.testing.assert_allclose(Qd, _qd_by_quadrature(A, F, DT), rtol=1e-9, atol=1e-16)


def test_gain_and_innovation_covariance_match_a_kalman_filter_loop_and_the_dare():
    A, C, F, Rm = _plant()
    Phi = expm(A * DT)
    Qd = _qd_by_quadrature(A, F, DT)
    P_loop, K_loop, S_loop = _kalman_loop(Phi, C, Qd, Rm)
    # the loop and scipy's DARE of the same filter agree: the reference is sound
    np.testing.assert_allclose(solve_discrete_are(Phi.T, C.T, Qd, Rm), P_loop, rtol=1e-8)
    # the innovation form: given the innovation covariance S, the same filter
    g = steady_gain(A, C, F, S_loop, DT)
    np.testing.assert_allclose(g.P, P_loop, rtol=1e-8)
    np.testing.assert_allclose(g.K, K_loop, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(g.measurement_noise, Rm, rtol=1e-8, atol=1e-14)
    assert np.all(np.diag(g.KC) < 1.0)


def test_gain_derivative_matches_central_differences_of_the_riccati_solution():
    A, C, F, Rm = _plant()
    R = _kalman_loop(expm(A * DT), C, _qd_by_quadrature(A, F, DT), Rm)[2]
    dA = np.array([[0.1, 0.0, 0.0], [0.3, -0.2, 0.0], [0.0, 0.1, 0.05]])
    dC = np.array([[0.0, 0.1, 0.0], [0.2, 0.0, -0.1]])
    dF = np.diag([0.01, 0.02, -0.03])

    def K_at(e):
        return steady_gain(A + e * dA, C + e * dC, F + e * dF, R, DT).K

    eps = 1e-5
    fd = (K_at(eps) - K_at(-eps)) / (2 * eps)
    g = steady_gain(A, C, F, R, DT)
    exact = g.derivative(dA, dC, dF @ F.T + F @ dF.T)
    np.testing.assert_allclose(exact, fd, rtol=1e-6, atol=1e-9 * np.abs(fd).max())


def test_gain_derivative_along_the_innovation_covariance_matches_central_differences():
    A, C, F, Rm = _plant()
    R = _kalman_loop(expm(A * DT), C, _qd_by_quadrature(A, F, DT), Rm)[2]
    dR = np.array([[2e-5, -1e-5], [-1e-5, 5e-5]])
    dA = np.array([[0.1, 0.0, 0.0], [0.3, -0.2, 0.0], [0.0, 0.1, 0.05]])

    def K_at(e, with_a=False):
        return steady_gain(A + (e * dA if with_a else 0.0), C, F, R + e * dR, DT).K

    eps = 1e-3
    g = steady_gain(A, C, F, R, DT)
    fd = (K_at(eps) - K_at(-eps)) / (2 * eps)
    np.testing.assert_allclose(g.derivative(np.zeros_like(A), np.zeros_like(C),
                                            np.zeros((3, 3)), dR),
                               fd, rtol=1e-6, atol=1e-9 * np.abs(fd).max())
    # with a change of A too: the two parts add
    fd2 = (K_at(eps, True) - K_at(-eps, True)) / (2 * eps)
    np.testing.assert_allclose(g.derivative(dA, np.zeros_like(C), np.zeros((3, 3)), dR), fd2,
                               rtol=1e-5, atol=1e-8 * np.abs(fd2).max())


def test_zero_process_noise_gives_a_zero_gain_and_zero_derivatives():
    A, C, _, _ = _plant()
    g = steady_gain(A, C, np.zeros((3, 3)), np.eye(2), DT)
    assert not np.any(g.K) and not np.any(g.P)
    assert not np.any(g.derivative(A, C, np.zeros((3, 3))))


def test_process_noise_too_large_for_the_innovation_covariance_is_a_gain_error():
    A, C, F, _ = _plant()
    with pytest.raises(GainError, match="F is too large"):
        steady_gain(A, C, 100.0 * F, 1e-6 * np.eye(2), DT)
