"""The extended Kalman filter of the filter error method, against independent computations."""

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

import lftid
from lftid.cases.short_period import (
    SHORT_PERIOD_CUBIC_TRUE,
    SHORT_PERIOD_X0,
    short_period_cubic,
    short_period_records,
)
from lftid.estimation.filter_error import estimate_filter_error, sampled_system
from lftid.estimation.filter_error import estimator as fe
from lftid.estimation.filter_error import extended_estimator as xe
from lftid.estimation.filter_error.extended import time_varying_gain, transition_maps
from lftid.estimation.filter_error.problem import _gain, _runs

NAMES = ["Za", "Ma", "Mq", "Zd", "Md", "Ma3"]


def _stable_maps(N, n=2, c=3, seed=0):
    """A stable, slowly varying T_k with Q_k, C_k and random directions of change."""
    rng = np.random.default_rng(seed)
    A = np.array([[-1.2, 1.0], [-6.0, -1.8]])
    T, Q = [], []
    for k in range(N - 1):
        Ak = A + 0.3 * np.sin(0.05 * k) * np.array([[0.0, 0.0], [1.0, 0.0]])
        Phi, Qd = sampled_system(Ak, np.diag([0.03, 0.0]), 0.02)
        T.append(Phi)
        Q.append(Qd)
    C = np.repeat(np.eye(n)[None], N, axis=0) + 0.01 * rng.standard_normal((N, n, n))
    sym = rng.standard_normal((c, n, n))
    return (np.array(T), np.array(Q), C, np.diag([1e-6, 4e-6]),
            1e-2 * rng.standard_normal((N - 1, c, n, n)),
            1e-7 * np.repeat((sym + sym.transpose(0, 2, 1))[None], N - 1, axis=0),
            0.1 * rng.standard_normal((N, c, n, n)),
            1e-6 * np.array([np.diag([1.0, 0.0]), np.zeros((n, n)), np.diag([0.5, 2.0])]))


def test_time_varying_gain_derivatives_equal_central_differences_over_a_long_record():
    # 600 samples: long enough for an antisymmetric part of dP, if it were left to grow,
    # to show (it did, before dP was symmetrized: 1 % by sample 500)
    T, Q, C, Rm, dT, dQ, dC, dRm = _stable_maps(600)
    tv = time_varying_gain(T, Q, C, Rm, dT=dT, dQ=dQ, dC=dC, dRm=dRm)
    for j in range(dT.shape[1]):
        h = 1e-4
        plus = time_varying_gain(T + h * dT[:, j], Q + h * dQ[:, j], C + h * dC[:, j],
                                 Rm + h * dRm[j])
        minus = time_varying_gain(T - h * dT[:, j], Q - h * dQ[:, j], C - h * dC[:, j],
                                  Rm - h * dRm[j])
        for got, p, m in ((tv.dK[:, j], plus.K, minus.K), (tv.dS[:, j], plus.S, minus.S)):
            fd = (p - m) / (2 * h)
            assert np.max(np.abs(got - fd)) <= 1e-6 * np.max(np.abs(fd))


def test_time_varying_gain_settles_on_the_discrete_riccati_solution_of_a_constant_system():
    A = np.array([[-1.2, 1.0], [-6.0, -1.8]])
    Phi, Qd = sampled_system(A, np.diag([0.03, 0.01]), 0.02)
    N = 3000
    C = np.repeat(np.eye(2)[None], N, axis=0)
    Rm = np.diag([1e-6, 4e-6])
    tv = time_varying_gain(np.repeat(Phi[None], N - 1, 0), np.repeat(Qd[None], N - 1, 0), C, Rm)
    P = solve_discrete_are(Phi.T, np.eye(2), Qd, Rm)
    np.testing.assert_allclose(tv.P[-1], P, rtol=1e-9, atol=1e-12 * np.abs(P).max())
    np.testing.assert_allclose(tv.K[-1], P @ np.linalg.inv(P + Rm), rtol=1e-8)


def _linear_case():
    model = lftid.StateSpaceModel(
        {"alpha": "Za*alpha + q + Zd*de", "q": "Ma*alpha + Mq*q + Md*de"},
        {"alpha_m": "alpha", "q_m": "q"}, inputs=["de"],
        parameters=["Za", "Ma", "Mq", "Zd", "Md"])
    w = np.array([-1.2, -4.0, -1.5, -0.1, -6.0])
    t = 0.02 * np.arange(201)
    rec = lftid.Record(t, np.sin(t)[:, None], np.zeros((201, 2)), inputs=["de"],
                       outputs=["alpha_m", "q_m"])
    return model, w, rec


