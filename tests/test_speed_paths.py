"""The fast paths of the fixed-grid simulator and of the grid, against plain references.

Every fast path (the compiled stage loop of an explicit-loop LFT, its numpy
loop, the generic loop) must give the numbers of the straightforward RK4
below to round-off, with numba and without it, and an estimation must end
at the same numbers whichever runs.
"""

import importlib

import numpy as np
import pytest

from benchmarks import _reference as _REF
from lftid import (
    CoulombViscous,
    Cubic,
    Elementwise,
    Freeplay,
    LFTModel,
    Linear,
    OddPower,
    Polynomial,
    Record,
    SmoothSaturation,
    StateSpaceModel,
    SympyElement,
    estimate,
)
from lftid.cases.cubic_damper import (
    CUBIC_DAMPER_GUESS,
    CUBIC_DAMPER_X0,
    cubic_damper,
    cubic_damper_record,
)
from lftid.grid import Grid, compiled_available, use_compiled
from lftid.models import elements as elements_mod
from lftid.numerics import rk4 as rk4_mod
from lftid.simulate import integrate_fixed

grid_mod = importlib.import_module("lftid.numerics.compiled")  # the switch behind lftid.grid
ss_mod = importlib.import_module("lftid.models.statespace")

MODES = [pytest.param(True, id="numba", marks=pytest.mark.skipif(
    not compiled_available(), reason="numba is not installed")),
    pytest.param(False, id="numpy")]
TOL = 1e-12


# The original one-point-per-call RK4, kept once in benchmarks/_reference.py (the
# "before" of the benchmarks), is the reference of these tests.


def ref_integrate(model, w, x0, grid, ev):
    """Reference RK4: nodes, midpoints (None after a failure), index of the failed step."""
    nodes, mids, ok, _ = _REF.integrate_fixed(model, w, x0, grid, ev)
    if ok:
        return nodes, mids, -1
    return nodes, None, int(np.argmax(np.isnan(nodes).any(axis=1))) - 1


def assert_close(actual, expected, tol=TOL):
    scale = np.maximum(np.max(np.abs(expected), axis=0, keepdims=True), 1e-300)
    err = np.max(np.abs(actual - expected) / scale)
    assert err <= tol, err


def oscillator(element, algebraic=False):
    """A two-state oscillator with the element on the velocity (and an input in the loop)."""
    return LFTModel([[0.0, 1.0], [-4.0, -0.2]], B1=[[0.0], [1.0]], B2=[[0.0], [-1.0]],
                    C1=np.eye(2), C2=[[0.0, 1.0]], D21=[[0.3]],
                    D22=[[0.2]] if algebraic else None, nonlinearity=element, inputs=["u"])


ELEMENTS = [
    ("linear", Linear("k1"), [0.7]),
    ("cubic", Cubic("be"), [0.5]),
    ("oddpower", OddPower(2.5, "c"), [0.4]),
    ("polynomial", Polynomial((0, 1, 3)), [0.1, 0.3, 0.5]),
    ("saturation", SmoothSaturation(), [1.5, 2.0]),
    ("coulomb", CoulombViscous(0.05), [0.3, 0.2]),
    ("freeplay", Freeplay(0.02), [2.0, 0.1]),
    ("sympy", SympyElement("a*sin(p) + b*p**3", parameters=("a", "b")), [0.6, 0.2]),
]


def record(zoh=False, n=41):
    t = np.linspace(0.0, 4.0, n)
    return Record(t, np.sign(np.sin(1.7 * t)) if zoh else np.sin(1.7 * t), inputs=["u"],
                  interpolation="zoh" if zoh else "linear")


def run_both(model, w, x0, rec, compiled, refine=3):
    grid = Grid.from_samples(rec.t, refine=refine)
    ev = grid.evaluation_points(rec)
    with use_compiled(compiled):
        got = integrate_fixed(model, np.asarray(w, dtype=float), np.asarray(x0, dtype=float),
                              grid, ev)
    ref = ref_integrate(model, np.asarray(w, dtype=float), np.asarray(x0, dtype=float), grid,
                        ev)
    return got, ref


@pytest.mark.parametrize("compiled", MODES)
@pytest.mark.parametrize("zoh", [False, True], ids=["linear-input", "zoh-input"])
@pytest.mark.parametrize("name, element, be", ELEMENTS, ids=[e[0] for e in ELEMENTS])
def test_lft_fast_simulation_equals_the_reference(name, element, be, zoh, compiled):
    model = oscillator(element)
    (xn, xm, ok, msg), (rn, rm, failed) = run_both(model, be, [0.8, 0.0], record(zoh), compiled)
    assert ok and failed < 0, msg
    assert_close(xn, rn)
    assert_close(xm, rm)


