"""HFB-320 flight test: maximum-likelihood estimation against an independent solver.

The independent estimate uses none of lftid's numerics: the model equations
of the data set's README written out in numpy, a classical Runge-Kutta
integration at a finer step than lftid's grid, finite-difference Jacobians
and ``scipy.optimize.least_squares``, with the noise covariance R
re-estimated between least-squares solves (the relaxation form of the
maximum-likelihood output-error method). lftid must agree within one
standard error for every parameter.
"""

import math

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


def _stage_inputs(t, u, sub):
    """The inputs at every RK4 stage time, interpolated once (they do not depend on w)."""
    h = np.diff(t)[:, None] / sub
    s0 = t[:-1, None] + np.arange(sub)[None, :] * h                # (N-1, sub)
    times = s0[..., None] + np.array([0.0, 0.5, 1.0]) * h[..., None]  # (N-1, sub, 3)
    return h[:, 0], np.stack([np.interp(times, t, u[:, k]) for k in (0, 1)], axis=-1)


def _float_rhs(w, V, al, th, q, de, Fe):
    """:func:`readme_model`'s state derivative on Python floats (the same equations)."""
    CD0, CDV, CDal, CL0, CLV, CLal, Cm0, CmV, Cmal, Cmq, Cmde = w
    g, Sm, ScIy, ltIy, V0, m, sT, rho, c = (9.80665, 4.028e-3, 8.0027e-4, -7.0153e-6, 104.67,
                                            7472.0, 0.0524, 0.792, 1.215)
    qbar = 0.5 * rho * V * V
    CD = CD0 + CDV * V / V0 + CDal * al
    CL = CL0 + CLV * V / V0 + CLal * al
    Cm = Cm0 + CmV * V / V0 + Cmal * al + Cmq * q * c / V0 + Cmde * de
    dV = -Sm * qbar * CD + Fe * math.cos(al + sT) / m + g * math.sin(al - th)
    dal = (-Sm * qbar * CL / V - Fe * math.sin(al + sT) / (m * V) + q
           + g * math.cos(al - th) / V)
    return dV, dal, q, ScIy * qbar * Cm + ltIy * Fe


_STAGE_INPUTS: dict = {}


def independent_simulation(w, t, u, sub=4):
    """RK4 of the README's equations (``sub`` steps per sample), outputs by readme_model."""
    key = (id(t), id(u), sub)
    if key not in _STAGE_INPUTS:
        _STAGE_INPUTS[key] = _stage_inputs(t, u, sub)
    h_all, ui = _STAGE_INPUTS[key]
    wf = [float(v) for v in w]
    x = [float(HFB320_X0[k]) for k in ("V", "alpha", "theta", "q")]
    states = np.empty((t.size, 4))
    for i in range(t.size):
        states[i] = x
        if i + 1 == t.size:
            break
        h = float(h_all[i])
        for j in range(sub):
            (a0, b0), (am, bm), (a1, b1) = ui[i, j].tolist()
            k1 = _float_rhs(wf, *x, a0, b0)
            k2 = _float_rhs(wf, *[xi + 0.5 * h * ki for xi, ki in zip(x, k1, strict=True)], am, bm)
            k3 = _float_rhs(wf, *[xi + 0.5 * h * ki for xi, ki in zip(x, k2, strict=True)], am, bm)
            k4 = _float_rhs(wf, *[xi + h * ki for xi, ki in zip(x, k3, strict=True)], a1, b1)
            x = [xi + h / 6 * (p1 + 2 * p2 + 2 * p3 + p4)
                 for xi, p1, p2, p3, p4 in zip(x, k1, k2, k3, k4, strict=True)]
    return np.array([readme_model(w, xs, *ui_)[1] for xs, ui_ in zip(states, u, strict=True)])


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
    assert any(f.kind == "correlation" and f.components == ("CD0", "CDV") for f in res.flags)