def test_transition_maps_of_a_linear_model_equal_the_exponential_and_van_loans_integral():
    model, w, rec = _linear_case()
    grid = lftid.grid.Grid.from_samples(rec.t, refine=4)
    ev = grid.evaluation_points(rec)
    stages = np.zeros((grid.n_steps, 4, 2))  # a linear model's Jacobian is the same anywhere
    F = np.diag([0.02, 0.15])
    T, Q, _, _ = transition_maps(model, w, grid, ev, stages, F @ F.T)
    Phi, Qd = sampled_system(np.array([[-1.2, 1.0], [-4.0, -1.5]]), F, 0.02)
    np.testing.assert_allclose(T, np.broadcast_to(Phi, T.shape), rtol=0, atol=1e-10)
    np.testing.assert_allclose(Q, np.broadcast_to(Qd, Q.shape), rtol=0,
                               atol=1e-8 * np.abs(Qd).max())


def test_transition_map_derivatives_equal_central_differences_in_the_parameters():
    model = short_period_cubic()
    recs = short_period_records(1, variant="cubic", process_noise=0.03, n_samples=101,
                                duration=2.0, seed=3)
    grid = lftid.grid.Grid.from_samples(recs[0].t, refine=2)
    ev = grid.evaluation_points(recs[0])
    rng = np.random.default_rng(1)
    stages = 0.05 * rng.standard_normal((grid.n_steps, 4, 2))
    w = model.parameter_vector(SHORT_PERIOD_CUBIC_TRUE)
    FF = np.diag([9e-4, 0.0])
    cols = np.arange(w.size)
    dFF = np.zeros((w.size + 1, 2, 2))
    dFF[-1, 0, 0] = 1.0
    _, _, dT, dQ = transition_maps(model, w, grid, ev, stages, FF,
                                   derivatives=(cols, w.size + 1, dFF))
    for j in range(w.size + 1):
        h = 1e-6 * (abs(w[j]) if j < w.size else 1e-3)
        wp, wm = w.copy(), w.copy()
        if j < w.size:
            wp[j] += h
            wm[j] -= h
        Tp, Qp, _, _ = transition_maps(model, wp, grid, ev, stages, FF + h * dFF[j])
        Tm, Qm, _, _ = transition_maps(model, wm, grid, ev, stages, FF - h * dFF[j])
        np.testing.assert_allclose(dT[:, j], (Tp - Tm) / (2 * h), rtol=0, atol=1e-7)
        scale = max(np.abs(dQ[:, j]).max(), 1e-30)
        np.testing.assert_allclose(dQ[:, j], (Qp - Qm) / (2 * h), rtol=0, atol=1e-6 * scale)


def _independent_ekf_nll(p, F2, rm, u, y, h, refine, second=0.0):
    """A continuous-discrete EKF of the cubic short period in plain numpy (mean and
    covariance by RK4 between samples, the input interpolated linearly); ``second=1``:
    the mean with ``E[alpha^3] = m^3 + 3 m P_aa`` (a second-order filter)."""
    def f(a, q, uu, Paa):
        return np.array([p[0] * a + q + p[3] * uu,
                         p[1] * a + p[5] * (a**3 + 3.0 * second * a * Paa) + p[2] * q
                         + p[4] * uu])

    def dP(a, P):
        A = np.array([[p[0], 1.0], [p[1] + 3.0 * p[5] * a * a, p[2]]])
        return A @ P + P @ A.T + np.diag([F2, 0.0])

    m = np.array([SHORT_PERIOD_X0["alpha"], SHORT_PERIOD_X0["q"]])
    P, J, hs = np.zeros((2, 2)), 0.0, h / refine
    for k in range(y.shape[0]):
        S = P + np.diag(rm)
        nu = y[k] - m
        J += 0.5 * (nu @ np.linalg.solve(S, nu) + np.log(np.linalg.det(S)))
        K = P @ np.linalg.inv(S)
        m, P = m + K @ nu, P - K @ P
        if k == y.shape[0] - 1:
            break
        du = (u[k + 1] - u[k]) / refine
        for i in range(refine):
            u0 = u[k] + i * du
            k1, c1 = f(*m, u0, P[0, 0]), dP(m[0], P)
            m2, P2 = m + 0.5 * hs * k1, P + 0.5 * hs * c1
            k2, c2 = f(*m2, u0 + 0.5 * du, P2[0, 0]), dP(m2[0], P2)
            m3, P3 = m + 0.5 * hs * k2, P + 0.5 * hs * c2
            k3, c3 = f(*m3, u0 + 0.5 * du, P3[0, 0]), dP(m3[0], P3)
            m4, P4 = m + hs * k3, P + hs * c3
            k4, c4 = f(*m4, u0 + du, P4[0, 0]), dP(m4[0], P4)
            m = m + hs / 6.0 * (k1 + 2.0 * (k2 + k3) + k4)
            P = P + hs / 6.0 * (c1 + 2.0 * (c2 + c3) + c4)
    return J


