"""The predictor-corrector against a direct filter loop of the exactly sampled system."""

import numpy as np
import pytest
from scipy.linalg import expm

import lftid
import lftid.cases.cubic_damper
from lftid.cases.short_period import (
    SHORT_PERIOD_CUBIC_TRUE,
    short_period_cubic,
    short_period_records,
)
from lftid.estimation.filter_error import (
    innovation_cost,
    innovation_covariance,
    run_filter,
    steady_gain,
)
from lftid.estimation.filter_error.compiled_predictor import compiled_prediction
from lftid.estimation.filter_error.estimator import _setup
from lftid.estimation.filter_error.problem import _gain, _Point, _runs
from lftid.grid import Grid, compiled_available, use_compiled
from tests.estimation.filter_error.short_period import DT, GUESS, TRUE, lft, matrices, state_space


def _direct_filter(A, B, C, K, x0, u, y):
    """``x~_{k+1} = Phi x^_k + Gam u_k`` (zero-order hold), ``nu_k = y_k - C x~_k``."""
    M = np.zeros((3, 3))
    M[:2, :2], M[:2, 2:] = A, B
    E = expm(M * DT)
    Phi, Gam = E[:2, :2], E[:2, 2:]
    x, nus = x0.copy(), []
    for k in range(y.shape[0]):
        nu = y[k] - C @ x
        nus.append(nu)
        x = Phi @ (x + K @ nu) + Gam[:, 0] * u[k, 0]
    return np.array(nus)


@pytest.mark.parametrize("make", [state_space, lft], ids=["statespace", "lft"])
def test_innovations_and_cost_match_a_direct_filter_loop(noisy, make):
    model = make()
    A, B = matrices(TRUE)
    C = np.eye(2)
    R = np.diag([1e-4, 4e-3])
    g = steady_gain(A, C, noisy.F, R, DT)
    rec = noisy.record
    grid = Grid.from_samples(rec.t, refine=4)
    x0 = np.array([0.01, -0.02])
    run = run_filter(model, model.parameter_vector(TRUE), x0, g.K, grid,
                     grid.evaluation_points(rec), rec.y)
    nu = _direct_filter(A, B, C, g.K, x0, rec.u, rec.y)
    # RK4 on the grid against the exact transition: agreement to its truncation error
    np.testing.assert_allclose(run.nu, nu, rtol=0, atol=1e-9)
    np.testing.assert_allclose(run.x_filt, run.x_pred + run.nu @ g.K.T, atol=1e-15)
    N = nu.shape[0]
    J = 0.5 * np.sum(nu @ np.linalg.inv(R) * nu) + 0.5 * N * np.log(np.linalg.det(R))
    assert innovation_cost([run.nu], R) == pytest.approx(J, rel=1e-9)
    np.testing.assert_allclose(innovation_covariance([run.nu], "full"), nu.T @ nu / N,
                               rtol=1e-7)


@pytest.mark.parametrize("make", [state_space, lft], ids=["statespace", "lft"])
def test_innovation_sensitivities_with_the_gain_terms_match_central_differences(noisy, make):
    model = make()
    s = _setup(model, noisy.record, None, {"alpha": 0.05, "q": 0.4}, True, ["q"], 2)
    R = np.diag([1e-4, 4e-3])
    pt = _Point(model.parameter_vector(GUESS), s.noise.guess, [np.array([0.0, 0.01])])
    refs = [np.zeros((noisy.record.n_samples, 2))]
    _assert_columns_match_central_differences(s, refs, pt, R)


def test_sensitivities_of_a_nonlinear_lft_match_central_differences():
    """A cubic damper in the loop: the gain's A, C averaged over a trajectory, dA/dth from
    the model's second derivatives."""
    model = lftid.cases.cubic_damper.cubic_damper()
    t = np.linspace(0.0, 6.0, 121)
    true = {"k": 4.0, "be": 0.5}
    rec = lftid.simulate(model, true, [0.5, 0.0], lftid.Record(t, 2.0 * np.sin(1.3 * t)),
                         integrator="RK4", refine=2).to_record(noise=0.01, seed=2)
    s = _setup(model, rec, None, [0.0, 0.2], True, "all", 2)
    pt = _Point(model.parameter_vector({"k": 3.5, "be": 0.7}), s.noise.guess,
                [np.array([0.4, 0.1])])
    refs = [lftid.simulate(model, true, [0.5, 0.0], rec, integrator="RK4", refine=2).x]
    R = np.diag([2e-2] * model.n_outputs)
    _assert_columns_match_central_differences(s, refs, pt, R)


