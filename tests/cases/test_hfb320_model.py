"""The HFB-320 benchmark: model transcription, exact derivatives, data, simulation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from lftid.cases.hfb320 import (
    HFB320_CONSTANTS,
    HFB320_START,
    HFB320_X0,
    hfb320_data_path,
    hfb320_model,
    load_hfb320,
)


@pytest.fixture(scope="module")
def model():
    return hfb320_model()


@pytest.fixture(scope="module")
def data():
    try:
        return load_hfb320()
    except FileNotFoundError as exc:
        pytest.skip(f"HFB-320 data folder absent (shared/data/flight/hfb320): {exc}")


def flight_points(model, n_points=5, seed=0):
    """The README's initial state, a few perturbations of it, and typical inputs."""
    rng = np.random.default_rng(seed)
    x0 = model.state_vector(HFB320_X0)
    x = x0 + rng.normal(size=(n_points, 4)) * [2.0, 0.02, 0.02, 0.02]
    x[0] = x0
    u = np.column_stack([-0.008 + 0.02 * rng.normal(size=n_points),
                         11500.0 + 500 * rng.normal(size=n_points)])
    t = np.linspace(0.0, 1.0, n_points)
    return t, x, model.parameter_vector(HFB320_START), u


def readme_model(x, w, u):
    """The README's equations, written out in numpy independently of sympy."""
    V, al, th, q = x.T
    de, Fe = u.T
    CD0, CDV, CDal, CL0, CLV, CLal, Cm0, CmV, Cmal, Cmq, Cmde = w
    k = HFB320_CONSTANTS
    g, Sm, ScIy, ltIy, V0, m = k["g"], k["Sm"], k["ScIy"], k["ltIy"], k["V0"], k["m"]
    sig, rho, c = k["sigT"], k["rho"], k["c"]
    qbar = rho * V**2 / 2
    CD = CD0 + CDV * V / V0 + CDal * al
    CL = CL0 + CLV * V / V0 + CLal * al
    Cm = Cm0 + CmV * V / V0 + Cmal * al + Cmq * q * c / V0 + Cmde * de
    Vd = -Sm * qbar * CD + Fe * np.cos(al + sig) / m + g * np.sin(al - th)
    ald = (-Sm * qbar * CL / V - Fe * np.sin(al + sig) / (m * V) + q
           + g * np.cos(al - th) / V)
    qd = ScIy * qbar * Cm + ltIy * Fe
    ax = Sm * qbar * (CL * np.sin(al) - CD * np.cos(al)) + Fe * np.cos(sig) / m
    az = Sm * qbar * (-CL * np.cos(al) - CD * np.sin(al)) - Fe * np.sin(sig) / m
    return (np.column_stack([Vd, ald, q, qd]),
            np.column_stack([V, al, th, q, qd, ax, az]))


# Finite-difference helpers: a copy of those in tests/models/test_statespace.py
# (test folders are not packages, so they cannot import each other).

def fd_jacobians(model, t, x, w, u, eps=1e-6):
    N, n, nw, r = x.shape[0], model.n_states, model.n_parameters, model.n_outputs
    out = {"fx": np.zeros((N, n, n)), "hx": np.zeros((N, r, n)),
           "fw": np.zeros((N, n, nw)), "hw": np.zeros((N, r, nw))}
    for j in range(n):
        h = eps * np.maximum(1.0, np.abs(x[:, j]))
        xp, xm = x.copy(), x.copy()
        xp[:, j] += h
        xm[:, j] -= h
        ep, em = model.evaluate(t, xp, w, u), model.evaluate(t, xm, w, u)
        out["fx"][:, :, j] = (ep.f - em.f) / (2 * h[:, None])
        out["hx"][:, :, j] = (ep.h - em.h) / (2 * h[:, None])
    for j in range(nw):
        h = eps * max(1.0, abs(w[j]))
        wp, wm = w.copy(), w.copy()
        wp[j] += h
        wm[j] -= h
        ep, em = model.evaluate(t, x, wp, u), model.evaluate(t, x, wm, u)
        out["fw"][:, :, j] = (ep.f - em.f) / (2 * h)
        out["hw"][:, :, j] = (ep.h - em.h) / (2 * h)
    return out


def scaled_close(fd, exact, row_scale, col_scale, tol):
    s = col_scale[None, None, :] / row_scale[:, :, None]
    np.testing.assert_allclose(fd * s, exact * s, rtol=tol, atol=tol)


def test_structure(model):
    assert model.state_names == ("V", "alpha", "theta", "q")
    assert model.input_names == ("de", "Fe")
    assert model.output_names == ("V", "alpha", "theta", "q", "qdot", "ax", "az")
    assert model.parameter_names == ("CD0", "CDV", "CDal", "CL0", "CLV", "CLal",
                                     "Cm0", "CmV", "Cmal", "Cmq", "Cmde")
    assert tuple(HFB320_START) == model.parameter_names
    assert tuple(HFB320_X0) == model.state_names
    assert "HFB-320" in repr(model)


