"""HFB-320 flight test: maximum-likelihood estimation against an independent solver.

The independent estimate uses none of lftid's numerics: the model equations
of the data set's README written out in numpy, a classical Runge-Kutta
integration at a finer step than lftid's grid, finite-difference Jacobians
and ``scipy.optimize.least_squares``, with the noise covariance R
re-estimated between least-squares solves (the relaxation form of the
maximum-likelihood output-error method). lftid must agree within one
standard error for every parameter.
"""

import numpy as np
import pytest
from scipy.optimize import least_squares

import lftid
from lftid.cases.hfb320 import HFB320_START, HFB320_X0, hfb320_model, load_hfb320

NAMES = list(HFB320_START)


@pytest.fixture(scope="module")
def data():
    try:
        return load_hfb320()
    except FileNotFoundError as exc:
        pytest.skip(f"HFB-320 data folder absent: {exc}")


def readme_model(w, x, de, Fe):
    """The README's equations in numpy; x = (V, alpha, theta, q)."""
    CD0, CDV, CDal, CL0, CLV, CLal, Cm0, CmV, Cmal, Cmq, Cmde = w
    g, Sm, ScIy, ltIy, V0, m, sT, rho, c = (9.80665, 4.028e-3, 8.0027e-4, -7.0153e-6, 104.67,
                                            7472.0, 0.0524, 0.792, 1.215)
    V, al, th, q = x
    qbar = 0.5 * rho * V**2
    CD = CD0 + CDV * V / V0 + CDal * al
    CL = CL0 + CLV * V / V0 + CLal * al
    Cm = Cm0 + CmV * V / V0 + Cmal * al + Cmq * q * c / V0 + Cmde * de
    dV = -Sm * qbar * CD + Fe * np.cos(al + sT) / m + g * np.sin(al - th)
    dal = -Sm * qbar * CL / V - Fe * np.sin(al + sT) / (m * V) + q + g * np.cos(al - th) / V
    dq = ScIy * qbar * Cm + ltIy * Fe
    ax = Sm * qbar * (CL * np.sin(al) - CD * np.cos(al)) + Fe * np.cos(sT) / m
    az = Sm * qbar * (-CL * np.cos(al) - CD * np.sin(al)) - Fe * np.sin(sT) / m
    return np.array([dV, dal, q, dq]), np.array([V, al, th, q, dq, ax, az])


def independent_simulation(w, t, u, sub=4):
    x = np.array([HFB320_X0[k] for k in ("V", "alpha", "theta", "q")])
    out = np.empty((t.size, 7))
    for i in range(t.size):
        out[i] = readme_model(w, x, *u[i])[1]
        if i + 1 == t.size:
            break
        h = (t[i + 1] - t[i]) / sub
        for j in range(sub):
            s0 = t[i] + j * h
            ui = [np.interp(s0 + f * h, t, u[:, k]) for f in (0, 0.5, 1) for k in (0, 1)]
            k1 = readme_model(w, x, *ui[0:2])[0]
            k2 = readme_model(w, x + 0.5 * h * k1, *ui[2:4])[0]
            k3 = readme_model(w, x + 0.5 * h * k2, *ui[2:4])[0]
            k4 = readme_model(w, x + h * k3, *ui[4:6])[0]
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return out


@pytest.fixture(scope="module")
def lftid_estimates(data):
    rec = lftid.Record(data["t"], data["u"], data["y"], inputs=data["input_names"],
                       outputs=data["output_names"])
    return {m: lftid.estimate(hfb320_model(), rec, HFB320_START, x0=HFB320_X0, method=m,
                              weights="ml", refine=2)
            for m in ("ql2", "tangent-hyperbolas", "kogan")}


def test_every_method_converges_to_the_same_ml_estimate(lftid_estimates):
    ref = lftid_estimates["kogan"]
    for res in lftid_estimates.values():
        assert res.converged, res.message
        for k in NAMES:
            assert abs(res.params[k] - ref.params[k]) < 0.05 * ref.standard_errors[k]


def test_lftid_agrees_with_independent_least_squares_within_one_standard_error(
        data, lftid_estimates):
    t, u, y = data["t"], data["u"], data["y"]
    w = np.array([HFB320_START[k] for k in NAMES])
    for _ in range(3):
        R = np.mean((y - independent_simulation(w, t, u)) ** 2, axis=0)
        scale = 1.0 / np.sqrt(R)
        w = least_squares(lambda v, s=scale: ((y - independent_simulation(v, t, u)) * s).ravel(),
                          w, x_scale="jac", xtol=1e-8, ftol=1e-8).x
    res = lftid_estimates["kogan"]
    for i, k in enumerate(NAMES):
        assert abs(res.params[k] - w[i]) < res.standard_errors[k], k


def test_ml_cost_and_flags_are_reported(lftid_estimates):
    res = lftid_estimates["ql2"]
    assert np.isfinite(res.det_r) and res.det_r > 0
    assert all(np.isfinite(list(res.standard_errors.values())))
    # the data hardly separate the constant and speed derivatives: flagged, not hidden
    assert any("CD0 and CDV" in f for f in res.flags)