@pytest.fixture(scope="module")
def cubic_record():
    return short_period_records(1, variant="cubic", process_noise=0.03, n_samples=501,
                                duration=10.0, seed=2031, refine=4)[0]


def _setup_at_truth(record, F=0.03):
    model = short_period_cubic()
    s = fe._setup(model, record, None, {"alpha": F}, True, "none", 2)
    pt = fe._Point(model.parameter_vector(SHORT_PERIOD_CUBIC_TRUE), s.noise.guess.copy(),
                   [model.state_vector(SHORT_PERIOD_X0)])
    R = np.diag([2e-5, 5e-6])
    runs = _runs(s, pt, _gain(s, [np.zeros((record.t.size, 2))], pt, R, False)[0], None)
    return model, s, pt, runs


@pytest.mark.parametrize("second", [False, True])
def test_extended_likelihood_equals_an_independent_ekf_run_on_its_own_trajectory(
        cubic_record, second):
    rel = 1e-9
    _, s, pt, runs = _setup_at_truth(cubic_record)
    q = xe._XPoint(pt, np.array([1e-6, 4e-6]))
    fs = xe._filter(s, q, runs, False, second)
    for _ in range(4):  # relinearized along its own trajectory: the extended filter
        fs = xe._filter(s, q, [f.run for f in fs], False, second)
    got = xe.likelihood(fs)
    ref = _independent_ekf_nll(pt.w, 0.03**2, q.rm, cubic_record.u[:, 0], cubic_record.y,
                               0.02, 2, 1.0 if second else 0.0)
    assert got == pytest.approx(ref, rel=rel)
    if second:  # and the term matters at that tolerance: it is not the extended filter's
        assert abs(got - _independent_ekf_nll(pt.w, 0.03**2, q.rm, cubic_record.u[:, 0],
                                              cubic_record.y, 0.02, 2)) > 10 * rel * abs(ref)


def test_second_order_term_of_the_cubic_is_three_ma3_alpha_times_its_variance(cubic_record):
    from lftid.estimation.filter_error.extended import second_order_forcing

    model, s, pt, runs = _setup_at_truth(cubic_record)
    q = xe._XPoint(pt, np.array([1e-6, 4e-6]))
    tv = xe._filter(s, q, runs, False)[0].gain
    st = runs[0].stages
    FF = np.diag([0.03**2, 0.0])
    c = second_order_forcing(model, pt.w, s.grids[0], s.evs[0], st, tv, FF)
    # P at each stage: the RK4 stage values of P' = A P + P A' + F F' from P^_k, A the
    # cubic's Jacobian at the stage state, written out here
    Za, Ma, Mq, _, _, Ma3 = (SHORT_PERIOD_CUBIC_TRUE[k] for k in NAMES)
    h, m = 0.01, 2
    want = np.zeros_like(st)
    for k in range(tv.P.shape[0] - 1):
        P = tv.P[k] - tv.K[k] @ tv.S[k] @ tv.K[k].T
        for i in range(m):
            j = k * m + i
            Ps, X, ks = [], P, []
            for stage, a in enumerate((0.5, 0.5, 1.0, None)):
                Ps.append(X)
                A = np.array([[Za, 1.0], [Ma + 3 * Ma3 * st[j, stage, 0] ** 2, Mq]])
                ks.append(A @ X + X @ A.T + FF)
                if a is not None:
                    X = P + a * h * ks[-1]
            P = P + h / 6 * (ks[0] + 2 * ks[1] + 2 * ks[2] + ks[3])
            want[j, :, 1] = [3 * Ma3 * st[j, g, 0] * Ps[g][0, 0] for g in range(4)]
    np.testing.assert_allclose(c, want, rtol=1e-9, atol=1e-15)