def test_matches_readme_equations(model):
    t, x, w, u = flight_points(model)
    f, h = readme_model(x, w, u)
    ev = model.evaluate(t, x, w, u)
    np.testing.assert_allclose(ev.f, f, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(ev.h, h, rtol=1e-12, atol=1e-15)


def test_qdot_output_is_rhs_of_q(model):
    i_q, i_qdot = model.index_of("state", "q")[0], model.index_of("output", "qdot")[0]
    assert model.output_expressions[i_qdot] == model.rhs_expressions[i_q]
    t, x, w, u = flight_points(model, 20, seed=4)
    ev = model.evaluate(t, x, w, u, order=1)
    np.testing.assert_array_equal(ev.h[:, i_qdot], ev.f[:, i_q])
    np.testing.assert_array_equal(ev.hw[:, i_qdot], ev.fw[:, i_q])


def test_jacobians_against_finite_differences(model):
    t, x, w, u = flight_points(model)
    ev = model.evaluate(t, x, w, u, order=1)
    fd = fd_jacobians(model, t, x, w, u)
    xs = np.maximum(1.0, np.abs(x)).max(axis=0)
    ws = np.maximum(1.0, np.abs(w))
    fs, hs = np.maximum(1.0, np.abs(ev.f)), np.maximum(1.0, np.abs(ev.h))
    for key, rows, cols in (("fx", fs, xs), ("fw", fs, ws), ("hx", hs, xs), ("hw", hs, ws)):
        scaled_close(fd[key], getattr(ev, key), rows, cols, 1e-6)


def test_jacobian_derivative_against_finite_differences(model):
    t, x, w, u = flight_points(model)
    rng = np.random.default_rng(2)
    xs = np.maximum(1.0, np.abs(x)).max(axis=0)
    ws = np.maximum(1.0, np.abs(w))
    dx = 0.1 * rng.normal(size=x.shape) * xs
    dw = 0.1 * rng.normal(size=w.shape) * ws
    eps = 1e-5
    dj = model.jacobian_derivative(t, x, w, u, dx, dw)
    ev = model.evaluate(t, x, w, u, order=1)
    ep = model.evaluate(t, x + eps * dx, w + eps * dw, u, order=1)
    em = model.evaluate(t, x - eps * dx, w - eps * dw, u, order=1)
    fs, hs = np.maximum(1.0, np.abs(ev.f)), np.maximum(1.0, np.abs(ev.h))
    for key, rows, cols in (("fx", fs, xs), ("fw", fs, ws), ("hx", hs, xs), ("hw", hs, ws)):
        fd = (getattr(ep, key) - getattr(em, key)) / (2 * eps)
        scaled_close(fd, getattr(dj, "d" + key), rows, cols, 1e-6)


def test_load(data):
    assert data["t"].shape == (601,)
    assert data["u"].shape == (601, 2)
    assert data["y"].shape == (601, 7)
    np.testing.assert_allclose(data["t"][[0, -1]], [0.0, 60.0], atol=1e-4)  # file rounding
    np.testing.assert_allclose(np.diff(data["t"]), 0.1, atol=1e-4)
    assert data["input_names"] == ("de", "Fe")
    assert data["output_names"] == hfb320_model().output_names
    assert data["output_units"][4] == "rad/s^2" and data["input_units"] == ("rad", "N")
    # The first sample is close to the README's initial state.
    np.testing.assert_allclose(data["y"][0, :4], list(HFB320_X0.values()), rtol=0.05,
                               atol=2e-3)


def test_load_with_explicit_folder_and_env(data, monkeypatch, tmp_path):
    folder = hfb320_data_path().parent
    assert load_hfb320(folder)["t"].shape == (601,)
    monkeypatch.setenv("LFTID_SHARED", str(folder.parents[2]))
    assert hfb320_data_path() == folder / "hfb320_1_10.asc"
    monkeypatch.setenv("LFTID_SHARED", str(tmp_path))
    with pytest.raises(FileNotFoundError, match="LFTID_SHARED"):
        load_hfb320()


def test_missing_file_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="HFB-320 data file not found"):
        load_hfb320(tmp_path)


def test_simulation_reproduces_measured_pitch_rate(model, data):
    t, U, Y = data["t"], data["u"], data["y"]
    w = model.parameter_vector(HFB320_START)
    x0 = model.state_vector(HFB320_X0)

    def f(tk, xk):
        # Inputs interpolated linearly between samples, as in the README.
        uk = np.array([[np.interp(tk, t, U[:, 0]), np.interp(tk, t, U[:, 1])]])
        return model.rhs(np.array([tk]), xk[None], w, uk)[0]

    sol = solve_ivp(f, (t[0], t[-1]), x0, t_eval=t, rtol=1e-6, atol=1e-9, max_step=0.1)
    assert sol.success, sol.message
    x = sol.y.T
    assert x.shape == (601, 4) and np.all(np.isfinite(x))
    y = model.output(t, x, w, U)
    assert np.all(np.isfinite(y))
    i_q = model.index_of("output", "q")[0]
    # The starting values are near the book's estimates: the pitch-rate
    # response has the measured shape (r ~ 0.80 here) and size.
    r = np.corrcoef(y[:, i_q], Y[:, i_q])[0, 1]
    assert r > 0.7, r
    assert 0.5 < np.std(y[:, i_q]) / np.std(Y[:, i_q]) < 2.0
    i_al = model.index_of("output", "alpha")[0]
    assert np.corrcoef(y[:, i_al], Y[:, i_al])[0, 1] > 0.9
