"""StateSpaceModel: values, exact Jacobians and their directional derivatives."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest
import sympy

from lftid.models.statespace import StateSpaceModel
from lftid.models.symbolic import as_expression

W = np.array([0.3, 0.8, -1.2])  # a, b, c


def pendulum() -> StateSpaceModel:
    """Parameters in nonlinear places, explicit time and input dependence."""
    return StateSpaceModel(
        {"theta": "omega",
         "omega": "-g0/l*exp(a)*sin(theta) - damp + drive + a*b*theta**2/(1 + c**2)"},
        {"theta": "theta",  # an output may share a state's name
         "y2": "sin(theta)*c**2 + omega*tau",
         "E": "exp(-b*t)*omega**2/2 + a*cos(theta)*damp"},
        inputs=["tau"], parameters=["a", "b", "c"],
        constants={"g0": 9.81, "l": 0.7},
        definitions={"damp": "b**2*omega", "drive": "c*tau*cos(t) + damp*tau"},
        name="pendulum",
    )


def reference(t, x, w, u):
    """The pendulum written out in numpy."""
    th, om = x[:, 0], x[:, 1]
    a, b, c = w
    tau = u[:, 0]
    damp = b**2 * om
    drive = c * tau * np.cos(t) + damp * tau
    f = np.stack([om, -9.81 / 0.7 * np.exp(a) * np.sin(th) - damp + drive
                  + a * b * th**2 / (1 + c**2)], axis=1)
    h = np.stack([th, np.sin(th) * c**2 + om * tau,
                  np.exp(-b * t) * om**2 / 2 + a * np.cos(th) * damp], axis=1)
    return f, h


def points(n_points=6, seed=0):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 2.5, n_points)
    x = rng.normal(size=(n_points, 2))
    u = rng.normal(size=(n_points, 1))
    return t, x, u


# -- finite-difference checks, shared in spirit with the HFB-320 test ---------

def fd_jacobians(model, t, x, w, u, eps=1e-6):
    """Central differences of f and h in x (per point) and in w."""
    N, n, nw = x.shape[0], model.n_states, model.n_parameters
    r = model.n_outputs
    fx, hx = np.zeros((N, n, n)), np.zeros((N, r, n))
    fw, hw = np.zeros((N, n, nw)), np.zeros((N, r, nw))
    for j in range(n):
        h = eps * np.maximum(1.0, np.abs(x[:, j]))
        xp, xm = x.copy(), x.copy()
        xp[:, j] += h
        xm[:, j] -= h
        ep, em = model.evaluate(t, xp, w, u), model.evaluate(t, xm, w, u)
        fx[:, :, j] = (ep.f - em.f) / (2 * h[:, None])
        hx[:, :, j] = (ep.h - em.h) / (2 * h[:, None])
    for j in range(nw):
        h = eps * max(1.0, abs(w[j]))
        wp, wm = w.copy(), w.copy()
        wp[j] += h
        wm[j] -= h
        ep, em = model.evaluate(t, x, wp, u), model.evaluate(t, x, wm, u)
        fw[:, :, j] = (ep.f - em.f) / (2 * h)
        hw[:, :, j] = (ep.h - em.h) / (2 * h)
    return {"fx": fx, "fw": fw, "hx": hx, "hw": hw}


def scaled_close(fd, exact, row_scale, col_scale, tol):
    """Compare Jacobian-like arrays entry by entry in units of the row/column scales."""
    s = col_scale[None, None, :] / row_scale[:, :, None]
    np.testing.assert_allclose(fd * s, exact * s, rtol=tol, atol=tol)


def check_jacobians(model, t, x, w, u, tol=1e-6):
    ev = model.evaluate(t, x, w, u, order=1)
    fd = fd_jacobians(model, t, x, w, u)
    xs = np.maximum(1.0, np.abs(x)).max(axis=0)
    ws = np.maximum(1.0, np.abs(w))
    fs = np.maximum(1.0, np.abs(ev.f))
    hs = np.maximum(1.0, np.abs(ev.h))
    scaled_close(fd["fx"], ev.fx, fs, xs, tol)
    scaled_close(fd["fw"], ev.fw, fs, ws, tol)
    scaled_close(fd["hx"], ev.hx, hs, xs, tol)
    scaled_close(fd["hw"], ev.hw, hs, ws, tol)


def check_jacobian_derivative(model, t, x, w, u, seed=1, eps=1e-5, tol=1e-6):
    rng = np.random.default_rng(seed)
    xs = np.maximum(1.0, np.abs(x)).max(axis=0)
    ws = np.maximum(1.0, np.abs(w))
    dx = 0.1 * rng.normal(size=x.shape) * xs
    dw = 0.1 * rng.normal(size=w.shape) * ws
    dj = model.jacobian_derivative(t, x, w, u, dx, dw)
    ep = model.evaluate(t, x + eps * dx, w + eps * dw, u, order=1)
    em = model.evaluate(t, x - eps * dx, w - eps * dw, u, order=1)
    ev = model.evaluate(t, x, w, u, order=1)
    fs = np.maximum(1.0, np.abs(ev.f))
    hs = np.maximum(1.0, np.abs(ev.h))
    for key, rows, cols in (("fx", fs, xs), ("fw", fs, ws), ("hx", hs, xs), ("hw", hs, ws)):
        fd = (getattr(ep, key) - getattr(em, key)) / (2 * eps)
        scaled_close(fd, getattr(dj, "d" + key), rows, cols, tol)


# -- tests ------------------------------------------------------------------------

def test_values_match_numpy_reference():
    m = pendulum()
    t, x, u = points()
    ev = m.evaluate(t, x, W, u)
    f, h = reference(t, x, W, u)
    np.testing.assert_allclose(ev.f, f, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(ev.h, h, rtol=1e-13, atol=1e-13)
    assert ev.fx is None and ev.hw is None
    # Vectorised over time: the same as point by point.
    for k in range(len(t)):
        one = m.evaluate(t[k:k + 1], x[k:k + 1], W, u[k:k + 1], order=1)
        full = m.evaluate(t, x, W, u, order=1)
        np.testing.assert_allclose(one.fx[0], full.fx[k], rtol=1e-14)
        np.testing.assert_allclose(one.hw[0], full.hw[k], rtol=1e-14)


def test_shapes_and_names():
    m = pendulum()
    t, x, u = points(4)
    ev = m.evaluate(t, x, W, u, order=1)
    assert (ev.f.shape, ev.h.shape) == ((4, 2), (4, 3))
    assert (ev.fx.shape, ev.fw.shape, ev.hx.shape, ev.hw.shape) == \
        ((4, 2, 2), (4, 2, 3), (4, 3, 2), (4, 3, 3))
    assert m.state_names == ("theta", "omega")
    assert m.output_names == ("theta", "y2", "E")
    assert m.input_names == ("tau",)
    assert m.parameter_names == ("a", "b", "c")
    assert m.index_of("output", "theta") == [0]
    text = repr(m)
    for nm in ("pendulum", "theta", "omega", "tau", "y2", "E", "'a'", "'b'", "'c'"):
        assert nm in text


def test_jacobians_against_finite_differences():
    m = pendulum()
    t, x, u = points()
    check_jacobians(m, t, x, W, u)


def test_jacobian_derivative_against_finite_differences():
    m = pendulum()
    t, x, u = points()
    check_jacobian_derivative(m, t, x, W, u)


def test_jacobian_derivative_is_linear_in_direction():
    m = pendulum()
    t, x, u = points()
    rng = np.random.default_rng(3)
    d1 = (rng.normal(size=x.shape), rng.normal(size=3))
    d2 = (rng.normal(size=x.shape), rng.normal(size=3))
    a = m.jacobian_derivative(t, x, W, u, *d1)
    b = m.jacobian_derivative(t, x, W, u, *d2)
    c = m.jacobian_derivative(t, x, W, u, 2 * d1[0] - d2[0], 2 * d1[1] - d2[1])
    for key in ("dfx", "dfw", "dhx", "dhw"):
        np.testing.assert_allclose(getattr(c, key), 2 * getattr(a, key) - getattr(b, key),
                                   rtol=1e-12, atol=1e-12)


def test_constants_and_definitions_are_substituted():
    m = pendulum()
    names = {str(s) for e in (*m.rhs_expressions, *m.output_expressions)
             for s in e.free_symbols}
    assert names <= {"theta", "omega", "tau", "a", "b", "c", "t"}
    assert dict(m.constants) == {"g0": 9.81, "l": 0.7}
    assert set(m.definitions) == {"damp", "drive"}
    b, om = m.symbols["b"], m.symbols["omega"]
    assert sympy.simplify(m.definitions["damp"] - b**2 * om) == 0


def test_definition_may_not_use_a_later_one():
    with pytest.raises(ValueError, match=r"definition 'A'.*unknown names \['B'\]"):
        StateSpaceModel({"x": "-A*x"}, {"y": "x"},
                        definitions={"A": "2*B", "B": "x**2"})


def test_sequence_form_and_default_names():
    x1, k = sympy.symbols("x1 k")  # plain symbols: matched to the model's by name
    m = StateSpaceModel([-k * x1**3], [x1, 2 * x1], parameters=["k"])
    assert m.state_names == ("x1",)
    assert m.output_names == ("y1", "y2")
    ev = m.evaluate([0.0], [[2.0]], [0.5], None, order=1)
    np.testing.assert_allclose(ev.f, [[-4.0]])
    np.testing.assert_allclose(ev.fx, [[[-6.0]]])
    np.testing.assert_allclose(ev.fw, [[[-8.0]]])


def test_states_reorder_a_mapping():
    m = StateSpaceModel({"a": "b", "b": "-a"}, {"y": "a"}, states=["b", "a"])
    assert m.state_names == ("b", "a")
    np.testing.assert_allclose(m.rhs([0.0], [[1.0, 2.0]], [], None), [[-2.0, 1.0]])
    with pytest.raises(ValueError, match="states"):
        StateSpaceModel({"a": "b", "b": "-a"}, {"y": "a"}, states=["b", "c"])


def test_custom_time_name_and_no_parameters():
    m = StateSpaceModel({"x": "-x + sin(tau)"}, {"y": "x"}, time="tau")
    ev = m.evaluate([0.5, 1.0], [[0.0], [1.0]], [], None, order=1)
    np.testing.assert_allclose(ev.f[:, 0], [np.sin(0.5), -1 + np.sin(1.0)])
    assert ev.fw.shape == (2, 1, 0) and ev.hw.shape == (2, 1, 0)
    dj = m.jacobian_derivative([0.5, 1.0], [[0.0], [1.0]], [], None, [[1.0], [1.0]], [])
    assert dj.dfw.shape == (2, 1, 0)
    np.testing.assert_array_equal(dj.dfx, 0.0)


def test_symbol_named_like_a_numpy_function():
    # Compiled code must not let a model symbol shadow numpy's `sin`.
    th, sin_gain = sympy.Symbol("th"), sympy.Symbol("sin")
    m = StateSpaceModel({"th": -sin_gain * sympy.sin(th)}, {"y": th}, parameters=["sin"])
    np.testing.assert_allclose(m.rhs([0.0], [[0.3]], [2.0], None), [[-2 * np.sin(0.3)]])


# -- errors -------------------------------------------------------------------------

def test_unknown_symbol_names_expression_and_symbol():
    with pytest.raises(ValueError, match=r"rhs of state 'omega'.*unknown names \['kk'\]"):
        StateSpaceModel({"theta": "omega", "omega": "-kk*theta"}, {"y": "theta"},
                        parameters=["k"])
    with pytest.raises(ValueError, match=r"output 'y'.*unknown names \['z'\]"):
        StateSpaceModel({"x": "-x"}, {"y": "x + z"})
    with pytest.raises(ValueError, match=r"unknown names \['f\(\)'\]"):
        StateSpaceModel({"x": "-f(x)"}, {"y": "x"})


def test_imaginary_unit_rejected():
    with pytest.raises(ValueError, match="imaginary unit"):
        StateSpaceModel({"x": "-I*x"}, {"y": "x"})


def test_unparsable_expression():
    with pytest.raises(ValueError, match="cannot parse"):
        StateSpaceModel({"x": "-x +* 2"}, {"y": "x"})


def test_duplicate_state_names():
    with pytest.raises(ValueError, match=r"`states` repeats the names \['x'\]"):
        StateSpaceModel(["-x", "x"], ["x"], states=["x", "x"])


@pytest.mark.parametrize("kw", [
    dict(inputs=["theta"]),
    dict(parameters=["theta"]),
    dict(constants={"theta": 1.0}),
    dict(definitions={"theta": "1"}),
    dict(time="theta"),
])
def test_name_used_twice(kw):
    with pytest.raises(ValueError, match="'theta' is used both as a state"):
        StateSpaceModel({"theta": "omega", "omega": "-theta"}, {"y": "theta"}, **kw)


def test_bad_names_and_arguments():
    with pytest.raises(ValueError, match="not a valid identifier"):
        StateSpaceModel({"x": "-x"}, {"y": "x"}, parameters=["lambda"])
    with pytest.raises(ValueError, match="at least one output"):
        StateSpaceModel({"x": "-x"}, {})
    with pytest.raises(TypeError, match="mapping"):
        StateSpaceModel("-x", {"y": "x"})


@pytest.mark.parametrize("which, bad, expected", [
    ("t", np.zeros((5, 1)), r"`t` has shape \(5, 1\); expected \(N,\)"),
    ("x", np.zeros((5, 3)), r"`x` has shape \(5, 3\); expected \(N, n\) = \(5, 2\)"),
    ("x", np.zeros(2), r"`x` has shape \(2,\); expected \(N, n\) = \(5, 2\)"),
    ("w", np.zeros(4), r"`w` has shape \(4,\); expected \(nw,\) = \(3,\)"),
    ("u", np.zeros((4, 1)), r"`u` has shape \(4, 1\); expected \(N, m\) = \(5, 1\)"),
    ("u", None, r"`u` has shape \(\)"),
])
def test_wrong_shapes(which, bad, expected):
    m = pendulum()
    t, x, u = points(5)
    args = dict(t=t, x=x, w=W, u=u)
    args[which] = bad
    with pytest.raises(ValueError, match=expected):
        m.evaluate(**args, order=1)


@pytest.mark.parametrize("which, bad, expected", [
    ("dx", np.zeros((4, 2)), r"`dx` has shape \(4, 2\); expected \(N, n\) = \(5, 2\)"),
    ("dw", np.zeros((5, 3)), r"`dw` has shape \(5, 3\); expected \(nw,\) = \(3,\)"),
])
def test_wrong_direction_shapes(which, bad, expected):
    m = pendulum()
    t, x, u = points(5)
    args = dict(dx=np.zeros_like(x), dw=np.zeros(3))
    args[which] = bad
    with pytest.raises(ValueError, match=expected):
        m.jacobian_derivative(t, x, W, u, **args)


def test_bad_order():
    m = pendulum()
    t, x, u = points(2)
    with pytest.raises(ValueError, match="`order`"):
        m.evaluate(t, x, W, u, order=2)


def test_immutable_and_picklable():
    m = pendulum()
    with pytest.raises(AttributeError, match="immutable"):
        m.state_names = ("a", "b")
    with pytest.raises(AttributeError):
        del m.name
    t, x, u = points()
    for other in (pickle.loads(pickle.dumps(m)), copy.deepcopy(m)):
        assert repr(other) == repr(m)
        a, b = m.evaluate(t, x, W, u, order=1), other.evaluate(t, x, W, u, order=1)
        np.testing.assert_array_equal(a.fw, b.fw)
        np.testing.assert_array_equal(a.h, b.h)


def test_a_python_builtin_name_is_a_clear_parse_error():
    # sympify("all") is Python's `all`, not an expression (found by the config fuzz test)
    with pytest.raises(ValueError, match="'all' is not an expression"):
        as_expression("all", {"x": sympy.Symbol("x")}, "rhs.x")