def test_extended_filter_sensitivities_equal_central_differences(cubic_record):
    _, s, pt, runs = _setup_at_truth(cubic_record)
    q = xe._XPoint(pt, np.array([1e-6, 4e-6]))
    fd_ = xe._filter(s, q, runs, derivatives=True)[0]
    v = q.vector(s)
    for j in range(v.size):
        h = 1e-5 * abs(v[j])
        d = np.zeros(v.size)
        d[j] = h
        p = xe._filter(s, q.moved(s, d), runs, derivatives=False)[0]
        m = xe._filter(s, q.moved(s, -d), runs, derivatives=False)[0]
        for got, a, b in ((fd_.run.dnu[:, :, j], p.run.nu, m.run.nu),
                          (fd_.gain.dS[:, j], p.gain.S, m.gain.S)):
            fd = (a - b) / (2 * h)
            assert np.max(np.abs(got - fd)) <= 1e-5 * max(np.max(np.abs(fd)), 1e-300), j


def test_extended_estimate_of_a_linear_plant_is_the_steady_state_estimate_within_its_bounds():
    rec = short_period_records(1, variant="linear", process_noise=0.01, n_samples=751,
                               duration=15.0, seed=7)[0]
    model = lftid.cases.short_period.short_period()
    guess = {k: 1.05 * v for k, v in lftid.cases.short_period.SHORT_PERIOD_TRUE.items()}
    kw = dict(x0=SHORT_PERIOD_X0, process_noise={"alpha": 0.005})
    steady = estimate_filter_error(model, rec, guess, **kw)
    ext = estimate_filter_error(model, rec, guess, gain="extended", **kw)
    assert steady.converged and ext.converged
    assert ext.options["gain"] == "extended" and "R[alpha]" in ext.labels
    for k in [*guess, "F[alpha]"]:
        a = {**steady.params, **steady.process_noise}[k]
        b = {**ext.params, **ext.process_noise}[k]
        # the filters differ over the start-up transient (the extended one starts from
        # P = 0) and in their noise model (R_m diagonal, against a full innovation R)
        assert abs(a - b) < 0.25 * steady.standard_errors[k], k
        assert ext.standard_errors[k] == pytest.approx(steady.standard_errors[k], rel=0.1), k
    assert "R[alpha]" in ext.summary() and "R (innovation" not in ext.summary()


def test_extended_gain_is_refused_with_output_error_or_a_fixed_r(cubic_record):
    model = short_period_cubic()
    with pytest.raises(ValueError, match="noise='measurement'"):
        lftid.estimate(model, cubic_record, SHORT_PERIOD_CUBIC_TRUE, gain="extended")
    with pytest.raises(ValueError, match="`gain` must be"):
        estimate_filter_error(model, cubic_record, SHORT_PERIOD_CUBIC_TRUE,
                              process_noise={"alpha": 0.01}, gain="ekf")
    with pytest.raises(ValueError, match="noise_covariance"):
        estimate_filter_error(model, cubic_record, SHORT_PERIOD_CUBIC_TRUE,
                              process_noise={"alpha": 0.01}, gain="extended",
                              noise_covariance=np.eye(2))


def test_compiled_recursion_equals_the_numpy_loop():
    from lftid.grid import compiled_available, use_compiled
    if not compiled_available():
        pytest.skip("numba is not installed")
    T, Q, C, Rm, dT, dQ, dC, dRm = _stable_maps(300)
    with use_compiled(True):
        a = time_varying_gain(T, Q, C, Rm, dT=dT, dQ=dQ, dC=dC, dRm=dRm)
        a0 = time_varying_gain(T, Q, C, Rm)
    with use_compiled(False):
        b = time_varying_gain(T, Q, C, Rm, dT=dT, dQ=dQ, dC=dC, dRm=dRm)
    for x, y in ((a.K, b.K), (a.S, b.S), (a.P, b.P), (a.dK, b.dK), (a.dS, b.dS),
                 (a0.K, b.K)):
        np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-14 * np.abs(y).max())


