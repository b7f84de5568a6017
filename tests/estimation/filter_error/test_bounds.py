"""Cramer-Rao bounds with the innovation covariance estimated: the sensitivities to R, the Schur
complement, and the bounds against the curvature of an independently written likelihood.

References: central differences of the predictor-corrector's innovations
along the entries of ``R``, and the numerical Hessian of the exact negative
log-likelihood of ``test_maximum_likelihood.py`` (scipy's DARE and a direct
filter loop, in the five parameters, ``ln F`` and the Cholesky factor of
the measurement noise).
"""

from __future__ import annotations

import numpy as np
import pytest

from lftid.cases.short_period import SHORT_PERIOD_TRUE, short_period
from lftid.estimation.filter_error import estimate_filter_error, run_filter, steady_gain
from lftid.estimation.filter_error.bounds import information_with_r_estimated, r_directions
from lftid.estimation.filter_error.estimator import _setup
from lftid.estimation.filter_error.problem import _gain, _Point, _runs
from tests.estimation.filter_error.short_period import GUESS, state_space
from tests.estimation.filter_error.test_maximum_likelihood import F_TRUE, NAMES, _nll, _record


def test_r_directions_are_the_free_entries_of_the_innovation_covariance():
    assert len(r_directions("diagonal", 3)) == 3 and len(r_directions("full", 3)) == 6
    full = r_directions("full", 2)
    np.testing.assert_array_equal(full[1], [[0.0, 1.0], [1.0, 0.0]])
    assert all(np.array_equal(E, E.T) for E in full)


def _problem(noisy):
    model = state_space()
    s = _setup(model, noisy.record, None, {"alpha": 0.05, "q": 0.4}, True, ["q"], 2)
    pt = _Point(model.parameter_vector(GUESS), s.noise.guess, [np.array([0.0, 0.01])])
    refs = [np.zeros((noisy.record.n_samples, 2))]
    return s, pt, refs


def test_the_innovations_sensitivities_to_r_match_central_differences(noisy):
    s, pt, refs = _problem(noisy)
    R = np.array([[1e-4, 2e-5], [2e-5, 4e-3]])
    g = _gain(s, refs, pt, R, derivatives=False)[0]
    n, r = g.K.shape
    E = r_directions("full", r)[1]
    dKr = g.derivative(np.zeros((n, n)), np.zeros((r, n)), np.zeros((n, n)), dR=E)
    grid, ev = s.grids[0], s.evs[0]
    run = run_filter(s.model, pt.w, pt.x0[0], g.K, grid, ev, s.ys[0],
                     w_columns=np.zeros(0, dtype=int), dK=dKr[None])

    def nu_at(e):
        K = _gain(s, refs, pt, R + e * E, derivatives=False)[0].K
        return run_filter(s.model, pt.w, pt.x0[0], K, grid, ev, s.ys[0]).nu

    h = 1e-3 * R[0, 0]
    fd = (nu_at(h) - nu_at(-h)) / (2 * h)
    np.testing.assert_allclose(run.dnu[:, :, 0], fd, rtol=1e-5, atol=1e-7 * np.abs(fd).max())


def test_the_information_is_the_schur_complement_of_the_joint_one(noisy):
    s, pt, refs = _problem(noisy)
    R = np.array([[1e-4, 2e-5], [2e-5, 4e-3]])
    g, dK, _ = _gain(s, refs, pt, R, derivatives=True)
    V = information_with_r_estimated(s, pt, g, dK, R, "diagonal")
    # R held: the innovations' information alone
    L = np.linalg.inv(np.linalg.cholesky(R))
    J = np.concatenate([np.einsum("ij,njc->nic", L, r.dnu).reshape(-1, dK.shape[0])
                        for r in _runs(s, pt, g, dK)])
    held = J.T @ J
    # the joint information by hand: columns for R's two variances, and their own term
    n, r = g.K.shape
    cols = []
    for E in r_directions("diagonal", r):
        dKr = g.derivative(np.zeros((n, n)), np.zeros((r, n)), np.zeros((n, n)), dR=E)
        run = run_filter(s.model, pt.w, pt.x0[0], g.K, s.grids[0], s.evs[0], s.ys[0],
                         w_columns=np.zeros(0, dtype=int), dK=dKr[None])
        cols.append(np.einsum("ij,nj->ni", L, run.dnu[:, :, 0]).reshape(-1))
    Jr = np.stack(cols, axis=1)
    Ri = np.linalg.inv(R)
    N = s.n_samples
    Irr = Jr.T @ Jr + 0.5 * N * np.array([[np.trace(Ri @ Ea @ Ri @ Eb)
                                            for Eb in r_directions("diagonal", r)]
                                           for Ea in r_directions("diagonal", r)])
    Ipr = J.T @ Jr
    np.testing.assert_allclose(V, held - Ipr @ np.linalg.solve(Irr, Ipr.T), rtol=1e-9,
                               atol=1e-12 * np.abs(held).max())
    # estimating R costs information: V is below the held one
    assert np.all(np.linalg.eigvalsh(held - V) > -1e-9 * np.abs(held).max())


@pytest.mark.slow
def test_bounds_with_r_estimated_follow_the_independent_likelihoods_curvature():
    record = _record(SHORT_PERIOD_TRUE, F_TRUE)
    guess = {k: 1.05 * SHORT_PERIOD_TRUE[k] for k in NAMES}
    kw = dict(process_noise={"alpha": 0.005}, tol=1e-9, max_iterations=200)
    est = estimate_filter_error(short_period(), record, guess, **kw)
    held = estimate_filter_error(short_period(), record, guess,
                                 noise_covariance=est.noise_covariance, **kw)
    th = np.array([est.params[k] for k in NAMES])
    F = est.process_noise["F[alpha]"]
    A = np.array([[th[0], 1.0], [th[1], th[2]]])
    Rm = steady_gain(A, np.eye(2), np.diag([F, 0.0]), est.noise_covariance,
                     0.02).measurement_noise
    C = np.linalg.cholesky(Rm)
    v0 = np.array([*th, np.log(F), np.log(C[0, 0]), np.log(C[1, 1]), C[1, 0]])
    u, y = record.u[:, 0], record.y
    h = 1e-4 * np.maximum(np.abs(v0), 1e-2)
    h[8] = 1e-4 * np.sqrt(Rm[1, 1])
    n = v0.size
    H = np.zeros((n, n))
    for i in range(n):
        for j in range(i, n):
            ei, ej = np.eye(n)[i] * h[i], np.eye(n)[j] * h[j]
            H[i, j] = H[j, i] = (_nll(v0 + ei + ej, u, y) - _nll(v0 + ei - ej, u, y)
                                 - _nll(v0 - ei + ej, u, y) + _nll(v0 - ei - ej, u, y)
                                 ) / (4 * h[i] * h[j])
    se = np.sqrt(np.diag(2.0 * np.linalg.inv(H)))  # _nll is -2 ln L
    ref = {**dict(zip(NAMES, se[:5], strict=True)), "F[alpha]": F * se[5]}
    for k in NAMES:  # the parameters hardly trade off with R
        assert est.standard_errors[k] == pytest.approx(ref[k], rel=0.03), k
    # F does: held, its bound is 0.64 of the curvature's on this record; estimated, 0.86
    ratio = est.standard_errors["F[alpha]"] / ref["F[alpha]"]
    ratio_held = held.standard_errors["F[alpha]"] / ref["F[alpha]"]
    assert abs(np.log(ratio)) < 0.5 * abs(np.log(ratio_held)), (ratio, ratio_held)