def _assert_columns_match_central_differences(s, refs, pt, R):
    """Every innovation sensitivity column, gain terms included, against central
    differences of the whole predictor-corrector (the gain re-solved at each point)."""
    g, dK, _ = _gain(s, refs, pt, R, derivatives=True)
    dnu = _runs(s, pt, g, dK)[0].dnu
    p0 = pt.vector(s)
    for j, label in enumerate(s.labels):
        h = 1e-6 * max(abs(p0[j]), 1e-2)
        e = np.zeros_like(p0)
        e[j] = h

        def nu_at(d):
            q = pt.moved(s, d)
            return _runs(s, q, _gain(s, refs, q, R, derivatives=False)[0], None)[0].nu

        fd = (nu_at(e) - nu_at(-e)) / (2 * h)
        np.testing.assert_allclose(dnu[:, :, j], fd, rtol=0, atol=1e-6 * np.abs(fd).max(),
                                   err_msg=f"column {label}")


@pytest.mark.parametrize("nodes", [[0, 3, 6, 9], [0, 2, 5, 6]], ids=["uniform", "nonuniform"])
def test_composed_sample_maps_match_stepwise_rk4_of_the_variational_equation(nodes):
    """The batched affine maps of the sensitivities against RK4 of ``S' = A S + B`` taken
    step by step, stage by stage (the form the predictor used before batching)."""
    from lftid.estimation.filter_error.predictor import _sample_maps

    rng = np.random.default_rng(4)
    steps, n, cw, c = nodes[-1], 3, 2, 4
    fx = rng.normal(size=(steps, 4, n, n))
    fw = rng.normal(size=(steps, 4, n, cw))
    h = rng.uniform(0.01, 0.05, size=steps)
    T, U = _sample_maps(fx, fw, h, np.array(nodes), c)
    S0 = rng.normal(size=(n, c))
    for k in range(len(nodes) - 1):
        S = S0.copy()
        for j in range(nodes[k], nodes[k + 1]):
            A, B = fx[j], fw[j]
            s1 = A[0] @ S
            s1[:, :cw] += B[0]
            s2 = A[1] @ (S + 0.5 * h[j] * s1)
            s2[:, :cw] += B[1]
            s3 = A[2] @ (S + 0.5 * h[j] * s2)
            s3[:, :cw] += B[2]
            s4 = A[3] @ (S + h[j] * s3)
            s4[:, :cw] += B[3]
            S = S + h[j] / 6.0 * (s1 + 2.0 * s2 + 2.0 * s3 + s4)
        np.testing.assert_allclose(T[k] @ S0 + U[k], S, rtol=1e-13, atol=1e-13)


@pytest.mark.skipif(not compiled_available(), reason="the compiled loop needs numba")
@pytest.mark.parametrize("interpolation", ["linear", "zoh"])
def test_compiled_prediction_of_an_lft_equals_the_python_loop(interpolation):
    """The cubic short-period LFT: values and sensitivities to round-off, either path."""
    model = short_period_cubic()
    rec = short_period_records(1, variant="cubic", process_noise=0.03, n_samples=401,
                               duration=8.0, seed=3)[0]
    rec = lftid.Record(rec.t, rec.u, rec.y, inputs=["de"], outputs=["alpha", "q"],
                       interpolation=interpolation)
    w = model.parameter_vector({k: 1.1 * v for k, v in SHORT_PERIOD_CUBIC_TRUE.items()})
    grid = Grid.from_samples(rec.t, refine=2)
    ev = grid.evaluation_points(rec)
    K = np.array([[0.8, 0.01], [3.0, 0.2]])
    dK = np.random.default_rng(0).standard_normal((8, 2, 2)) * 0.1
    kw = dict(w_columns=np.arange(6), dK=dK, x_columns=np.array([1]))
    x0 = np.array([0.01, -0.02])
    assert compiled_prediction(model, w, x0, K, grid, ev, rec.y) is not None
    fast = run_filter(model, w, x0, K, grid, ev, rec.y, **kw)
    with use_compiled(False):
        slow = run_filter(model, w, x0, K, grid, ev, rec.y, **kw)
    assert np.abs(slow.x_pred[:, 0]).max() > 0.05  # where the cubic term matters
    for name in ("x_pred", "x_filt", "y_pred", "nu", "dnu"):
        np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), rtol=0,
                                   atol=1e-14, err_msg=name)


@pytest.mark.skipif(not compiled_available(), reason="the compiled loop needs numba")
def test_compiled_prediction_names_the_sample_where_it_diverged():
    model = short_period_cubic()
    rec = short_period_records(1, variant="cubic", n_samples=101, duration=2.0)[0]
    w = model.parameter_vector({**SHORT_PERIOD_CUBIC_TRUE, "Ma3": 1e6})  # softening: runs off
    grid = Grid.from_samples(rec.t, refine=2)
    with pytest.raises(FloatingPointError, match=r"non-finite after sample \d+ \(t = "):
        compiled_prediction(model, w, np.array([0.5, 0.0]), np.zeros((2, 2)), grid,
                            grid.evaluation_points(rec), rec.y)