@pytest.mark.parametrize("gain", ["steady", "extended", "second-order"])
def test_filter_states_reproduce_the_estimates_predictions(cubic_record, gain):
    from lftid.estimation.filter_error import filter_states

    model = short_period_cubic()
    guess = {k: 1.05 * v for k, v in SHORT_PERIOD_CUBIC_TRUE.items()}
    est = lftid.estimate(model, cubic_record, guess, x0=SHORT_PERIOD_X0, noise="process",
                         process_noise={"alpha": 0.005}, gain=gain, tol=1e-8)
    assert est.converged
    (fs,) = filter_states(model, est, cubic_record)
    np.testing.assert_allclose(fs.y_pred, est.fitted[0], rtol=0,
                               atol=1e-6 * np.abs(est.fitted[0]).max())
    np.testing.assert_array_equal(fs.innovations, cubic_record.y - fs.y_pred)
    # the filter corrects towards the measurements: its states fit them better
    assert np.std(cubic_record.y - fs.x_filt) < np.std(fs.innovations)
    if gain == "steady":
        np.testing.assert_array_equal(fs.S[-1], est.noise_covariance)
        assert fs.P is None
    else:  # S_k = C P_k C' + R_m with C = I: the measurement noise plus the prediction's
        np.testing.assert_allclose(fs.S, fs.P + est.noise_covariance, rtol=1e-12)
        assert np.all(np.linalg.eigvalsh(fs.S) > 0)


def test_filter_states_refuse_an_output_error_estimate_and_a_wrong_record_count(
        cubic_record):
    from lftid.estimation.filter_error import filter_states

    model = short_period_cubic()
    oe = lftid.estimate(model, cubic_record, SHORT_PERIOD_CUBIC_TRUE, x0=SHORT_PERIOD_X0,
                        max_steps=1)
    with pytest.raises(ValueError, match="not a filter error estimate"):
        filter_states(model, oe, cubic_record)
    fe_est = lftid.estimate(model, cubic_record, SHORT_PERIOD_CUBIC_TRUE, x0=SHORT_PERIOD_X0,
                            noise="process", process_noise={"alpha": 0.03}, max_steps=1)
    with pytest.raises(ValueError, match="holds 2 records"):
        filter_states(model, fe_est, [cubic_record, cubic_record])


def test_a_vanishing_measurement_variance_is_held_at_its_bound_with_a_warning():
    # two 10 s records with their initial states estimated: the likelihood drives
    # R[alpha] towards 0 (the data do not separate alpha's measurement noise from the
    # process noise on alpha'); unheld, S_0 = R_m lost its conditioning and the
    # iteration reported overflowing sensitivities
    recs = short_period_records(2, variant="cubic", process_noise=0.03, n_samples=501,
                                duration=10.0, seed=5)
    guess = {k: 1.05 * v for k, v in SHORT_PERIOD_CUBIC_TRUE.items()}
    kw = dict(x0={"alpha": 0.01, "q": 0.0}, estimate_x0="all", noise="process",
              process_noise={"alpha": 0.005})
    est = lftid.estimate(short_period_cubic(), recs, guess, gain="extended", **kw)
    assert est.converged, est.message
    assert any("alpha is held at its lower bound" in w for w in est.warnings)
    # the bound: that fraction of the steady-state estimate's innovation variance
    steady = lftid.estimate(short_period_cubic(), recs, guess, **kw)
    bound = xe._RM_BOUND * steady.noise_covariance[0, 0]
    assert est.noise_covariance[0, 0] == pytest.approx(bound, rel=1e-12)
    assert est.noise_covariance[1, 1] > 10 * bound   # q's is not at its bound
    assert np.all(np.isfinite(list(est.standard_errors.values())))


def test_second_order_term_of_a_state_space_model_equals_the_lfts(cubic_record):
    # the same plant written as equations: the term comes from each kind's own Jacobian
    # derivative, so the two must agree at the same stages and covariances
    from lftid.estimation.filter_error.extended import second_order_forcing

    lft, s, pt, runs = _setup_at_truth(cubic_record)
    ss = lftid.StateSpaceModel(
        {"alpha": "Za*alpha + q + Zd*de", "q": "Ma*alpha + Ma3*alpha**3 + Mq*q + Md*de"},
        {"alpha": "alpha", "q": "q"}, inputs=["de"], parameters=NAMES)
    assert list(ss.parameter_names) == list(lft.parameter_names)
    q = xe._XPoint(pt, np.array([1e-6, 4e-6]))
    tv = xe._filter(s, q, runs, False)[0].gain
    FF = np.diag([0.03**2, 0.0])
    args = (pt.w, s.grids[0], s.evs[0], runs[0].stages, tv, FF)
    c_lft = second_order_forcing(lft, *args)
    c_ss = second_order_forcing(ss, *args)
    assert np.abs(c_lft).max() > 0
    np.testing.assert_allclose(c_ss, c_lft, rtol=1e-10, atol=1e-16)