@pytest.mark.parametrize("compiled", MODES)
def test_two_channel_lft_with_several_elements_equals_the_reference(compiled):
    nl = Elementwise([Cubic("b1"), SmoothSaturation(parameters=("L", "g"))])
    model = LFTModel([[0.0, 1.0, 0.0], [-4.0, -0.2, 1.0], [0.0, -1.0, -0.5]],
                     B1=[[0.0], [1.0], [0.2]], B2=[[0.0, 0.0], [-1.0, 0.2], [0.0, -0.7]],
                     C1=np.eye(3)[:2], C2=[[0.0, 1.0, 0.0], [0.5, 0.0, 1.0]],
                     D21=[[0.1], [0.0]], nonlinearity=nl, inputs=["u"])
    (xn, xm, ok, msg), (rn, rm, _) = run_both(model, [0.5, 1.2, 1.7], [0.3, -0.1, 0.2],
                                              record(), compiled)
    assert ok, msg
    assert_close(xn, rn)
    assert_close(xm, rm)


@pytest.mark.parametrize("compiled", MODES)
@pytest.mark.parametrize("which", ["algebraic-loop", "linear-lft", "state-space"])
def test_other_models_take_the_generic_path_and_equal_the_reference(which, compiled):
    if which == "algebraic-loop":
        model, w, x0 = oscillator(Cubic("be"), algebraic=True), [0.5], [0.8, 0.0]
    elif which == "linear-lft":
        model = LFTModel([[0.0, 1.0], [-4.0, -0.2]], B1=[[0.0], [1.0]], C1=np.eye(2),
                         inputs=["u"])
        w, x0 = [], [0.8, 0.0]
    else:
        model = StateSpaceModel({"th": "om", "om": "-g*sin(th) - c*om + u"}, {"th": "th"},
                                inputs=["u"], parameters=["g", "c"])
        w, x0 = [9.0, 0.3], [1.0, 0.0]
    (xn, xm, ok, msg), (rn, rm, _) = run_both(model, w, x0, record(), compiled)
    assert ok, msg
    assert_close(xn, rn)
    assert_close(xm, rm)


@pytest.mark.parametrize("compiled", MODES)
def test_divergence_is_reported_at_the_same_step(compiled):
    model = LFTModel([[0.0, 1.0], [-1.0, 0.0]], B2=[[0.0], [1.0]], C1=[[1.0, 0.0]],
                     C2=[[0.0, 1.0]], nonlinearity=Cubic("be"))  # be > 0: finite-time blow-up
    t = np.linspace(0.0, 5.0, 51)
    rec = Record(t)
    grid = Grid.from_samples(t, refine=2)
    ev = grid.evaluation_points(rec)
    w, x0 = np.array([2.0]), np.array([0.0, 2.0])
    with use_compiled(compiled):
        xn, xm, ok, msg = integrate_fixed(model, w, x0, grid, ev)
    rn, _, failed = ref_integrate(model, w, x0, grid, ev)
    assert not ok and failed >= 0
    assert f"t = {grid.nodes[failed + 1]:.6g} s" in msg
    assert np.array_equal(np.isnan(xn), np.isnan(rn))
    assert np.all(np.isnan(xm))


def test_a_custom_rhs_is_honoured():
    model = cubic_damper()
    rec = cubic_damper_record(n_samples=21)
    grid = Grid.from_samples(rec.t, refine=2)
    ev = grid.evaluation_points(rec)
    xn, _, ok, _ = integrate_fixed(model, np.array([3.0, 0.8]), np.array([1.0, 0.0]), grid, ev,
                                   rhs=lambda t, x, u: -x)
    assert ok
    np.testing.assert_allclose(xn[-1], np.exp(-rec.t[-1]) * np.array([1.0, 0.0]), rtol=1e-3)


@pytest.mark.parametrize("compiled", MODES)
@pytest.mark.parametrize("name, element, be", ELEMENTS[:-1], ids=[e[0] for e in ELEMENTS[:-1]])
def test_scalar_element_code_equals_the_element(name, element, be, compiled):
    be = np.asarray(be, dtype=float)
    p = np.concatenate([np.linspace(-3.0, 3.0, 61), [0.0, 1e-9, -1e-9, 0.1, -0.1, 40.0, -40.0]])
    code, par = element.scalar_form(be)
    par = np.asarray(par, dtype=float)
    fn = elements_mod.scalar_value
    if compiled:
        rk4_mod.kernels()
        fn = elements_mod.scalar_value
    else:
        fn = getattr(fn, "py_func", fn)
    got = np.array([fn(code, float(v), par) for v in p])
    want = element.evaluate_scalar(p, be).q
    np.testing.assert_allclose(got, want, rtol=1e-14, atol=1e-15)


def test_elements_without_scalar_code_use_the_element_itself():
    class MyCubic(Cubic):
        pass

    assert MyCubic("be").scalar_form(np.array([1.0])) is None
    assert SmoothSaturation().scalar_form(np.array([0.0, 1.0])) is None


@pytest.mark.parametrize("method", ["ql2", "kogan", "tangent-hyperbolas"])
def test_estimation_is_the_same_with_and_without_numba(method):
    if not compiled_available():
        pytest.skip("numba is not installed")
    model = cubic_damper()
    rec = cubic_damper_record(noise=0.01, n_samples=101)
    out = []
    for compiled in (True, False):
        with use_compiled(compiled):
            out.append(estimate(model, rec, CUBIC_DAMPER_GUESS, x0=CUBIC_DAMPER_X0,
                                estimate_x0="all", method=method, tol=1e-10))
    a, b = out
    assert a.n_steps == b.n_steps and a.converged and b.converged
    for k in a.params:
        assert abs(a.params[k] - b.params[k]) <= TOL * abs(b.params[k])
    assert abs(a.cost - b.cost) <= 1e-10 * b.cost


def test_use_compiled_switches_and_restores(monkeypatch):
    before = grid_mod.compiled_enabled()
    with use_compiled(False):
        assert not grid_mod.compiled_enabled()
    assert grid_mod.compiled_enabled() == before
    monkeypatch.setattr(grid_mod, "_NUMBA_FOUND", False)
    with pytest.raises(ImportError, match="numba"):
        with use_compiled(True):
            pass
    assert not grid_mod.compiled_available()


def ref_nodes(t, refine, max_step=None):
    dt = np.diff(t)
    counts = np.full(dt.shape, int(refine))
    if max_step is not None:
        counts = np.maximum(counts, np.ceil(dt / max_step).astype(int))
    pieces = [t[:1]]
    for i, c in enumerate(counts):
        pieces.append(t[i] + dt[i] * np.arange(1, c + 1) / c)
    nodes = np.concatenate(pieces)
    nodes[np.concatenate([[0], np.cumsum(counts)])] = t
    return nodes


@pytest.mark.parametrize("refine, max_step", [(1, None), (4, None), (2, 0.07)])
def test_vectorised_grid_is_bitwise_the_loop(refine, max_step):
    rng = np.random.default_rng(5)
    t = np.cumsum(rng.uniform(0.01, 0.3, 200))
    g = Grid.from_samples(t, refine=refine, max_step=max_step)
    assert np.array_equal(g.nodes, ref_nodes(t, refine, max_step))
    assert np.array_equal(g.nodes[g.sample_nodes], t)


def test_simulate_rk4_uses_the_fast_path_and_agrees_with_the_adaptive_one():
    model = cubic_damper()
    rec = cubic_damper_record(n_samples=101)
    from lftid import simulate
    fixed = simulate(model, CUBIC_DAMPER_GUESS, CUBIC_DAMPER_X0, rec, integrator="RK4", refine=8)
    adaptive = simulate(model, CUBIC_DAMPER_GUESS, CUBIC_DAMPER_X0, rec)
    np.testing.assert_allclose(fixed.y, adaptive.y, atol=1e-7)


@pytest.mark.parametrize("rhs", ["x**2", "sqrt(1 - x)", "exp(50*x)"],
                         ids=["blow-up", "domain", "overflow"])
def test_state_space_divergence_is_reported_at_the_step_of_the_reference(rhs):
    model = StateSpaceModel({"x": rhs}, {"y": "x"})
    t = np.linspace(0.0, 3.0, 31)
    rec = Record(t)
    grid = Grid.from_samples(t, refine=2)
    ev = grid.evaluation_points(rec)
    w, x0 = np.zeros(0), np.array([0.9])
    xn, _xm, ok, msg = integrate_fixed(model, w, x0, grid, ev)
    rn, _, failed = ref_integrate(model, w, x0, grid, ev)
    assert (not ok) == (failed >= 0)
    if failed >= 0:
        assert f"t = {grid.nodes[failed + 1]:.6g} s" in msg
    assert np.array_equal(np.isnan(xn), np.isnan(rn))
    assert_close(xn[np.isfinite(rn[:, 0])], rn[np.isfinite(rn[:, 0])])


@pytest.mark.parametrize("bad", ["raises", "disagrees"])
def test_state_space_functions_without_a_math_form_fall_back_to_numpy(monkeypatch, bad):
    model = StateSpaceModel({"x": "-x**3 + u"}, {"y": "x"}, inputs=["u"])

    def fake(*args, **kwargs):
        if bad == "raises":
            def fn(*a):
                raise NameError("besselj")
        else:
            def fn(*a):
                return [1.0]
        return fn

    monkeypatch.setattr(ss_mod.sympy, "lambdify", fake)
    (xn, xm, ok, msg), (rn, rm, _) = run_both(model, [], [0.5], record(), False)
    assert ok, msg
    assert_close(xn, rn)
    assert_close(xm, rm)
    assert model.float_rhs() is None


def test_a_numba_that_does_not_load_falls_back_to_numpy_with_a_warning(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "numba", None)  # `import numba` raises ImportError
    monkeypatch.setattr(grid_mod, "_NUMBA_FOUND", True)
    monkeypatch.setitem(grid_mod._compiled, "on", True)
    monkeypatch.setattr(rk4_mod, "_COMPILED", {})  # the one cache of the compiled loops
    model = oscillator(Cubic("be"))
    with pytest.warns(UserWarning, match="does not load"):
        (xn, xm, ok, msg), (rn, rm, _) = run_both(model, [0.5], [0.8, 0.0], record(), True)
    assert ok, msg
    assert_close(xn, rn)
    assert_close(xm, rm)
    assert not grid_mod.compiled_available()
